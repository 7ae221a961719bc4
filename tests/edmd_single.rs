//! One grain with no horizontal velocity and no spin: the EDMD's wall impacts are the single-grain
//! map's (`map::Bouncer`, searching flights over the EDMD's window), bit for bit, for the sine
//! and the parabolic drive, including chatter replaced by riding the wall (the 1D map as the
//! exact special case of the 3D engine), over the command line's whole working range.
use shallowbox::edmd::{Config, System};
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::kernel::Material;
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, Sine, WallMotion};

mod common;
use common::{Drive, Problem, RefOutcome};

fn cfg<S: Solver>(s: &S, rn: f64) -> Config {
    let m = Material { rn, rt: 0.5, mu_s: 0.3, mu_d: 0.2 };
    Config {
        lx: 3.0,
        ly: 3.0,
        horizon: s.period(),
        tc: 0.0,
        tc_walls: false,
        v0: 0.0,
        chatter_window: shallowbox::map::bounce::CHATTER_WINDOW,
        press_speed: 0.01,
        settle_speed: 0.01,
        gg: m,
        gw: m,
    }
}

/// A wall impact: side, time, u_in, u_out.
type Hit = (Side, PhaseTime, f64, f64);

/// The first `n` impacts of the map and of the EDMD from one grain at lab height `z0` with
/// velocity `v0` at t = 0 (fewer where the map's grain sticks for good or idles), and the
/// EDMD's chatter-to-riding switches; no horizontal motion or spin appears in the EDMD.
fn impacts<S: Solver>(s: S, rn: f64, z0: f64, v0: f64, n: usize) -> (Vec<Hit>, Vec<Hit>, u64) {
    let c = cfg(&s, rn);
    let mut sys = System::new(s.clone(), c, &[[1.5, 1.5, z0]], &[[0.0, 0.0, v0]], &[[0.0; 3]]);
    sys.wall_log = Some(Vec::new());
    let st = s.state_at(PhaseTime::ZERO, z0, v0);
    // the EDMD searches a wall flight one period at a time (its `horizon`); the map with the
    // same window
    let mut b = Bouncer::new(s, rn, st).with_window(c.horizon);
    let mut hits = Vec::with_capacity(n);
    while hits.len() < n {
        match b.next() {
            Some(Event::Impact { side, t, u_in, u_out, .. }) => hits.push((side, t, u_in, u_out)),
            Some(Event::StuckForever { .. }) | Some(Event::Idle { .. }) | None => break,
            _ => {}
        }
    }
    let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
    while sys.wall_log.as_ref().unwrap().len() < hits.len() {
        assert!(sys.step(far), "EDMD ran out of events");
    }
    let log = sys.wall_log.take().unwrap().iter().map(|e| (e.side, e.t, e.u_in, e.u_out)).collect();
    let g = &sys.grains[0];
    assert_eq!((g.v[0], g.v[1], g.w), (0.0, 0.0, [0.0; 3]));
    (hits, log, sys.counts.ride)
}

/// Whether two impacts are the same, bit for bit.
fn same(a: &Hit, b: &Hit) -> bool {
    a.0 == b.0 && a.1 == b.1 && a.2.to_bits() == b.2.to_bits() && a.3.to_bits() == b.3.to_bits()
}

/// Compare the first `n` impacts; returns how many chatter-to-riding switches occurred.
fn compare<S: Solver>(s: S, rn: f64, z0: f64, v0: f64, n: usize) -> u64 {
    let (hits, log, rides) = impacts(s, rn, z0, v0, n);
    for (k, (h, e)) in hits.iter().zip(log.iter()).enumerate() {
        assert!(same(h, e), "impact {k}: map {h:?}, EDMD {e:?}");
    }
    rides
}

#[test]
fn sine_high_bounce_matches_the_map() {
    let s = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, Column::new(1.82, 1.0));
    compare(s, 0.8, 0.0, 0.0, 20_000);
}

#[test]
fn sine_with_sticking_matches_the_map() {
    // Γ = 2.5 on the floor: chatter collapses into riding and release every period
    let s = SineSolver::new(Sine { amp: 0.025, omega: 10.0 }, Column::new(1.82, 1.0));
    let rides = compare(s, 0.5, -0.3, 0.0, 5_000);
    assert!(rides > 10, "riding exercised: {rides}");
}

#[test]
fn parabolic_matches_the_map() {
    for beta in [0.1, 0.5, 0.75] {
        let s = ParabolicSolver::new(Parabolic::new(0.29, 10.0, beta), Column::new(1.8, 1.0));
        compare(s, 0.91, 0.1, 0.5, 20_000);
    }
}

