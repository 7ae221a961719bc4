//! Hard cases of the impact solvers and the bounce map, one named test each: grazing contacts,
//! roots on arc boundaries, lift-off with zero relative velocity, extreme β, tiny A, r_n = 0,
//! Γ around 1, the parabolic take-off phase, and root searches that run out of steps.
mod common;

use approx::abs_diff_eq;
use common::{parabolic_case, run_case, sine_case, time_tol, Drive, Problem, RefOutcome, Wall};
use shallowbox::impact::{Column, Flight, ParabolicSolver, SineSolver, Solver, VState};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, Sine};
use std::f64::consts::PI;

const H: f64 = 1.82;

fn sine(amp: f64, omega: f64) -> SineSolver {
    SineSolver::new(Sine { amp, omega }, Column::new(H, 1.0))
}
fn parab(amp: f64, omega: f64, beta: f64) -> ParabolicSolver {
    ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(H, 1.0))
}
fn state<S: Solver>(s: &S, tau: f64, y: f64, u: f64) -> VState {
    VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u }
}

/// MODEL.md's arc accelerations A α″ of the parabolic profile, arcs 0..3.
fn arc_accels(amp: f64, omega: f64, beta: f64) -> [f64; 4] {
    let t = 2.0 * PI / omega;
    let (ld, lu) = (beta * t, (1.0 - beta) * t);
    let (ad, au) = (8.0 * amp / (ld * ld), 8.0 * amp / (lu * lu));
    [-ad, ad, au, -au]
}
/// MODEL.md's arc starts 0, βT/2, βT, (1+β)T/2, T.
fn arc_starts(omega: f64, beta: f64) -> [f64; 5] {
    let t = 2.0 * PI / omega;
    [0.0, 0.5 * beta * t, beta * t, 0.5 * (1.0 + beta) * t, t]
}

fn elapsed<S: Solver>(s: &S, st: &VState, t0: PhaseTime) -> f64 {
    st.t.since(&t0, s.period())
}

// ---------------------------------------------------------------- grazing

/// Parabolic: on an arc with y″ = a the gap to the wall whose gap is convex is a parabola; put
/// its minimum δ = ±1e-9 (and ±1e-12) from the wall in the middle of the arc.
#[test]
fn grazing_parabolic_hit_and_miss() {
    let (amp, omega) = (0.3, 8.0);
    for &beta in &[0.5, 0.2] {
        let s = parab(amp, omega, beta);
        let d = s.column().d;
        let acc = arc_accels(amp, omega, beta);
        let b = arc_starts(omega, beta);
        // arc 0: y″ = −1 − Aα″ > 0, the bottom gap y + d is convex;
        // arc 1: y″ < 0, the top gap d − y is convex
        for &(k, side) in &[(0usize, Side::Bottom), (1, Side::Top), (2, Side::Top)] {
            let a = -1.0 - acc[k];
            let len = b[k + 1] - b[k];
            let tau0 = b[k] + 0.1 * len;
            let st_ = 0.5 * len; // time to the tangency
            for &delta in &[1e-9, -1e-9, 1e-12, -1e-12] {
                // y(s) = y* + a (s − s*)²/2 with y* = ∓(d − δ) at the tangency, u(s*) = 0
                let ystar = if side == Side::Bottom { -d + delta } else { d - delta };
                let y0 = ystar + 0.5 * a * st_ * st_;
                let u0 = -a * st_;
                let mut st = state(&s, tau0, y0, u0);
                let t0 = st.t;
                let f = s.flight(&mut st, len - 0.1 * len - 1e-6);
                if delta > 0.0 {
                    assert_eq!(f, Flight::Horizon, "β={beta} arc {k} δ={delta}: near miss hit");
                    // the full flight goes on past the arc
                    let mut st = state(&s, tau0, y0, u0);
                    let f = s.flight(&mut st, 10.0);
                    assert!(matches!(f, Flight::Impact { .. }));
                    assert!(elapsed(&s, &st, t0) > 0.9 * len, "β={beta} arc {k} δ={delta}");
                } else {
                    let Flight::Impact { side: got, u_in } = f else {
                        panic!("β={beta} arc {k} δ={delta}: grazing hit missed")
                    };
                    assert_eq!(got, side);
                    // first root s* − √(2|δ|/|a|), rate √(2|δ||a|)
                    let want = st_ - (2.0 * delta.abs() / a.abs()).sqrt();
                    let rate = (2.0 * delta.abs() * a.abs()).sqrt();
                    let tol = time_tol(want, rate, 1.0);
                    let e = elapsed(&s, &st, t0);
                    assert!(
                        abs_diff_eq!(e, want, epsilon = tol),
                        "β={beta} arc {k} δ={delta}: {e} vs {want} (tol {tol:e})"
                    );
                    assert!(abs_diff_eq!(u_in.abs(), rate, epsilon = 1e-6 * rate + a.abs() * tol));
                }
            }
        }
    }
}

