//! Physics of the single-grain map against exact results (MODEL.md "Exact checks"): elastic
//! conservation, the no-gravity period-1 orbit, long-run phase keeping, β = ½ versus the sine,
//! the sawtooth's geometric approach to u* and its closed-form flights under gravity, the mirror
//! symmetries of the drives without gravity (β against 1 − β; the sine against itself half a
//! period on), and the scaling of g with ω².
mod common;

use approx::abs_diff_eq;
use common::Drive;
use shallowbox::impact::{Column, ParabolicSolver, SawtoothSolver, SineSolver, Solver, VState};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sawtooth, Side, Sine};
use std::f64::consts::PI;

/// One impact as the map reports it, with lab velocities from MODEL.md's wall formulas.
#[derive(Debug, Clone, Copy)]
struct Hit {
    side: Side,
    t: PhaseTime,
    u_in: f64,
    u_out: f64,
}

fn next_hit<S: Solver>(b: &mut Bouncer<S>) -> Option<Hit> {
    match b.next_impact()? {
        Event::Impact { side, t, u_in, u_out, .. } => Some(Hit { side, t, u_in, u_out }),
        _ => unreachable!(),
    }
}

fn drop_at_midplane<S: Solver>(s: S, rn: f64) -> Bouncer<S> {
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    Bouncer::new(s, rn, st)
}

// ---------------------------------------------------------------- r_n = 1

/// r_n = 1 for 10⁵ impacts: |u_out| = |u_in| at every impact, and between impacts the lab
/// flight z(s) = z₀ + v₀s − gs²/2 holds, so ½v² + gz is the same at both ends of each flight.
/// Lab values are rebuilt from y = ±d and MODEL.md's wall position and velocity at the impact
/// times. Tolerances: every quantity is O(1) (|v| ≲ 10, |z| < 1) and computed in a few
/// operations from O(1) terms, so round-off is a few 1e-16; 1e-12 leaves room and still fails
/// for any real slip (a wrong root moves E by O(|u|·Δt)).
fn elastic_run<S: Solver>(s: S, drive: Drive, n: usize) -> (f64, f64) {
    let d = s.column().d;
    let g = s.column().g;
    let period = s.period();
    let mut b = drop_at_midplane(s, 1.0);
    let lab = |h: &Hit, u: f64| {
        let (w, wv) = drive.wall(h.t.tau);
        let z = if h.side == Side::Bottom { -d + w } else { d + w };
        (z, u + wv)
    };
    let mut prev = next_hit(&mut b).expect("first impact");
    let (mut max_de, mut max_dz) = (0.0f64, 0.0f64);
    for k in 0..n {
        let h = next_hit(&mut b).unwrap_or_else(|| panic!("elastic run ended at {k}"));
        assert_eq!(h.u_out.abs(), h.u_in.abs(), "impact {k}: {h:?}");
        assert!(h.u_in * h.side.normal() < 0.0, "impact {k}: not approaching {h:?}");
        let (z0, v0) = lab(&prev, prev.u_out);
        let (z1, v1) = lab(&h, h.u_in);
        let e0 = 0.5 * v0 * v0 + g * z0;
        let e1 = 0.5 * v1 * v1 + g * z1;
        let de = (e1 - e0).abs();
        let scale = 1.0 + 0.5 * v0 * v0;
        assert!(de <= 1e-12 * scale, "flight {k}: energy {e0} → {e1}\n{prev:?}\n{h:?}");
        // and the flight itself: z₁ = z₀ + v₀s − gs²/2, v₁ = v₀ − gs
        let sft = h.t.since(&prev.t, period);
        let dz = (z0 + v0 * sft - 0.5 * g * sft * sft - z1).abs();
        let dv = (v0 - g * sft - v1).abs();
        assert!(
            dz <= 1e-12 * (1.0 + v0.abs() * sft) && dv <= 1e-12 * (1.0 + v0.abs()),
            "flight {k}: Δz {dz:e} Δv {dv:e}"
        );
        max_de = max_de.max(de / scale);
        max_dz = max_dz.max(dz);
        prev = h;
    }
    (max_de, max_dz)
}

