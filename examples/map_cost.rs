//! Where a sine A–ζ map's impacts go: every initial condition of a 40 × 40 grid classified on its
//! own (no joining of known cycles), impacts by regime, and impacts and time per impact by band
//! of A. `cargo run --release --example map_cost`
use shallowbox::impact::{Column, SineSolver};
use shallowbox::map::classify::{classify_from, initial_state, ClassifyParams, Regime};
use shallowbox::wall::Sine;
use std::collections::BTreeMap;
fn main() {
    let p = ClassifyParams::default();
    let mut cost: BTreeMap<Regime, (u64, u64)> = BTreeMap::new();
    // (seconds, impacts) in bands of A 0.05σ wide
    let mut band = [(0.0f64, 0u64); 10];
    for i in 0..40 {
        for j in 0..40 {
            let amp = 0.5 * (i as f64 + 0.5) / 40.0;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / 40.0;
            let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
            for k in 0..4 {
                let t0 = std::time::Instant::now();
                let o = classify_from(&s, 0.8, initial_state(&s, (i * 40 + j) as u64, k), &p);
                let b = &mut band[i / 4];
                b.0 += t0.elapsed().as_secs_f64();
                b.1 += o.impacts;
                let e = cost.entry(o.regime).or_default();
                e.0 += 1;
                e.1 += o.impacts;
            }
        }
    }
    let tot: u64 = cost.values().map(|v| v.1).sum();
    for (r, (n, imp)) in cost {
        println!(
            "{:?}: {} runs, {} impacts ({:.0}/run, {:.1}% of all)",
            r,
            n,
            imp,
            imp as f64 / n as f64,
            100.0 * imp as f64 / tot as f64
        );
    }
    for (k, (secs, imp)) in band.iter().enumerate() {
        println!(
            "A in [{:.2}, {:.2})σ: {:.1}% of the impacts, {:.0} ns per impact",
            0.05 * k as f64,
            0.05 * (k + 1) as f64,
            100.0 * *imp as f64 / tot as f64,
            secs * 1e9 / *imp as f64
        );
    }
}