/// Sine: build the flight backwards from a tangency at t* (relative velocity 0, gap δ) inside
/// a piece where that gap is convex, so δ is the gap's minimum over the piece.
#[test]
fn grazing_sine_hit_and_miss() {
    let (amp, omega) = (0.3, 8.0);
    let s = sine(amp, omega);
    let d = s.column().d;
    let drive = Drive::Sine { amp, omega };
    let t = 2.0 * PI / omega;
    let tc = (1.0 / (amp * omega * omega)).acos() / omega; // y″ = 0: Γ cos ωt = 1
                                                           // (start, tangency, piece end, wall): y″ > 0 on [0, tc) (bottom convex), < 0 on [tc, T − tc)
    let cases = [
        (0.02, 0.1, tc, Side::Bottom),
        (0.5 * t - 0.1, 0.5 * t, t - tc, Side::Top),
        (tc + 0.01, tc + 0.08, t - tc, Side::Top),
    ];
    for &(tau0, tstar, tend, side) in &cases {
        for &delta in &[1e-9, -1e-9, 1e-12, -1e-12] {
            let (w, wv) = drive.wall(tstar);
            let zs = if side == Side::Bottom { -d + delta + w } else { d - delta + w };
            let ss = tstar - tau0;
            // z(t) = z* + v*(t − t*) − (t − t*)²/2 back to t0
            let z0 = zs - wv * ss - 0.5 * ss * ss;
            let v0 = wv + ss;
            let (w0, wv0) = drive.wall(tau0);
            let mut st = state(&s, tau0, z0 - w0, v0 - wv0);
            let t0 = st.t;
            let p = Problem { drive, d, g: 1.0, t0: tau0, z0, v0 };
            let ctx = format!("τ0={tau0} t*={tstar} {side:?} δ={delta}");
            if delta > 0.0 {
                // no contact with the grazed wall on its convex piece; whatever comes first
                // after it is the reference's
                let f = s.flight(&mut st, 2.0);
                let e = elapsed(&s, &st, t0);
                let Flight::Impact { side: got, .. } = f else { panic!("{ctx}: {f:?}") };
                assert!(got != side || e > tend - tau0, "{ctx}: near miss hit after {e}");
                let RefOutcome::Hit { wall, s: sr, rate, scale } = p.first_impact(2.0, None) else { panic!("{ctx}") };
                assert_eq!(common::wall_of(got), wall, "{ctx}");
                assert!(abs_diff_eq!(e, sr, epsilon = time_tol(sr, rate, scale)), "{ctx}: {e} vs {sr}");
            } else {
                let f = s.flight(&mut st, tend - tau0);
                let Flight::Impact { side: got, .. } = f else { panic!("{ctx}: grazing hit missed") };
                assert_eq!(got, side, "{ctx}");
                // the gap is convex and decreasing on [t0, t*]: its root there is unique
                let RefOutcome::Hit { wall, s: sr, rate, scale } = p.first_impact(ss, None) else {
                    panic!("{ctx}: reference found no root")
                };
                assert_eq!(wall, if side == Side::Bottom { Wall::Bottom } else { Wall::Top });
                let e = elapsed(&s, &st, t0);
                let tol = time_tol(sr, rate, scale);
                assert!(abs_diff_eq!(e, sr, epsilon = tol), "{ctx}: {e} vs {sr} (tol {tol:e})");
                // and it sits √(2|δ|/y″(t*)) before the tangency
                let ypp = (-1.0 + amp * omega * omega * (omega * tstar).cos()).abs();
                let lead = (2.0 * delta.abs() / ypp).sqrt();
                assert!(((ss - e) / lead - 1.0).abs() < 1e-2, "{ctx}");
            }
        }
    }
}

// ---------------------------------------------------------------- arc boundaries

