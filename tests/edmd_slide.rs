//! The pressed-contact valve against the enduring contact it stands for.
//!
//! A grain F released at rest against a grain R that rests on the floor (static walls, gravity
//! g, smooth grains and walls) slides off R. The floor takes no horizontal impulse, so R is
//! free in the plane, and the exact hard-sphere motion is an enduring frictionless contact:
//! with θ the angle of F − R from the vertical, horizontal momentum x_F′ + x_R′ = 0 gives
//! x_F′ = ½ cos θ θ′, and energy gives
//!
//!   θ′² = f(θ) = 4g (cos θ₀ − cos θ) / (1 + sin²θ),   θ″ = f′(θ)/2,
//!
//! until the normal force N = x_F″ / sin θ vanishes, i.e. cos θ f′(θ)/2 = sin θ f(θ) (a closed
//! form for the angle at which F lets go); then F flies free and R slides on at constant
//! velocity. With the valve on, F meets R ever more slowly, and the valve sends it off at
//! `press_speed` each time, a hop of height ~v_p²/(2g). As v_p → 0 those hops must converge onto
//! the sliding motion, while every kick conserves horizontal momentum and adds at most ½v_p² of
//! energy. With the valve off (`press_speed = 0`) the engine integrates the enduring contact
//! itself and must follow the exact motion to round-off.
//!
//! The same holds under the drive, in the walls' frame: on the first arc of the parabolic
//! profile at β = 0.9 the walls decelerate at 3g, a field of 2g towards the lid for 0.99 √(σ/g).
//! A grain R riding the lid holds a grain F hanging at 40° below it; F slides up around R with g
//! replaced by 2g, and the valve's speed grows by √2 so that its hops keep their height.
use shallowbox::edmd::{Config, System};
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::kernel::Material;
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};

const THETA0_DEG: f64 = 40.0;
/// step of the reference integration (RK4: its error is far below the valve's)
const DT: f64 = 1e-6;

/// f(θ) and f′(θ) for the start angle θ₀ in a field of strength `a` (θ from the direction the
/// field points away from: the top of R under gravity).
fn f_and_fp(theta0: f64, a: f64, th: f64) -> (f64, f64) {
    let c0 = theta0.cos();
    let (s, c) = th.sin_cos();
    let den = 1.0 + s * s;
    let f = 4.0 * a * (c0 - c) / den;
    let fp = 4.0 * a * (s * den - (c0 - c) * 2.0 * s * c) / (den * den);
    (f, fp)
}

