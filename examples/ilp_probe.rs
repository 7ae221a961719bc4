//! Whether the impact solvers leave room for instruction-level parallelism: two independent
//! trajectories at the bench point, one after the other and interleaved impact by impact in
//! one thread (best of five of each). `cargo run --release --example ilp_probe`
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};

fn rates<S: Solver + Clone>(name: &str, s: S, n: u64) {
    let starts = [s.state_at(PhaseTime::ZERO, 0.0, 0.0), s.state_at(PhaseTime::ZERO, 0.1, 0.2)];
    let (mut one_by_one, mut interleaved, mut acc) = (f64::INFINITY, f64::INFINITY, 0.0);
    let mut take = |b: &mut Bouncer<S>| {
        if let Some(Event::Impact { u_out, .. }) = b.next_impact() {
            acc += u_out;
        }
    };
    for _ in 0..5 {
        let mut b = starts.map(|st| Bouncer::new(s.clone(), 0.8, st));
        let t0 = std::time::Instant::now();
        for one in b.iter_mut() {
            for _ in 0..n {
                take(one);
            }
        }
        one_by_one = one_by_one.min(t0.elapsed().as_secs_f64());
        let mut b = starts.map(|st| Bouncer::new(s.clone(), 0.8, st));
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            take(&mut b[0]);
            take(&mut b[1]);
        }
        interleaved = interleaved.min(t0.elapsed().as_secs_f64());
    }
    let rate = |t: f64| 2.0 * n as f64 / t / 1e6;
    println!(
        "{name}: one after the other {:.2} M/s, interleaved {:.2} M/s (checksum {acc:.6e})",
        rate(one_by_one),
        rate(interleaved)
    );
}

fn main() {
    let col = Column::new(1.82, 1.0);
    rates("sine", SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col), 300_000);
    rates("parabolic", ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.5), col), 1_000_000);
}