#[test]
fn elastic_grain_keeps_speed_and_flight_energy_over_1e5_impacts() {
    let (amp, omega) = (0.1, 8.0);
    let s = SineSolver::new(Sine { amp, omega }, Column::new(1.82, 1.0));
    let (de, dz) = elastic_run(s, Drive::Sine { amp, omega }, 100_000);
    println!("sine: max relative energy change per flight {de:.2e}, max flight Δz {dz:.2e}");
    for &beta in &[0.5, 0.3] {
        let s = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(1.82, 1.0));
        let (de, dz) = elastic_run(s, Drive::Parabolic { amp, omega, beta }, 100_000);
        println!("parabolic β={beta}: max relative energy change per flight {de:.2e}, max flight Δz {dz:.2e}");
    }
}

// ---------------------------------------------------------------- no gravity, period 1

/// MODEL.md: two walls, g = 0, sine, full gap D = h − σ, K = (1 + r)/(1 − r). The symmetric
/// period-1 orbit has lab speed u = K A ω cos ψ after each impact, with π K A cos ψ + 2 A sin ψ
/// = D (flight T/2 covers D − 2A sin ψ at speed u), bottom impacts at phase ωt = ψ − π/2.
/// It exists for A ≥ D/√(π²K² + 4); the larger u attracts.
#[test]
fn no_gravity_period_one_orbit_exact() {
    let (rn, omega, h, amp) = (0.8f64, 8.0f64, 1.8f64, 0.0564f64);
    let k = (1.0 + rn) / (1.0 - rn);
    let dd = h - 1.0;
    let r = (PI * PI * k * k + 4.0).sqrt();
    let a_min = dd / r;
    assert!((a_min - 0.028224).abs() < 5e-7, "A_min = {a_min}");
    // π K A cos ψ + 2 A sin ψ = A r cos(ψ − χ), tan χ = 2/(πK)
    let chi = 2.0f64.atan2(PI * k);
    let c = (dd / (amp * r)).acos();
    let psi = [chi + c, chi - c].into_iter().max_by(|a, b| a.cos().total_cmp(&b.cos())).unwrap();
    assert!((PI * k * amp * psi.cos() + 2.0 * amp * psi.sin() - dd).abs() < 1e-15);
    let u = k * amp * omega * psi.cos();
    assert!((u - 2.27511).abs() < 5e-6, "u = {u}");

    let s = SineSolver::new(Sine { amp, omega }, Column::new(h, 0.0));
    let drive = Drive::Sine { amp, omega };
    let period = 2.0 * PI / omega;
    let d = s.column().d;
    let tb = (psi - 0.5 * PI).rem_euclid(2.0 * PI) / omega;
    let (_, wb) = drive.wall(tb);
    assert!((wb - amp * omega * psi.cos()).abs() < 1e-15);

    // on the orbit from the start: every impact leaves with lab speed u, top half a period later
    let st = VState { t: PhaseTime { n: 0, tau: tb }, piece: s.piece_of(tb), y: -d, u: u - wb };
    let mut b = Bouncer::new(s.clone(), rn, st);
    let mut max_dev = 0.0f64;
    for i in 0..2000 {
        let hgt = next_hit(&mut b).expect("impact");
        let want_side = if i % 2 == 0 { Side::Top } else { Side::Bottom };
        assert_eq!(hgt.side, want_side, "impact {i}");
        let (_, wv) = drive.wall(hgt.t.tau);
        let v_out = hgt.u_out + wv;
        let v_in = hgt.u_in + wv;
        let sign = hgt.side.normal();
        max_dev = max_dev.max((v_out - sign * u).abs()).max((v_in + sign * u).abs());
        // phases: bottom at ψ − π/2, top half a period later
        let ph = (tb / period + if want_side == Side::Top { 0.5 } else { 0.0 }).fract();
        let dph = (hgt.t.phase(period) - ph + 0.5).rem_euclid(1.0) - 0.5;
        assert!(dph.abs() < 1e-10, "impact {i}: phase {} want {ph}", hgt.t.phase(period));
        // and the flight lasts T/2
        assert_eq!(hgt.t.n, ((i + 1) as f64 * 0.5 + tb / period).floor() as i64, "impact {i}");
    }
    println!("no-gravity period-1 orbit: u = {u:.12}, A_min = {a_min:.8}, max |v − u| over 2000 impacts {max_dev:.2e}");
    assert!(max_dev < 1e-10, "max deviation {max_dev:e}");

    // it attracts: from 5% too fast, off phase, the speeds converge onto u
    let st = VState { t: PhaseTime { n: 0, tau: tb + 0.01 }, piece: s.piece_of(tb + 0.01), y: -d, u: 1.05 * u - wb };
    let mut b = Bouncer::new(s, rn, st);
    let mut last = 0.0;
    for _ in 0..3000 {
        let hgt = next_hit(&mut b).expect("impact");
        let (_, wv) = drive.wall(hgt.t.tau);
        last = (hgt.u_out + wv).abs();
    }
    assert!((last - u).abs() < 1e-10, "converged to {last}, want {u}");
}

