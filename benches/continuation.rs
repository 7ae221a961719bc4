//! Continuation speed on one core: a one-parameter branch of 10⁴ points and a 1000-point
//! two-parameter period-doubling curve, on the paper's sine setup (ω̃ = 8, r_n = 0.8,
//! h = 1.82σ), the period-T orbit with two top and one bottom impact per period found by the
//! classifier at A = 0.42σ (its period doubling is at A = 0.424507σ).
use criterion::{criterion_group, criterion_main, Criterion};
use shallowbox::map::classify::{initial_state, ClassifyParams};
use shallowbox::map::continuation::{EventKind, Options, Problem};
use shallowbox::map::curves::{Curve, CurveKind, CurveOptions};
use shallowbox::map::cycle::{cycle_from_state, Family};
use shallowbox::map::spec::{Fixed, Param};
use shallowbox::units::Profile;
use shallowbox::wall::Side;
use shallowbox::with_solver;
use std::hint::black_box;

fn start() -> (Problem, [f64; 3]) {
    let fixed = Fixed {
        profile: Some(Profile::Sine),
        omega: Some(8.0),
        rn: Some(0.8),
        height: Some(1.82),
        ..Default::default()
    };
    let fam = Family { fixed, params: vec![Param::Amp] };
    let setup = fam.setup(&[0.42]).unwrap();
    let (cycle, x) = with_solver!(&setup.solver(), s => (0..32).find_map(|k| {
        cycle_from_state(s, setup.rn, initial_state(s, 1, k), &ClassifyParams::default())
            .filter(|(c, _)| c.sides.len() == 3 && c.sides.iter().filter(|s| **s == Side::Top).count() == 2)
    }))
    .unwrap();
    let prob = Problem::new(fam, cycle, 0.42).unwrap();
    let z0 = prob.converge_at(x, 0.42).unwrap();
    (prob, z0)
}

fn continuation(c: &mut Criterion) {
    let (prob, z0) = start();
    // 5001 points each way (the start shared), every step the largest allowed
    let opts = |watch| Options {
        range: [0.3, 0.6],
        max_points: 5001,
        step: 2e-5,
        max_step: 2e-5,
        min_step: 1e-7,
        switch_depth: 0,
        watch_gaps: watch,
    };
    let n = prob.branch(z0, &opts(false)).unwrap().len();
    assert!(n >= 10_000, "{n} points");
    let mut g = c.benchmark_group("continuation");
    g.sample_size(10);
    g.bench_function("branch_1e4_points", |b| {
        b.iter(|| black_box(prob.branch(black_box(z0), &opts(false)).unwrap().len()))
    });
    g.bench_function("branch_1e4_points_gaps", |b| {
        b.iter(|| black_box(prob.branch(black_box(z0), &opts(true)).unwrap().len()))
    });

    // the period-doubling curve in the (A, ζ) plane, from the point located on the branch
    let pts = prob.branch(z0, &Options { range: [0.40, 0.43], switch_depth: 0, ..Default::default() }).unwrap();
    let pd = pts.iter().find(|p| p.event == Some(EventKind::PeriodDoubling)).unwrap();
    let zeta = pd.lam * 8.0;
    let mut fixed = prob.family.fixed.clone();
    fixed.omega = None;
    let fam = Family { fixed, params: vec![Param::Amp, Param::Zeta] };
    let curve = Curve::new(fam, prob.cycle.clone(), CurveKind::PeriodDoubling, [pd.lam, zeta]).unwrap();
    let z = curve.start(pd.x, [pd.lam, zeta]).unwrap();
    let co = CurveOptions {
        range: [[0.0, 10.0], [0.0, 100.0]],
        max_points: 500,
        step: 1e-4,
        max_step: 1e-4,
        min_step: 1e-8,
    };
    let n = curve.curve(z, &co).unwrap().len();
    assert!(n >= 999, "{n} curve points");
    g.bench_function("pd_curve_1000_points", |b| b.iter(|| black_box(curve.curve(black_box(z), &co).unwrap().len())));
    g.finish();
}

criterion_group!(benches, continuation);
criterion_main!(benches);
