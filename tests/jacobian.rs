//! The impact map's exact Jacobian against finite differences of the real solvers, the
//! determinant (sum) rule, Lyapunov exponents and stability multipliers (MODEL.md exact checks).
use approx::assert_abs_diff_eq;
use shallowbox::impact::{Column, Flight, ParabolicSolver, SawtoothSolver, SineSolver, Solver, VState};
use shallowbox::map::jacobian::{
    cycle_det, cycle_product, impact_jacobian, lyapunov_of, lyapunov_run, multipliers, ImpactPoint, LyapunovRun,
};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sawtooth, Side, Sine};

fn sine(amp: f64, omega: f64, h: f64) -> SineSolver {
    SineSolver::new(Sine { amp, omega }, Column::new(h, 1.0))
}
fn parab(amp: f64, omega: f64, beta: f64, h: f64) -> ParabolicSolver {
    ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(h, 1.0))
}

/// A grain at rest-ish mid-box at t = 0 (lab height z0 above the box's mid-plane, velocity v0).
fn bouncer<S: Solver>(s: S, rn: f64, z0: f64, v0: f64) -> Bouncer<S> {
    let st = s.state_at(PhaseTime::ZERO, s.wall_offset(0.0) + z0, v0);
    Bouncer::new(s, rn, st)
}

#[derive(Debug, Clone, Copy)]
struct Hit {
    side: Side,
    t: PhaseTime,
    u_in: f64,
    u_out: f64,
}

/// Up to `n` consecutive impacts with no stick in between (stops at the first stick or end).
fn impacts<S: Solver>(b: &mut Bouncer<S>, n: usize) -> Vec<Hit> {
    let mut v = Vec::with_capacity(n);
    while v.len() < n {
        match b.next() {
            Some(Event::Impact { side, t, u_in, u_out, .. }) => v.push(Hit { side, t, u_in, u_out }),
            _ => break,
        }
    }
    v
}

fn skip<S: Solver>(b: &mut Bouncer<S>, n: usize) {
    for _ in 0..n {
        if b.next_impact().is_none() {
            return;
        }
    }
}

/// `t + dt` for a small dt of either sign.
fn shift(t: PhaseTime, dt: f64, period: f64) -> PhaseTime {
    let mut tau = t.tau + dt;
    let mut n = t.n;
    if tau < 0.0 {
        tau += period;
        n -= 1;
    } else if tau >= period {
        tau -= period;
        n += 1;
    }
    PhaseTime { n, tau }
}

/// Leave `side` at `t` with lab velocity `v` (the grain on the wall) and fly to the next impact,
/// rebounding there: the impact and the solver's piece holding it.
fn fly<S: Solver>(s: &S, rn: f64, side: Side, t: PhaseTime, v: f64) -> (Hit, usize) {
    let d = s.column().d;
    let on_wall = if side == Side::Bottom { -d } else { d };
    let mut st: VState = s.state_at(t, on_wall + s.wall_offset(t.tau), v);
    st.y = on_wall; // exactly on the wall (z − Aα may round off by an ulp)
    loop {
        // a search that ran out of steps still ends on its wall, at its last estimate
        if let Flight::Impact { side, u_in } | Flight::Unconverged { side, u_in } = s.flight(&mut st, s.period()) {
            let hit = Hit { side, t: st.t, u_in, u_out: -rn * u_in };
            return (hit, st.piece);
        }
    }
}

/// Lab velocity just after a hit.
fn v_out<S: Solver>(s: &S, h: &Hit) -> f64 {
    h.u_out + s.wall_velocity(h.t.tau)
}

fn point<S: Solver>(s: &S, h: &Hit, origin: &PhaseTime) -> ImpactPoint {
    ImpactPoint::from_impact(s, h.side, &h.t, h.u_in, h.u_out, origin)
}

