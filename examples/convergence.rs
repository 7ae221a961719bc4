//! Map convergence: share of pixels whose dominant regime is unchanged when the transient cap
//! and analysis window double. `cargo run --release --example convergence`
use rayon::prelude::*;
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::classify::{classify_point, mix, ClassifyParams};
use shallowbox::wall::{Parabolic, Sine};

fn agree<S: Solver, F: Fn(f64, f64) -> S + Sync>(make: F, n: usize) -> (usize, usize) {
    let p = ClassifyParams::default();
    let q = p.doubled();
    let same: usize = (0..n * n)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = make(amp, zeta / amp);
            let seed = mix(1, k as u64);
            (classify_point(&s, 0.8, 4, seed, &p)[0].regime == classify_point(&s, 0.8, 4, seed, &q)[0].regime) as usize
        })
        .sum();
    (same, n * n)
}

fn main() {
    let n = 100;
    let col = Column::new(1.8, 1.0);
    let report = |name: &str, (s, t): (usize, usize)| {
        println!("{name}: {s}/{t} pixels unchanged ({:.2}%)", 100.0 * s as f64 / t as f64)
    };
    report("sine", agree(|a, w| SineSolver::new(Sine { amp: a, omega: w }, col), n));
    if std::env::args().nth(1).as_deref() == Some("sine") {
        return;
    }
    for beta in [0.1, 0.5, 0.9] {
        report(
            &format!("parabolic β = {beta}"),
            agree(|a, w| ParabolicSolver::new(Parabolic::new(a, w, beta), col), n),
        );
    }
}
