use rayon::prelude::*;
use shallowbox::impact::{Column, ParabolicSolver};
use shallowbox::map::classify::{classify_point, mix, ClassifyParams};
use shallowbox::wall::Parabolic;
use std::collections::BTreeMap;
fn main() {
    let beta: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let scale: u64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(2);
    let n = 100;
    let base: u64 = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let d0 = ClassifyParams::default();
    let p = ClassifyParams {
        warmup: d0.warmup * base,
        early_probe: d0.early_probe * base,
        probe: d0.probe * base,
        cap: d0.cap * base,
        ..d0
    };
    let q = ClassifyParams {
        warmup: p.warmup * scale,
        early_probe: p.early_probe * scale,
        probe: p.probe * scale,
        cap: p.cap * scale,
        ..p
    };
    let col = Column::new(1.8, 1.0);
    let v: Vec<_> = (0..n * n)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = ParabolicSolver::new(Parabolic::new(amp, zeta / amp, beta), col);
            let seed = mix(1, k as u64);
            (classify_point(&s, 0.8, 4, seed, &p)[0].regime, classify_point(&s, 0.8, 4, seed, &q)[0].regime, amp, zeta)
        })
        .collect();
    let mut m: BTreeMap<(String, String), usize> = BTreeMap::new();
    for (a, b, _, _) in &v {
        if a != b {
            *m.entry((a.name().into(), b.name().into())).or_default() += 1;
        }
    }
    let tot: usize = m.values().sum();
    for ((a, b), c) in m {
        println!("{a} -> {b}: {c}");
    }
    println!("changed {tot} of {}", n * n);
}
