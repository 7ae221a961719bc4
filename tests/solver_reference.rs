//! The impact solvers against an independent slow method (tests/common: dense sampling made
//! rigorous by a curvature bound, then bisection) on thousands of seeded random states per
//! drive: same outcome, same wall, same time to 1e-12 relative.
mod common;

use approx::abs_diff_eq;
use common::{check, parabolic_case, run_case, sine_case, Drive, Tally};

// (A, ω, h, g): Γ from 0.64 (one piece) to 40, the paper's box, a taller box, no gravity, and
// fast small drives (Γ = 100, T = 0.063; up to Γ = 3.4·10⁴, T = 8.6·10⁻⁴) whose flights cross
// the gap over ~20 to hundreds of periods, most of them in the band out of both walls' reach
// that the solver passes without a search
const SINE_CASES: [(f64, f64, f64, f64); 9] = [
    (0.3, 8.0, 1.82, 1.0),
    (0.05, 8.0, 1.82, 1.0),
    (0.01, 8.0, 1.82, 1.0),
    (1.0, 3.0, 1.95, 1.0),
    (0.1, 20.0, 1.5, 1.0),
    (0.2, 8.0, 1.8, 0.0),
    (0.01, 100.0, 1.8, 1.0),
    // the A–ζ maps' small-amplitude corner: ω = ζ/A = 1000 and 7300 (ζ = 3, 4.7), flights over
    // hundreds of periods, within A of a wall for a few windows at each end
    (0.003, 1000.0, 1.8, 1.0),
    (6.4e-4, 7300.0, 1.8, 1.0),
];

#[test]
fn sine_solver_matches_reference() {
    let mut total = Tally::default();
    for (i, &(amp, omega, h, g)) in SINE_CASES.iter().enumerate() {
        let (s, c) = sine_case(amp, omega, h, g);
        // more starts at ω ≥ 1000, where more of them end at the search horizon
        let starts = if omega >= 1000.0 { 2000 } else { 1500 };
        let t = run_case(&s, &c, 0x5EED_0000 + i as u64, starts, 150, 10);
        check(&format!("sine A={amp} ω={omega} h={h} g={g}"), &t, 1000);
        total.impacts += t.impacts;
        total.max_rel = total.max_rel.max(t.max_rel);
        total.max_rel_well = total.max_rel_well.max(t.max_rel_well);
    }
    println!(
        "sine total: {} impacts, max rel. time error {:.2e}, well-conditioned {:.2e}",
        total.impacts, total.max_rel, total.max_rel_well
    );
    assert!(total.impacts >= 2000);
    assert!(total.max_rel_well <= 1e-12);
}

// (A, ω, β, h, g)
const PARABOLIC_CASES: [(f64, f64, f64, f64, f64); 9] = [
    (0.3, 8.0, 0.5, 1.82, 1.0),
    (0.3, 8.0, 0.1, 1.82, 1.0),
    (0.3, 8.0, 0.9, 1.82, 1.0),
    (0.05, 8.0, 0.1, 1.82, 1.0),
    (0.05, 8.0, 0.5, 1.82, 1.0),
    (0.01, 8.0, 0.9, 1.82, 1.0),
    (1.0, 3.0, 0.3, 1.95, 1.0),
    (0.1, 15.0, 0.75, 1.5, 1.0),
    (0.2, 8.0, 0.22, 1.8, 0.0),
];

#[test]
fn parabolic_solver_matches_reference() {
    let mut total = Tally::default();
    for (i, &(amp, omega, beta, h, g)) in PARABOLIC_CASES.iter().enumerate() {
        let (s, c) = parabolic_case(amp, omega, beta, h, g);
        let t = run_case(&s, &c, 0xBEEF_0000 + i as u64, 1200, 120, 10);
        check(&format!("parabolic A={amp} ω={omega} β={beta} h={h} g={g}"), &t, 1000);
        total.impacts += t.impacts;
        total.max_rel = total.max_rel.max(t.max_rel);
        total.max_rel_well = total.max_rel_well.max(t.max_rel_well);
    }
    println!(
        "parabolic total: {} impacts, max rel. time error {:.2e}, well-conditioned {:.2e}",
        total.impacts, total.max_rel, total.max_rel_well
    );
    assert!(total.impacts >= 2000);
    assert!(total.max_rel_well <= 1e-12);
}