/// The angle at which F lets go: the root of cos θ f′/2 − sin θ f in (θ₀, π/2), by bisection.
fn detachment_angle(theta0: f64) -> f64 {
    let h = |th: f64| {
        let (f, fp) = f_and_fp(theta0, 1.0, th);
        th.cos() * 0.5 * fp - th.sin() * f
    };
    let (mut lo, mut hi) = (theta0 + 1e-9, std::f64::consts::FRAC_PI_2);
    assert!(h(lo) > 0.0 && h(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if h(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The exact motion in a field `a`: θ(k·DT) for k = 0..=t_end/DT (sliding, then free flight),
/// the time and angle at which F lets go. (The let-go angle does not depend on `a`.)
fn reference(theta0: f64, a: f64, t_end: f64) -> (Vec<f64>, f64, f64) {
    let acc = |th: f64| 0.5 * f_and_fp(theta0, a, th).1;
    let (mut th, mut w, mut t) = (theta0, 0.0, 0.0);
    let mut out = vec![th];
    loop {
        let k1 = (w, acc(th));
        let k2 = (w + 0.5 * DT * k1.1, acc(th + 0.5 * DT * k1.0));
        let k3 = (w + 0.5 * DT * k2.1, acc(th + 0.5 * DT * k2.0));
        let k4 = (w + DT * k3.1, acc(th + DT * k3.0));
        let th_n = th + DT / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        let w_n = w + DT / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        // N ∝ x_F″ = (cos θ θ″ − sin θ θ′²)/2
        if th_n.cos() * acc(th_n) - th_n.sin() * w_n * w_n <= 0.0 {
            break;
        }
        (th, w, t) = (th_n, w_n, t + DT);
        out.push(th);
    }
    let (t_off, th_off) = (t, th);
    // free flight in the relative coordinates X = x_F − x_R, Z = z_F − z_R: X′ = 2x_F′
    let (mut x, mut z) = (th.sin(), th.cos());
    let (vx, mut vz) = (th.cos() * w, -th.sin() * w);
    while t < t_end {
        t += DT;
        x += vx * DT;
        z += vz * DT - 0.5 * a * DT * DT;
        vz -= a * DT;
        out.push(x.atan2(z));
    }
    (out, t_off, th_off)
}

struct Slide {
    /// largest |θ − θ_ref| while F is on R in the exact motion, and after (before F lands)
    err_on: f64,
    err_off: f64,
    /// the time and angle of the last valve kick
    last_kick: (f64, f64),
    kicks: u64,
    /// largest |P_x|, |P_y| (both start at 0)
    p_max: f64,
    /// largest |E − E₀| against the kicks' allowance ½v_p² each (largest of |E − E₀| − allowance)
    energy_excess: f64,
    other_pairs: u64,
    /// enduring contacts started (the valve off)
    leans: u64,
    /// time and angle at which the last one ended (F let go of R)
    let_go: (f64, f64),
}

/// A scene: the solver (one wall period as the search window), the field's strength `a` (g)
/// in the walls' frame over the run, `above`: F starts above R (R on the floor, gravity) or
/// below it (R on the lid, a field towards the lid), and the last sample time.
struct Case<S> {
    solver: S,
    a: f64,
    above: bool,
    t_end: f64,
}

fn slide<S: Solver>(case: &Case<S>, vp: f64, theta_ref: &[f64], t_off: f64) -> Slide {
    let s = case.solver.clone();
    let period = s.period();
    let cfg = Config {
        lx: 10.0,
        ly: 10.0,
        horizon: if s.static_walls() { f64::INFINITY } else { period },
        tc: 0.0,
        tc_walls: false,
        v0: 0.0,
        chatter_window: 1e-9,
        press_speed: vp,
        settle_speed: 0.01,
        gg: Material::smooth(0.5),
        gw: Material::smooth(0.5),
    };
    let d = s.column().d;
    let th0 = THETA0_DEG.to_radians();
    let gap = 1.0 + 1e-12;
    // R on its wall, F touching it at θ₀ from the side the field points away from, both at
    // rest in the walls' frame (the walls are at an extremum at t = 0)
    let side = if case.above { 1.0 } else { -1.0 };
    let (off, wv) = (s.wall_offset(0.0), s.wall_velocity(0.0));
    let zr = -side * d + off;
    let r = [[5.0, 5.0, zr], [5.0 + gap * th0.sin(), 5.0, zr + side * gap * th0.cos()]];
    let v = [[0.0, 0.0, wv]; 2];
    let mut sys = System::new(s, cfg, &r, &v, &[[0.0; 3]; 2]);
    // energy in the walls' frame, where the field y″ is uniform: kinetic minus y″·y
    let energy = |sys: &System<S>, t: PhaseTime| -> f64 {
        let tau = t.tau;
        let (off, wv) = (sys.solver.wall_offset(tau), sys.solver.wall_velocity(tau));
        let y2 = sys.solver.rel_accel(sys.solver.piece_of(tau), tau);
        (0..2)
            .map(|i| {
                let (r, v) = sys.pos_at(i, t);
                let u = v[2] - wv;
                0.5 * (v[0] * v[0] + v[1] * v[1] + u * u) - y2 * (r[2] - off)
            })
            .sum()
    };
    let e0 = energy(&sys, PhaseTime::ZERO);
    let at = |t: f64| PhaseTime { n: (t / period).floor() as i64, tau: t - period * (t / period).floor() };
    let angle = |sys: &System<S>, t: PhaseTime| {
        let (r0, _) = sys.pos_at(0, t);
        let (r1, _) = sys.pos_at(1, t);
        (r1[0] - r0[0]).atan2(side * (r1[2] - r0[2]))
    };
    // the valve's speed in this field, and the energy each kick may add
    let vs = vp * case.a.max(1.0).sqrt();
    let mut out = Slide {
        err_on: 0.0,
        err_off: 0.0,
        last_kick: (0.0, th0),
        kicks: 0,
        p_max: 0.0,
        energy_excess: f64::NEG_INFINITY,
        other_pairs: 0,
        leans: 0,
        let_go: (f64::NAN, f64::NAN),
    };
    let samples = (case.t_end / 0.005).round() as u32;
    for k in 1..=samples {
        let t = 0.005 * k as f64;
        let until = at(t);
        // event by event, to catch each kick
        loop {
            let leaning = matches!(sys.grains[1].mode, shallowbox::edmd::state::Mode::Lean(_));
            if !sys.step(until) {
                break;
            }
            if sys.counts.pair_pressed > out.kicks {
                out.kicks = sys.counts.pair_pressed;
                out.last_kick = (sys.now.periods(period) * period, angle(&sys, sys.now));
            }
            if leaning && !matches!(sys.grains[1].mode, shallowbox::edmd::state::Mode::Lean(_)) {
                out.let_go = (sys.now.periods(period) * period, angle(&sys, sys.now));
            }
        }
        let err = (angle(&sys, until) - theta_ref[(t / DT).round() as usize]).abs();
        if t < t_off {
            out.err_on = out.err_on.max(err);
        } else {
            out.err_off = out.err_off.max(err);
        }
        let (_, v0) = sys.pos_at(0, until);
        let (_, v1) = sys.pos_at(1, until);
        out.p_max = out.p_max.max((v0[0] + v1[0]).abs()).max((v0[1] + v1[1]).abs());
        let allowance = 0.5 * vs * vs * sys.counts.pair_pressed as f64;
        out.energy_excess = out.energy_excess.max((energy(&sys, until) - e0).abs() - allowance);
    }
    out.other_pairs = sys.counts.pair;
    out.leans = sys.counts.lean;
    out
}

/// The three valve speeds on one case: the checks and the convergence test. Returns each
/// speed's number of kicks and the angle of its last kick.
fn converges<S: Solver>(label: &str, case: &Case<S>) -> Vec<(u64, f64)> {
    let th0 = THETA0_DEG.to_radians();
    let (theta_ref, t_off, th_off) = reference(th0, case.a, case.t_end);
    // the integrated motion lets go where the closed form says
    let th_d = detachment_angle(th0);
    println!(
        "{label}: F lets go at t = {t_off:.5}, θ = {:.5}° (closed form {:.5}°)",
        th_off.to_degrees(),
        th_d.to_degrees()
    );
    assert!((th_off - th_d).abs() < 1e-5, "{th_off} against {th_d}");
    assert!(t_off < case.t_end);
    let (mut errs, mut kicks) = (Vec::new(), Vec::new());
    for vp in [0.1, 0.01, 0.001] {
        let s = slide(case, vp, &theta_ref, t_off);
        kicks.push((s.kicks, s.last_kick.1));
        println!(
            "{label}, press_speed {vp}: {} kicks, |θ − θ_ref| ≤ {:.2e} rad on R, {:.2e} after; last kick at t = {:.4} \
             (θ = {:.3}°); |P| ≤ {:.1e}; |E − E₀| − ½v_s²·kicks ≤ {:.1e}",
            s.kicks,
            s.err_on,
            s.err_off,
            s.last_kick.0,
            s.last_kick.1.to_degrees(),
            s.p_max,
            s.energy_excess
        );
        // every contact is a valve kick (F never meets R faster than the valve's speed), and
        // each conserves the horizontal momentum exactly; the sliding conserves the walls'-frame
        // energy, and the kicks change it by at most ½v_s² each
        assert_eq!(s.other_pairs, 0, "{label}");
        assert!(s.kicks > 0, "{label}");
        assert!(s.p_max <= 1e-15, "{label}: {}", s.p_max);
        assert!(s.energy_excess <= 1e-12, "{label}: {}", s.energy_excess);
        // no kick once the exact motion has let go
        assert!(s.last_kick.0 <= t_off, "{label}: {:?} against {t_off}", s.last_kick);
        errs.push((vp, s.err_on, s.err_off, t_off - s.last_kick.0));
    }
    // at least first-order convergence in v_p on R; F leaves R with the error it has there.
    // The pull back onto R vanishes linearly at the let-go instant, so a kick at a time δ before
    // it hops for ~2v_p/(αδ): the last kick comes ~√(2v_p/α) early, a gap that shrinks as √v_p
    for w in errs.windows(2) {
        let ((_, on_a, off_a, gap_a), (_, on_b, off_b, gap_b)) = (w[0], w[1]);
        assert!(on_b <= on_a / 10.0, "{label}: {errs:?}");
        assert!(off_b <= off_a / 5.0, "{label}: {errs:?}");
        assert!(gap_b <= gap_a / 2.0, "{label}: {errs:?}");
    }
    // at the smallest speed the hops follow the sliding motion to 1e-5 rad
    assert!(errs[2].1 < 1e-5 && errs[2].2 < 1e-4, "{label}: {errs:?}");
    kicks
}

/// Static walls, gravity: F slides off the top of R resting on the floor (it lands at
/// t ≈ 1.41, after the last sample).
fn resting() -> Case<SineSolver> {
    Case {
        solver: SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(1.8, 1.0)),
        a: 1.0,
        above: true,
        t_end: 1.3,
    }
}

#[test]
fn the_valve_converges_onto_the_enduring_sliding_contact() {
    converges("on the floor", &resting());
}

#[test]
fn under_the_drive_the_valve_scales_with_the_field_and_still_converges() {
    // parabolic β = 0.9, T = 2.2: on the first arc (0.99 long) Aα″ = −8A/(βT)² = −3g, so the
    // walls' frame has a uniform field y″ = +2g towards the lid; F hangs below R on the lid
    let (beta, period) = (0.9, 2.2);
    let amp = 3.0 * (beta * period) * (beta * period) / 8.0;
    let solver =
        ParabolicSolver::new(Parabolic::new(amp, 2.0 * std::f64::consts::PI / period, beta), Column::new(1.8, 1.0));
    assert!((solver.rel_accel(0, 0.0) - 2.0).abs() < 1e-12);
    let hanging = Case { solver, a: 2.0, above: false, t_end: 0.85 };
    let driven = converges("under the lid", &hanging);
    // the valve's speed × √(|y″|/g) keeps its hops' height, so the kicked motion in the field
    // 2g is the one under g with time shrunk by √2: the same kicks at the same angles
    let still = converges("on the floor", &resting());
    for ((k2, th2), (k1, th1)) in driven.iter().zip(&still) {
        assert_eq!(k2, k1);
        assert!((th2 - th1).abs() < 1e-6, "{th2} against {th1}");
    }
}

fn resting_run() -> (Slide, f64) {
    let c = resting();
    let (r, t_off, _) = reference(THETA0_DEG.to_radians(), c.a, c.t_end);
    (slide(&c, 0.0, &r, t_off), t_off)
}

/// With the valve off (`press_speed = 0`) the engine follows the enduring contact itself: F
/// leans on R once, slides on it along the exact motion and lets go at the closed-form angle, in
/// the same time under g as under 2g shrunk by √2; horizontal momentum is exact and the sliding
/// conserves the walls'-frame energy.
#[test]
fn with_the_valve_off_the_engine_slides_along_the_exact_contact() {
    let th0 = THETA0_DEG.to_radians();
    let th_d = detachment_angle(th0);
    let (beta, period) = (0.9, 2.2);
    let amp = 3.0 * (beta * period) * (beta * period) / 8.0;
    let hanging = Case {
        solver: ParabolicSolver::new(
            Parabolic::new(amp, 2.0 * std::f64::consts::PI / period, beta),
            Column::new(1.8, 1.0),
        ),
        a: 2.0,
        above: false,
        t_end: 0.85,
    };
    let mut let_go_times = Vec::new();
    let runs = [
        ("on the floor", resting_run()),
        ("under the lid", {
            let (r, t_off, _) = reference(th0, hanging.a, hanging.t_end);
            (slide(&hanging, 0.0, &r, t_off), t_off)
        }),
    ];
    for (label, (out, t_end)) in runs {
        println!(
            "{label}, press_speed 0: {} enduring contact(s), {} collisions, {} kicks; |θ − θ_ref| ≤ {:.2e} rad on R, \
             {:.2e} after; lets go at t = {:.6} (exact {:.6}), θ = {:.7}° (closed form {:.7}°); |P| ≤ {:.1e}; \
             |E − E₀| ≤ {:.1e}",
            out.leans,
            out.other_pairs,
            out.kicks,
            out.err_on,
            out.err_off,
            out.let_go.0,
            t_end,
            out.let_go.1.to_degrees(),
            th_d.to_degrees(),
            out.p_max,
            out.energy_excess
        );
        assert_eq!(out.kicks, 0, "{label}");
        assert_eq!(out.leans, 1, "{label}");
        assert!(out.err_on < 1e-9 && out.err_off < 1e-8, "{label}: {} {}", out.err_on, out.err_off);
        assert!((out.let_go.1 - th_d).abs() < 1e-9, "{label}: {} against {th_d}", out.let_go.1);
        assert!((out.let_go.0 - t_end).abs() < 2.0 * DT, "{label}: {} against {t_end}", out.let_go.0);
        assert!(out.p_max <= 1e-15, "{label}: {}", out.p_max);
        // F starts 1e-12σ off R: the collisions that bring it onto R dissipate at most the
        // energy of that fall, 1e-12·a per unit mass; the sliding itself conserves energy
        let a = if label == "on the floor" { 1.0 } else { 2.0 };
        assert!(out.energy_excess <= 1e-12 + a * 1e-12, "{label}: {}", out.energy_excess);
        let_go_times.push(out.let_go.0);
    }
    assert!((let_go_times[0] - let_go_times[1] * 2f64.sqrt()).abs() < 1e-9, "{let_go_times:?}");
}