// ---------------------------------------------------------------- long runs

/// The state after `n` impacts: the last impact at each wall, as (phase, lab v_out).
fn steady<S: Solver>(b: &mut Bouncer<S>, n: u64) -> [(f64, f64); 2] {
    let period = b.solver.period();
    let mut out = [(f64::NAN, f64::NAN); 2];
    for _ in 0..n {
        let h = next_hit(b).expect("the grain stopped bouncing");
        let v = h.u_out + b.solver.wall_velocity(h.t.tau);
        out[(h.side == Side::Top) as usize] = (h.t.phase(period), v);
    }
    out
}

fn long_run<S: Solver>(s: S, name: &str, n: u64) {
    let mut b = drop_at_midplane(s, 0.8);
    let early = steady(&mut b, 1000);
    let late = steady(&mut b, n - 1000);
    println!("{name}: after 1e3 {early:?}, after {n:e} {late:?}");
    for w in 0..2 {
        assert!(early[w].0.is_finite(), "{name}: a wall never hit");
        let dph = (late[w].0 - early[w].0).abs();
        let dv = (late[w].1 - early[w].1).abs();
        assert!(dph <= 1e-12 && dv <= 1e-12 * early[w].1.abs(), "{name}: wall {w} drifted: phase {dph:e}, v {dv:e}");
    }
}

/// 10⁸ impacts on the parabolic β = ½ period-1 (top + bottom) orbit at A = 0.1, ω = 8,
/// r_n = 0.8, h = 1.82: the same phases and velocities as after 10³, to 1e-12.
#[test]
fn parabolic_period_one_orbit_unchanged_after_1e8_impacts() {
    let s = ParabolicSolver::new(Parabolic::new(0.1, 8.0, 0.5), Column::new(1.82, 1.0));
    let t0 = std::time::Instant::now();
    long_run(s, "parabolic β=0.5 A=0.1", 100_000_000);
    println!("  ({:.1} s)", t0.elapsed().as_secs_f64());
}

/// The same on the sine at 10⁷ impacts (the sine solver is slower; 10⁸ is the ignored test below).
#[test]
fn sine_period_one_orbit_unchanged_after_1e7_impacts() {
    let s = SineSolver::new(Sine { amp: 0.1, omega: 8.0 }, Column::new(1.82, 1.0));
    long_run(s, "sine A=0.1", 10_000_000);
}

#[test]
#[ignore = "10⁸ sine impacts take ~30 s; run with --ignored"]
fn sine_period_one_orbit_unchanged_after_1e8_impacts() {
    let s = SineSolver::new(Sine { amp: 0.1, omega: 8.0 }, Column::new(1.82, 1.0));
    long_run(s, "sine A=0.1", 100_000_000);
}

// ---------------------------------------------------------------- β = ½ versus sine

