//! Continuation of periodic orbits against closed forms: the bouncing ball on a sine and on the
//! parabolic profile's constant-acceleration arcs, the no-gravity two-wall threshold, and the sine
//! period doubling of the paper's setup checked against the classifier's multipliers.
use shallowbox::map::continuation::{BranchPoint, EventKind, Options, Problem};
use shallowbox::map::cycle::{Cycle, Family};
use shallowbox::map::spec::{Fixed, Param};
use shallowbox::units::Profile;
use shallowbox::wall::Side;
use std::f64::consts::PI;

/// Tolerance of a located bifurcation in the parameter.
const LOC: f64 = 1e-10;

fn events(pts: &[BranchPoint], kind: EventKind) -> Vec<f64> {
    pts.iter().filter(|p| p.event == Some(kind)).map(|p| p.lam).collect()
}

fn nearest(v: &[f64], want: f64) -> f64 {
    *v.iter().min_by(|a, b| (*a - want).abs().total_cmp(&(*b - want).abs())).unwrap_or_else(|| {
        panic!("no event near {want}");
    })
}

// Bouncing ball, one wall (a box tall enough that the top is never reached), period-n orbit:
// one impact per n periods at phase φ, flight nT, returning to the same wall position, so
// v_in = −v_out and v_out = g nT/2. The rule v_out = W − r(v_in − W) gives the wall velocity at
// the hit W = v_out (1 − r)/(1 + r) = g nπ(1 − r)/(ω(1 + r)). With the impact Jacobian of
// map::jacobian (s = nT, v_arr = −v_out, D = −(v_out + W), so t_t = 1, t_v = nT/(v_out + W) =
// (1 + r)/g, c = (1 + r)a + r g with a the wall acceleration at the hit):
//   J = [[1, t_v], [(1 + r)a, c t_v − r]],  tr J = 1 − r + r(1 + r) + (1 + r)²a/g,  det J = r².
// Fold (μ = +1): 1 − tr + det = −(1 + r)² a/g = 0, i.e. a = 0.
// Period doubling (μ = −1): 1 + tr + det = 0, i.e. a = −2g(1 + r²)/(1 + r)².
// The orbit is stable for −2g(1 + r²)/(1 + r)² < a < 0.
// Sine: W = −Aω sin φ, a = −Aω² cos φ. a = 0 needs Aω = W: Γ = nπ(1 − r)/(1 + r) (the orbit's
// birth). a = −2g(1 + r²)/(1 + r)² with the same W: Γ² = (nπ(1−r)/(1+r))² + (2(1+r²)/(1+r)²)².
fn sine_ball(n: u32, r: f64, omega: f64) -> (Problem, [f64; 3], f64, f64) {
    let g_fold = n as f64 * PI * (1.0 - r) / (1.0 + r);
    let g_pd = (g_fold.powi(2) + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt();
    let gamma0 = 0.5 * (g_fold + g_pd);
    // stable orbit: a < 0, so cos φ > 0, and W > 0, so sin φ = −Γ_fold/Γ < 0
    let phi = 2.0 * PI - (g_fold / gamma0).asin();
    let v_out = n as f64 * PI / omega;
    let fixed = Fixed {
        profile: Some(Profile::Sine),
        omega: Some(omega),
        rn: Some(r),
        height: Some(4.0),
        ..Default::default()
    };
    let family = Family { fixed, params: vec![Param::Gamma] };
    let cycle = Cycle { sides: vec![Side::Bottom], periods: n };
    let prob = Problem::new(family, cycle, gamma0).unwrap();
    let z0 = prob.converge_at([phi / (2.0 * PI), v_out], gamma0).unwrap_or_else(|e| panic!("n {n} r {r}: {e:?}"));
    (prob, z0, g_fold, g_pd)
}

#[test]
fn sine_bouncing_ball_fold_and_period_doubling() {
    for r in [0.8, 0.5] {
        for n in 1..=3 {
            let (prob, z0, g_fold, g_pd) = sine_ball(n, r, 8.0);
            let opts = Options { range: [0.5 * g_fold, 1.3 * g_pd], switch_depth: 0, ..Default::default() };
            let pts = prob.branch(z0, &opts).unwrap();
            let folds = events(&pts, EventKind::Fold);
            let pds = events(&pts, EventKind::PeriodDoubling);
            let f = nearest(&folds, g_fold);
            let p = nearest(&pds, g_pd);
            println!("n = {n}, r = {r}: fold {f:.15} ({:.1e}), PD {p:.15} ({:.1e})", f - g_fold, p - g_pd);
            assert!((f - g_fold).abs() < LOC, "n = {n}, r = {r}: fold at {f}, closed form {g_fold}");
            assert!((p - g_pd).abs() < LOC, "n = {n}, r = {r}: PD at {p}, closed form {g_pd}");
            // stable exactly between the two
            for q in &pts {
                if q.event.is_none() && (q.lam - g_fold).abs() > 1e-6 && (q.lam - g_pd).abs() > 1e-6 {
                    let inside = q.lam > g_fold && q.lam < g_pd;
                    if q.stable {
                        assert!(inside, "stable at Γ = {} outside ({g_fold}, {g_pd})", q.lam);
                    }
                }
            }
        }
    }
}

fn family(profile: Profile, fixed: Fixed, p: Param) -> Family {
    Family { fixed: Fixed { profile: Some(profile), ..fixed }, params: vec![p] }
}

/// A converged start on `cycle` found from seeded initial conditions by the classifier.
fn classified_start(fam: &Family, lam: f64, sides: usize, tops: usize, periods: u32) -> (Problem, [f64; 3]) {
    use shallowbox::map::classify::{initial_state, ClassifyParams};
    use shallowbox::map::cycle::cycle_from_state;
    use shallowbox::with_solver;
    let setup = fam.setup(&[lam]).unwrap();
    let found = with_solver!(&setup.solver(), s => (0..32).find_map(|k| {
        cycle_from_state(s, setup.rn, initial_state(s, 1, k), &ClassifyParams::default())
            .filter(|(c, _)| {
                c.sides.len() == sides && c.periods == periods && c.sides.iter().filter(|s| **s == Side::Top).count() == tops
            })
    }));
    let (cycle, x) = found.expect("the classifier finds the orbit");
    let prob = Problem::new(fam.clone(), cycle, lam).unwrap();
    let z0 = prob.converge_at(x, lam).unwrap();
    (prob, z0)
}

// No gravity, two walls, sine (MODEL.md): the symmetric period-1 orbit (one hit per wall per
// period, each flight T/2 at speed u in the lab) needs π K A cos φ + 2 A sin φ = d with
// K = (1 + r)/(1 − r) and d = h − σ the gap the centre travels; the left side is at most
// A √(π²K² + 4), so the two solutions (the larger u attracting) are born together at
// A_min = d/√(π²K² + 4): a fold of the cycle map. r = 0.8, ω = 8, h = 1.8: A_min = 0.028224σ,
// and A = 0.0564σ gives u ≈ 2.27511.
#[test]
fn no_gravity_two_wall_threshold_is_a_fold() {
    let (r, h) = (0.8, 1.8);
    let fixed = Fixed { omega: Some(8.0), rn: Some(r), height: Some(h), gravity: Some(0.0), ..Default::default() };
    let fam = family(Profile::Sine, fixed, Param::Amp);
    let (prob, z0) = classified_start(&fam, 0.0564, 2, 1, 1);
    // the attracting orbit's speed
    let u = (z0[1] * prob.vs).abs();
    assert!((u - 2.27511).abs() < 5e-6, "u = {u}");
    let k = (1.0 + r) / (1.0 - r);
    let a_min = (h - 1.0) / (PI * PI * k * k + 4.0).sqrt();
    assert!((a_min - 0.028224).abs() < 5e-7);
    let opts = Options { range: [0.01, 0.06], switch_depth: 0, ..Default::default() };
    let pts = prob.branch(z0, &opts).unwrap();
    let f = nearest(&events(&pts, EventKind::Fold), a_min);
    println!("fold at A = {f:.15}, closed form {a_min:.15} ({:.1e})", f - a_min);
    assert!((f - a_min).abs() < LOC);
    // the branch turns there: both sides of it lie above A_min, stable (larger u) and unstable
    assert!(pts.iter().all(|p| p.lam >= a_min - LOC));
    assert!(pts.iter().any(|p| p.stable) && pts.iter().any(|p| !p.stable && p.lam > a_min + 1e-3));
}

// The paper's sine setup (ω̃ = 8, h = 1.82σ, r_n = 0.8): the period-T orbit with two top hits
// and one bottom hit per period (one of two coexisting period-T orbits at A = 0.42σ) period-
// doubles near A ≈ 0.42451σ. The located point must agree with the multipliers the classifier
// reports for the attractor it finds: just below, a period-T orbit with a multiplier whose
// extrapolation from two amplitudes crosses −1 at the located A; just above, a period-2T orbit.
#[test]
fn sine_period_doubling_agrees_with_the_classifier() {
    use shallowbox::map::classify::{classify_point, ClassifyParams, Regime};
    use shallowbox::with_solver;
    let fixed = Fixed { omega: Some(8.0), rn: Some(0.8), height: Some(1.82), ..Default::default() };
    let fam = family(Profile::Sine, fixed, Param::Amp);
    let (prob, z0) = classified_start(&fam, 0.42, 3, 2, 1);
    let opts = Options { range: [0.40, 0.43], switch_depth: 0, ..Default::default() };
    let pts = prob.branch(z0, &opts).unwrap();
    let pd = nearest(&events(&pts, EventKind::PeriodDoubling), 0.42451);
    println!("period doubling at A = {pd:.13}");
    assert!((pd - 0.42451).abs() < 5e-5);
    let classify = |a: f64| {
        let setup = fam.setup(&[a]).unwrap();
        with_solver!(&setup.solver(), s => classify_point(s, setup.rn, 8, 1, &ClassifyParams::default()))
    };
    let low_mu = |a: f64| {
        let at = classify(a);
        let o = at
            .iter()
            .find(|o| o.regime == Regime::BothT && o.top_v_out.len() == 2)
            .expect("period-T orbit with two top hits below the doubling");
        o.multipliers.iter().map(|m| m.0).fold(f64::INFINITY, f64::min)
    };
    // the classifier's multiplier at three amplitudes below, its quadratic through them, and
    // where that reaches −1 (extrapolation error of order (1e-4)³·|μ‴|)
    let a = [pd - 3e-4, pd - 2e-4, pd - 1e-4];
    let m = a.map(low_mu);
    assert!(m.iter().all(|&x| x > -1.0) && m[2] < m[1] && m[1] < m[0]);
    let quad = |x: f64| {
        let l = |i: usize, j: usize, k: usize| (x - a[j]) * (x - a[k]) / ((a[i] - a[j]) * (a[i] - a[k]));
        m[0] * l(0, 1, 2) + m[1] * l(1, 0, 2) + m[2] * l(2, 0, 1)
    };
    let (mut lo, mut hi) = (a[2], a[2] + 1e-3);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if quad(mid) > -1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let crossing = 0.5 * (lo + hi);
    println!("classifier: μ = {m:?} at {a:?}: −1 crossed at {crossing:.12}");
    assert!((crossing - pd).abs() < 2e-8, "classifier crossing {crossing} vs located {pd}");
    let (a2, m2) = (a[2], m[2]);
    let above = classify(pd + 1e-4);
    assert!(above.iter().any(|o| o.regime == Regime::Both2T), "{above:?}");
    assert!(!above.iter().any(|o| o.regime == Regime::BothT && o.top_v_out.len() == 2));
    // the branch's own multipliers there are the classifier's
    let z = prob.converge_at(pts[0].x, a2).unwrap();
    let e = shallowbox::map::cycle::eval(&prob.family, &prob.cycle, [z[0], z[1] * prob.vs], &[a2], false).unwrap();
    let mu = shallowbox::map::jacobian::multipliers(e.mono);
    let mine = mu[0].0.min(mu[1].0);
    assert!((mine - m2).abs() < 1e-8, "continuation μ {mine} vs classifier {m2}");
}

// Bouncing ball on the parabolic profile: the arcs have constant wall acceleration, so the
// closed forms above hold with a the arc's acceleration. The hit needs W > 0, i.e. the up stroke
// τ ∈ (βT, T); on its second arc ((1+β)T/2 < τ < T, a = −8A/((1−β)T)², W falling linearly from
// W_max = 4A/((1−β)T) to 0) the orbit is stable until a = −2g(1+r²)/(1+r)²:
//   Γ_PD = (1−β)²π²(1+r²)/(1+r)²  (independent of n),
// and it exists while W = g nT(1−r)/(2(1+r)) ≤ W_max, i.e. down to the joint τ = (1+β)T/2 at
//   Γ_ex = nπ²(1−β)(1−r)/(2(1+r)),
// where the hit moves onto the first up-stroke arc (a > 0: unstable): a border crossing, not a
// smooth fold (the multiplier jumps from below 1 to above).
#[test]
fn parabolic_bouncing_ball_border_and_period_doubling() {
    let omega = 8.0;
    let period = 2.0 * PI / omega;
    for (beta, r) in [(0.5, 0.8), (0.3, 0.5)] {
        for n in 1..=2u32 {
            let g_pd = (1.0 - beta) * (1.0 - beta) * PI * PI * (1.0 + r * r) / (1.0 + r) / (1.0 + r);
            let g_ex = n as f64 * PI * PI * (1.0 - beta) * (1.0 - r) / (2.0 * (1.0 + r));
            assert!(g_ex < g_pd);
            let gamma0 = 0.5 * (g_ex + g_pd);
            let amp = gamma0 / (omega * omega);
            let w = n as f64 * period * (1.0 - r) / (2.0 * (1.0 + r));
            let tau = period - w * (1.0 - beta).powi(2) * period * period / (8.0 * amp);
            let fixed =
                Fixed { omega: Some(omega), beta: Some(beta), rn: Some(r), height: Some(4.0), ..Default::default() };
            let fam = family(Profile::Parabolic, fixed, Param::Gamma);
            let cycle = Cycle { sides: vec![Side::Bottom], periods: n };
            let prob = Problem::new(fam, cycle, gamma0).unwrap();
            let z0 = prob.converge_at([tau / period, n as f64 * period / 2.0], gamma0).unwrap();
            let opts = Options { range: [0.5 * g_ex, 1.2 * g_pd], switch_depth: 0, ..Default::default() };
            let pts = prob.branch(z0, &opts).unwrap();
            let pd = nearest(&events(&pts, EventKind::PeriodDoubling), g_pd);
            let ex = nearest(&events(&pts, EventKind::Border), g_ex);
            println!(
                "β = {beta}, r = {r}, n = {n}: PD {pd:.15} ({:.1e}), border {ex:.15} ({:.1e})",
                pd - g_pd,
                ex - g_ex
            );
            assert!((pd - g_pd).abs() < LOC && (ex - g_ex).abs() < LOC);
            // the border is the branch's end here: the orbit exists on one side of it only
            let ends: Vec<EventKind> = pts.iter().filter_map(|q| q.event).collect();
            assert_eq!(ends.first(), Some(&EventKind::Border), "{ends:?}");
            // points on the border or the doubling themselves (within 1e-9) take either side
            for q in pts.iter().filter(|q| (q.lam - g_ex).abs() > 1e-9 && (q.lam - g_pd).abs() > 1e-9) {
                let inside = q.lam > g_ex && q.lam < g_pd;
                assert!(!q.stable || inside, "stable at Γ = {} outside ({g_ex}, {g_pd})", q.lam);
            }
        }
    }
}

// Grazing: the sine bouncing ball's period-1 orbit does not depend on the box height (positions
// relative to the bottom wall are fixed), so lowering h it first touches the top wall where
// h* − σ = max over the flight of D(s) = A cos φ + v₀s − gs²/2 − A cos(φ + ωs), the grain's height
// above the bottom contact minus the walls' displacement. D is maximised here independently of
// the solver (dense samples, then golden section on the closed-form D).
/// h* − σ for the sine bouncing ball's period-1 orbit at Γ (ω = 8, r = 0.8): the maximum over
/// the flight of D(s) (see the test below), by dense samples and a golden section.
fn grazing_height(gamma: f64, omega: f64, r: f64) -> f64 {
    let g_fold = PI * (1.0 - r) / (1.0 + r);
    let phi = 2.0 * PI - (g_fold / gamma).asin();
    let (v0, amp) = (PI / omega, gamma / (omega * omega));
    let big_d = |s: f64| amp * phi.cos() + v0 * s - 0.5 * s * s - amp * (phi + omega * s).cos();
    let period = 2.0 * PI / omega;
    let k = (0..=10_000)
        .max_by(|&i, &j| big_d(i as f64 * period / 1e4).total_cmp(&big_d(j as f64 * period / 1e4)))
        .unwrap();
    let (mut lo, mut hi) = ((k as f64 - 1.0) * period / 1e4, (k as f64 + 1.0) * period / 1e4);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (hi - gr * (hi - lo), lo + gr * (hi - lo));
        if big_d(c) > big_d(d) {
            hi = d;
        } else {
            lo = c;
        }
    }
    1.0 + big_d(0.5 * (lo + hi))
}

