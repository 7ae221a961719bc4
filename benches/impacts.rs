//! Impacts per second of the single-grain map on one core:
//! A = 0.3, ω = 8, r_n = 0.8, h = 1.82; parabolic β = 0.5 and 0.2, sine.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};
use std::hint::black_box;

const N: u64 = 100_000;

fn run<S: Solver>(s: &S, n: u64) -> f64 {
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let mut b = Bouncer::new(s.clone(), 0.8, st);
    let mut acc = 0.0;
    for _ in 0..n {
        match b.next_impact() {
            Some(shallowbox::map::Event::Impact { u_out, .. }) => acc += u_out,
            _ => break,
        }
    }
    acc
}

fn impacts(c: &mut Criterion) {
    let col = Column::new(1.82, 1.0);
    let mut g = c.benchmark_group("impacts");
    g.throughput(Throughput::Elements(N));
    for beta in [0.5, 0.2] {
        let s = ParabolicSolver::new(Parabolic::new(0.3, 8.0, beta), col);
        g.bench_function(format!("parabolic_beta{beta}"), |b| b.iter(|| black_box(run(black_box(&s), N))));
    }
    let s = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col);
    g.bench_function("sine", |b| b.iter(|| black_box(run(black_box(&s), N))));
    g.finish();
}

criterion_group!(benches, impacts);
criterion_main!(benches);