/// Steady bounce velocities (lab v_out at the bottom and at the top after 5000 impacts from a
/// grain dropped at the mid-plane at t = 0), and whether they repeat impact to impact.
fn bounce_velocities<S: Solver>(s: S) -> ([f64; 2], f64) {
    let mut b = drop_at_midplane(s, 0.8);
    let a = steady(&mut b, 5000);
    let c = steady(&mut b, 2);
    let spread = (a[0].1 - c[0].1).abs().max((a[1].1 - c[1].1).abs());
    ([a[0].1, a[1].1], spread)
}

/// Paper: β = ½ and the sine give "almost exactly the same" bounce velocities up to about
/// A = 0.2 (ω̃ = 8, r_n = 0.8, h = 1.82): within 1% at A = 0.1, more than 10% apart at A = 0.3.
#[test]
fn beta_half_matches_sine_at_small_amplitude_only() {
    let (omega, h) = (8.0, 1.82);
    let mut rel = [0.0f64; 2];
    for (i, &amp) in [0.1, 0.3].iter().enumerate() {
        let (vs, ss) = bounce_velocities(SineSolver::new(Sine { amp, omega }, Column::new(h, 1.0)));
        let (vp, sp) = bounce_velocities(ParabolicSolver::new(Parabolic::new(amp, omega, 0.5), Column::new(h, 1.0)));
        // both are period-1 two-wall orbits here, so "the" velocities are well defined
        assert!(ss < 1e-9 && sp < 1e-9, "A={amp}: not period 1 (spread {ss:e}, {sp:e})");
        let r = [(vp[0] - vs[0]).abs() / vs[0].abs(), (vp[1] - vs[1]).abs() / vs[1].abs()];
        println!("A={amp}: sine bottom {:.6} top {:.6}; parabolic β=0.5 bottom {:.6} top {:.6}; relative differences {:.4} {:.4}", vs[0], vs[1], vp[0], vp[1], r[0], r[1]);
        rel[i] = r[0].max(r[1]);
        if i == 0 {
            assert!(r[0] < 0.01 && r[1] < 0.01, "A=0.1: {r:?}");
        } else {
            assert!(r[0] > 0.10 && r[1] > 0.10, "A=0.3: {r:?}");
        }
    }
}

// ---------------------------------------------------------------- sawtooth

/// Sawtooth, g = 0: at every hit the wall approaches at V₀, so |v′| = r|v| + (1 + r)V₀ and
/// u_k − u* = r^k (u₀ − u*), u* = (1 + r)V₀/(1 − r) (MODEL.md).
#[test]
fn sawtooth_speeds_converge_geometrically() {
    for &(rn, v0w, u0) in &[(0.7, 1.0, 0.3), (0.999, 1.0, 0.5), (0.5, 2.5, 20.0), (0.0, 1.0, 0.1)] {
        let s = SawtoothSolver::new(Sawtooth { v0: v0w }, Column::new(1.9, 0.0));
        let ustar = (1.0 + rn) * v0w / (1.0 - rn);
        let st = s.state_at(PhaseTime::ZERO, 0.0, u0);
        let mut b = Bouncer::new(s, rn, st);
        let mut rk = 1.0;
        for k in 1..=300 {
            let h = next_hit(&mut b).expect("impact");
            rk *= rn;
            let want = ustar + rk * (u0 - ustar);
            let got = h.u_out.abs();
            assert!(abs_diff_eq!(got, want, epsilon = 1e-12 * want), "r={rn} k={k}: {got} vs {want}");
            assert_eq!(h.u_out.signum(), h.side.normal(), "leaves into the box");
            assert!(abs_diff_eq!(h.u_in.abs(), ustar + rk / rn * (u0 - ustar), epsilon = 1e-12 * want) || rn == 0.0);
        }
    }
}