// Grazing: the sine bouncing ball's period-1 orbit does not depend on the box height (positions
// relative to the bottom wall are fixed), so lowering h it first touches the top wall where
// h* − σ = max over the flight of D(s) = A cos φ + v₀s − gs²/2 − A cos(φ + ωs), the grain's height
// above the bottom contact minus the walls' displacement. D is maximised here independently of
// the solver (dense samples, then golden section on the closed-form D). Then the grazing curve
// in the (h, Γ) plane against h*(Γ) at every point.
#[test]
fn sine_bouncing_ball_grazes_the_top_wall() {
    let (r, omega, gamma) = (0.8, 8.0, 0.7);
    let g_fold = PI * (1.0 - r) / (1.0 + r);
    let phi = 2.0 * PI - (g_fold / gamma).asin();
    let v0 = PI / omega;
    let fixed = Fixed { omega: Some(omega), gamma: Some(gamma), rn: Some(r), ..Default::default() };
    let fam = family(Profile::Sine, fixed.clone(), Param::Height);
    let prob = Problem::new(fam, Cycle { sides: vec![Side::Bottom], periods: 1 }, 4.0).unwrap();
    let z0 = prob.converge_at([phi / (2.0 * PI), v0], 4.0).unwrap();
    let opts = Options { range: [1.01, 4.5], switch_depth: 0, ..Default::default() };
    let pts = prob.branch(z0, &opts).unwrap();
    let hg = nearest(&events(&pts, EventKind::Grazing), 1.1);
    let want = grazing_height(gamma, omega, r);
    println!("grazing at h = {hg:.15}, closed form {want:.15} ({:.1e})", hg - want);
    assert!((hg - want).abs() < LOC);
    // the curve h*(Γ) over Γ ∈ [0.4, 1.0] (the orbit's stable range is 0.349 … 1.071), located
    // on 30 rows of Γ as map overlays draw it, against the closed form at every point
    use shallowbox::map::overlay::event_rows;
    use shallowbox::map::spec::AxisSpec;
    let xa = AxisSpec { param: Param::Height, min: 1.01, max: 4.5, n: 1 };
    let ya = AxisSpec { param: Param::Gamma, min: 0.4, max: 1.0, n: 1 };
    let base = Fixed { profile: Some(Profile::Sine), omega: Some(omega), rn: Some(r), ..Default::default() };
    let segs = event_rows(&prob.cycle, [phi / (2.0 * PI), v0], &base, [4.0, gamma], &xa, &ya, EventKind::Grazing, 30);
    let pts2: Vec<(f64, f64)> = segs.into_iter().flatten().collect();
    let worst = pts2.iter().map(|&(h, g)| (h - grazing_height(g, omega, r)).abs()).fold(0.0, f64::max);
    println!("grazing curve: {} points, worst |Δh| = {worst:.1e}", pts2.len());
    assert_eq!(pts2.len(), 30);
    assert!(worst < LOC);
}