/// A root exactly at each of the four joints (the last one the period wrap), both walls.
#[test]
fn root_exactly_on_arc_boundary_parabolic() {
    let (amp, omega, beta) = (0.3, 8.0, 0.3);
    let s = parab(amp, omega, beta);
    let d = s.column().d;
    let acc = arc_accels(amp, omega, beta);
    let b = arc_starts(omega, beta);
    for k in 1..=4 {
        for &side in &[Side::Bottom, Side::Top] {
            let a = -1.0 - acc[k - 1];
            let sb = 0.01;
            let tau0 = b[k] - sb;
            let sb = b[k] - tau0;
            // arrive at the wall at the joint with relative speed 0.5
            let ub = if side == Side::Bottom { -0.5 } else { 0.5 };
            let yb = if side == Side::Bottom { -d } else { d };
            let y0 = yb - ub * sb + 0.5 * a * sb * sb;
            let u0 = ub - a * sb;
            let mut st = state(&s, tau0, y0, u0);
            assert_eq!(st.piece, k - 1);
            let t0 = st.t;
            let f = s.flight(&mut st, 1.0);
            let ctx = format!("joint {k} {side:?}: {f:?} {st:?}");
            let Flight::Impact { side: got, u_in } = f else { panic!("{ctx}") };
            assert_eq!(got, side, "{ctx}");
            let e = elapsed(&s, &st, t0);
            assert!(abs_diff_eq!(e, sb, epsilon = 1e-12 * sb), "{ctx}: after {e}, want {sb}");
            assert!(abs_diff_eq!(u_in, ub, epsilon = 1e-12), "{ctx}");
            // the state is at the joint (or an ulp either side), in the right piece and period
            let (n, tau) = if k == 4 { (1, 0.0) } else { (0, b[k]) };
            assert!(st.t.n == n && abs_diff_eq!(st.t.tau, tau, epsilon = 1e-15), "{ctx}");
            assert_eq!(st.piece, s.piece_of(st.t.tau), "{ctx}");
        }
    }
}

/// The sine's pieces end at the inflections tc, T − tc and at T: a root exactly there.
#[test]
fn root_exactly_on_piece_boundary_sine() {
    let (amp, omega) = (0.3, 8.0);
    let s = sine(amp, omega);
    let d = s.column().d;
    let drive = Drive::Sine { amp, omega };
    let t = 2.0 * PI / omega;
    let mut unconverged = 0;
    for k in 1..=3 {
        let tb = s.piece_start(k);
        for &side in &[Side::Bottom, Side::Top] {
            for i in 0..200 {
                // arrive at the wall at the boundary with relative speed 0.5, from a little before
                let tau0 = tb - (0.01 + 1e-7 * i as f64);
                let sb = tb - tau0;
                let (w, wv) = drive.wall(tb);
                let (zb, vb) = match side {
                    Side::Bottom => (-d + w, wv - 0.5),
                    Side::Top => (d + w, wv + 0.5),
                };
                let (z0, v0) = (zb - vb * sb - 0.5 * sb * sb, vb + sb);
                let (w0, wv0) = drive.wall(tau0);
                let mut st = state(&s, tau0, z0 - w0, v0 - wv0);
                let t0 = st.t;
                let f = s.flight(&mut st, 1.0);
                let ctx = format!("boundary {k} {side:?} τ0={tau0}: {f:?} {st:?}");
                let (Flight::Impact { side: got, .. } | Flight::Unconverged { side: got, .. }) = f else {
                    panic!("{ctx}")
                };
                if let Flight::Unconverged { .. } = f {
                    // known: the top's convex gap closing exactly on the inflection T − tc
                    // (where its curvature bound is 0) ends on the step cap, not on the
                    // tolerance; the time is still right to 1e-12
                    unconverged += 1;
                    assert!(k == 2 && side == Side::Top, "{ctx}: the search ran out of steps");
                }
                assert_eq!(got, side, "{ctx}");
                let e = elapsed(&s, &st, t0);
                assert!(abs_diff_eq!(e, sb, epsilon = 1e-12 * sb), "{ctx}: after {e}, want {sb}");
                assert!(st.t.tau >= 0.0 && st.t.tau < t, "{ctx}");
                assert_eq!(st.piece, s.piece_of(st.t.tau), "{ctx}");
            }
        }
    }
    // 55 of these 200 (the count pins the known case; fewer is better)
    assert!(unconverged <= 55, "{unconverged} searches ran out of steps");
}

// ---------------------------------------------------------------- lift-off with u = 0

