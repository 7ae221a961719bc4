//! One grain with no horizontal velocity and no spin: the EDMD's wall impacts are the single-grain
//! map's (`map::Bouncer`, searching flights over the EDMD's window), bit for bit, for the sine
//! and the parabolic drive, including chatter replaced by riding the wall (the 1D map as the
//! exact special case of the 3D engine).
use shallowbox::edmd::{Config, System};
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::kernel::Material;
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};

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

/// Compare the first `n` impacts; returns how many chatter-to-riding switches occurred.
fn compare<S: Solver>(s: S, rn: f64, z0: f64, v0: f64, n: usize) -> u64 {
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
    let log = sys.wall_log.as_ref().unwrap();
    for (k, (h, e)) in hits.iter().zip(log.iter()).enumerate() {
        assert_eq!(e.side, h.0, "impact {k}");
        assert_eq!(e.t, h.1, "impact {k}: time");
        assert_eq!(e.u_in.to_bits(), h.2.to_bits(), "impact {k}: u_in");
        assert_eq!(e.u_out.to_bits(), h.3.to_bits(), "impact {k}: u_out");
    }
    // no horizontal motion or spin appeared
    let g = &sys.grains[0];
    assert_eq!((g.v[0], g.v[1], g.w), (0.0, 0.0, [0.0; 3]));
    sys.counts.ride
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