#[test]
fn parabolic_with_sticking_matches_the_map() {
    let s = ParabolicSolver::new(Parabolic::new(0.03, 10.0, 0.3), Column::new(1.8, 1.0));
    let rides = compare(s, 0.5, 0.0, 0.0, 5_000);
    assert!(rides > 10, "riding exercised: {rides}");
}

/// Without gravity, under the parabolic drive at β = 0.999 and ω = 1000, a flight spans tens of
/// thousands of one-period search windows. Both the map and the EDMD go on from the lab-frame
/// line of the flight's start at every window's end, and they agree bit for bit. Between two
/// impacts the lab velocity stays constant to the rounding of one window's arcs. Before, the
/// windows' rounded wall-frame increments added up: the first impact arrived with
/// v_in = 1 − 1.1e-8, and in a box of h = 100σ one impact came 14 periods late.
#[test]
fn parabolic_without_gravity_keeps_its_lab_speed_and_matches_the_map() {
    let s = ParabolicSolver::new(Parabolic::new(0.001, 1000.0, 0.999), Column::new(1.82, 0.0));
    compare(s.clone(), 0.8, 0.0, 1.0, 40);
    // one window's arcs: four rounded increments of at most max|y″|·T each
    let bound = 4.0 * s.accel_bound() * s.period() * f64::EPSILON;
    let st = s.state_at(PhaseTime::ZERO, 0.0, 1.0);
    let mut b = Bouncer::new(s.clone(), 0.8, st);
    let mut v_lab = 1.0;
    for k in 0..40 {
        let Some(Event::Impact { u_in, u_out, wall_v, .. }) = b.next_impact() else { panic!("impact {k}") };
        let v_in = u_in + wall_v;
        assert!((v_in - v_lab).abs() <= bound, "impact {k}: v_in {v_in}, flew at {v_lab} (bound {bound:e})");
        v_lab = u_out + wall_v;
    }
}

/// Under gravity at extreme β (ω = 1000, A = 0.001σ) a grain thrown from near the floor at
/// 2√(gσ) reaches the lid after 72 periods, 72 one-period search windows of the EDMD. It goes on
/// from its own lab parabola at every window's end, as the map does, so its impact lands where
/// the closed form puts it, to the rounding of the root and of the lab velocity rebuilt from
/// the wall frame. Before, each window went on from the searched state and the up-stroke's or
/// down-stroke's rounded arcs added up: at β = 0.999 the impact came 1.5·10⁻⁹ late with v_in off
/// by 1.4·10⁻⁸, at β = 0.99 1.5·10⁻¹¹ early, at β = 0.01 and 0.001 4·10⁻¹⁴ and 4·10⁻¹³ late.
#[test]
fn long_flights_under_gravity_land_where_the_closed_form_does() {
    let (z0, v0, h) = (-0.4, 2.0, 1.82);
    for beta in [0.999, 0.99, 0.5, 0.01, 0.001] {
        let w = Parabolic::new(0.001, 1000.0, beta);
        let s = ParabolicSolver::new(w, Column::new(h, 1.0));
        // the independent reference (MODEL.md's wall, summed without rounding, and the lab
        // parabola), over 100 periods
        let drive = Drive::Parabolic { amp: 0.001, omega: 1000.0, beta };
        let p = Problem { drive, d: 0.5 * (h - 1.0), g: 1.0, t0: 0.0, z0, v0 };
        let RefOutcome::Hit { s: t_ref, .. } = p.first_impact(100.0 * drive.period(), None) else {
            panic!("β = {beta}: no reference contact")
        };
        let v_ref = v0 - t_ref;
        let mut sys = System::new(s.clone(), cfg(&s, 0.8), &[[1.5, 1.5, z0]], &[[0.0, 0.0, v0]], &[[0.0; 3]]);
        sys.wall_log = Some(Vec::new());
        let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
        while sys.wall_log.as_ref().unwrap().is_empty() {
            assert!(sys.step(far), "β = {beta}: EDMD ran out of events");
        }
        let e = sys.wall_log.as_ref().unwrap()[0];
        assert!(e.t.n > 70, "β = {beta}: a flight over many windows ({} periods)", e.t.n);
        let t = e.t.n as f64 * s.period() + e.t.tau;
        let v = e.u_in + w.velocity(e.t.tau);
        // the root's rounding (a few ulps of t), and the lab velocity's: u_in + wall velocity
        let wall_speed = 4.0 * w.amp / (beta.min(1.0 - beta) * s.period());
        assert!((t - t_ref).abs() <= 8.0 * f64::EPSILON * t_ref, "β = {beta}: t {t} against {t_ref}");
        assert!(
            (v - v_ref).abs() <= 8.0 * f64::EPSILON * (v_ref.abs() + wall_speed),
            "β = {beta}: v_in {v} against {v_ref}"
        );
        // and the map, searching the same windows, agrees bit for bit
        compare(s, 0.8, z0, v0, 200);
    }
}

