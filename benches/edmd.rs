//! EDMD events per second on one core: the Fig. 5 scene (N = 410, parabolic β = 0.1,
//! Γ = 29) and square boxes of 10⁴ and 10⁵ grains at the same areal density (0.98/σ²), walls
//! vibrating. Each state is warmed up first (seeded), then a fixed number of events is timed.
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use shallowbox::edmd::{start, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

mod common;

const EVENTS: u64 = 200_000;

fn bench_one<S: Solver>(c: &mut Criterion, name: &str, mut sys: System<S>, warm_periods: i64) {
    sys.run_until(PhaseTime { n: warm_periods, tau: 0.0 }, u64::MAX);
    let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
    let mut g = c.benchmark_group("edmd");
    g.throughput(Throughput::Elements(EVENTS));
    g.sample_size(10);
    g.bench_function(name, |b| {
        b.iter_batched(
            || sys.clone(),
            |mut s| {
                s.run_until(far, EVENTS);
                s.counts.events
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn edmd(c: &mut Criterion) {
    for (key, name) in common::CASES {
        let (sc, warm) = common::case(key).expect("a listed case");
        let st = start(&sc).unwrap();
        with_solver!(st.solver, s => {
            let sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            bench_one(c, name, sys, warm);
        });
    }
}

criterion_group!(benches, edmd);
criterion_main!(benches);
