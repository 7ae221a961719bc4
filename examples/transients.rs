//! Lengths of chaotic transients: every run classified chaotic on an n × n A–ζ grid (4 initial
//! conditions) goes on for up to 10⁵ impacts looking for cycles; prints when the transients end.
//! `cargo run --release --example transients -- BETA [N]` (BETA = sine for the sine profile)
use rayon::prelude::*;
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::classify::{classify_from, initial_state, ClassifyParams, Regime};
use shallowbox::seed::mix;
use shallowbox::wall::{Parabolic, Sine};

fn lengths<S: Solver, F: Fn(f64, f64) -> S + Sync>(make: F, n: usize, confirm: u64) -> Vec<(u64, Regime, u64)> {
    let p = ClassifyParams::default();
    let c = ClassifyParams { confirm, ..p };
    (0..n * n)
        .into_par_iter()
        .flat_map_iter(|k| {
            let (i, j) = (k % n, k / n);
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = make(amp, zeta / amp);
            let seed = mix(1, k as u64);
            let mut out = Vec::new();
            for ic in 0..4 {
                let st = initial_state(&s, seed, ic);
                let o = classify_from(&s, 0.8, st, &p);
                if o.regime == Regime::Chaotic {
                    let q = classify_from(&s, 0.8, st, &c);
                    out.push((k as u64, q.regime, q.impacts));
                }
            }
            out
        })
        .collect()
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(2).map_or(50, |s| s.parse().unwrap());
    let col = Column::new(1.8, 1.0);
    let confirm = 100_000;
    let v = if a[1] == "sine" {
        lengths(|am, w| SineSolver::new(Sine { amp: am, omega: w }, col), n, confirm)
    } else {
        let beta: f64 = a[1].parse().unwrap();
        lengths(|am, w| ParabolicSolver::new(Parabolic::new(am, w, beta), col), n, confirm)
    };
    let still = v.iter().filter(|x| x.1 == Regime::Chaotic).count();
    println!("{} chaotic runs of {}; still chaotic after {confirm} more impacts: {still}", v.len(), 4 * n * n);
    let edges = [1_000u64, 2_000, 4_000, 8_000, 16_000, 32_000, 64_000, 128_000];
    let mut lo = 0;
    for e in edges {
        let ended: Vec<_> = v.iter().filter(|x| x.1 != Regime::Chaotic && x.2 > lo && x.2 <= e).collect();
        let stuck = ended.iter().filter(|x| x.1 == Regime::Stuck).count();
        println!("ended in ({lo}, {e}] impacts: {} ({stuck} stuck)", ended.len());
        lo = e;
    }
}
