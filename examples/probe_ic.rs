use shallowbox::impact::{Column, SineSolver};
use shallowbox::map::classify::{classify_from, initial_state, ClassifyParams};
use shallowbox::wall::Sine;
fn main() {
    let s = SineSolver::new(Sine { amp: 0.0564, omega: 8.0 }, Column::new(1.8, 0.0));
    let p = ClassifyParams::default();
    for scale in [1u64, 2, 4, 16] {
        let q = ClassifyParams {
            warmup: p.warmup * scale,
            early_probe: p.early_probe * scale,
            probe: p.probe * scale,
            cap: p.cap * scale,
            ..p
        };
        let r: Vec<String> = (0..8)
            .map(|k| {
                let o = classify_from(&s, 0.8, initial_state(&s, 7, k), &q);
                format!("{}@{}:{:.3}", o.regime.name(), o.impacts, o.lyapunov.unwrap_or(f64::NAN))
            })
            .collect();
        println!("{scale}x: {}", r.join(" "));
    }
}