// Two-parameter curves of the sine bouncing ball in the (Γ, r) plane, started from the points
// located on a one-parameter branch at r = 0.8: every point of the period-doubling curve lies
// on Γ_PD(r) = √((nπ(1−r)/(1+r))² + (2(1+r²)/(1+r)²)²) and every point of the fold curve on
// Γ_fold(r) = nπ(1−r)/(1+r) (derivation above), to 1e-9.
#[test]
fn two_parameter_curves_of_the_bouncing_ball() {
    use shallowbox::map::curves::{Curve, CurveKind, CurveOptions};
    for n in 1..=2u32 {
        let (prob, z0, g_fold, g_pd) = sine_ball(n, 0.8, 8.0);
        let opts = Options { range: [0.5 * g_fold, 1.3 * g_pd], switch_depth: 0, ..Default::default() };
        let pts = prob.branch(z0, &opts).unwrap();
        for (kind, ev, want) in
            [(CurveKind::PeriodDoubling, EventKind::PeriodDoubling, g_pd), (CurveKind::Fold, EventKind::Fold, g_fold)]
        {
            let p = pts.iter().find(|p| p.event == Some(ev) && (p.lam - want).abs() < 1e-8).unwrap();
            let mut fixed = prob.family.fixed.clone();
            fixed.rn = None;
            let fam = Family { fixed, params: vec![Param::Gamma, Param::Rn] };
            let curve = Curve::new(fam, prob.cycle.clone(), kind, [p.lam, 0.8]).unwrap();
            let z = curve.start(p.x, [p.lam, 0.8]).unwrap();
            let o = CurveOptions { range: [[0.0, 20.0], [0.3, 0.95]], ..Default::default() };
            let c = curve.curve(z, &o).unwrap();
            let closed = |r: f64| {
                let f = n as f64 * PI * (1.0 - r) / (1.0 + r);
                match kind {
                    CurveKind::PeriodDoubling => (f * f + (2.0 * (1.0 + r * r) / (1.0 + r).powi(2)).powi(2)).sqrt(),
                    _ => f,
                }
            };
            let worst = c.iter().map(|q| (q.lam[0] - closed(q.lam[1])).abs()).fold(0.0, f64::max);
            let (rlo, rhi) = c.iter().fold((1.0f64, 0.0f64), |(a, b), q| (a.min(q.lam[1]), b.max(q.lam[1])));
            println!("n = {n} {}: {} points, r ∈ [{rlo:.3}, {rhi:.3}], worst |ΔΓ| = {worst:.1e}", kind.name(), c.len());
            assert!(c.len() >= 50 && rlo < 0.32 && rhi > 0.93, "the curve spans r ∈ [0.3, 0.95]");
            assert!(worst < 1e-9);
        }
    }
}

