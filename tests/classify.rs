//! Classification on points with known answers, the paper's qualitative claims about β, and the
//! map command's reproducibility (threads, resume) and spec checking.
use shallowbox::impact::{Column, ParabolicSolver, SawtoothSolver, SineSolver, Solver, VState};
use shallowbox::map::classify::{classify_from, classify_point, initial_state, ClassifyParams, Regime};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sawtooth, Sine};
use std::path::{Path, PathBuf};
use std::process::Command;

fn sine(amp: f64, omega: f64, h: f64, g: f64) -> SineSolver {
    SineSolver::new(Sine { amp, omega }, Column::new(h, g))
}

fn dominant<S: Solver>(s: &S, rn: f64) -> shallowbox::map::classify::Attractor {
    classify_point(s, rn, 8, 7, &ClassifyParams::default()).remove(0)
}

/// The paper's green, "top and bottom with period 2T", needs both walls: a grain bouncing on
/// the floor alone with period 2T is another periodic orbit (white). In a 50σ-high box at
/// ω = 8, r_n = 0.8 the one-wall period-1 bounce has doubled (past Γ = 1.0708), and at Γ = 1.1 a
/// share of the initial conditions reaches the two-hit period-2T floor orbit.
#[test]
fn a_floor_only_period_two_orbit_is_not_the_two_wall_regime() {
    let s = sine(1.1 / 64.0, 8.0, 50.0, 1.0);
    let att = classify_point(&s, 0.8, 8, 1, &ClassifyParams::default());
    let two = att.iter().find(|a| a.period == Some(2) && a.impacts_per_cycle == Some(2)).expect("the 2T floor orbit");
    assert!(two.top_v_out.is_empty() && two.bottom_v_out.len() == 2, "{two:?}");
    assert_eq!(two.regime, Regime::Periodic);
    for a in &att {
        assert!(a.top_v_out.is_empty(), "the lid 49σ up is out of reach: {a:?}");
        assert_ne!(a.regime, Regime::Both2T);
        assert_ne!(a.regime, Regime::BothT);
    }
}

/// MODEL.md: the sawtooth without gravity drives every grain to u* = (1 + r)V₀/(1 − r), hitting
/// the walls in turn: a cycle of two impacts over 2·2d/u* with multipliers 1 (its time is
/// neutral: the walls never move) and r² (u − u* shrinks by r at each hit), so λ₁ = 0 and
/// λ₂ = 2 ln r / (4d/u*) per unit of time. It has no box period. The cycle is converged past the
/// repeat tolerance, so its speed is the closed form's to a few ulps.
#[test]
fn sawtooth_settles_on_the_two_impact_cycle_at_the_closed_form_speed() {
    for (r, v0, h) in [(0.8f64, 1.0f64, 1.82f64), (0.5, 2.5, 1.5), (0.95, 0.3, 1.99)] {
        let s = SawtoothSolver::new(Sawtooth { v0 }, Column::new(h, 0.0));
        let att = classify_point(&s, r, 8, 7, &ClassifyParams::default());
        assert_eq!(att.len(), 1, "r = {r}: {att:?}");
        let a = &att[0];
        assert_eq!((a.regime, a.period, a.impacts_per_cycle, a.basin_fraction), (Regime::Periodic, None, Some(2), 1.0));
        let u = (1.0 + r) * v0 / (1.0 - r);
        assert_eq!((a.top_v_out.len(), a.bottom_v_out.len()), (1, 1), "{a:?}");
        // the cycle map's round-off (16 ulps of u) over 1 − r², its contraction per cycle, which
        // sets how far its fixed point moves; the run alone repeats to 1e-10 (u off by up to
        // ~1e-10·r/(1 − r))
        let ulps = 16.0 * f64::EPSILON * u / (1.0 - r * r);
        assert!((a.bottom_v_out[0] - u).abs() <= ulps, "r = {r}: {} against {u}", a.bottom_v_out[0]);
        assert!((a.top_v_out[0] + u).abs() <= ulps, "r = {r}: {} against {}", a.top_v_out[0], -u);
        let mu: Vec<f64> = a.multipliers.iter().map(|(re, im)| re.hypot(*im)).collect();
        assert!((mu[0] - 1.0).abs() < 1e-9 && (mu[1] - r * r).abs() < 1e-9, "r = {r}: {mu:?}");
        let d = 0.5 * (h - 1.0);
        let l2 = 2.0 * r.ln() / (4.0 * d / u);
        assert!(a.lyap.lyapunov.unwrap().abs() < 1e-8, "{:?}", a.lyap);
        assert!((a.lyap.lyapunov2.unwrap() / l2 - 1.0).abs() < 1e-8, "{:?} against {l2}", a.lyap);
        assert_eq!(a.lyap.sum_rule_residual, None);
    }
}