/// Sawtooth with gravity (the command line's default g = 1): the walls stand at ±d, so every
/// flight is the parabola y = y₀ + ws − gs²/2 and the map is closed form. From the bottom with
/// w > 0 the grain reaches the lid iff w² > 4gd, after 4d/(w + √(w² − 4gd)) at √(w² − 4gd),
/// else it falls back after 2w/g at −w; from the lid with w < 0 it lands after
/// 4d/(√(w² + 4gd) − w) at −√(w² + 4gd); each wall approaches at V₀ (kick +V₀ at the bottom,
/// −V₀ at the top), u′ = kick − r(u − kick). Two runs from rest at mid-height: V₀ = 0.1√(gσ),
/// whose grain hops on the floor alone (v* = (1 + r)V₀/(1 − r) = 0.9 has its apex v*²/2g below
/// the lid), its flights of ~1.8 √(σ/g) longer than one search window; and V₀ = 2√(gσ)
/// (v* = 18), top and bottom in turn. 300 impacts each: times, walls and velocities against the
/// closed form.
#[test]
fn sawtooth_with_gravity_flies_parabolas_between_fixed_walls() {
    let (rn, g, h) = (0.8, 1.0, 1.82);
    for (v0w, floor_only) in [(0.1, true), (2.0, false)] {
        let s = SawtoothSolver::new(Sawtooth { v0: v0w }, Column::new(h, g));
        let d = s.column().d;
        let mut b = Bouncer::new(s.clone(), rn, s.state_at(PhaseTime::ZERO, 0.0, 0.0));
        // the first fall from rest at mid-height
        let (mut side, mut dt, mut u_in) = (Side::Bottom, (2.0 * d / g).sqrt(), -(2.0 * g * d).sqrt());
        let mut prev_t = 0.0;
        let mut tops = 0;
        for k in 0..300 {
            let hit = next_hit(&mut b).unwrap_or_else(|| panic!("V0 = {v0w}: the run ended at {k}"));
            let kick = side.normal() * v0w;
            let u_out = kick - rn * (u_in - kick);
            let scale = u_out.abs().max(1.0);
            assert_eq!(hit.side, side, "V0 = {v0w}, impact {k}");
            let t = hit.t.as_time(b.solver.period());
            for (what, got, want) in [("time", t - prev_t, dt), ("u_in", hit.u_in, u_in), ("u_out", hit.u_out, u_out)] {
                let err = (got - want).abs() / scale;
                assert!(err <= 1e-12, "V0 = {v0w}, impact {k}: {what} {got} against {want}");
            }
            prev_t = t;
            tops += (side == Side::Top) as u32;
            // the next flight, launched at w = u_out from `side`
            let w = u_out;
            (side, dt, u_in) = match side {
                Side::Bottom if w * w > 4.0 * g * d => {
                    let q = (w * w - 4.0 * g * d).sqrt();
                    (Side::Top, 4.0 * d / (w + q), q)
                }
                Side::Bottom => (Side::Bottom, 2.0 * w / g, -w),
                Side::Top => {
                    let q = (w * w + 4.0 * g * d).sqrt();
                    (Side::Bottom, 4.0 * d / (q - w), -q)
                }
            };
        }
        if floor_only {
            let vstar = (1.0 + rn) * v0w / (1.0 - rn);
            assert_eq!(tops, 0, "V0 = {v0w}: the apex {} stays below the lid", vstar * vstar / (2.0 * g));
            assert!((dt - 2.0 * vstar / g).abs() <= 1e-9, "V0 = {v0w}: flights settle at 2v*/g, {dt}");
        } else {
            assert_eq!(tops, 150, "V0 = {v0w}: top and bottom in turn");
        }
    }
}