/// The reference itself, where the answer is closed-form: fixed walls (A = 0), free fall.
#[test]
fn reference_matches_free_fall_between_fixed_walls() {
    use common::{Problem, RefOutcome, Wall};
    let d = 0.41;
    for &(z0, v0, wall) in
        &[(0.0, 0.0, Wall::Bottom), (0.2, -1.5, Wall::Bottom), (-0.3, 2.0, Wall::Top), (-0.41, 0.5, Wall::Bottom)]
    {
        let p = Problem { drive: Drive::Sine { amp: 0.0, omega: 8.0 }, d, g: 1.0, t0: 0.3, z0, v0 };
        let leaving = if z0 == -d { Some(Wall::Bottom) } else { None };
        // z0 + v0 s − s²/2 = −d  →  s = v0 + √(v0² + 2(z0 + d));  = d: s = v0 − √(v0² − 2(d − z0))
        let want = match wall {
            Wall::Bottom => v0 + (v0 * v0 + 2.0 * (z0 + d)).sqrt(),
            Wall::Top => v0 - (v0 * v0 - 2.0 * (d - z0)).sqrt(),
        };
        match p.first_impact(10.0, leaving) {
            RefOutcome::Hit { wall: w, s, .. } => {
                assert_eq!(w, wall);
                assert!(abs_diff_eq!(s, want, epsilon = 1e-14 * want), "{s} vs {want}");
            }
            o => panic!("{o:?}"),
        }
    }
}

/// Free flight ignoring the walls, in the frame of the walls: the state is y = z − Aα(t),
/// u = v − Aα′(t) while the lab-frame motion is the parabola z₀ + v₀t − gt²/2 whatever the wall
/// does, so advancing by any dt (across arcs or pieces and whole periods) and returning to the
/// lab frame gives that parabola back. Parabolic arcs of several asymmetries, the sine (one
/// piece and several), gravity and none.
#[test]
fn advance_is_the_lab_frame_parabola_in_the_wall_frame() {
    use shallowbox::impact::Solver;
    use shallowbox::time::PhaseTime;
    fn check_solver<S: Solver>(label: &str, s: &S) {
        let (g, period) = (s.column().g, s.period());
        for (k, &(t0, z0, v0)) in
            [(0.013, 0.1, 0.7), (0.37, -0.2, -1.3), (0.81, 0.0, 2.4), (0.5, 0.3, 0.0)].iter().enumerate()
        {
            for frac in [0.05, 0.3, 0.77, 1.0, 2.6] {
                let start = PhaseTime::from_time(t0 * period, period);
                let mut st = s.state_at(start, z0, v0);
                let dt = frac * period;
                s.advance(&mut st, dt);
                let (z, v) = s.lab(&st);
                let (zw, vw) = (z0 + v0 * dt - 0.5 * g * dt * dt, v0 - g * dt);
                let scale = 1.0 + z0.abs() + (v0 * dt).abs() + g * dt * dt;
                assert!((z - zw).abs() < 1e-12 * scale, "{label} case {k} dt {frac} T: z {z} vs {zw}");
                assert!(
                    (v - vw).abs() < 1e-12 * (1.0 + v0.abs() + g * dt),
                    "{label} case {k} dt {frac} T: v {v} vs {vw}"
                );
                assert!((st.t.periods(period) - (t0 + frac)).abs() < 1e-12, "{label}: the clock");
                assert_eq!(st.piece, s.piece_of(st.t.tau), "{label}: piece of τ");
            }
        }
    }
    for &(amp, omega, beta, h, g) in &PARABOLIC_CASES {
        check_solver(&format!("parabolic β={beta} A={amp} g={g}"), &parabolic_case(amp, omega, beta, h, g).0);
    }
    for &(amp, omega, h, g) in &SINE_CASES {
        check_solver(&format!("sine A={amp} ω={omega} g={g}"), &sine_case(amp, omega, h, g).0);
    }
}