/// Max |J_fd − J| / max|J| over the checked pairs of `orbit`, and the (from, to) sides seen.
/// `h`: relative step (see the comment at its use).
fn fd_check<S: Solver>(s: &S, rn: f64, orbit: &[Hit], h: f64, seen: &mut Vec<(Side, Side)>) -> (f64, usize) {
    let period = s.period();
    let g = s.column().g;
    let mut worst = 0.0f64;
    let mut checked = 0;
    for w in orbit.windows(2) {
        let (a, b) = (w[0], w[1]);
        // grazing arrivals make J (∝ 1/u_in) and its derivatives blow up: FD is meaningless there
        if b.u_in.abs() < 0.05 || a.u_out.abs() < 1e-3 {
            continue;
        }
        let pa = point(s, &a, &a.t);
        let pb = point(s, &b, &a.t);
        let j = impact_jacobian(&pa, &pb, g, rn);
        let v0 = pa.v_out;
        // the unperturbed re-flight reproduces the orbit's next impact
        let (h0, piece0) = fly(s, rn, a.side, a.t, v0);
        assert_eq!(h0.side, b.side);
        assert!(h0.t.since(&b.t, period).abs() < 1e-12);
        // h = 1e-7 (T ≈ 0.1–0.8): central-difference truncation h²|f‴|/6 stays below 1e-8|J| even
        // on strongly expanding flights (|J| ~ 1e3 gives |f‴| ~ |J|³a²/D² ~ 1e8; at h = 1e-6 that
        // is a measured 9e-6 |J|), and round-off ε|f|/h ≈ 1e-9 is far below 1e-6 |J| too.
        // In the tall one-wall box y ≈ ±500 carries ulp 1e-13, so there h = 1e-6 (|J| ~ 1).
        // Strongly expanding flights (|J| ~ 1e4 on short top→top hops) have |f‴| large enough
        // that even h = 1e-7 leaves ~1e-6 |J|: the differences at h and h/2 are combined by
        // Richardson extrapolation, (4 D(h/2) − D(h))/3, whose error is O(h⁴).
        let mut col = [[0.0; 2]; 2];
        let mut ok = true;
        for (jcol, (ut, uv)) in [(1.0, 0.0), (0.0, v0.abs().max(1.0))].into_iter().enumerate() {
            let mut d = [[0.0; 2]; 2]; // d[level][row]: central differences at h, h/2
            for (level, frac) in [1.0, 0.5].into_iter().enumerate() {
                let (dt, dv) = (h * frac * ut, h * frac * uv);
                let mut out = [[0.0; 2]; 2];
                for (k, sg) in [1.0, -1.0].into_iter().enumerate() {
                    let tk = shift(a.t, sg * dt, period);
                    let (h1, piece1) = fly(s, rn, a.side, tk, v0 + sg * dv);
                    // a parabolic joint within h of either end makes the FD only O(h) accurate
                    if h1.side != b.side || piece1 != piece0 || s.piece_of(tk.tau) != s.piece_of(a.t.tau) {
                        ok = false; // the perturbation changes the branch of the map (another wall or arc)
                    }
                    out[k] = [h1.t.since(&a.t, period), v_out(s, &h1)];
                }
                let hh = if jcol == 0 { dt } else { dv };
                for i in 0..2 {
                    d[level][i] = (out[0][i] - out[1][i]) / (2.0 * hh);
                }
            }
            for i in 0..2 {
                col[i][jcol] = (4.0 * d[1][i] - d[0][i]) / 3.0;
            }
        }
        if !ok {
            continue;
        }
        let scale = j.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = (0..2)
            .flat_map(|i| (0..2).map(move |k| (i, k)))
            .fold(0.0f64, |m, (i, k)| m.max((col[i][k] - j[i][k]).abs()));
        if err / scale > 1e-6 {
            println!("  worst-case flight {:?}→{:?} u_out {:.3e} u_in' {:.3e} s {:.3e} |J| {scale:.3e} err {:.2e} tau_k/T {:.9} tau_k+1/T {:.9}\n  J {j:?}\n  fd {col:?}", a.side, b.side, a.u_out, b.u_in, pb.t, err / scale, a.t.tau / period, b.t.tau / period);
        }
        worst = worst.max(err / scale);
        checked += 1;
        if !seen.contains(&(a.side, b.side)) {
            seen.push((a.side, b.side));
        }
    }
    (worst, checked)
}

/// Smallest m ≤ 64 such that the last `hits` repeat after m impacts (same wall, phase and
/// velocity to `tol`): (impacts per cycle, cycle length in periods).
fn find_cycle<S: Solver>(s: &S, hits: &[Hit], tol: f64) -> Option<(usize, i64)> {
    let period = s.period();
    let n = hits.len();
    'm: for m in 1..=64.min(n / 3) {
        for i in n - 2 * m..n - m {
            let (a, b) = (&hits[i], &hits[i + m]);
            let dphase = b.t.since(&a.t, period) / period;
            if a.side != b.side || (dphase - dphase.round()).abs() > tol || (a.u_out - b.u_out).abs() > tol {
                continue 'm;
            }
        }
        let p = (hits[n - 1].t.since(&hits[n - 1 - m].t, period) / period).round() as i64;
        return Some((m, p));
    }
    None
}

/// Multipliers of the cycle ending at the last hit (m impacts per cycle).
fn cycle_mult<S: Solver>(s: &S, rn: f64, hits: &[Hit], m: usize) -> [(f64, f64); 2] {
    let n = hits.len();
    let origin = hits[n - 1 - m].t;
    let pts: Vec<ImpactPoint> = hits[n - 1 - m..].iter().map(|h| point(s, h, &origin)).collect();
    multipliers(cycle_product(&pts, s.column().g, rn))
}

/// Newton on the cycle map: from (t0, v0) leaving `side0`, the walls `sides` are hit in turn and
/// the grain is back after `p` periods. Returns the fixed point's hits (start included) once the
/// residual is below 1e-12. The derivative is the product of the exact Jacobians.
fn newton_cycle<S: Solver>(
    s: &S,
    rn: f64,
    side0: Side,
    mut t0: PhaseTime,
    mut v0: f64,
    sides: &[Side],
    p: i64,
) -> Option<Vec<Hit>> {
    let period = s.period();
    let g = s.column().g;
    for _ in 0..40 {
        let w0 = s.wall_velocity(t0.tau);
        let mut hits = vec![Hit { side: side0, t: t0, u_in: -(v0 - w0) / rn, u_out: v0 - w0 }];
        let (mut side, mut t, mut v) = (side0, t0, v0);
        for &want in sides {
            let (h, _) = fly(s, rn, side, t, v);
            if h.side != want {
                return None;
            }
            (side, t, v) = (h.side, h.t, v_out(s, &h));
            hits.push(h);
        }
        let f = [t.since(&t0, period) - p as f64 * period, v - v0];
        if f[0].abs() < 1e-12 && f[1].abs() < 1e-12 {
            return Some(hits);
        }
        let pts: Vec<ImpactPoint> = hits.iter().map(|h| point(s, h, &t0)).collect();
        let mut m = cycle_product(&pts, g, rn);
        m[0][0] -= 1.0;
        m[1][1] -= 1.0;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let dt = -(m[1][1] * f[0] - m[0][1] * f[1]) / det;
        let dv = -(-m[1][0] * f[0] + m[0][0] * f[1]) / det;
        t0 = shift(t0, dt, period);
        v0 += dv;
    }
    None
}

fn hits_mult<S: Solver>(s: &S, rn: f64, hits: &[Hit]) -> [(f64, f64); 2] {
    let pts: Vec<ImpactPoint> = hits.iter().map(|h| point(s, h, &hits[0].t)).collect();
    multipliers(cycle_product(&pts, s.column().g, rn))
}

fn modulus(m: (f64, f64)) -> f64 {
    m.0.hypot(m.1)
}