/// The bound on |y″| that the conservative searches step by (`accel_bound`) is the largest
/// relative acceleration over the period, and is reached: g + Aω² for the sine (at ωτ = π,
/// where the wall's acceleration −Aω² cos ωτ is largest upwards), the largest arc's |−g − Aα″|
/// for the piecewise-parabolic drive, 2Aω²/(β²π²) or 2Aω²/((1 − β)²π²) plus g.
#[test]
fn acceleration_bound_is_the_largest_relative_acceleration() {
    fn check<S: Solver>(s: &S, name: &str) {
        let t = s.period();
        let m = (0..=20_000)
            .map(|k| {
                let tau = (k as f64 / 20_000.0 * t).min(t * (1.0 - 1e-15));
                s.rel_accel(s.piece_of(tau), tau).abs()
            })
            .fold(0.0f64, f64::max);
        let b = s.accel_bound();
        assert!(b >= m * (1.0 - 1e-12), "{name}: bound {b} below max |y″| = {m}");
        assert!(b <= m * (1.0 + 1e-6), "{name}: bound {b} far above max |y″| = {m}");
    }
    for (amp, omega, h) in [(0.3, 8.0, 1.82), (0.05, 3.0, 1.5), (1e-3, 100.0, 1.9)] {
        let s = SineSolver::new(Sine { amp, omega }, Column::new(h, 1.0));
        check(&s, "sine");
        assert!((s.accel_bound() - (1.0 + amp * omega * omega)).abs() <= 1e-12 * s.accel_bound());
        for beta in [0.1, 0.5, 0.83] {
            let p = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(h, 1.0));
            check(&p, "parabolic");
            let arc = 2.0 * amp * omega * omega / (PI * PI * beta.min(1.0 - beta).powi(2));
            assert!((p.accel_bound() - (1.0 + arc)).abs() <= 1e-12 * p.accel_bound(), "β = {beta}");
        }
    }
}

/// The map's first `n` impacts (r_n = 0.8) from lab height `z` and velocity `v` at phase `tau`,
/// and the period.
fn impacts_from<S: Solver>(s: S, tau: f64, z: f64, v: f64, n: usize) -> (Vec<Hit>, f64) {
    let p = s.period();
    let st = s.state_at(PhaseTime { n: 0, tau }, z, v);
    let mut b = Bouncer::new(s, 0.8, st);
    let hits = (0..n).map(|k| next_hit(&mut b).unwrap_or_else(|| panic!("the run ended after {k} impacts"))).collect();
    (hits, p)
}

/// Whether the impacts `m` of a run started at phase `tau_m` are the mirror images of `a`, started
/// at `tau_a` (the other wall, the same times from each start, u_in negated) to 10⁻⁹ of the
/// period and of the speed `scale`; the largest deviation.
fn mirrored(a: &[Hit], tau_a: f64, m: &[Hit], tau_m: f64, p: f64, scale: f64, what: &str) -> f64 {
    let mut worst: f64 = 0.0;
    for (k, (x, y)) in a.iter().zip(m).enumerate() {
        let dt = ((y.t.as_time(p) - tau_m) - (x.t.as_time(p) - tau_a)).abs() / p;
        let du = (x.u_in + y.u_in).abs() / scale;
        worst = worst.max(dt).max(du);
        assert!(
            x.side != y.side && dt <= 1e-9 && du <= 1e-9,
            "{what}, impact {k}: {x:?} against {y:?} (Δt {dt:e} T, Δu {du:e})"
        );
    }
    worst
}

/// Without gravity the box turned upside down (z → −z) is the box of the mirrored drive
/// −α(τ; β) = α(τ + (1 − β)T; 1 − β) (MODEL.md's arcs: the fall over βT becomes the rise, and
/// each arc's curvature stays with its length). So from the mirrored start every impact is the
/// mirror of one at β: the other wall, the time shifted by (1 − β)T, u_in negated. Checked over
/// 2000 impacts at a stable period-T orbit (where round-off does not grow; 6.8e-14 of T and of
/// 1 + Aω) and over the first 12 of a chaotic run (2e-13 and 4.5e-13), at β = 0.3, 0.1 and 0.02;
/// with the shift βT instead, the first impact is off by a third of a period.
#[test]
fn without_gravity_beta_and_one_minus_beta_are_mirror_images() {
    let col = Column::new(1.8, 0.0);
    let solver = |beta: f64, amp: f64, omega: f64| ParabolicSolver::new(Parabolic::new(amp, omega, beta), col);
    // (β, A, ω, impacts compared): Γ = 30 and ζ = 2 at β = 0.3 is a period-T orbit of both walls
    // (stable); at β = 0.1 and 0.02 the motion is chaotic
    for (beta, amp, omega, n) in [(0.3, 2.0 / 15.0, 15.0, 2000), (0.1, 0.1, 20.0, 12), (0.02, 0.1, 20.0, 12)] {
        let (tau0, z0, v0) = (0.137, 0.05, 0.7);
        let (a, p) = impacts_from(solver(beta, amp, omega), tau0, z0, v0, n);
        let tau_m = (tau0 + (1.0 - beta) * p).rem_euclid(p);
        let (m, _) = impacts_from(solver(1.0 - beta, amp, omega), tau_m, -z0, -v0, n);
        let worst = mirrored(&a, tau0, &m, tau_m, p, 1.0 + amp * omega, &format!("β = {beta}"));
        println!("β = {beta}: {n} impacts mirrored to {worst:.1e}");
    }
}