/// Over the command line's working range (A from 10⁻³ to 100σ and ω from 10⁻² to 10⁴,
/// log-uniform, with Γ ≤ 10⁶ and ζ ≤ 10³; h = 1.8σ or up to 100σ; r_n from 0 to 1; no gravity
/// at a quarter of the points; both drives, β from 0.001 to 0.999), one grain in the EDMD makes
/// the map's impacts bit for bit, from a start whose lab and wall-frame forms convert into each
/// other exactly (both programs then start from the same state; a start given in the lab frame
/// is a rounding away from the map's wall-frame one, and a flight over more than one window,
/// which goes on from the lab parabola of its start, lands an ulp or so apart). The one
/// exception: without gravity, a flight that has searched `MAX_IDLE_PERIODS` windows without an
/// impact is searched on by the map in windows that double, by the EDMD a period at a time,
/// and the two land to within the rounding of the flight time (1,100–10,100 periods here); that
/// trajectory is compared no further.
#[test]
fn one_grain_matches_the_map_over_the_working_range() {
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use shallowbox::map::bounce::MAX_IDLE_PERIODS;
    // a start (z, v) at t = 0 that the wall-frame conversion and back leaves as it is
    fn exact<S: Solver>(s: &S, mut z: f64, mut v: f64) -> (f64, f64) {
        for _ in 0..20 {
            let (z1, v1) = s.lab(&s.state_at(PhaseTime::ZERO, z, v));
            if (z1, v1) == (z, v) {
                return (z, v);
            }
            (z, v) = (z1, v1);
        }
        panic!("no start that converts exactly near z = {z}, v = {v}")
    }
    // (impacts compared bit for bit, long free flights compared to round-off)
    fn check<S: Solver>(s: S, rn: f64, z: f64, v: f64, what: &str) -> (usize, usize) {
        let (z, v) = exact(&s, z, v);
        let (p, m) = (s.period(), s.column().g + s.accel_bound());
        let free = s.column().g == 0.0;
        let (hits, log, _) = impacts(s, rn, z, v, 300);
        assert_eq!(hits.len(), log.len(), "{what}");
        let mut from = PhaseTime::ZERO;
        for (k, (h, e)) in hits.iter().zip(&log).enumerate() {
            let flight = h.1.since(&from, p);
            if free && flight >= MAX_IDLE_PERIODS as f64 * p {
                let dt = e.1.since(&h.1, p).abs();
                assert!(
                    e.0 == h.0 && dt <= 1e-15 * flight && (e.2 - h.2).abs() <= m * dt + 1e-12 * h.2.abs(),
                    "{what}, impact {k} after a free flight of {} periods: map {h:?}, EDMD {e:?}",
                    flight / p
                );
                return (k, 1);
            }
            assert!(same(h, e), "{what}, impact {k}: map {h:?}, EDMD {e:?}");
            from = h.1;
        }
        (hits.len(), 0)
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x0E_D51);
    let (mut compared, mut long_free, mut points) = (0, 0, 0);
    for _ in 0..400 {
        let (amp, omega, h, g) = common::working_range_point(&mut rng);
        let col = Column::new(h, g);
        let (rn, beta) = (rng.random_range(0.0..=1.0), rng.random_range(0.001..0.999));
        let (z, v) = (rng.random_range(-0.99..0.99) * col.d, rng.random_range(-3.0..3.0));
        let what = format!("A = {amp:e}, ω = {omega:e}, h = {h:e}, g = {}, r_n = {rn}, z = {z:e}, v = {v:e}", col.g);
        let (k, l) = if rng.random_range(0..2) == 0 {
            check(SineSolver::new(Sine { amp, omega }, col), rn, z, v, &format!("sine {what}"))
        } else {
            check(ParabolicSolver::new(Parabolic::new(amp, omega, beta), col), rn, z, v, &format!("β = {beta}, {what}"))
        };
        compared += k;
        long_free += l;
        points += (k > 0) as usize;
    }
    println!("{points} points, {compared} impacts bit for bit, {long_free} long free flights to round-off");
    assert!(points >= 300 && compared >= 50_000 && long_free >= 1, "coverage: {points} points, {compared} impacts");
}