#[test]
fn jacobian_matches_central_differences_of_the_solvers() {
    let rn = 0.8;
    let mut seen = Vec::new();
    let mut worst = 0.0f64;
    let mut total = 0;
    let mut run = |name: &str, worst: &mut f64, res: (f64, usize)| {
        println!("FD {name}: max rel. discrepancy {:.2e} over {} flights", res.0, res.1);
        assert!(res.1 >= 100, "{name}: only {} flights checked", res.1);
        *worst = worst.max(res.0);
        total += res.1;
    };
    // sine: period-1 BT, the TBT orbit (a top→top flight), chaotic/irregular points, one wall
    for &(amp, omega, h) in
        &[(0.06, 8.0, 1.82), (0.42, 8.0, 1.82), (0.04, 8.0, 1.8), (0.03, 20.0, 1.8), (0.3, 8.0, 1.82)]
    {
        let s = sine(amp, omega, h);
        let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
        skip(&mut b, 500);
        let orbit = impacts(&mut b, 400);
        run(&format!("sine A={amp} ω={omega} h={h}"), &mut worst, fd_check(&s, rn, &orbit, 1e-7, &mut seen));
    }
    // one bottom wall (h = 1000): the high-bounce orbit, Γ = 0.8, started on it
    {
        let s = sine(0.8 / 64.0, 8.0, 1000.0);
        let (t0, v0, _) = high_bounce(0.8 / 64.0, 8.0, 0.8).unwrap();
        let d = s.column().d;
        let st = s.state_at(t0, -d + s.wall_offset(t0.tau), v0);
        let mut b = Bouncer::new(s.clone(), rn, st);
        let orbit = impacts(&mut b, 200);
        run("sine one wall Γ=0.8", &mut worst, fd_check(&s, rn, &orbit, 1e-6, &mut seen));
    }
    for &beta in &[0.2, 0.5, 0.8] {
        for &(amp, omega, h) in &[(0.1, 20.0, 1.8), (0.3, 8.0, 1.82), (0.15, 20.0, 1.8), (0.05, 40.0, 1.8)] {
            let s = parab(amp, omega, beta, h);
            // the first throw after which the grain keeps off the walls from impact 500 to 900:
            // at A = 0.05σ, ω = 40 some stick on a chaotic transient (from rest within 600
            // impacts), and which ones moves with the trajectory's rounding
            let orbit = [0.5, 1.0, 1.5, 2.0, 3.0]
                .iter()
                .map(|&v0| {
                    let mut b = bouncer(s.clone(), rn, 0.1, v0);
                    skip(&mut b, 500);
                    impacts(&mut b, 400)
                })
                .find(|o| o.len() == 400)
                .unwrap_or_default();
            run(
                &format!("parabolic β={beta} A={amp} ω={omega}"),
                &mut worst,
                fd_check(&s, rn, &orbit, 1e-7, &mut seen),
            );
        }
    }
    println!("FD overall: {worst:.2e} over {total} flights, kinds {seen:?}");
    for kind in
        [(Side::Bottom, Side::Top), (Side::Top, Side::Bottom), (Side::Bottom, Side::Bottom), (Side::Top, Side::Top)]
    {
        assert!(seen.contains(&kind), "no {kind:?} flight checked");
    }
    // central differences with h = 1e-6 leave ~1e-9 (round-off) + ~1e-10 (truncation)
    assert!(worst < 1e-6, "max relative FD discrepancy {worst:e}");
}

/// `cycle_det`, the determinant of a chain of impacts as the product of each impact's closed
/// form −r_n (v_out,k − W_k)/(V_{k+1} − W_{k+1}), is the determinant of the chain's product
/// matrix: over chains of one to four impacts along runs on moving walls (sine and parabolic,
/// with top–bottom and same-wall flights), where the product's own determinant is accurate at
/// r_n = 0.8 (it loses digits only as ε|M|² against r_n^{2m}). So it carries the sign of an odd
/// chain too, which a cycle's second multiplier μ₂ = det/μ₁ takes.
#[test]
fn cycle_det_is_the_determinant_of_the_product_matrix() {
    let (rn, g) = (0.8, 1.0);
    let mut checked = [0usize; 2];
    let mut check = |pts: &[ImpactPoint]| {
        for m in 1..=4 {
            for w in pts.windows(m + 1) {
                let p = cycle_product(w, g, rn);
                let want = p[0][0] * p[1][1] - p[0][1] * p[1][0];
                let got = cycle_det(w, g, rn);
                let scale = p.iter().flatten().map(|x| x * x).sum::<f64>();
                assert!((got - want).abs() <= 1e-12 * scale, "{m} impacts: {got} against det M = {want}");
                checked[(m + 1) % 2] += (want.abs() > 1e-3 * scale) as usize;
            }
        }
    };
    for &(amp, omega, h) in &[(0.06, 8.0, 1.82), (0.42, 8.0, 1.82), (0.3, 8.0, 1.82)] {
        let s = sine(amp, omega, h);
        let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
        skip(&mut b, 500);
        let hits = impacts(&mut b, 200);
        check(&hits.iter().map(|h| point(&s, h, &hits[0].t)).collect::<Vec<_>>());
    }
    for &beta in &[0.2, 0.5, 0.8] {
        let s = parab(0.3, 8.0, beta, 1.82);
        let mut b = bouncer(s.clone(), rn, 0.1, 1.0);
        skip(&mut b, 500);
        let hits = impacts(&mut b, 200);
        check(&hits.iter().map(|h| point(&s, h, &hits[0].t)).collect::<Vec<_>>());
    }
    // chains of an odd and of an even number of impacts, each with a determinant well above the
    // round-off of the product's
    assert!(checked[0] >= 1000 && checked[1] >= 1000, "chains checked (odd, even): {checked:?}");
}

