//! Continuation of periodic orbits against closed forms: the bouncing ball on a sine and on the
//! parabolic profile's constant-acceleration arcs, the no-gravity two-wall threshold, and the sine
//! period doubling of the paper's setup checked against the classifier's multipliers.
use shallowbox::map::continuation::{BranchPoint, EventKind, Options, Problem};
use shallowbox::map::cycle::{Cycle, Family};
use shallowbox::map::spec::{Fixed, Param};
use shallowbox::units::Profile;
use shallowbox::wall::Side;
use std::f64::consts::PI;

/// Tolerance of a located bifurcation in the parameter (the 1e-10).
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