/// MODEL.md: no gravity, sine, r = 0.8, ω = 8, h = 1.8: the symmetric period-1 orbit has speed
/// u = K A ω cos φ with π K A cos φ + 2 A sin φ = d (larger u attracting), here at A = 0.0564σ,
/// 0.1σ and 0.2σ. The cycle is converged past the repeat tolerance (1e-10) to the round-off of
/// the cycle map: the velocities agree with the closed form to a few ulps, top and bottom alike.
#[test]
fn no_gravity_orbit_is_both_t_with_the_exact_speed() {
    let (r, w, h) = (0.8f64, 8.0, 1.8);
    let k = (1.0 + r) / (1.0 - r);
    let d = h - 1.0;
    for (a, u_paper) in [(0.0564, Some(2.27511)), (0.1, None), (0.2, None)] {
        // larger-u root: φ closest to 0 solving π K A cos φ + 2 A sin φ = d, by bisection on [-π/2, 0]
        let f = |p: f64| std::f64::consts::PI * k * a * p.cos() + 2.0 * a * p.sin() - d;
        let (mut lo, mut hi) = (-std::f64::consts::FRAC_PI_2, 0.0);
        // f(0) > 0 and f(-π/2) < 0 for these numbers; the larger cos φ is nearer 0
        assert!(f(hi) > 0.0 && f(lo) < 0.0);
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            if f(m) > 0.0 {
                hi = m
            } else {
                lo = m
            }
        }
        let u = k * a * w * (0.5 * (lo + hi)).cos();
        if let Some(up) = u_paper {
            assert!((u - up).abs() < 1e-5, "u = {u}");
        }
        let at = dominant(&sine(a, w, h, 0.0), r);
        assert_eq!(at.regime, Regime::BothT, "A = {a}");
        if u_paper.is_some() {
            assert_eq!(at.basin_fraction, 1.0);
        }
        assert_eq!((at.top_v_out.len(), at.bottom_v_out.len()), (1, 1));
        // 16 ulps of u (about 7e-15): the cycle map's round-off, far below the 1e-10 to which
        // the orbit repeats when it is handed to Newton's method
        let ulps = 16.0 * f64::EPSILON * u;
        assert!((at.bottom_v_out[0] - u).abs() <= ulps, "A = {a}: {:?} vs {u}", at.bottom_v_out);
        assert!((at.top_v_out[0] + u).abs() <= ulps, "A = {a}: {:?} vs {u}", at.top_v_out);
        // a stable orbit: both multipliers inside the unit circle
        assert!(at.multipliers.iter().all(|(re, im)| re.hypot(*im) < 1.0));
    }
}

/// MODEL.md: one bottom wall only (a lid out of reach), sine, r = 0.8: the period-1 high bounce
/// is stable for 0.3491 < Γ < 1.0708.
#[test]
fn one_wall_high_bounce_window() {
    let w = 8.0;
    for (gamma, inside) in [(0.5, true), (0.9, true), (1.05, true), (1.12, false), (0.30, false)] {
        let s = sine(gamma / (w * w), w, 1000.0, 1.0);
        let att = classify_point(&s, 0.8, 4, 3, &ClassifyParams::default());
        let has_high_bounce = att.iter().any(|a| {
            a.regime == Regime::BottomT
                && !a.bottom_v_out.is_empty()
                && {
                    // a high bounce: flight of one period, v ≈ gT/2 (= π/8·... ) at least not a chatter
                    a.bottom_v_out[0] > 0.1
                }
                && a.multipliers.iter().all(|(re, im)| re.hypot(*im) < 1.0)
        });
        assert_eq!(has_high_bounce, inside, "Γ = {gamma}: {att:?}");
    }
}

/// A period-2 point confirmed by the test's own method: after a long transient the post-impact
/// states repeat after two periods but not after one.
#[test]
fn period_two_point() {
    let s = sine(0.426, 8.0, 1.82, 1.0);
    let att = classify_point(&s, 0.8, 16, 1, &ClassifyParams::default());
    let p2 = att.iter().find(|a| a.regime == Regime::Both2T).expect("a both_2T attractor at A = 0.426");
    assert_eq!(p2.period, Some(2));
    // own check from the classifier's initial conditions: iterate 20000 impacts, then compare
    let period = s.period();
    let mut found = false;
    for k in 0..16 {
        let st = shallowbox::map::classify::initial_state(&s, 1, k);
        let mut b = Bouncer::new(s.clone(), 0.8, st);
        let mut rec: Vec<(PhaseTime, f64)> = Vec::new();
        while rec.len() < 20_000 + 12 {
            match b.next() {
                Some(Event::Impact { t, u_out, .. }) => rec.push((t, u_out)),
                Some(_) => {}
                None => break,
            }
        }
        if rec.len() < 20_012 {
            continue;
        }
        let tail = &rec[20_000..];
        // impacts per period in the tail
        let per = |m: usize| {
            (0..6).all(|j| {
                (tail[j].1 - tail[j + m].1).abs() < 1e-9
                    && (tail[j + m].0.since(&tail[j].0, period) / period
                        - (tail[j + m].0.since(&tail[j].0, period) / period).round())
                    .abs()
                        < 1e-9
            })
        };
        if per(6) && !per(3) {
            let n = (tail[6].0.since(&tail[0].0, period) / period).round();
            assert_eq!(n, 2.0);
            found = true;
        }
    }
    assert!(found, "no initial condition settled on a period-2 cycle of 6 impacts");
}