/// A grain leaving a wall with zero relative velocity where the pull turns away from it must
/// not hit that wall again at once; its next impact is the reference's, searched from a time by
/// which the gap is provably open (the pieces where the gap is convex and started at 0 with
/// slope 0).
fn check_liftoff<S: Solver>(s: &S, drive: Drive, st0: VState, side: Side, open_until: f64) {
    let d = s.column().d;
    let mut st = st0;
    let f = s.flight(&mut st, 10.0);
    let ctx = format!("{side:?} from {st0:?}: {f:?} {st:?}");
    let Flight::Impact { side: got, .. } = f else { panic!("{ctx}") };
    let e = st.t.since(&st0.t, s.period());
    assert!(e >= open_until, "{ctx}: re-hit after {e} < {open_until}");
    // reference from open_until: free flight there from the lab state at lift-off
    let t0 = st0.t.tau;
    let (w, wv) = drive.wall(t0);
    let (z, v) = (st0.y + w, st0.u + wv);
    let p = Problem {
        drive,
        d,
        g: 1.0,
        t0: t0 + open_until,
        z0: z + v * open_until - 0.5 * open_until * open_until,
        v0: v - open_until,
    };
    match p.first_impact(10.0, None) {
        RefOutcome::Hit { wall, s: sr, rate, scale } => {
            assert_eq!(common::wall_of(got), wall, "{ctx}");
            let tol = time_tol(sr, rate, scale) + 1e-12 * open_until;
            assert!(abs_diff_eq!(e - open_until, sr, epsilon = tol), "{ctx}: {e} vs {}", open_until + sr);
        }
        o => panic!("{ctx}: reference {o:?}"),
    }
}

#[test]
fn leaving_wall_with_zero_relative_velocity_does_not_rehit() {
    // sine, Γ = 3: y″ > 0 on [0, tc) and [T − tc, T), < 0 on [tc, T − tc)
    let (amp, omega) = (3.0 / 64.0, 8.0);
    let s = sine(amp, omega);
    let d = s.column().d;
    let drive = Drive::Sine { amp, omega };
    let t = 2.0 * PI / omega;
    let tc = (1.0f64 / 3.0).acos() / omega;
    // bottom: leaves at T − tc, gap convex (y″ ≥ 0) until T + tc
    let st = VState { t: PhaseTime { n: 0, tau: s.piece_start(2) }, piece: 2, y: -d, u: 0.0 };
    assert!((s.piece_start(2) - (t - tc)).abs() < 1e-15);
    check_liftoff(&s, drive, st, Side::Bottom, 2.0 * tc);
    // top: leaves at tc, top gap convex (y″ ≤ 0) until T − tc
    let st = VState { t: PhaseTime { n: 0, tau: s.piece_start(1) }, piece: 1, y: d, u: 0.0 };
    check_liftoff(&s, drive, st, Side::Top, t - 2.0 * tc);

    // parabolic β = 0.3, A = 0.1: y″ > 0 on arcs 0 and 3, < 0 on arcs 1 and 2
    let (amp, beta) = (0.1, 0.3);
    let s = parab(amp, omega, beta);
    let drive = Drive::Parabolic { amp, omega, beta };
    let b = arc_starts(omega, beta);
    let st = VState { t: PhaseTime { n: 0, tau: b[3] }, piece: 3, y: -d, u: 0.0 };
    check_liftoff(&s, drive, st, Side::Bottom, (b[4] - b[3]) + b[1]);
    let st = VState { t: PhaseTime { n: 0, tau: b[1] }, piece: 1, y: d, u: 0.0 };
    check_liftoff(&s, drive, st, Side::Top, b[3] - b[1]);

    // the same through the bounce map: after every Release the next impact is a real flight away
    let s = sine(3.0 / 64.0, 8.0);
    let st = s.state_at(PhaseTime { n: 0, tau: 0.5 * t }, -d + s.wall_offset(0.5 * t) + 1e-3, s.wall_velocity(0.5 * t));
    let mut bm = Bouncer::new(s.clone(), 0.5, st);
    let mut releases = 0;
    let mut last_release: Option<PhaseTime> = None;
    for _ in 0..200_000 {
        match bm.next() {
            Some(Event::Release { t: tr, .. }) => {
                releases += 1;
                last_release = Some(tr);
                if releases == 5 {
                    break;
                }
            }
            Some(Event::Impact { t: ti, .. }) => {
                if let Some(tr) = last_release.take() {
                    let gap = ti.since(&tr, t);
                    assert!(gap > 2.0 * tc - 1e-12, "impact {gap} after release");
                }
            }
            Some(_) => {}
            None => break,
        }
    }
    assert_eq!(releases, 5, "the grain should stick and be released every period");
}

// ---------------------------------------------------------------- extreme parameters

#[test]
fn beta_001_and_099() {
    for (i, &beta) in [0.01, 0.99].iter().enumerate() {
        for (j, &amp) in [0.3, 0.02].iter().enumerate() {
            let (s, c) = parabolic_case(amp, 8.0, beta, H, 1.0);
            let t = run_case(&s, &c, 0xB0 + 10 * i as u64 + j as u64, 300, 30, 10);
            common::check(&format!("β={beta} A={amp}"), &t, 200);
            // and the map keeps the grain in the box, time running forward
            bounce_sanity(s, 0.8, 20_000);
        }
    }
}