// The same orbit on the parabolic profile, β = ½ (then α(τ + T/2) = −α(τ)), no gravity: with
// W = u/K at the bottom hit (phase τ) and the flight u T/2 = d − 2Aα(τ), the orbit needs
// d = A f(τ), f = K T α′/2 + 2α. On the first up-stroke arc f′ = 16K/T + 2α′ > 0, on the second
// f′ = −16K/T + 2α′ ≤ 16(1 − K)/T < 0, so f is largest at their joint τ = 3T/4, where α = 0 and
// α′ = 8/T: f = 4K and A_min = d/(4K), reached with the hits on the joints (a border, not a
// fold). r = 0.8, h = 1.8: A_min = 0.8/36 σ.
#[test]
fn no_gravity_two_wall_threshold_parabolic_is_a_border() {
    let (r, h) = (0.8, 1.8);
    let fixed = Fixed {
        omega: Some(8.0),
        beta: Some(0.5),
        rn: Some(r),
        height: Some(h),
        gravity: Some(0.0),
        ..Default::default()
    };
    let fam = family(Profile::Parabolic, fixed, Param::Amp);
    let (prob, z0) = classified_start(&fam, 0.0564, 2, 1, 1);
    let k = (1.0 + r) / (1.0 - r);
    let a_min = (h - 1.0) / (4.0 * k);
    let opts = Options { range: [0.01, 0.06], switch_depth: 0, ..Default::default() };
    let pts = prob.branch(z0, &opts).unwrap();
    let b = nearest(&events(&pts, EventKind::Border), a_min);
    println!("border at A = {b:.15}, closed form {a_min:.15} ({:.1e})", b - a_min);
    assert!((b - a_min).abs() < LOC);
    assert!(pts.iter().all(|p| p.lam >= a_min - LOC));
}

