//! Elastic smooth spheres (r_n = 1, r_t = −1) between static walls: energy and horizontal
//! momentum conserved to round-off over 10⁶ pair collisions, no overlap beyond 1e-10σ, and
//! equipartition between horizontal and vertical degrees of freedom; perfectly rough elastic
//! spheres and walls (r_t = 1): energy, spins included.
use shallowbox::edmd::init::{gaussian, place};
use shallowbox::edmd::{Config, Counts, System};
use shallowbox::impact::{Column, SineSolver, Solver};
use shallowbox::kernel::Material;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;

fn elastic_system(n: usize, lx: f64, ly: f64, h: f64, g: f64, seed: u64, vz0: bool) -> System<SineSolver> {
    elastic_system_of(n, lx, ly, h, g, seed, vz0, Material::smooth(1.0))
}

#[allow(clippy::too_many_arguments)]
fn elastic_system_of(
    n: usize,
    lx: f64,
    ly: f64,
    h: f64,
    g: f64,
    seed: u64,
    vz0: bool,
    m: Material,
) -> System<SineSolver> {
    // A = 0: static walls
    let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(h, g));
    let d = 0.5 * (h - 1.0);
    let cfg = Config {
        lx,
        ly,
        horizon: s.period(),
        tc: 0.0,
        tc_walls: false,
        v0: 0.0,
        chatter_window: 1e-9,
        press_speed: 0.01,
        settle_speed: 0.01,
        gg: m,
        gw: m,
    };
    let r = place(n, lx, ly, d, 0.0, seed).unwrap();
    let mut v = gaussian(n, 1.0, seed + 1);
    if !vz0 {
        for x in &mut v {
            x[2] = 0.0;
        }
    }
    let w = gaussian(n, 0.5, seed + 2);
    System::new(s, cfg, &r, &v, &w)
}

/// Total energy (kinetic + rotational + potential g z) and horizontal momentum at `t`.
fn invariants(sys: &System<SineSolver>, t: PhaseTime) -> (f64, [f64; 2]) {
    let mut e = 0.0;
    let mut p = [0.0, 0.0];
    for (r, v, w) in sys.snapshot(t) {
        e += 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            + 0.05 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            + sys.g() * r[2];
        p[0] += v[0];
        p[1] += v[1];
    }
    (e, p)
}

fn conservation(g: f64) {
    conservation_of(g, Material::smooth(1.0), true);
}

/// Energy (and with smooth walls, which take no horizontal impulse, horizontal momentum) over
/// 10⁶ pair collisions of 400 grains of material `m`, grains and walls alike; the run's counts.
fn conservation_of(g: f64, m: Material, momentum: bool) -> Counts {
    let mut sys = elastic_system_of(400, 30.0, 12.0, 1.8, g, 11, true, m);
    let t0 = PhaseTime::ZERO;
    let (e0, p0) = invariants(&sys, t0);
    let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
    let mut worst_overlap: f64 = 0.0;
    let target = 1_000_000;
    while sys.counts.pair < target {
        for _ in 0..100_000 {
            sys.step(far);
        }
        worst_overlap = worst_overlap.max(sys.max_overlap_at(sys.now));
    }
    let (e1, p1) = invariants(&sys, sys.now);
    let scale = e0.abs().max(1.0);
    println!(
        "g = {g}: {} pair collisions, {} events, t = {} T, ΔE/E = {:e}, Δp = {:e} {:e}, max overlap at collisions {:e}, at checks {:e}",
        sys.counts.pair,
        sys.counts.events,
        sys.now.periods(sys.period()),
        (e1 - e0) / scale,
        p1[0] - p0[0],
        p1[1] - p0[1],
        sys.counts.max_overlap,
        worst_overlap
    );
    assert!(((e1 - e0) / scale).abs() < 1e-10, "energy drift {}", (e1 - e0) / scale);
    assert!(!momentum || (p1[0] - p0[0]).abs() < 1e-9 && (p1[1] - p0[1]).abs() < 1e-9);
    assert!(sys.counts.max_overlap < 1e-10, "overlap {}", sys.counts.max_overlap);
    assert!(worst_overlap < 1e-10, "overlap {worst_overlap}");
    assert_eq!(sys.counts.pair_tc, 0);
    sys.counts
}

#[test]
fn elastic_smooth_conserve_without_gravity() {
    conservation(0.0);
}

#[test]
fn elastic_smooth_conserve_with_gravity() {
    conservation(1.0);
}

#[test]
fn equipartition_between_static_walls() {
    // start with no vertical motion at all: collisions alone must feed the vertical degree
    let mut sys = elastic_system(300, 25.0, 12.0, 1.8, 0.0, 5, false);
    let period = sys.period();
    let (mut th, mut tv, mut k) = (0.0, 0.0, 0u64);
    for m in 1..=400u64 {
        let t = PhaseTime { n: m as i64, tau: 0.0 };
        sys.run_until(t, u64::MAX);
        if m <= 100 {
            continue; // relaxation
        }
        for (_, v, _) in sys.snapshot(t) {
            th += 0.5 * (v[0] * v[0] + v[1] * v[1]);
            tv += v[2] * v[2];
        }
        k += 1;
    }
    let ratio = tv / th;
    println!("T_v/T_h = {ratio} over {k} samples ({} collisions, t = {} T)", sys.counts.pair, sys.now.periods(period));
    // samples 1 period apart are ~10 collisions per grain apart: ~3e4 nearly independent
    // samples of each degree; the ratio's noise is ~1%
    assert!((ratio - 1.0).abs() < 0.03, "T_v/T_h = {ratio}");
}

/// Perfectly rough elastic spheres and walls (r_n = r_t = 1, always sticking): every
/// collision reverses the normal and the tangential relative velocity of the contact points,
/// which keeps the kinetic energy of translation and rotation (COLLISIONS.md), so between static
/// walls the total energy is conserved, the spins taking their share; the rough walls take
/// horizontal impulse, so momentum is not.
#[test]
fn elastic_rough_conserve_energy_with_and_without_gravity() {
    for g in [0.0, 1.0] {
        let c = conservation_of(g, Material { rn: 1.0, rt: 1.0, mu_s: 1e9, mu_d: 0.3 }, false);
        // every collision on the rough branch that exchanges energy with the spins
        assert!(c.pair_stick == c.pair && c.wall_stick == c.wall_bottom + c.wall_top && c.wall_stick > 0, "{c:?}");
    }
}