#[test]
fn amplitude_1e_8() {
    let amp = 1e-8;
    let (s, c) = sine_case(amp, 8.0, H, 1.0);
    tiny_amplitude(s, c, 0xA0, "sine");
    let (s, c) = parabolic_case(amp, 8.0, 0.5, H, 1.0);
    tiny_amplitude(s, c, 0xA1, "parabolic");
}

fn tiny_amplitude<S: Solver>(s: S, c: common::Case, seed: u64, name: &str) {
    let amp = c.drive.amp();
    let t = run_case(&s, &c, seed, 300, 30, 10);
    common::check(&format!("{name} A={amp}"), &t, 200);
    // dropped from rest at mid-height: lands after √(2d), up to the walls' excursion A
    let d = s.column().d;
    let e = first_fall(&s);
    let tol = 1.01 * amp / (2.0 * d).sqrt() + 1e-15;
    assert!(abs_diff_eq!(e, (2.0 * d).sqrt(), epsilon = tol), "{name}: fall {e}");
    // with Γ ≈ 6e-7 the bouncing decays and the grain ends on the bottom for good
    ends_stuck_forever(s, 0.8, d, name);
}

fn first_fall<S: Solver>(s: &S) -> f64 {
    let mut st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let f = s.flight(&mut st, 10.0);
    assert!(matches!(f, Flight::Impact { side: Side::Bottom, .. }));
    st.t.since(&PhaseTime::ZERO, s.period())
}

/// Run the map from a grain dropped from `height` above the bottom at t = 0: it must end
/// `StuckForever` on the bottom within a bounded number of events.
fn ends_stuck_forever<S: Solver>(s: S, rn: f64, height: f64, name: &str) {
    let d = s.column().d;
    let st = VState { t: PhaseTime::ZERO, piece: 0, y: -d + height, u: 0.0 };
    let name = format!("{name}, dropped from {height}");
    let mut b = Bouncer::new(s, rn, st);
    let mut events = 0usize;
    let mut last = None;
    while let Some(e) = b.next() {
        events += 1;
        last = Some(e);
        assert!(events < 100_000, "{name}: no end after {events} events, last {e:?}, state {:?}", b.state);
    }
    assert!(matches!(last, Some(Event::StuckForever { side: Side::Bottom, .. })), "{name}: ended with {last:?}");
}

/// Impact-by-impact sanity of the map: time increases, y = ±d at every impact with the
/// rebound law, every velocity finite.
fn bounce_sanity<S: Solver>(s: S, rn: f64, n: usize) {
    let d = s.column().d;
    let p = s.period();
    let st = s.state_at(PhaseTime::ZERO, s.wall_offset(0.0), 0.0);
    let mut b = Bouncer::new(s, rn, st);
    let mut prev = PhaseTime::ZERO;
    for _ in 0..n {
        let Some(e) = b.next() else { break };
        if let Event::Impact { t, u_in, u_out, wall_v, side, .. } = e {
            assert!(t.since(&prev, p) >= 0.0 && t.tau >= 0.0 && t.tau < p, "{e:?}");
            assert!(u_in.is_finite() && u_out.is_finite() && wall_v.is_finite(), "{e:?}");
            assert_eq!(u_out, -rn * u_in, "{e:?}");
            assert!(u_in * side.normal() <= 0.0, "{e:?}: not approaching");
            assert_eq!(b.state.y.abs(), d);
            prev = t;
        }
    }
}

// ---------------------------------------------------------------- sticking

