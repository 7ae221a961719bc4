use shallowbox::impact::{Column, SineSolver};
use shallowbox::map::classify::{classify_from, initial_state, ClassifyParams, Regime};
use shallowbox::wall::Sine;
use std::collections::BTreeMap;
fn main() {
    let p = ClassifyParams::default();
    let mut cost: BTreeMap<Regime, (u64, u64)> = BTreeMap::new();
    for i in 0..40 {
        for j in 0..40 {
            let amp = 0.5 * (i as f64 + 0.5) / 40.0;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / 40.0;
            let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
            for k in 0..4 {
                let o = classify_from(&s, 0.8, initial_state(&s, (i * 40 + j) as u64, k), &p);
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
}
