//! Impacts of the bench point for instruction counting:
//! `valgrind --tool=callgrind target/release/examples/count_evals [sine|parabolic] [N]`.
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};

fn run<S: Solver>(s: S, n: u64) {
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let mut b = Bouncer::new(s, 0.8, st);
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        if let Some(shallowbox::map::Event::Impact { u_out, .. }) = b.next_impact() {
            acc += u_out;
        }
    }
    let el = t0.elapsed();
    println!("{n} impacts in {el:?} ({:.2} M/s), checksum {acc:.12e}", n as f64 / el.as_secs_f64() / 1e6);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("sine", |s| s.as_str());
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2_000_000);
    let col = Column::new(1.82, 1.0);
    match which {
        "parabolic" => run(ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.5), col), n),
        "parabolic02" => run(ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.2), col), n),
        _ => run(SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col), n),
    }
}
