//! Map convergence: share of pixels whose dominant regime is unchanged when the warm-up, probes,
//! cap and chaotic confirmation all double, the changes by kind, and the CPU time of each map.
//! `cargo run --release --example convergence -- [PROFILE…] [--confirm N]`, PROFILE one of sine,
//! 0.5, 0.9, 0.1 (default: all four), N the chaotic confirmation in impacts (default 0).
use rayon::prelude::*;
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::classify::{classify_point, ClassifyParams, Regime};
use shallowbox::seed::mix;
use shallowbox::wall::{Parabolic, Sine};

/// Dominant regimes of the 100 × 100 A–ζ map (4 initial conditions) and the map's CPU-seconds.
fn map<S: Solver, F: Fn(f64, f64) -> S + Sync>(make: &F, n: usize, p: &ClassifyParams) -> (Vec<Regime>, f64) {
    let cpu = cpu_seconds();
    let dom = (0..n * n)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let amp = 0.5 * (i as f64 + 0.5) / n as f64;
            let zeta = 0.5 + 4.5 * (j as f64 + 0.5) / n as f64;
            classify_point(&make(amp, zeta / amp), 0.8, 4, mix(1, k as u64), p)[0].regime
        })
        .collect();
    (dom, cpu_seconds() - cpu)
}

/// CPU time of this process (user + system), from /proc/self/stat.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn report<S: Solver, F: Fn(f64, f64) -> S + Sync>(name: &str, make: F, p: &ClassifyParams) {
    let n = 100;
    let (a, ta) = map(&make, n, p);
    let (b, tb) = map(&make, n, &p.doubled());
    let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
    let chaotic = a.iter().filter(|r| **r == Regime::Chaotic).count();
    println!(
        "{name}: {same}/{} pixels unchanged ({:.2}%); {chaotic} chaotic; map {ta:.1} CPU-s, doubled {tb:.1} CPU-s",
        n * n,
        100.0 * same as f64 / (n * n) as f64
    );
    // the changes by kind: a transient that ends within the longer budget shows as chaotic → a cycle
    let mut flips = std::collections::BTreeMap::new();
    for (x, y) in a.iter().zip(&b).filter(|(x, y)| x != y) {
        *flips.entry((x.name(), y.name())).or_insert(0) += 1;
    }
    let list: Vec<String> = flips.iter().map(|((x, y), k)| format!("{x} → {y}: {k}")).collect();
    if !list.is_empty() {
        println!("  changed: {}", list.join(", "));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let confirm = args.iter().position(|a| a == "--confirm").map_or(0, |i| args[i + 1].parse().unwrap());
    let p = ClassifyParams { confirm, ..Default::default() };
    let mut which: Vec<&str> =
        args.iter().map(|s| s.as_str()).filter(|a| ["sine", "0.5", "0.9", "0.1"].contains(a)).collect();
    if which.is_empty() {
        which = vec!["sine", "0.5", "0.9", "0.1"];
    }
    let col = Column::new(1.8, 1.0);
    println!("confirm = {confirm}");
    for w in which {
        if w == "sine" {
            report("sine", |a, om| SineSolver::new(Sine { amp: a, omega: om }, col), &p);
        } else {
            let beta: f64 = w.parse().unwrap();
            report(
                &format!("parabolic β = {beta}"),
                |a, om| ParabolicSolver::new(Parabolic::new(a, om, beta), col),
                &p,
            );
        }
    }
}