/// r_n = 0: a grain hitting a wall that pushes it sticks at the impact instant; one hitting it
/// where the pull points away leaves with zero relative velocity instead.
#[test]
fn rn_zero_sticks_immediately_if_pushed() {
    let omega = 8.0;
    let t = 2.0 * PI / omega;
    // Γ = 0.5: the bottom always pushes; stuck for good right away
    let s = sine(0.5 / 64.0, omega);
    let d = s.column().d;
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let ev: Vec<Event> = Bouncer::new(s.clone(), 0.0, st).take(10).collect();
    let [Event::Impact { side: Side::Bottom, t: ti, u_out, .. }, Event::Stick { side: Side::Bottom, t: ts }, Event::StuckForever { side: Side::Bottom, .. }] =
        ev[..]
    else {
        panic!("{ev:?}")
    };
    assert_eq!(u_out, 0.0);
    assert_eq!(ti, ts);

    // Γ = 3: pushed on [tc, T − tc) → stick at once, released at T − tc (Γ cos φ = 1)
    let s = sine(3.0 / 64.0, omega);
    let tau0 = 0.5 * t;
    let st = state(&s, tau0, -d + 1e-3, -0.5);
    let ev: Vec<Event> = Bouncer::new(s.clone(), 0.0, st).take(3).collect();
    let [Event::Impact { side: Side::Bottom, t: ti, u_out, .. }, Event::Stick { side: Side::Bottom, t: ts }, Event::Release { side: Side::Bottom, t: tr }] =
        ev[..]
    else {
        panic!("{ev:?}")
    };
    assert_eq!(u_out, 0.0);
    assert_eq!(ti, ts);
    assert!((3.0 * (2.0 * PI * tr.phase(t)).cos() - 1.0).abs() < 1e-12 && tr.phase(t) > 0.5, "{tr:?}");
    // top wall, pushed up where y″ > 0 (near phase 0): sticks, released at tc
    let st = state(&s, 0.01, d - 1e-3, 0.5);
    let ev: Vec<Event> = Bouncer::new(s.clone(), 0.0, st).take(3).collect();
    let [Event::Impact { side: Side::Top, t: ti, .. }, Event::Stick { side: Side::Top, t: ts }, Event::Release { side: Side::Top, t: tr }] =
        ev[..]
    else {
        panic!("{ev:?}")
    };
    assert_eq!(ti, ts);
    assert!((3.0 * (2.0 * PI * tr.phase(t)).cos() - 1.0).abs() < 1e-12 && tr.phase(t) < 0.5, "{tr:?}");

    // not pushed: bottom hit at phase ~0.03 where y″ > 0 → leaves with u = 0, next is a flight
    let st = state(&s, 0.02, -d + 1e-4, -0.5);
    let ev: Vec<Event> = Bouncer::new(s.clone(), 0.0, st).take(2).collect();
    let [Event::Impact { side: Side::Bottom, t: t1, u_out, .. }, Event::Impact { t: t2, .. }] = ev[..] else {
        panic!("{ev:?}")
    };
    assert_eq!(u_out, 0.0);
    assert!(t2.since(&t1, t) > 1e-3, "{ev:?}");
}

#[test]
fn gamma_just_below_one_ends_stuck_forever() {
    let omega = 8.0;
    // from rest on the bottom and from small drops (higher drops may find the period-1 "high
    // bounce" orbit, stable for 0.349 < Γ < 1.07 at r_n = 0.8, and rightly never stick)
    let heights = [0.0, 1e-6, 1e-4, 1e-3];
    for &gamma in &[1.0 - 1e-6, 0.999, 0.5] {
        for &z in &heights {
            ends_stuck_forever(sine(gamma / (omega * omega), omega), 0.8, z, &format!("sine Γ={gamma}"));
        }
    }
    // parabolic: the strongest deceleration 2Aω²/(β²π²) (β ≤ ½) just below g
    for &beta in &[0.5, 0.3] {
        let amp = (1.0 - 1e-6) * beta * beta * PI * PI / (2.0 * omega * omega);
        assert!(arc_accels(amp, omega, beta).iter().all(|a| a.abs() < 1.0));
        for &z in &heights {
            ends_stuck_forever(parab(amp, omega, beta), 0.8, z, &format!("parabolic β={beta}"));
        }
    }
}

/// Chattering after a real drop (not only from rest) must collapse into sticking: the rebounds
/// shrink geometrically until their flights are far below the chattering window, which needs
/// the gap near the wall computed without cancellation against d.
#[test]
fn sine_chatter_after_a_drop_collapses_into_sticking() {
    let omega = 8.0;
    for &gamma in &[0.5, 0.2] {
        let s = sine(gamma / (omega * omega), omega);
        let d = s.column().d;
        // dropped at t = 0 from several heights, one of them the lab's mid-plane (z0 = 0, as
        // `orbit --gamma 0.5 --omega 8` does)
        for &z in &[d, d - s.wall_offset(0.0), 0.3] {
            ends_stuck_forever(s.clone(), 0.8, z, &format!("sine Γ={gamma}"));
        }
    }
}

