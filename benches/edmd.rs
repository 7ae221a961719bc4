//! EDMD events per second on one core (issue 4): the Fig. 5 scene (N = 410, parabolic β = 0.1,
//! Γ = 29) and square boxes of 10⁴ and 10⁵ grains at the same areal density (0.98/σ²), walls
//! vibrating. Each state is warmed up first (seeded), then a fixed number of events is timed.
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use shallowbox::edmd::{start, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

const EVENTS: u64 = 200_000;

fn scene(n: usize, lx: f64, ly: f64, profile: &str) -> Scene {
    let drive = if profile == "sine" {
        "profile = \"sine\"\nomega = 10.0\namp = 0.29".to_string()
    } else {
        "profile = \"parabolic\"\nbeta = 0.1\nomega = 10.0\namp = 0.29".to_string()
    };
    let text = format!(
        "[box]\nlx = {lx}\nly = {ly}\nheight = 1.8\n[drive]\n{drive}\n[grains]\nn = {n}\nseed = 1\n\
         [grain_grain]\nrn = 0.91\nrt = 0.91\nmu_s = 0.17\nmu_d = 0.10\n\
         [grain_wall]\nrn = 0.91\nrt = 0.91\nmu_s = 0.17\nmu_d = 0.10\n"
    );
    Scene::from_toml(&text, "bench").unwrap()
}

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
    let rho = 410.0 / (90.01 * 4.65);
    let mut cases = vec![
        ("fig5_parabolic_beta0.1_N410".to_string(), scene(410, 90.01, 4.65, "parabolic"), 20),
        ("fig5_box_sine_N410".to_string(), scene(410, 90.01, 4.65, "sine"), 20),
    ];
    for n in [10_000usize, 100_000] {
        let l = (n as f64 / rho).sqrt();
        cases.push((
            format!("square_parabolic_beta0.1_N{n}"),
            scene(n, l, l, "parabolic"),
            if n > 50_000 { 1 } else { 3 },
        ));
    }
    for (name, sc, warm) in cases {
        let st = start(&sc).unwrap();
        with_solver!(st.solver, s => {
            let sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            bench_one(c, &name, sys, warm);
        });
    }
}

criterion_group!(benches, edmd);
criterion_main!(benches);