/// A chaotic point (parabolic β = 0.1, A = 0.3, ζ = 3): λ₁ > 0 per period.
#[test]
fn chaotic_point() {
    let s = ParabolicSolver::new(Parabolic::new(0.3, 10.0, 0.1), Column::new(1.8, 1.0));
    let at = dominant(&s, 0.8);
    assert_eq!(at.regime, Regime::Chaotic);
    assert!(at.lyap.lyapunov.unwrap() > 0.5, "{at:?}");
    assert!(at.period.is_none() && at.top_v_out.is_empty());
}

/// Γ < 1: the grain ends riding the bottom wall for good, from every initial condition or it
/// settles on the high bounce (stable only for Γ > 0.349): at Γ = 0.3 only sticking remains.
#[test]
fn stuck_point() {
    let s = sine(0.3 / 64.0, 8.0, 1.82, 1.0);
    let att = classify_point(&s, 0.8, 8, 1, &ClassifyParams::default());
    assert_eq!(att.len(), 1, "{att:?}");
    assert_eq!(att[0].regime, Regime::Stuck);
}

// ------------------------------------------------------------------ the map command

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shallowbox"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sb-classify-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, body).unwrap();
    p
}

const SMALL: &str = r#"
ics = 2
seed = 5
[x]
param = "amp"
min = 0.0
max = 0.5
n = 24
[y]
param = "zeta"
min = 0.5
max = 5.0
n = 16
[fixed]
profile = "sine"
rn = 0.8
height = 1.8
"#;

fn run_map(spec: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let o = bin().arg("map").arg(spec).arg("--out").arg(out).args(extra).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out.with_extension("csv")).unwrap()
}

#[test]
fn map_bytes_do_not_depend_on_threads() {
    let d = tmpdir("threads");
    let s = spec(&d, SMALL);
    let one = run_map(&s, &d.join("one"), &["--threads", "1"]);
    let two = run_map(&s, &d.join("two"), &["--threads", "2"]);
    assert_eq!(one, two);
    assert_eq!(String::from_utf8_lossy(&one).lines().count(), 1 + 24 * 16);
    assert!(d.join("one.png").exists());
    // confirmed chaos: the runs that stick at small A go on through jittered releases, whose
    // speeds are seeded per run, not per thread
    let s = spec(&d, &format!("{SMALL}\n[classify]\nconfirm = 4000\n"));
    let one = run_map(&s, &d.join("one_c"), &["--threads", "1"]);
    let two = run_map(&s, &d.join("two_c"), &["--threads", "2"]);
    assert_eq!(one, two);
}

#[test]
fn killed_map_resumes_to_the_same_bytes() {
    let d = tmpdir("resume");
    let s = spec(&d, SMALL);
    let full = run_map(&s, &d.join("full"), &[]);
    // a kill: the partial output holds some complete rows and a torn last line
    let out = d.join("cut");
    let _ = run_map(&s, &out, &[]);
    let csv = out.with_extension("csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let keep: usize = text.lines().take(150).map(|l| l.len() + 1).sum::<usize>() + 17;
    std::fs::write(out.with_extension("csv.partial"), &text.as_bytes()[..keep]).unwrap();
    std::fs::remove_file(&csv).unwrap();
    // the runner keeps the spec beside a partial output while it runs; a kill leaves it there
    std::fs::write(out.with_extension("spec.toml.partial"), toml_of(&s)).unwrap();
    let o = bin().arg("map").arg(&s).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("resumed at 149"), "{err}");
    assert_eq!(std::fs::read(&csv).unwrap(), full);
}

/// The canonical spec text the runner stores beside a partial output.
fn toml_of(spec: &Path) -> String {
    let s: shallowbox::map::raster::MapSpec = shallowbox::spec_file::read_spec(spec).unwrap();
    toml::to_string(&s).unwrap()
}

#[test]
fn bad_specs_are_rejected_naming_the_key() {
    let d = tmpdir("bad");
    let cases = [
        (SMALL.replace("seed = 5", "seed = 5\nsede = 3"), "sede"),
        (SMALL.replace("max = 0.5\n", ""), "max"),
        (
            SMALL
                .replace("height = 1.8", "height = 1.8\nbeta = 0.5\n")
                .replace("\"sine\"", "\"parabolic\"")
                .replace("param = \"zeta\"", "param = \"beta\"")
                .replace("max = 5.0", "max = 1.2"),
            "beta",
        ),
        (SMALL.replace("n = 24", "n = 0"), "x.n"),
        (SMALL.replace("height = 1.8", "height = 0.9"), "height"),
    ];
    for (body, key) in cases {
        let s = spec(&d, &body);
        let o = bin().arg("map").arg(&s).arg("--out").arg(d.join("x")).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "accepted: {body}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(key), "{err} does not name {key}");
        assert!(!d.join("x.csv").exists() && !d.join("x.csv.partial").exists(), "work started for {key}");
    }
}

// ------------------------------------------------------------------ the paper's claims on β

fn fractions(beta: f64, n: usize) -> (f64, f64) {
    // share of pixels whose dominant state is both_T, and share that is chaotic
    let (mut reg, mut ch) = (0usize, 0usize);
    let p = ClassifyParams::default();
    for i in 0..n {
        for j in 0..n {
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = ParabolicSolver::new(Parabolic::new(amp, zeta / amp, beta), Column::new(1.8, 1.0));
            let a = classify_point(&s, 0.8, 2, (i * n + j) as u64, &p);
            match a[0].regime {
                Regime::BothT => reg += 1,
                Regime::Chaotic => ch += 1,
                _ => {}
            }
        }
    }
    let tot = (n * n) as f64;
    (reg as f64 / tot, ch as f64 / tot)
}