// Where a hit of the parabolic profile's two-wall orbit crosses a joint (β = 0.4, ζ = 3, at
// A ≈ 0.13399σ) the wall acceleration at that hit jumps, and with it the multipliers: from
// beyond −1 back inside the unit circle. The branch records the border and goes on; the jump of
// the test function is not reported as a period doubling.
#[test]
fn a_border_crossing_is_not_a_period_doubling() {
    let fixed = Fixed { beta: Some(0.4), zeta: Some(3.0), rn: Some(0.8), height: Some(1.8), ..Default::default() };
    let fam = family(Profile::Parabolic, fixed, Param::Amp);
    let (prob, z0) = classified_start(&fam, 0.17, 2, 1, 1);
    let opts = Options { range: [0.01, 0.5], switch_depth: 0, ..Default::default() };
    let pts = prob.branch(z0, &opts).unwrap();
    let b = nearest(&events(&pts, EventKind::Border), 0.134);
    assert!((b - 0.134).abs() < 1e-3);
    assert!(events(&pts, EventKind::PeriodDoubling).iter().all(|p| (p - b).abs() > 1e-6));
    // unstable just below, stable just above
    let side = |lo: f64, hi: f64| {
        pts.iter().filter(|p| p.event.is_none() && p.lam > lo && p.lam < hi).map(|p| p.stable).collect::<Vec<_>>()
    };
    let (below, above) = (side(b - 0.01, b - 1e-9), side(b + 1e-9, b + 0.01));
    assert!(!below.is_empty() && below.iter().all(|s| !s), "{below:?}");
    assert!(!above.is_empty() && above.iter().all(|s| *s), "{above:?}");
}