/// One bottom wall, sine: the period-1 high bounce (flight time T, v = ±gT/2) leaves at phase φ
/// with sin φ = −π(1−r)/(Γ(1+r)), cos φ > 0 (the other root has a > 0 and is always unstable).
/// Returns (take-off time, lab velocity after the impact, its ImpactPoint pair one period apart).
fn high_bounce(amp: f64, omega: f64, r: f64) -> Option<(PhaseTime, f64, [ImpactPoint; 2])> {
    let gamma = amp * omega * omega;
    let period = 2.0 * std::f64::consts::PI / omega;
    let sn = -std::f64::consts::PI * (1.0 - r) / (gamma * (1.0 + r));
    if sn.abs() > 1.0 {
        return None;
    }
    let cs = (1.0 - sn * sn).sqrt();
    let phi = sn.atan2(cs) + 2.0 * std::f64::consts::PI; // in (3π/2, 2π]
    let tau = (phi / omega) % period;
    let v = 0.5 * period;
    let p = ImpactPoint {
        t: 0.0,
        side: Side::Bottom,
        v_out: v,
        v_in: -v,
        wall_v: -amp * omega * sn,
        wall_a: -amp * omega * omega * cs,
    };
    Some((PhaseTime { n: 0, tau }, v, [p, ImpactPoint { t: period, ..p }]))
}