#[test]
fn regular_region_largest_near_half_and_more_chaos_far_from_it() {
    let n = 24;
    let (r1, c1) = fractions(0.1, n);
    let (r5, c5) = fractions(0.5, n);
    let (r9, c9) = fractions(0.9, n);
    assert!(r5 > r1 && r5 > r9, "period-T share: β=0.1 {r1}, 0.5 {r5}, 0.9 {r9}");
    assert!(c1 > c5 && c9 > c5, "chaotic share: β=0.1 {c1}, 0.5 {c5}, 0.9 {c9}");
}

/// Map convergence: doubling the transient cap and analysis window changes the dominant regime
/// of at most 0.5% of the pixels.
#[test]
fn regimes_converged_in_cap_and_window() {
    let n = 30;
    let p = ClassifyParams::default();
    let q = p.doubled();
    let mut changed = 0;
    for i in 0..n {
        for j in 0..n {
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = sine(amp, zeta / amp, 1.8, 1.0);
            let a = classify_point(&s, 0.8, 4, (i * n + j) as u64, &p);
            let b = classify_point(&s, 0.8, 4, (i * n + j) as u64, &q);
            if a[0].regime != b[0].regime {
                changed += 1;
            }
        }
    }
    let frac = changed as f64 / (n * n) as f64;
    assert!(frac <= 0.005, "{changed} of {} pixels changed", n * n);
}

/// results/ matches what maps/ produces now: the small map is regenerated and compared byte for
/// byte with the committed CSV.
#[test]
fn committed_ci_map_is_current() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let d = tmpdir("ci-map");
    let fresh = run_map(&root.join("maps/azeta_small_ci.toml"), &d.join("azeta_small_ci"), &[]);
    let committed =
        std::fs::read(root.join("results/maps/azeta_small_ci.csv")).expect("results/maps/azeta_small_ci.csv");
    assert!(
        fresh == committed,
        "results/maps/azeta_small_ci.csv is stale: rerun `shallowbox map maps/azeta_small_ci.toml`"
    );
}

// ------------------------------------------------------------------ exponents with standard errors

fn refine(rel: f64) -> ClassifyParams {
    ClassifyParams { lyap_rel_se: rel, ..Default::default() }
}

/// The standard errors are honest: at the parabolic chaotic point, 16 classifications to the
/// default 1% target from independent seeds scatter about a 0.1% reference as their SEs say
/// (χ²/n of 16 terms has a spread of ±0.35 about 1; a SE off by 2× gives 4 or 0.25).
#[test]
fn lyapunov_standard_errors_match_the_spread_of_runs() {
    let s = ParabolicSolver::new(Parabolic::new(0.3, 10.0, 0.1), Column::new(1.8, 1.0));
    let reference = classify_point(&s, 0.8, 1, 99, &refine(0.001)).remove(0).lyap;
    let lref = reference.lyapunov.unwrap();
    assert!(reference.lyapunov_se.unwrap() <= 0.001 * lref);
    let mut chi2 = 0.0;
    for seed in 0..16 {
        let e = classify_point(&s, 0.8, 1, seed, &refine(0.01)).remove(0).lyap;
        let (l, se) = (e.lyapunov.unwrap(), e.lyapunov_se.unwrap());
        assert!(se <= 0.01 * l && se > 0.003 * l, "seed {seed}: {l} ± {se}");
        chi2 += ((l - lref) / se).powi(2);
    }
    chi2 /= 16.0;
    println!("λ₁ reference {lref:.5}; χ²/n of 16 runs at 1% = {chi2:.3}");
    assert!(chi2 > 0.25 && chi2 < 2.5, "χ²/n = {chi2}");
}

/// At small r_n a cycle's multipliers are μ₁ of order 1 and μ₂ = r_n^{2m}/μ₁: μ₂ keeps its
/// relative precision, so λ₂ and the sum rule hold however small r_n (taken from the product
/// matrix's determinant, μ₂ stuck at 3.7e-20 for every r_n ≤ 1e-5 and the sum rule's residual
/// reached 7.4 at r_n = 1e-6 and 63 at 1e-12).
#[test]
fn a_cycles_second_multiplier_keeps_its_precision_at_small_restitution() {
    let s = sine(0.5912822956221974, 51.9835718990228, 3.0, 1.0);
    for rn in [1e-3, 1e-6, 1e-12] {
        let at = classify_point(&s, rn, 2, 1, &ClassifyParams::default()).remove(0);
        assert_eq!(at.regime, Regime::BothT, "r_n = {rn}");
        let m = at.impacts_per_cycle.unwrap() as i32;
        let (mu1, mu2) = (at.multipliers[0].0, at.multipliers[1].0);
        assert_eq!((at.multipliers[0].1, at.multipliers[1].1), (0.0, 0.0));
        let det = rn.powi(2 * m);
        // to the closure of the cycle found (its u_in after m impacts against its first)
        assert!((mu1 * mu2 / det - 1.0).abs() < 1e-9, "r_n = {rn}: μ₁μ₂ = {} against {det}", mu1 * mu2);
        let e = &at.lyap;
        let n = at.period.unwrap() as f64;
        assert!((e.lyapunov2.unwrap() - mu2.abs().ln() / n).abs() < 1e-12);
        assert!(e.sum_rule_residual.unwrap().abs() < 1e-9, "r_n = {rn}: {:?}", e.sum_rule_residual);
    }
}

