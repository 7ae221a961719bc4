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
//! velocity. The engine has no enduring contact: F meets R ever more slowly, and the valve
//! sends it off at `press_speed` each time, a hop of height ~v_p²/(2g). As v_p → 0 those hops
//! must converge onto the sliding motion, while every kick conserves horizontal momentum and
//! adds at most ½v_p² of energy.
use shallowbox::edmd::{Config, System};
use shallowbox::impact::{Column, SineSolver, Solver};
use shallowbox::kernel::Material;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;

const THETA0_DEG: f64 = 40.0;
/// step of the reference integration (RK4: its error is far below the valve's)
const DT: f64 = 1e-6;

/// f(θ) and f′(θ) for the start angle θ₀ (g = 1).
fn f_and_fp(theta0: f64, th: f64) -> (f64, f64) {
    let c0 = theta0.cos();
    let (s, c) = th.sin_cos();
    let den = 1.0 + s * s;
    let f = 4.0 * (c0 - c) / den;
    let fp = 4.0 * (s * den - (c0 - c) * 2.0 * s * c) / (den * den);
    (f, fp)
}

/// The angle at which F lets go: the root of cos θ f′/2 − sin θ f in (θ₀, π/2), by bisection.
fn detachment_angle(theta0: f64) -> f64 {
    let h = |th: f64| {
        let (f, fp) = f_and_fp(theta0, th);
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

/// The exact motion: θ(k·DT) for k = 0..=t_end/DT (sliding, then free flight), the time and
/// angle at which F lets go.
fn reference(theta0: f64, t_end: f64) -> (Vec<f64>, f64, f64) {
    let acc = |th: f64| 0.5 * f_and_fp(theta0, th).1;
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
        z += vz * DT - 0.5 * DT * DT;
        vz -= DT;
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
}

fn slide(vp: f64, theta_ref: &[f64], t_off: f64) -> Slide {
    let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(1.8, 1.0));
    let period = s.period();
    let cfg = Config {
        lx: 10.0,
        ly: 10.0,
        horizon: f64::INFINITY,
        tc: 0.0,
        tc_walls: false,
        v0: 0.0,
        chatter_window: 1e-9,
        press_speed: vp,
        settle_speed: 0.01,
        gg: Material::smooth(0.5),
        gw: Material::smooth(0.5),
    };
    let th0 = THETA0_DEG.to_radians();
    let gap = 1.0 + 1e-12;
    // R on the floor (z = −d), F above it at θ₀, both at rest
    let r = [[5.0, 5.0, -0.4], [5.0 + gap * th0.sin(), 5.0, -0.4 + gap * th0.cos()]];
    let mut sys = System::new(s, cfg, &r, &[[0.0; 3]; 2], &[[0.0; 3]; 2]);
    let energy = |sys: &System<SineSolver>, t: PhaseTime| -> f64 {
        (0..2)
            .map(|i| {
                let (r, v) = sys.pos_at(i, t);
                0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + r[2]
            })
            .sum()
    };
    let e0 = energy(&sys, PhaseTime::ZERO);
    let at = |t: f64| PhaseTime { n: (t / period).floor() as i64, tau: t - period * (t / period).floor() };
    let angle = |sys: &System<SineSolver>, t: PhaseTime| {
        let (r0, _) = sys.pos_at(0, t);
        let (r1, _) = sys.pos_at(1, t);
        (r1[0] - r0[0]).atan2(r1[2] - r0[2])
    };
    let mut out = Slide {
        err_on: 0.0,
        err_off: 0.0,
        last_kick: (0.0, th0),
        kicks: 0,
        p_max: 0.0,
        energy_excess: f64::NEG_INFINITY,
        other_pairs: 0,
    };
    // samples every 0.005 up to 1.3 (F lands on the floor at t ≈ 1.41)
    for k in 1..=260u32 {
        let t = 0.005 * k as f64;
        let until = at(t);
        // event by event, to catch each kick
        while sys.step(until) {
            if sys.counts.pair_pressed > out.kicks {
                out.kicks = sys.counts.pair_pressed;
                out.last_kick = (sys.now.periods(period) * period, angle(&sys, sys.now));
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
        let allowance = 0.5 * vp * vp * sys.counts.pair_pressed as f64;
        out.energy_excess = out.energy_excess.max((energy(&sys, until) - e0).abs() - allowance);
    }
    out.other_pairs = sys.counts.pair;
    out
}

#[test]
fn the_valve_converges_onto_the_enduring_sliding_contact() {
    let th0 = THETA0_DEG.to_radians();
    let (theta_ref, t_off, th_off) = reference(th0, 1.3);
    // the integrated motion lets go where the closed form says
    let th_d = detachment_angle(th0);
    println!("F lets go at t = {t_off:.5}, θ = {:.5}° (closed form {:.5}°)", th_off.to_degrees(), th_d.to_degrees());
    assert!((th_off - th_d).abs() < 1e-5, "{th_off} against {th_d}");
    let mut errs = Vec::new();
    for vp in [0.1, 0.01, 0.001] {
        let s = slide(vp, &theta_ref, t_off);
        println!(
            "press_speed {vp}: {} kicks, |θ − θ_ref| ≤ {:.2e} rad on R, {:.2e} after; last kick at t = {:.4} (θ = {:.3}°); \
             |P| ≤ {:.1e}; |E − E₀| − ½v_p²·kicks ≤ {:.1e}",
            s.kicks,
            s.err_on,
            s.err_off,
            s.last_kick.0,
            s.last_kick.1.to_degrees(),
            s.p_max,
            s.energy_excess
        );
        // every contact is a valve kick (F never meets R faster than v_p), and each conserves
        // the horizontal momentum exactly; the sliding conserves energy, and the kicks change it
        // by at most ½v_p² each
        assert_eq!(s.other_pairs, 0);
        assert!(s.kicks > 0);
        assert!(s.p_max <= 1e-15, "{}", s.p_max);
        assert!(s.energy_excess <= 1e-12, "{}", s.energy_excess);
        // no kick once the exact motion has let go
        assert!(s.last_kick.0 <= t_off, "{:?} against {t_off}", s.last_kick);
        errs.push((vp, s.err_on, s.err_off, t_off - s.last_kick.0));
    }
    // at least first-order convergence in v_p on R; F leaves R with the error it has there.
    // The pull back onto R vanishes linearly at the let-go instant, so a kick at a time δ before
    // it hops for ~2v_p/(αδ): the last kick comes ~√(2v_p/α) early, a gap that shrinks as √v_p
    for w in errs.windows(2) {
        let ((_, on_a, off_a, gap_a), (_, on_b, off_b, gap_b)) = (w[0], w[1]);
        assert!(on_b <= on_a / 10.0, "{errs:?}");
        assert!(off_b <= off_a / 5.0, "{errs:?}");
        assert!(gap_b <= gap_a / 2.0, "{errs:?}");
    }
    // at the smallest speed the hops follow the sliding motion to 1e-5 rad
    assert!(errs[2].1 < 1e-5 && errs[2].2 < 1e-4, "{errs:?}");
}