#[test]
fn one_wall_high_bounce_stability_window() {
    let (r, omega) = (0.8f64, 8.0);
    let k = std::f64::consts::PI * (1.0 - r) / (1.0 + r);
    let lo = k; // 0.3491
    let hi = (k * k + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt(); // 1.0708
    assert!((lo - 0.3491).abs() < 1e-4 && (hi - 1.0708).abs() < 1e-4);
    let mult = |gamma: f64| {
        let (_, _, [a, b]) = high_bounce(gamma / (omega * omega), omega, r).unwrap();
        multipliers(impact_jacobian(&a, &b, 1.0, r))
    };
    for &gamma in &[lo * 1.001, 0.4, 0.6, 0.8, 1.0, 1.06, hi * 0.999] {
        let m = mult(gamma);
        println!("one wall Γ={gamma:.4}: μ = {m:?}");
        assert!(modulus(m[0]) < 1.0 && modulus(m[1]) < 1.0, "Γ={gamma}: {m:?}");
        // det = r² exactly on a one-wall period-1 orbit
        let det = m[0].0 * m[1].0 + m[0].1 * m[0].1;
        assert!((det - r * r).abs() < 1e-12);
    }
    // the edges: a multiplier through +1 at Γ = π(1−r)/(1+r), through −1 at the upper bound
    // (the pair is complex, |μ| = r, until Γ cos φ < ((1−r)/(1+r))², i.e. within 6e-4 of lo)
    let m = mult(lo * (1.0 + 1e-5));
    println!("one wall Γ=lo(1+1e-5): μ = {m:?}");
    assert!(m[0].1 == 0.0 && m[0].0 > 0.95 && m[0].0 < 1.0, "{m:?}");
    assert!(high_bounce(lo * 0.999 / (omega * omega), omega, r).is_none());
    let m = mult(hi * (1.0 - 1e-4));
    println!("one wall Γ=hi(1−1e-4): μ = {m:?}");
    assert!(m[0].1 == 0.0 && m[0].0 < -0.995 && m[0].0 > -1.0, "{m:?}");
    for &gamma in &[hi * 1.001, 1.1, 1.3] {
        let m = mult(gamma);
        println!("one wall Γ={gamma:.4}: μ = {m:?}");
        assert!(m[0].1 == 0.0 && m[0].0 < -1.0, "Γ={gamma}: {m:?}");
    }
    // the solver agrees: started slightly off the orbit at Γ = 0.8 it converges onto it, at
    // Γ = 1.1 it leaves it
    for &(gamma, stable) in &[(0.8, true), (1.1, false)] {
        let amp = gamma / (omega * omega);
        let s = sine(amp, omega, 1000.0);
        let (t0, v0, _) = high_bounce(amp, omega, r).unwrap();
        let d = s.column().d;
        let st = s.state_at(t0, -d + s.wall_offset(t0.tau), v0 + 1e-6);
        let mut b = Bouncer::new(s.clone(), r, st);
        let hits = impacts(&mut b, 300);
        let last = hits.last().unwrap();
        let dev = (v_out(&s, last) - v0).abs();
        println!("one wall Γ={gamma}: |v − gT/2| after {} impacts = {dev:e}", hits.len());
        if stable {
            assert!(hits.len() == 300 && dev < 1e-10, "{dev}");
        } else {
            assert!(hits.len() < 300 || dev > 1e-3, "{dev}");
        }
    }
}

/// Σ ln|det J| over `n` steps (by the Lyapunov accumulator) against the telescoped exact value
/// 2n ln r + ln|u_in,first / u_in,last|; returns (λ₁, λ₂, error of λ₁+λ₂ after removing the
/// boundary term, the boundary term /n).
fn sum_rule<S: Solver>(b: &mut Bouncer<S>, rn: f64, n: u64) -> (f64, f64, f64, f64) {
    let mut twin = b.clone();
    let g = b.solver.column().g;
    let mut lyap = shallowbox::map::jacobian::Lyapunov::new();
    let hits = impacts(b, n as usize + 1);
    assert_eq!(hits.len() as u64, n + 1, "the orbit sticks");
    for w in hits.windows(2) {
        let a = point(&b.solver, &w[0], &w[0].t);
        let c = point(&b.solver, &w[1], &w[0].t);
        lyap.push(impact_jacobian(&a, &c, g, rn));
    }
    let (l1, l2) = lyap.exponents_per_impact();
    let boundary = (hits[0].u_in / hits[n as usize].u_in).abs().ln() / n as f64;
    let err = (l1 + l2) - 2.0 * rn.ln() - boundary;
    // lyapunov_of drives the same orbit to the same numbers
    let (m1, m2) = lyapunov_of(&mut twin, n).unwrap();
    assert!((m1 - l1).abs() < 1e-12 && (m2 - l2).abs() < 1e-12);
    (l1, l2, err, boundary)
}

#[test]
fn exponents_sum_to_two_ln_rn_per_impact() {
    let rn = 0.8;
    let n = 1_000_000;
    let mut cases: Vec<(String, (f64, f64, f64, f64))> = Vec::new();
    {
        let mut b = bouncer(parab(0.3, 10.0, 0.1, 1.8), rn, 0.1, 0.0);
        skip(&mut b, 2000);
        cases.push(("parabolic β=0.1 A=0.3 ζ=3 (chaotic)".into(), sum_rule(&mut b, rn, n)));
    }
    {
        let mut b = bouncer(parab(0.3, 20.0 / 3.0, 0.1, 1.8), rn, 0.1, 0.0);
        skip(&mut b, 2000);
        cases.push(("parabolic β=0.1 A=0.3 ζ=2 (chaotic)".into(), sum_rule(&mut b, rn, n)));
    }
    {
        // the motion settles on a period-1 cycle through both walls, but from some starts only
        // after a chaotic transient that can stick first (4 of the 12 starts z0 = 0.10σ, 0.11σ,
        // …, 0.21σ within 10⁶ impacts, z0 = 0.1σ after 2·10⁴): this one reaches the cycle
        let mut b = bouncer(parab(0.15, 20.0, 0.9, 1.8), rn, 0.12, 0.0);
        skip(&mut b, 2000);
        cases.push(("parabolic β=0.9 A=0.15 ζ=3 (regular)".into(), sum_rule(&mut b, rn, n)));
    }
    {
        let mut b = bouncer(sine(0.06, 8.0, 1.82), rn, 0.1, 0.0);
        skip(&mut b, 2000);
        cases.push(("sine A=0.06 ω=8 (period 1)".into(), sum_rule(&mut b, rn, 100_000)));
    }
    for (name, (l1, l2, err, boundary)) in &cases {
        println!(
            "sum rule {name}: λ = ({l1:.6}, {l2:.6}), λ₁+λ₂ − 2 ln r = {:.3e}, minus boundary term {err:.3e}",
            l1 + l2 - 2.0 * rn.ln()
        );
        // Σ ln|det J| telescopes exactly; what is left is round-off in the entries (~1e-16|J|²/|det| per step)
        assert!(err.abs() < 1e-10, "{name}: {err:e}");
        assert_abs_diff_eq!(l1 + l2, 2.0 * rn.ln(), epsilon = boundary.abs() + 1e-10);
        assert!(boundary.abs() < 1e-4);
    }
}

#[test]
fn chaotic_point_has_positive_largest_exponent() {
    // parabolic β = 0.1 (far from ½), A = 0.3σ, ζ = 3 (ω̃ = 10), h = 1.8σ, r_n = 0.8: chosen
    // from a scan of A ∈ {0.05 … 0.3}, ζ ∈ {1 … 5} at β ∈ {0.1, 0.2, 0.8, 0.9} as a point with
    // λ₁ > 0 that does not stick within 10⁶ impacts (at A = 0.1 the chaos is transient and ends
    // sticking after a few 10⁴ impacts)
    let rn = 0.8;
    let s = parab(0.3, 10.0, 0.1, 1.8);
    let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
    skip(&mut b, 2000);
    let start = b.clone();
    let LyapunovRun::Smooth(l) = lyapunov_run(&mut b, 200_000) else { panic!("the orbit sticks") };
    let (l1, l2) = l.exponents_per_impact();
    let (p1, _) = l.exponents_per_period().unwrap();
    println!(
        "chaotic: λ per impact ({l1:.4}, {l2:.4}), λ₁ per period {p1:.4}, {:.3} impacts per period",
        l.steps() as f64 / l.periods()
    );
    assert!(l1 > 0.2, "λ₁ = {l1}");
    assert!(p1 > 0.0);
    // convergence: the second half of a twice-longer window gives the same λ₁ to 1%
    let mut b2 = b.clone();
    let (l1b, _) = lyapunov_of(&mut b2, 200_000).unwrap();
    assert!((l1b - l1).abs() < 0.01 * l1, "{l1} vs {l1b}");
    // independent check: separation of twin trajectories of the real solver, renormalised at
    // every impact (ε = 1e-8), not using the Jacobian at all
    let mut b = start;
    let orbit = impacts(&mut b, 20_001);
    let period = s.period();
    let (mut e, eps) = ([0.6f64, 0.8f64], 1e-8);
    let (mut sum, mut steps) = (0.0, 0);
    for w in orbit.windows(2) {
        let (a, c) = (w[0], w[1]);
        let (h1, _) = fly(&s, rn, a.side, shift(a.t, eps * e[0], period), v_out(&s, &a) + eps * e[1]);
        if h1.side != c.side {
            e = [0.6, 0.8]; // the twin took another branch: restart the direction
            continue;
        }
        let dv = [h1.t.since(&c.t, period) / eps, (v_out(&s, &h1) - v_out(&s, &c)) / eps];
        let norm = dv[0].hypot(dv[1]);
        sum += norm.ln();
        steps += 1;
        e = [dv[0] / norm, dv[1] / norm];
    }
    let twin = sum / steps as f64;
    println!("chaotic: twin-trajectory λ₁ = {twin:.4} over {steps} steps");
    // 20000 steps of a chaotic orbit: statistical spread of a few percent
    assert!(steps > 19_000 && (twin - l1).abs() < 0.05 * l1, "{twin} vs {l1}");
}

#[test]
fn period_one_orbit_is_stable() {
    // sine, A = 0.06σ, ω̃ = 8, h = 1.82σ, r_n = 0.8: one hit per wall per period (both_T)
    let rn = 0.8;
    let s = sine(0.06, 8.0, 1.82);
    let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
    skip(&mut b, 5000);
    let hits = impacts(&mut b, 200);
    let (m, p) = find_cycle(&s, &hits, 1e-10).expect("no cycle");
    assert_eq!((m, p), (2, 1));
    let mu = cycle_mult(&s, rn, &hits, m);
    let l1 = lyapunov_of(&mut b, 10_000).unwrap().0;
    println!("period 1: μ = {mu:?}, λ₁ = {l1:.6} per impact");
    assert!(modulus(mu[0]) < 1.0 && modulus(mu[1]) < 1.0);
    assert!(l1 < 0.0);
    // λ₁ per impact = ln|μ₁| / (impacts per cycle), to O(1/n) from the start direction
    assert!((l1 - modulus(mu[0]).ln() / m as f64).abs() < 1e-3);
}

#[test]
fn period_doubling_along_amplitude() {
    // sine, ω̃ = 8, r_n = 0.8, h = 1.82σ: the period-1 orbit hitting top, bottom, top per period
    // (found by scanning A in steps of 0.005) loses stability through μ = −1 near A = 0.4242σ
    let rn = 0.8;
    let s = sine(0.420, 8.0, 1.82);
    let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
    skip(&mut b, 20_000);
    let hits = impacts(&mut b, 400);
    let (m, p) = find_cycle(&s, &hits, 1e-10).expect("no cycle at A = 0.420");
    assert_eq!((m, p), (3, 1));
    let mu = cycle_mult(&s, rn, &hits, m);
    println!("PD: A = 0.420 attractor period 1, {m} impacts, μ = {mu:?}");
    assert!(mu[0].1 == 0.0 && mu[0].0 > -1.0 && mu[0].0 < -0.9, "{mu:?}");
    assert!(modulus(mu[1]) < 1.0);
    // continue the period-1 orbit past the bifurcation by Newton on the cycle map
    let n = hits.len();
    let start = hits[n - 1 - m];
    let sides: Vec<Side> = hits[n - m..].iter().map(|h| h.side).collect();
    let (mut t0, mut v0) = (start.t, v_out(&s, &start));
    let mut branch = Vec::new();
    for i in 0..=60 {
        let amp = 0.420 + 1e-4 * i as f64;
        let si = sine(amp, 8.0, 1.82);
        let cyc = newton_cycle(&si, rn, start.side, t0, v0, &sides, p).expect("Newton failed");
        (t0, v0) = (cyc[0].t, v_out(&si, &cyc[0]));
        branch.push((amp, hits_mult(&si, rn, &cyc)[0].0));
    }
    // the Newton fixed point at A = 0.420 is the attractor's cycle
    assert!((branch[0].1 - mu[0].0).abs() < 1e-8);
    let cross = branch.windows(2).find(|w| w[0].1 > -1.0 && w[1].1 <= -1.0).expect("no crossing");
    let a_pd = cross[0].0 + (cross[1].0 - cross[0].0) * (-1.0 - cross[0].1) / (cross[1].1 - cross[0].1);
    println!("PD: period-1 multiplier crosses −1 at A ≈ {a_pd:.5} ({:.4} → {:.4})", cross[0].1, cross[1].1);
    assert!(a_pd > 0.4243 && a_pd < 0.4247);
    let last = branch.last().unwrap();
    println!("PD: A = {:.4}: unstable period-1 multiplier {:.4}", last.0, last.1);
    assert!(last.1 < -1.01);
    // past it the attractor is the period-2 orbit, its multiplier just below +1
    let s = sine(0.426, 8.0, 1.82);
    let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
    skip(&mut b, 20_000);
    let hits = impacts(&mut b, 400);
    let (m2, p2) = find_cycle(&s, &hits, 1e-10).expect("no cycle at A = 0.426");
    let mu2 = cycle_mult(&s, rn, &hits, m2);
    println!("PD: A = 0.426 attractor {m2} impacts, {p2} periods, μ = {mu2:?}");
    assert_eq!((m2, p2), (6, 2));
    assert!(mu2[0].1 == 0.0 && mu2[0].0 > 0.8 && mu2[0].0 < 1.0, "{mu2:?}");
}

#[test]
fn sawtooth_fixed_walls_give_a_neutral_time_direction() {
    // g = 0, fixed walls kicked at V₀: J = [[1, −s/v], [0, −r]], exponents (0, ln r)
    let rn = 0.8;
    let s = SawtoothSolver::new(Sawtooth { v0: 1.0 }, Column::new(1.9, 0.0));
    let mut b = bouncer(s, rn, 0.1, 0.3);
    skip(&mut b, 200);
    let (l1, l2) = lyapunov_of(&mut b, 10_000).unwrap();
    println!("sawtooth: λ = ({l1:e}, {l2:.6})");
    assert!(l1.abs() < 1e-3 && (l2 - rn.ln()).abs() < 1e-3);
}

// ------------------------------------------------------------------ classify's exponents against twins

/// λ₁ per box period by twin trajectories, without the Jacobian: from each impact of a long
/// orbit a twin displaced by ε·e in (t, v) flies to its next impact; the separation there is
/// renormalised to ε (e its new direction) at every impact. Pairs across a stick, or where the
/// twin hits the other wall, restart e. Every release gives the grain a random separating speed
/// of at most 10⁻¹² (noise in the limit of none): the state after a release is the release
/// phase alone, so without it the orbit would repeat one chaotic stretch, a path round-off chose,
/// for good. Returns (λ₁, its standard error from 100 equal blocks, the steps used).
fn twin_lyapunov<S: Solver>(s: &S, rn: f64, n: usize) -> (f64, f64, usize) {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let period = s.period();
    let mut b = bouncer(s.clone(), rn, 0.1, 0.0);
    skip(&mut b, 2000);
    let (mut e, eps) = ([0.6f64, 0.8f64], 1e-8);
    let mut prev: Option<Hit> = None;
    let nb = 100;
    let mut blocks = vec![(0.0f64, 0.0f64); nb]; // (Σ ln growth, Σ periods) per block
    let mut steps = 0usize;
    let mut seen = 0usize;
    while seen < n {
        let c = match b.next().expect("the orbit ended") {
            Event::Impact { side, t, u_in, u_out, .. } => Hit { side, t, u_in, u_out },
            Event::Stick { .. } => {
                prev = None;
                continue;
            }
            Event::Release { side, .. } => {
                b.state.u = side.normal() * 1e-12 * rng.random::<f64>();
                continue;
            }
            _ => continue,
        };
        seen += 1;
        if let Some(a) = prev {
            let (h1, _) = fly(s, rn, a.side, shift(a.t, eps * e[0], period), v_out(s, &a) + eps * e[1]);
            if h1.side == c.side {
                let dv = [h1.t.since(&c.t, period) / eps, (v_out(s, &h1) - v_out(s, &c)) / eps];
                let norm = dv[0].hypot(dv[1]);
                let blk = &mut blocks[(seen - 1) * nb / n];
                blk.0 += norm.ln();
                blk.1 += c.t.since(&a.t, period) / period;
                steps += 1;
                e = [dv[0] / norm, dv[1] / norm];
            } else {
                e = [0.6, 0.8];
            }
        }
        prev = Some(c);
    }
    let (a, t): (f64, f64) = blocks.iter().fold((0.0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1));
    let lam = a / t;
    let ss: f64 = blocks.iter().map(|(ai, ti)| (ai - lam * ti).powi(2)).sum();
    let se = (ss / (nb * (nb - 1)) as f64).sqrt() / (t / nb as f64);
    (lam, se, steps)
}

/// λ₁ of `classify` at two chaotic points (parabolic β = 0.1, A = 0.3σ, ζ = 3; sine A = 0.04σ,
/// ζ = 2; r_n = 0.8, h = 1.8σ) against twin trajectories of the real solver, to 1%. classify is
/// asked for a 0.2% standard error and the twins run 2·10⁶ impacts (SE ≈ 0.15%), so a 1%
/// difference is over 3 combined standard errors.
#[test]
fn classify_largest_exponent_matches_twin_trajectories() {
    use approx::assert_relative_eq;
    use shallowbox::map::classify::{classify_point, ClassifyParams, LyapunovStatus, Regime};
    let rn = 0.8;
    let p = ClassifyParams { lyap_rel_se: 0.002, ..Default::default() };
    let check = |name: &str, l: (f64, f64, usize), at: &shallowbox::map::classify::Attractor| {
        let (twin, twin_se, steps) = l;
        let e = &at.lyap;
        let (l1, se) = (e.lyapunov.unwrap(), e.lyapunov_se.unwrap());
        println!(
            "{name}: classify λ₁ = {l1:.5} ± {se:.5} per period ({} impacts), twins {twin:.5} ± {twin_se:.5} ({steps} steps)",
            e.lyapunov_impacts.unwrap()
        );
        assert_eq!(at.regime, Regime::Chaotic);
        assert_eq!(e.lyapunov_status, LyapunovStatus::Converged);
        // the parabolic point never sticks; the sine point's motion is reset by sticking
        assert_eq!(e.lyapunov_stretches.is_some(), name.starts_with("sine"), "{name}: {e:?}");
        assert!(se <= 0.002 * l1 && twin_se <= 0.002 * twin, "{se} {twin_se}");
        assert_relative_eq!(l1, twin, max_relative = 0.01);
    };
    let s = parab(0.3, 10.0, 0.1, 1.8);
    let at = classify_point(&s, rn, 4, 1, &p).remove(0);
    check("parabolic β = 0.1", twin_lyapunov(&s, rn, 2_000_000), &at);
    let s = sine(0.04, 50.0, 1.8);
    let at = classify_point(&s, rn, 4, 1, &p).remove(0);
    check("sine A = 0.04", twin_lyapunov(&s, rn, 2_000_000), &at);
}

/// The impact points the classification builds from the map's events (the wall's velocity and
/// acceleration from the impact phase's sin/cos left by the solver) are those built with fresh
/// wall evaluations, to the round-off of the phase, for the three drives; the sawtooth's kick is
/// not taken for a wall motion. Both phases carry a few ulps of ωτ, which move Aα′ by up to
/// Aω·δφ and Aα″ by Aω²·δφ.
#[test]
fn impact_points_from_events_match_fresh_evaluations() {
    fn check<S: Solver>(s: S, name: &str, aw: f64, aw2: f64, omega: f64) {
        let mut b = bouncer(s.clone(), 0.8, 0.1, 0.7);
        let (mut n, mut worst) = (0, 0.0f64);
        let origin = PhaseTime::ZERO;
        while n < 2000 {
            let Some(ev) = b.next() else { break };
            let Event::Impact { side, t, u_in, u_out, wall_v, wall_a } = ev else { continue };
            let fresh = ImpactPoint::from_impact(&s, side, &t, u_in, u_out, &origin);
            let ours = ImpactPoint::from_event(&s, side, &t, u_in, u_out, wall_v, wall_a, &origin);
            assert_eq!((ours.side, ours.t), (fresh.side, fresh.t));
            let dphi = 8.0 * f64::EPSILON * (1.0 + omega * t.tau);
            let pairs = [
                (ours.wall_v, fresh.wall_v, aw),
                (ours.v_out, fresh.v_out, aw),
                (ours.v_in, fresh.v_in, aw),
                (ours.wall_a, fresh.wall_a, aw2),
            ];
            for (a, f, rate) in pairs {
                let bound = rate * dphi + 4.0 * f64::EPSILON * f.abs();
                assert!((a - f).abs() <= bound, "{name}, impact {n}: {a:e} against {f:e}");
                worst = worst.max((a - f).abs() / bound.max(f64::MIN_POSITIVE));
            }
            n += 1;
        }
        println!("{name}: {n} impacts, worst difference {worst:.2} of its bound");
        assert!(n >= 100, "{name}: only {n} impacts");
    }
    check(sine(0.3, 8.0, 1.82), "sine", 0.3 * 8.0, 0.3 * 64.0, 8.0);
    check(sine(0.006, 400.0, 1.8), "sine, fast drive", 0.006 * 400.0, 0.006 * 160_000.0, 400.0);
    let p = parab(0.29, 10.0, 0.2, 1.8);
    let (pv, pa) = (4.0 * 0.29 * 10.0 / (2.0 * std::f64::consts::PI * 0.2), 1e3);
    check(p, "parabolic", pv, pa, 10.0);
    check(SawtoothSolver::new(Sawtooth { v0: 1.0 }, Column::new(1.9, 0.0)), "sawtooth", 0.0, 0.0, 0.0);
}

/// Where the chaotic motion sticks and is released again, λ₁ is a property of the motion, not
/// of round-off: at the sine point A = 0.04σ, ζ = 2 (r_n = 0.8, h = 1.8σ) a change of A by one
/// ulp either way gives, without the release jitter, floating-point orbits that repeat one
/// stretch between two releases for good (1043 T, 1124 T, and 3440 T through two release states),
/// and λ₁ = 0.7036 ± 0.0062, 0.7631 ± 0.0050 and 0.7349 ± 0.0035 per period: ten standard errors
/// apart. With the jitter the three agree within three combined standard errors.
#[test]
fn chaotic_exponent_with_sticking_does_not_depend_on_the_last_bit_of_the_amplitude() {
    use shallowbox::map::classify::{classify_point, ClassifyParams, Regime};
    let p = ClassifyParams { lyap_rel_se: 0.01, ..Default::default() };
    let amp: f64 = 0.04;
    let at: Vec<(f64, f64)> = [amp, f64::from_bits(amp.to_bits() + 1), f64::from_bits(amp.to_bits() - 1)]
        .iter()
        .map(|&a| {
            let s = sine(a, 2.0 / a, 1.8);
            let at = classify_point(&s, 0.8, 8, 1, &p).remove(0);
            assert_eq!(at.regime, Regime::Chaotic);
            let (l1, se) = (at.lyap.lyapunov.unwrap(), at.lyap.lyapunov_se.unwrap());
            println!("A = {a:e}: λ₁ = {l1:.5} ± {se:.5}");
            assert!(se <= 0.01 * l1);
            // the errors' blocks are the stretches between releases, at least 32 of them
            assert!(at.lyap.lyapunov_stretches.is_some_and(|k| k >= 32), "{:?}", at.lyap);
            (l1, se)
        })
        .collect();
    for i in 0..3 {
        for j in 0..i {
            let (a, b) = (at[i], at[j]);
            let z = (a.0 - b.0).abs() / a.1.hypot(b.1);
            assert!(z < 3.0, "{a:?} and {b:?}: {z:.1} combined standard errors apart");
        }
    }
}

/// A cycle through riding the wall that is too long to report as periodic (1424 T: parabolic
/// β = 0.001, A = 0.001σ, ζ = 5, r_n = 0.01, h = 1.9999σ), whose stretch between releases comes
/// back the same after the release jitter: no chaos (its positive exponent was that of the
/// stretch alone, the riding that contracts every neighbourhood onto one release point left out)
/// but a superstable cycle, reported periodic with its period and the floating-point orbit's
/// velocities, one attractor from every initial condition.
#[test]
fn a_long_cycle_through_riding_that_the_jitter_does_not_change_is_periodic() {
    use shallowbox::map::classify::{classify_point, ClassifyParams, Regime};
    let (amp, zeta) = (0.001, 5.0);
    let s = parab(amp, zeta / amp, 0.001, 1.9999);
    let att = classify_point(&s, 0.01, 8, 1, &ClassifyParams::default());
    assert_eq!(att.len(), 1, "{att:?}");
    let a = &att[0];
    assert_eq!((a.regime, a.period, a.basin_fraction), (Regime::Periodic, Some(1424), 1.0), "{a:?}");
    assert!(a.lyap.lyapunov.is_none(), "{:?}", a.lyap);
    // the cycle reported is the floating-point orbit's own (its stretch from an unjittered
    // release), the same bit for bit from other initial conditions
    let other = classify_point(&s, 0.01, 8, 7, &ClassifyParams::default());
    assert_eq!(other.len(), 1, "{other:?}");
    assert_eq!((&other[0].top_v_out, &other[0].bottom_v_out), (&a.top_v_out, &a.bottom_v_out));
}

/// λ₁ ≥ λ₂ in every report: over a finite run two close exponents can come out of the QR steps
/// in the other order (an unresolved sawtooth run without gravity at r_n = 0.9999 gave
/// λ₁ = −0.163 below λ₂ = −0.134), and are then given in order, each with its own error.
#[test]
fn the_first_exponent_reported_is_the_larger() {
    use shallowbox::map::classify::{classify_point, ClassifyParams};
    let s = SawtoothSolver::new(Sawtooth { v0: 1.0 }, Column::new(1.8, 0.0));
    let att = classify_point(&s, 0.9999, 8, 1, &ClassifyParams::default());
    assert!(!att.is_empty());
    for a in &att {
        if let (Some(l1), Some(l2)) = (a.lyap.lyapunov, a.lyap.lyapunov2) {
            assert!(l1 >= l2, "{:?}: λ₁ = {l1} below λ₂ = {l2}", a.regime);
        }
    }
    assert!(att.iter().any(|a| a.lyap.lyapunov.is_some() && a.lyap.lyapunov2.is_some()), "{att:?}");
}