/// The sine drive without gravity is its own mirror half a period on: −cos ωτ = cos ω(τ + T/2).
/// From the mirrored start half a period later every impact is the mirror of one from the
/// start (other wall, same flight times, u_in negated): 2000 impacts of the paper's period-T
/// orbit of both walls (A = 0.3σ, ω = 8, h = 1.82σ; to 7.2e-14) and the first 8 of a chaotic run
/// (A = 0.05σ, ω = 40), whose round-off grows about fourfold an impact (7e-12 after 8).
#[test]
fn without_gravity_the_sine_drive_is_its_own_mirror_half_a_period_on() {
    let col = Column::new(1.82, 0.0);
    for (amp, omega, n) in [(0.3, 8.0, 2000), (0.05, 40.0, 8)] {
        let (tau0, z0, v0) = (0.137, 0.05, 0.7);
        let (a, p) = impacts_from(SineSolver::new(Sine { amp, omega }, col), tau0, z0, v0, n);
        let tau_m = (tau0 + 0.5 * p).rem_euclid(p);
        let (m, _) = impacts_from(SineSolver::new(Sine { amp, omega }, col), tau_m, -z0, -v0, n);
        let worst = mirrored(&a, tau0, &m, tau_m, p, 1.0 + amp * omega, &format!("sine A = {amp}"));
        println!("sine A = {amp}, ω = {omega}: {n} impacts mirrored to {worst:.1e}");
    }
}

/// Gravity sets only the time scale: with g → k²g and ω → kω (A and h kept) the motion is the
/// same in units of the period, every time divided by k and every velocity multiplied by k.
/// At A = 0.3σ, ω = 8, h = 1.82σ (the sine's period-T orbit of both walls, and the parabolic
/// period-2T orbit at β = 0.4 of README's first command), 2000 impacts agree in phase and in
/// u_in/k: bit for bit at k = 2 (every scaling exact), to 2.3e-13 at k = 3 (1e-12 asked).
#[test]
fn gravity_and_frequency_scale_together() {
    for k in [2.0, 3.0] {
        for sine in [true, false] {
            let run = |omega: f64, g: f64| {
                let col = Column::new(1.82, g);
                let (z, v) = (0.05, 0.7 * g.sqrt());
                if sine {
                    impacts_from(SineSolver::new(Sine { amp: 0.3, omega }, col), 0.0, z, v, 2000)
                } else {
                    impacts_from(ParabolicSolver::new(Parabolic::new(0.3, omega, 0.4), col), 0.0, z, v, 2000)
                }
            };
            let ((a, p), (b, q)) = (run(8.0, 1.0), run(8.0 * k, k * k));
            let mut worst: f64 = 0.0;
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                let dt = (x.t.as_time(p) / p - y.t.as_time(q) / q).abs();
                let du = (x.u_in - y.u_in / k).abs() / (1.0 + 0.3 * 8.0);
                worst = worst.max(dt).max(du);
                assert!(
                    x.side == y.side && dt <= 1e-12 && du <= 1e-12,
                    "k = {k}, sine {sine}, impact {i}: {x:?} against {y:?}"
                );
            }
            println!("k = {k}, {}: 2000 impacts alike to {worst:.1e}", if sine { "sine" } else { "parabolic" });
        }
    }
}
