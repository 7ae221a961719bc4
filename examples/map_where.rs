//! Where a sine A–ζ map spends its time: CPU time per pixel over a coarse grid.
use shallowbox::impact::{Column, SineSolver};
use shallowbox::map::classify::{classify_point, ClassifyParams};
use shallowbox::wall::Sine;
fn main() {
    let p = ClassifyParams::default();
    let n = 40;
    let mut rows = vec![];
    let mut tot = 0.0;
    for i in 0..n {
        for j in 0..n {
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
            let t0 = std::time::Instant::now();
            let a = classify_point(&s, 0.8, 4, (i * n + j) as u64, &p);
            let dt = t0.elapsed().as_secs_f64();
            tot += dt;
            rows.push((dt, amp, zeta, format!("{:?}", a.iter().map(|x| x.regime).collect::<Vec<_>>())));
        }
    }
    // by A band
    for b in 0..10 {
        let s: f64 = rows.iter().filter(|r| ((r.1 / 0.05) as usize) == b).map(|r| r.0).sum();
        println!("A in [{:.2},{:.2}): {:.1}%", b as f64 * 0.05, (b + 1) as f64 * 0.05, 100.0 * s / tot);
    }
    for b in 0..9 {
        let s: f64 = rows.iter().filter(|r| (((r.2 - 0.5) / 0.5) as usize) == b).map(|r| r.0).sum();
        println!("zeta in [{:.1},{:.1}): {:.1}%", 0.5 + b as f64 * 0.5, 1.0 + b as f64 * 0.5, 100.0 * s / tot);
    }
    rows.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    println!("total {tot:.3} s; costliest:");
    for r in rows.iter().take(12) {
        println!("{:.2} ms A={:.4} zeta={:.3} {}", r.0 * 1e3, r.1, r.2, r.3);
    }
}