/// A periodic attractor's exponents are the logs of its multipliers' moduli over its period
/// (standard errors 0), agree with a long finite run, and obey the sum rule exactly:
/// λ₁ + λ₂ = 2 ln r_n · impacts per period.
#[test]
fn periodic_exponents_come_from_the_multipliers() {
    use approx::assert_abs_diff_eq;
    use shallowbox::map::classify::LyapunovStatus;
    use shallowbox::map::jacobian::lyapunov_run;
    use shallowbox::map::jacobian::LyapunovRun;
    for (s, want) in [(sine(0.06, 8.0, 1.82, 1.0), Regime::BothT), (sine(0.426, 8.0, 1.82, 1.0), Regime::Both2T)] {
        let att = classify_point(&s, 0.8, 16, 1, &refine(0.01));
        let at = att.iter().find(|a| a.regime == want).expect("the periodic attractor");
        let e = &at.lyap;
        let n = at.period.unwrap() as f64;
        let m = at.impacts_per_cycle.unwrap() as f64;
        let modulus = |(re, im): (f64, f64)| f64::hypot(re, im);
        assert_eq!(e.lyapunov_status, LyapunovStatus::Cycle);
        assert_eq!((e.lyapunov_se, e.lyapunov2_se, e.lyapunov_impacts), (Some(0.0), Some(0.0), None));
        assert_abs_diff_eq!(e.lyapunov.unwrap(), modulus(at.multipliers[0]).ln() / n, epsilon = 1e-15);
        assert_abs_diff_eq!(e.lyapunov2.unwrap(), modulus(at.multipliers[1]).ln() / n, epsilon = 1e-15);
        assert_abs_diff_eq!(e.lyapunov.unwrap() + e.lyapunov2.unwrap(), 2.0 * 0.8f64.ln() * m / n, epsilon = 1e-9);
        assert_abs_diff_eq!(e.sum_rule_residual.unwrap(), 0.0, epsilon = 1e-9);
        // a finite run on the attractor converges to the same exponents (per period), O(1/N)
        let k = (0..16).find(|k| {
            let st = shallowbox::map::classify::initial_state(&s, 1, *k);
            let o = shallowbox::map::classify::classify_from(&s, 0.8, st, &ClassifyParams::default());
            o.regime == want && o.top_v_out == at.top_v_out
        });
        let st = shallowbox::map::classify::initial_state(&s, 1, k.unwrap());
        let mut b = Bouncer::new(s.clone(), 0.8, st);
        for _ in 0..30_000 {
            b.next_impact();
        }
        let LyapunovRun::Smooth(l) = lyapunov_run(&mut b, 100_000) else { panic!("sticks") };
        let (r1, r2) = l.exponents_per_period().unwrap();
        println!(
            "{want:?}: cycle λ = ({:.6}, {:.6}), run ({r1:.6}, {r2:.6})",
            e.lyapunov.unwrap(),
            e.lyapunov2.unwrap()
        );
        assert_abs_diff_eq!(r1, e.lyapunov.unwrap(), epsilon = 1e-3);
        assert_abs_diff_eq!(r2, e.lyapunov2.unwrap(), epsilon = 1e-3);
    }
}

/// A chaotic run reports both exponents with errors, the sum rule's residual (the boundary term
/// ln|u_in,first/u_in,last| over the run's periods: small), and says when it stopped at the
/// impact budget.
#[test]
fn chaotic_exponents_sum_rule_and_budget() {
    use shallowbox::map::classify::LyapunovStatus;
    let s = ParabolicSolver::new(Parabolic::new(0.3, 10.0, 0.1), Column::new(1.8, 1.0));
    let e = classify_point(&s, 0.8, 2, 3, &refine(0.01)).remove(0).lyap;
    assert_eq!(e.lyapunov_status, LyapunovStatus::Converged);
    assert!(e.lyapunov2.unwrap() < 0.0 && e.lyapunov2_se.unwrap() > 0.0);
    assert!(e.sum_rule_residual.unwrap().abs() < 1e-3, "{e:?}");
    let p = ClassifyParams { lyap_impacts: 2000, ..refine(0.01) };
    let e = classify_point(&s, 0.8, 2, 3, &p).remove(0).lyap;
    assert_eq!(e.lyapunov_status, LyapunovStatus::BudgetReached);
    assert!(e.lyapunov_se.unwrap() > 0.01 * e.lyapunov.unwrap());
    // the map's short estimate: the classification run only
    let e = classify_point(&s, 0.8, 2, 3, &ClassifyParams::default()).remove(0).lyap;
    assert_eq!(e.lyapunov_status, LyapunovStatus::ShortRun);
    assert!(e.lyapunov_se.is_some() && e.lyapunov2_se.is_some());
}