/// Γ just above 1 (sine): the grain, stuck on the bottom, is released where the wall's
/// deceleration first exceeds g, Γ cos φ = 1 (φ past ½ period), every period, without a hang.
#[test]
fn gamma_just_above_one_releases_at_gamma_cos_phi_one() {
    let omega = 8.0;
    let t = 2.0 * PI / omega;
    for &gamma in &[1.0 + 1e-6, 1.01, 1.2] {
        let s = sine(gamma / (omega * omega), omega);
        let d = s.column().d;
        // resting on the bottom mid-period
        let st = state(&s, 0.5 * t, -d, 0.0);
        let mut b = Bouncer::new(s, 0.8, st);
        let mut releases = 0;
        let mut events = 0;
        while releases < 3 {
            let e = b.next().expect("the map ended");
            events += 1;
            assert!(events < 100_000, "Γ={gamma}: no release after {events} events, last {e:?}");
            match e {
                Event::Release { side, t: tr } => {
                    assert_eq!(side, Side::Bottom);
                    let ph = tr.phase(t);
                    assert!(
                        ph > 0.5 && (gamma * (2.0 * PI * ph).cos() - 1.0).abs() < 1e-12,
                        "Γ={gamma}: release at phase {ph}"
                    );
                    releases += 1;
                }
                Event::StuckForever { .. } => panic!("Γ={gamma} > 1 must release"),
                _ => {}
            }
        }
    }
}

/// Parabolic: the grain leaves the bottom exactly at the start of the first arc after the
/// pushing ones whose deceleration 8A/(βT)² or 8A/((1−β)T)² exceeds g.
#[test]
fn parabolic_takeoff_at_arc_start() {
    let omega = 8.0;
    let t = 2.0 * PI / omega;
    // (β, A, arc where it leaves)
    for &(beta, amp, arc) in &[(0.3, 0.02, 0usize), (0.7, 0.02, 3), (0.5, 0.1, 3)] {
        let acc = arc_accels(amp, omega, beta);
        let b = arc_starts(omega, beta);
        // arcs 1, 2 push the grain into the bottom; of 3, 0 the first decelerating by > g lifts it
        assert!(-1.0 - acc[arc] > 0.0);
        if arc == 0 {
            assert!(-1.0 - acc[3] < 0.0);
        }
        let s = parab(amp, omega, beta);
        let d = s.column().d;
        let tau0 = 0.5 * (b[2] + b[3]);
        // at rest on the bottom in a pushing arc: sticks at once
        let st = state(&s, tau0, -d, 0.0);
        let mut bm = Bouncer::new(s, 0.8, st);
        let mut releases = 0;
        for _ in 0..100_000 {
            match bm.next() {
                Some(Event::Release { side, t: tr }) => {
                    assert_eq!(side, Side::Bottom);
                    assert!(
                        abs_diff_eq!(tr.tau, b[arc], epsilon = 1e-15 * t),
                        "β={beta}: release at τ={} not {}",
                        tr.tau,
                        b[arc]
                    );
                    releases += 1;
                    if releases == 3 {
                        break;
                    }
                }
                Some(Event::StuckForever { .. }) | None => panic!("β={beta}: never released"),
                _ => {}
            }
        }
        // the first release is certain; later ones only if the grain comes back to stick
        assert!(releases >= 1, "β={beta}");
    }
}

// ---------------------------------------------------------------- convergence
/// The sine's root search never runs out of steps (`Flight::Unconverged`) on the hard cases:
/// flights grazing a wall (gap minimum ±1e-6 … ±1e-15 and exactly 0, on both walls' convex
/// pieces), with the default tolerance and with none; and the bounce map through periodic,
/// chaotic, chattering and sticking motion, Γ just above 1 and r_n = 0. (Known cases: a root
/// exactly at the end of a search window, on an inflection in
/// `root_exactly_on_piece_boundary_sine`, or one period on in the one-wall high bounce of
/// tests/jacobian.rs, ends on the step cap.)
#[test]
fn sine_search_never_runs_out_of_steps() {
    let (amp, omega) = (0.3, 8.0);
    let drive = Drive::Sine { amp, omega };
    let t = 2.0 * PI / omega;
    let tc = (1.0 / (amp * omega * omega)).acos() / omega;
    for s in [sine(amp, omega), sine(amp, omega).with_tol(0.0)] {
        let d = s.column().d;
        let cases = [(0.02, 0.1, Side::Bottom), (0.5 * t - 0.1, 0.5 * t, Side::Top), (tc + 0.01, tc + 0.08, Side::Top)];
        for &(tau0, tstar, side) in &cases {
            for e in [6, 9, 12, 14, 15] {
                for delta in [10f64.powi(-e), -(10f64.powi(-e)), 0.0] {
                    let (w, wv) = drive.wall(tstar);
                    let zs = if side == Side::Bottom { -d + delta + w } else { d - delta + w };
                    let ss = tstar - tau0;
                    let (z0, v0) = (zs - wv * ss - 0.5 * ss * ss, wv + ss);
                    let (w0, wv0) = drive.wall(tau0);
                    let mut st = state(&s, tau0, z0 - w0, v0 - wv0);
                    let f = s.flight(&mut st, 2.0);
                    assert!(!matches!(f, Flight::Unconverged { .. }), "τ0={tau0} {side:?} δ={delta}: {f:?}");
                }
            }
        }
    }
    // (A, ω, r_n): period T, chaos, chatter into sticking, fast drive, Γ = 1.01, r_n = 0
    let runs = [
        (0.3, 8.0, 0.8),
        (0.45, 8.0, 0.8),
        (0.05, 8.0, 0.8),
        (0.02, 25.0, 0.8),
        (1.01 / 64.0, 8.0, 0.8),
        (0.3, 8.0, 0.0),
    ];
    for (amp, omega, rn) in runs {
        let s = sine(amp, omega);
        let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
        let mut b = Bouncer::new(s, rn, st);
        let mut impacts = 0;
        while impacts < 50_000 {
            match b.next() {
                Some(Event::Impact { .. }) => impacts += 1,
                Some(Event::StuckForever { .. } | Event::Idle { .. }) | None => break,
                _ => {}
            }
        }
        assert_eq!(b.unconverged, 0, "A={amp} ω={omega} r_n={rn}: {impacts} impacts");
    }
}

