//! Seeded random scenes across the EDMD's range: both drives (β from 0.001 to 0.999), Γ from 2
//! to 200, h from 1.3σ to 1.95σ, with and without gravity, 100–300 grains at 30–85% of a
//! monolayer, restitution, roughness and friction drawn for the grains and for the walls, the TC
//! model's t_c, and the pressed-contact valve on, off (enduring contacts) or at 0.1. Each runs
//! 20 periods under the stall checks: it must get there without a stall, with no overlap beyond
//! round-off and finite states, and with smooth walls (which take only vertical impulse) with
//! the horizontal momentum it started with, whatever rules fired.
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shallowbox::edmd::{start, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

/// A random scene and whether its walls are smooth.
fn scene(rng: &mut Xoshiro256PlusPlus, seed: u64) -> (String, bool) {
    let sine = rng.random_range(0..2) == 0;
    let (gamma, zeta) = loop {
        let gamma: f64 = 10f64.powf(rng.random_range(2f64.log10()..=200f64.log10()));
        let zeta: f64 = 10f64.powf(rng.random_range(-0.5..=1.3));
        // A = ζ²/Γ up to 3σ
        if zeta * zeta / gamma <= 3.0 {
            break (gamma, zeta);
        }
    };
    let drive = if sine {
        format!("profile = \"sine\"\ngamma = {gamma}\nzeta = {zeta}\n")
    } else {
        format!("profile = \"parabolic\"\nbeta = {}\ngamma = {gamma}\nzeta = {zeta}\n", rng.random_range(0.001..0.999))
    };
    let h: f64 = rng.random_range(1.3..1.95);
    let gravity = if rng.random_range(0..6) == 0 { 0.0 } else { 1.0 };
    let n: usize = rng.random_range(100..=300);
    // at 30–85% of a monolayer (1.054/σ²), in a square box or a strip at least 4σ wide
    let area = n as f64 / (1.054 * rng.random_range(0.3..0.85));
    let ly = if rng.random_range(0..3) == 0 { rng.random_range(4.0..area.sqrt()) } else { area.sqrt() };
    let lx = area / ly;
    let smooth = rng.random_range(0..2) == 0;
    let material = |rng: &mut Xoshiro256PlusPlus, smooth: bool| {
        let rn: f64 = rng.random_range(0.3..=1.0);
        if smooth {
            format!("rn = {rn}\nrt = -1.0\nmu_s = 0.0\nmu_d = 0.0\n")
        } else {
            let (rt, mu): (f64, f64) = (rng.random_range(-1.0..=1.0), rng.random_range(0.0..0.5));
            format!("rn = {rn}\nrt = {rt}\nmu_s = {}\nmu_d = {mu}\n", 1.5 * mu)
        }
    };
    let gg = material(rng, false);
    let gw = material(rng, smooth);
    let tc = [1e-5, 1e-4][rng.random_range(0..2)];
    let press = [0.0, 0.01, 0.1][rng.random_range(0..3)];
    let text = format!(
        "[box]\nlx = {lx}\nly = {ly}\nheight = {h}\ngravity = {gravity}\n[drive]\n{drive}[grains]\nn = {n}\n\
         seed = {seed}\n[grain_grain]\n{gg}[grain_wall]\n{gw}[run]\nperiods = 20.0\nwarmup = 0.0\n\
         samples_per_period = 1\nsnapshot_every = 0\nxyz_every = 0\ncheckpoint_every = 0\nstrip_width = 1.0\n\
         tc = {tc}\nchatter_window = 1e-9\npress_speed = {press}\n"
    );
    (text, smooth)
}

fn momentum(snap: &[([f64; 3], [f64; 3], [f64; 3])]) -> ([f64; 2], f64) {
    let (mut p, mut scale) = ([0.0; 2], 0.0);
    for (_, v, _) in snap {
        p[0] += v[0];
        p[1] += v[1];
        scale += v[0].abs() + v[1].abs();
    }
    (p, scale)
}

#[test]
fn random_scenes_run_without_stalls_and_keep_their_laws() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xED_F022);
    let (mut runs, mut smooth_runs, mut events) = (0, 0, 0);
    for k in 0..48 {
        let (text, smooth) = scene(&mut rng, k);
        let sc = Scene::from_toml(&text, "fuzz").unwrap_or_else(|e| panic!("scene {k}: {e}\n{text}"));
        // a box too full for the placement is refused with a clear error; the draws keep clear of it
        let st = start(&sc).unwrap_or_else(|e| panic!("scene {k}: {e}\n{text}"));
        with_solver!(st.solver, s => {
            let period = s.period();
            let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            // Σ|p| of the latest snapshot is the drift's scale
            let (p0, mut scale) = momentum(&sys.snapshot(sys.now));
            let end = PhaseTime::from_time(20.0 * period, period);
            let mut drift = 0.0f64;
            while sys.now.periods(period) < 20.0 {
                match sys.run_checked(end, 200_000) {
                    Ok(0) => break,
                    Ok(_) => {}
                    Err(stall) => panic!("scene {k}: {}\n{text}", stall.describe(period)),
                }
                assert!(sys.counts.events < 20_000_000, "scene {k}: {} events by {} T\n{text}", sys.counts.events, sys.now.periods(period));
                let snap = sys.snapshot(sys.now);
                assert!(snap.iter().all(|(r, v, w)| r.iter().chain(v).chain(w).all(|x| x.is_finite())), "scene {k}: a state is not finite\n{text}");
                let (p, sum_abs) = momentum(&snap);
                scale = sum_abs;
                drift = drift.max((p[0] - p0[0]).abs()).max((p[1] - p0[1]).abs());
            }
            assert!(sys.queue.peek().1.time().periods(period) >= 20.0, "scene {k}: ended at {} T\n{text}", sys.now.periods(period));
            assert!(sys.counts.max_overlap < 1e-9, "scene {k}: overlap {}\n{text}", sys.counts.max_overlap);
            if smooth {
                assert!(drift <= 1e-10 * scale.max(1.0), "scene {k}: horizontal momentum drifts by {drift:e} of Σ|p| = {scale}\n{text}");
                smooth_runs += 1;
            }
            runs += 1;
            events += sys.counts.events;
        });
    }
    println!("{runs} scenes ({smooth_runs} with smooth walls), {events} events");
    assert!(runs == 48 && smooth_runs >= 15, "coverage: {runs} scenes, {smooth_runs} smooth");
}