#[test]
fn classify_json_reports_exponents_with_errors() {
    let run = |extra: &[&str]| {
        let o = bin()
            .args(["classify", "--profile", "parabolic", "--beta", "0.1", "--amp", "0.3", "--zeta", "3"])
            .args(["--height", "1.8", "--ics", "2", "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let out = run(&[]);
    for key in ["\"lyapunov_se\"", "\"lyapunov2\"", "\"lyapunov2_se\"", "\"sum_rule_residual\"", "\"converged\""] {
        assert!(out.contains(key), "{key} missing: {out}");
    }
    assert!(!out.contains("NaN") && !out.contains("inf"));
    let out = run(&["--lyapunov-impacts", "1500"]);
    assert!(out.contains("\"budget_reached\""), "{out}");
    // this point never sticks; at sine A = 0.04σ, ζ = 2 the motion is reset by sticking, and the
    // stretches between releases are counted, with a word where too few give no error
    assert!(out.contains("\"lyapunov_stretches\": null"), "{out}");
    let sine = |extra: &[&str]| {
        let o =
            bin().args(["classify", "--amp", "0.04", "--zeta", "2", "--height", "1.8"]).args(extra).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let out = sine(&["--json"]);
    let k: u64 = out
        .split("\"lyapunov_stretches\": ")
        .nth(1)
        .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|d| d.parse().ok())
        .unwrap_or(0);
    assert!(k >= 32 && out.contains("\"converged\""), "{out}");
    let out = sine(&["--lyapunov-impacts", "20000", "--confirm", "0"]);
    assert!(out.contains("stretches between stickings, too few for a standard error (from 32)"), "{out}");
    let o = bin().args(["classify", "--amp", "0.3", "--zeta", "3", "--lyapunov-impacts", "10"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--lyapunov-impacts"));
    let o =
        bin().args(["classify", "--amp", "0.3", "--zeta", "3", "--lyapunov-impacts", "1000000001"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--lyapunov-impacts = 1000000001"), "{o:?}");
}

/// A chaotic transient resolved by the confirmation run: at parabolic β = 0.1, A = 0.111875σ,
/// ζ = 1.45 (h = 1.8σ, r_n = 0.8) many initial conditions look chaotic at the 450-impact probe
/// but land on a period-T orbit within the 16000-impact confirmation. The first of them (seeds
/// from 0, indices 0–3; seed 0, index 0, classified after 12428 impacts when this was written) is
/// checked by the test's own iteration: after 20000 impacts the post-impact states repeat with
/// 2 impacts per period.
#[test]
fn confirmation_run_resolves_a_chaotic_transient() {
    use shallowbox::map::classify::{classify_from, initial_state};
    let s = ParabolicSolver::new(Parabolic::new(0.111875, 1.45 / 0.111875, 0.1), Column::new(1.8, 1.0));
    let confirmed = ClassifyParams { confirm: 16_000, ..Default::default() };
    let (st, o) = (0..40u64)
        .flat_map(|seed| (0..4).map(move |k| (seed, k)))
        .map(|(seed, k)| initial_state(&s, seed, k))
        .filter(|st| classify_from(&s, 0.8, *st, &ClassifyParams::default()).regime == Regime::Chaotic)
        .map(|st| (st, classify_from(&s, 0.8, st, &confirmed)))
        .find(|(_, o)| o.regime == Regime::BothT)
        .expect("a start that looks chaotic at the probe and is resolved by the confirmation");
    assert!(o.impacts > 1000 && o.impacts < 16_000, "{}", o.impacts);
    let period = s.period();
    let mut b = Bouncer::new(s.clone(), 0.8, st);
    let mut rec: Vec<(PhaseTime, f64)> = Vec::new();
    while rec.len() < 20_004 {
        if let Some(Event::Impact { t, u_out, .. }) = b.next() {
            rec.push((t, u_out));
        }
    }
    let tail = &rec[20_000..];
    assert!((tail[0].1 - tail[2].1).abs() < 1e-9 && (tail[1].1 - tail[3].1).abs() < 1e-9);
    approx::assert_abs_diff_eq!(tail[2].0.since(&tail[0].0, period) / period, 1.0, epsilon = 1e-9);
    // the confirmation doubles with the other budgets
    assert_eq!(ClassifyParams { confirm: 16_000, ..Default::default() }.doubled().confirm, 32_000);
}

/// The map CSV's exponent columns (appended after the original ones): chaotic pixels carry a
/// short estimate with its standard error, periodic ones exact values (SE 0) that obey the sum
/// rule, stuck pixels empty fields; never NaN or inf.
#[test]
fn map_csv_exponent_columns() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("results/maps/azeta_small_ci.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        head[9..],
        ["lyapunov", "top_v_out", "bottom_v_out", "lyapunov_se", "lyapunov2", "lyapunov2_se", "sum_rule_residual"]
    );
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (dom, l1, se, l2, res) =
        (col("dominant"), col("lyapunov"), col("lyapunov_se"), col("lyapunov2"), col("sum_rule_residual"));
    let mut seen = [0usize; 3];
    let mut without_se = 0;
    for line in lines {
        assert!(!line.contains("NaN") && !line.contains("inf"), "{line}");
        let c: Vec<&str> = line.split(',').collect();
        let num = |i: usize| c[i].parse::<f64>().unwrap();
        match c[dom] {
            "chaotic" => {
                // no standard error only when a run stuck shortly before its verdict (< 64
                // smooth impacts)
                assert!(num(l1) > 0.0 && num(l2) < 0.0, "{line}");
                if !c[se].is_empty() {
                    assert!(num(se) > 0.0 && num(se) < num(l1), "{line}");
                    seen[0] += 1;
                } else {
                    without_se += 1;
                }
            }
            "both_T" | "both_2T" | "bottom_T" if !c[l1].is_empty() => {
                assert_eq!(num(se), 0.0);
                // the cycle closes to 1e-10 of the velocity scale, so u_in,last/u_in,first − 1 is
                // of order 1e-10·(1 + Aω)/|u_in|: up to ~1e-6 at slow impacts (median 2e-15)
                approx::assert_abs_diff_eq!(num(res), 0.0, epsilon = 1e-6);
                assert!(num(l2) <= num(l1));
                seen[1] += 1;
            }
            "stuck" => {
                assert!([l1, se, l2, res].iter().all(|&i| c[i].is_empty()), "{line}");
                seen[2] += 1;
            }
            _ => {}
        }
    }
    assert!(seen.iter().all(|&n| n > 10), "{seen:?}");
    assert!(without_se * 5 < seen[0], "{without_se} chaotic pixels without a standard error");
}

/// Map convergence at β = 0.1, where chaotic transients of 10³–10⁵ impacts are common: with the
/// 16000-impact confirmation fewer pixels change their dominant regime when every budget doubles
/// than without it, and no change ends chaotic: the longer budget ends chaotic transients that
/// outlived the shorter one (or picks another of coexisting cycles), and never finds chaos where
/// the shorter found none. On the 100 × 100 map
/// (README, *Map convergence*) 96.85% of pixels are unchanged without confirmation and 99.00%
/// with it; here 23 and 10 of 576 change. The chaotic runs that stick leave the motion between
/// stickings after lifetimes spread over decades, so confirmation halves the changes rather than
/// removing them.
#[test]
fn confirmation_converges_the_beta_01_map() {
    let n = 24;
    let changed = |p: &ClassifyParams| {
        let q = p.doubled();
        let mut c = 0;
        for i in 0..n {
            for j in 0..n {
                let amp = 0.5 * (i as f64 + 0.5) / n as f64;
                let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
                let s = ParabolicSolver::new(Parabolic::new(amp, zeta / amp, 0.1), Column::new(1.8, 1.0));
                let seed = (i * n + j) as u64;
                let (short, long) =
                    (classify_point(&s, 0.8, 4, seed, p)[0].regime, classify_point(&s, 0.8, 4, seed, &q)[0].regime);
                if short != long {
                    assert!(
                        long != Regime::Chaotic,
                        "pixel ({i}, {j}) went from {short:?} to {long:?} when the budgets doubled"
                    );
                    c += 1;
                }
            }
        }
        c
    };
    let plain = changed(&ClassifyParams::default());
    let confirmed = changed(&ClassifyParams { confirm: 16_000, ..Default::default() });
    println!("β = 0.1, {n}×{n}: {plain} pixels change without confirmation, {confirmed} with");
    assert!(confirmed * 2 <= plain && (confirmed as f64) <= 0.02 * (n * n) as f64, "{plain} vs {confirmed}");
}

/// Every periodic attractor a point reports is linearly stable, max |μ| < 1: Newton's method
/// can land on an unstable cycle next to a stable one (here a both_T cycle with |μ| ≈ 1.0014
/// at the CI map's pixel (50, 50), sine A = 0.4208σ, ζ = 4.2875), which must not be taken as an
/// attractor. The criterion itself is the oracle.
#[test]
fn reported_periodic_attractors_are_linearly_stable() {
    let (amp, zeta) = (0.42083333333333334, 4.2875);
    let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
    let att = classify_point(&s, 0.8, 4, shallowbox::seed::mix(1, 50 * 60 + 50), &ClassifyParams::default());
    assert!(att.iter().any(|a| a.regime.is_periodic()), "{att:?}");
    for a in &att {
        let mu = a.multipliers.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max);
        assert!(!a.regime.is_periodic() || mu < 1.0, "{:?} reported with |μ| = {mu}", a.regime);
    }
}

/// The chaotic attractor's standard error of λ₁ merges its K independent runs as the mean of K
/// estimates: √(Σ SEᵢ²)/K, each SEᵢ that of the run alone (parabolic β = 0.1, A = 0.3σ, ω = 10,
/// four initial conditions all chaotic). The same arithmetic on identical runs: 1e-12.
#[test]
fn merged_standard_error_of_the_exponent_is_that_of_a_mean() {
    let s = ParabolicSolver::new(Parabolic::new(0.3, 10.0, 0.1), Column::new(1.8, 1.0));
    let p = ClassifyParams::default();
    let att = classify_point(&s, 0.8, 4, 3, &p);
    let ses: Vec<f64> = (0..4)
        .map(|i| classify_from(&s, 0.8, initial_state(&s, 3, i), &p))
        .filter(|o| o.regime == Regime::Chaotic)
        .map(|o| o.lyap.lyapunov_se.unwrap())
        .collect();
    assert_eq!(ses.len(), 4, "not all four runs chaotic: {att:?}");
    let chaotic = att.iter().find(|a| a.regime == Regime::Chaotic).unwrap();
    let want = ses.iter().map(|x| x * x).sum::<f64>().sqrt() / ses.len() as f64;
    let got = chaotic.lyap.lyapunov_se.unwrap();
    assert!((got - want).abs() <= 1e-12 * want, "{got} against √(Σ SEᵢ²)/K = {want}");
}

/// Joining a cycle an earlier initial condition found is a shortcut, not a verdict: each
/// regime's basin at this point (sine A = 0.2109σ, ζ = 2.708, 16 initial conditions, where a
/// chaotic transient passes near the both_T cycle) equals the share of initial conditions whose
/// own run, under the lengthened limits the point continues chaotic runs with, reaches it.
/// Fractions are multiples of 1/16: exact.
#[test]
fn joining_a_known_cycle_does_not_change_a_basin() {
    let (amp, zeta) = (0.2109375, 2.7078125);
    let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
    let seed = shallowbox::seed::mix(7, 78 * 160 + 67);
    let p = ClassifyParams::default();
    let att = classify_point(&s, 0.8, 16, seed, &p);
    let own: Vec<Regime> =
        (0..16).map(|k| classify_from(&s, 0.8, initial_state(&s, seed, k), &p.lengthened(4)).regime).collect();
    assert!(own.contains(&Regime::Chaotic) && own.contains(&Regime::BothT), "{own:?}");
    for r in [Regime::BothT, Regime::Chaotic] {
        let got: f64 = att.iter().filter(|a| a.regime == r).map(|a| a.basin_fraction).sum();
        let want = own.iter().filter(|x| **x == r).count() as f64 / 16.0;
        assert_eq!(got, want, "{r:?}: basin {got} against {want} of the runs alone");
    }
}

/// The chaos verdict against the running largest exponent per impact, computed here from the
/// same trajectory with the public Jacobian (`lyapunov_run`, over the map steps from the warm-up
/// on): above 5× the threshold at `early_probe` the run is chaotic there; otherwise above the
/// threshold at `probe`, or at `cap`; below it at `cap` the run is unresolved. Each threshold is
/// set 1% to either side of the exponent that decides it.
#[test]
fn chaos_verdict_is_the_running_exponent_against_the_threshold() {
    let s = ParabolicSolver::new(Parabolic::new(0.3, 10.0, 0.1), Column::new(1.8, 1.0));
    let rn = 0.8;
    let base = ClassifyParams { cap: 2000, ..ClassifyParams::default() };
    // λ₁ per impact over the steps from impact `warmup` to impact `count` (None: it sticks)
    let running = |st: VState, count: u64| {
        let mut b = Bouncer::new(s.clone(), rn, st);
        b.chatter_window = base.chatter_window;
        for _ in 1..base.warmup {
            b.next_impact()?;
        }
        match shallowbox::map::jacobian::lyapunov_run(&mut b, count - base.warmup) {
            shallowbox::map::jacobian::LyapunovRun::Smooth(l) => Some(l.exponents_per_impact().0),
            _ => None,
        }
    };
    // the first start (seeds from 0, index 0) whose exponent rises from the probe to the cap, so
    // that each verdict is reached by a threshold between two of them (seed 0 when this was
    // written; 17 of the first 40 seeds qualify)
    let (st, l_early, l_probe, l_cap) = (0..40u64)
        .map(|seed| initial_state(&s, seed, 0))
        .find_map(|st| {
            let (e, p, c) = (running(st, base.early_probe)?, running(st, base.probe)?, running(st, base.cap)?);
            let apart = e > 0.05 && 1.01 * e / 5.0 < 0.99 * p && c > 1.02 * p;
            apart.then_some((st, e, p, c))
        })
        .expect("a chaotic start whose exponent rises from the probe to the cap");
    println!(
        "λ₁ per impact at {}, {}, {}: {l_early:.5}, {l_probe:.5}, {l_cap:.5}",
        base.early_probe, base.probe, base.cap
    );
    let verdict = |thr: f64| {
        let o = classify_from(&s, rn, st, &ClassifyParams { lyap_threshold: thr, ..base });
        (o.regime, o.impacts)
    };
    assert_eq!(verdict(0.99 * l_early / 5.0), (Regime::Chaotic, base.early_probe));
    assert!(1.01 * l_early / 5.0 < 0.99 * l_probe);
    assert_eq!(verdict(1.01 * l_early / 5.0), (Regime::Chaotic, base.probe));
    // not chaotic at the probe: the verdict waits for the cap (here the exponent has risen)
    assert!(l_cap > 1.02 * l_probe && l_early / 5.0 < l_probe);
    assert_eq!(verdict(1.01 * l_probe), (Regime::Chaotic, base.cap));
    let above_both = 1.01 * l_probe.max(l_cap).max(l_early / 5.0);
    assert_eq!(verdict(above_both), (Regime::Unresolved, base.cap));
}