// The same orbit's branch, followed with steps from 0.02 to 0.5 (scaled arclength), meets the
// same events at the same amplitudes: at its lower end the orbit's first hit reaches a joint
// and the branch ends there (A ≈ 0.021749σ), where it bends back non-smoothly; a long step that
// crossed that border and the bend in one went on along the branch's other side and reported a
// fold and a second border that are not there.
#[test]
fn branch_events_do_not_depend_on_the_step() {
    let fixed = Fixed { beta: Some(0.4), zeta: Some(3.0), rn: Some(0.8), height: Some(1.8), ..Default::default() };
    let fam = family(Profile::Parabolic, fixed, Param::Amp);
    let (prob, z0) = classified_start(&fam, 0.17, 2, 1, 1);
    let run = |max_step: f64| {
        let opts = Options { range: [0.01, 0.5], switch_depth: 1, step: 0.01, max_step, ..Default::default() };
        let pts = prob.branch(z0, &opts).unwrap();
        let mut ev: Vec<(EventKind, f64)> = pts.iter().filter_map(|p| p.event.map(|k| (k, p.lam))).collect();
        ev.sort_by(|a, b| a.1.total_cmp(&b.1));
        ev
    };
    let base = run(0.02);
    let borders = base.iter().filter(|e| e.0 == EventKind::Border).count();
    assert!(borders == 2 && base.iter().any(|e| e.0 == EventKind::PeriodDoubling), "{base:?}");
    let low = base.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    assert!((low - 0.021749).abs() < 1e-6 && base[0].0 == EventKind::Border, "{base:?}");
    for max_step in [0.05, 0.2, 0.5] {
        let ev = run(max_step);
        assert_eq!(ev.len(), base.len(), "max_step {max_step}: {ev:?}\nagainst {base:?}");
        for (a, b) in ev.iter().zip(&base) {
            assert!(a.0 == b.0 && (a.1 - b.1).abs() < 1e-9, "max_step {max_step}: {a:?} against {b:?}");
        }
    }
}