/// A long free flight under the parabolic drive, advanced or searched for impacts, follows the
/// lab-frame parabola z₀ + v₀t − gt²/2 however many periods it spans: its error is that of at most two periods' arcs (the first
/// period start's state is the sum of the arcs' increments, later ones come from the flight's
/// start), not one that grows with the periods. Over the maps' range at extreme β (A from
/// 6·10⁻⁴σ, ω = ζ/A up to ~8000, so up to ~1300 periods in a unit of time); before, the sum of
/// the arcs' rounded increments drifted by up to ~10⁻¹¹ per period, 9·10⁻⁹ over the unit.
#[test]
fn long_parabolic_flights_keep_to_the_lab_parabola() {
    let g = 1.0;
    let mut worst: f64 = 0.0;
    for &beta in &[0.01, 0.05, 0.5, 0.95, 0.99] {
        for &amp in &[6.38e-4, 3e-3, 0.02, 0.3] {
            for &zeta in &[0.7, 2.3, 4.69] {
                let s = parab(amp, zeta / amp, beta);
                let period = s.period();
                // the drift of one period's arcs is at most ~ their largest acceleration times
                // an ulp of the period at each of the four ends, for the first and last periods,
                // plus round-off of a few ulps of the speeds involved (the wall's up to
                // accel_bound·T/2 in the wall frame)
                let swing = s.accel_bound() * period;
                let bound = 8.0 * swing * f64::EPSILON + 32.0 * f64::EPSILON * (1.0 + swing);
                for k in 0..4 {
                    let tau = period * (0.137 + 0.21 * k as f64);
                    let (z0, v0) = (0.05, 0.3);
                    let start = s.state_at(PhaseTime { n: 0, tau }, z0, v0);
                    let mut st = start;
                    s.advance(&mut st, 1.0);
                    let (z, v) = s.lab(&st);
                    let (dz, dv) = ((z - (z0 + v0 - 0.5 * g)).abs(), (v - (v0 - g)).abs());
                    assert!(
                        dv <= bound && dz <= bound,
                        "β {beta}, A {amp}, ζ {zeta}, τ₀ {tau}: |Δv| {dv:e}, |Δz| {dz:e} > {bound:e}"
                    );
                    worst = worst.max(dv / bound);
                    // the impact search over the same unit of time: the grain stays between
                    // z = −0.15σ and 0.095σ, clear of walls that move by at most 2A ≤ 0.04σ
                    if amp <= 0.02 {
                        let mut st = start;
                        let f = s.flight(&mut st, 1.0);
                        assert_eq!(f, Flight::Horizon, "β {beta}, A {amp}, ζ {zeta}: a wall was hit");
                        let (z, v) = s.lab(&st);
                        let (dz, dv) = ((z - (z0 + v0 - 0.5 * g)).abs(), (v - (v0 - g)).abs());
                        assert!(
                            dv <= bound && dz <= bound,
                            "flight: β {beta}, A {amp}, ζ {zeta}, τ₀ {tau}: |Δv| {dv:e}, |Δz| {dz:e} > {bound:e}"
                        );
                    }
                }
            }
        }
    }
    assert!(worst > 0.0);
}
