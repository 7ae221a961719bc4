//! Impacts of the bench point for instruction counting and quick rates:
//! `valgrind --tool=callgrind target/release/examples/count_evals [sine|parabolic|parabolic02] [N]`;
//! `count_evals at A ZETA [N]`: the sine drive at (A, ζ) of the A–ζ maps (h = 1.8σ, ω = ζ/A).
//! Prints the rate, the time per impact and the periods a flight spans on average.
use shallowbox::impact::{Column, ParabolicSolver, SineSolver, Solver};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Sine};

fn run<S: Solver>(s: S, n: u64) {
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let mut b = Bouncer::new(s, 0.8, st);
    let t0 = std::time::Instant::now();
    let (mut acc, mut k, mut last) = (0.0, 0u64, 0i64);
    for _ in 0..n {
        if let Some(Event::Impact { u_out, t, .. }) = b.next_impact() {
            acc += u_out;
            k += 1;
            last = t.n;
        }
    }
    let el = t0.elapsed().as_secs_f64();
    println!(
        "{n} impacts in {el:.3} s ({:.2} M/s), {:.0} ns/impact, {:.2} periods/impact, checksum {acc:.12e}",
        n as f64 / el / 1e6,
        el * 1e9 / n as f64,
        last as f64 / k.max(1) as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("sine", |s| s.as_str());
    let num = |k: usize| args.get(k).and_then(|s| s.parse::<f64>().ok());
    let n = |k: usize| num(k).map_or(2_000_000, |x| x as u64);
    let col = Column::new(1.82, 1.0);
    match which {
        "parabolic" => run(ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.5), col), n(2)),
        "parabolic02" => run(ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.2), col), n(2)),
        "sine" => run(SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col), n(2)),
        "at" => match (num(2), num(3)) {
            (Some(amp), Some(zeta)) if amp > 0.0 && zeta > 0.0 => {
                run(SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0)), n(4))
            }
            _ => {
                eprintln!("usage: count_evals at A ZETA [N] (A > 0, ζ > 0)");
                std::process::exit(2);
            }
        },
        other => {
            eprintln!("unknown case {other}: one of sine, parabolic, parabolic02, at A ZETA");
            std::process::exit(2);
        }
    }
}
