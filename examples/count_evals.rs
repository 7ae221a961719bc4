use shallowbox::impact::{Column, SineSolver, Solver};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;
fn main() {
    let s = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, Column::new(1.82, 1.0));
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
    let mut b = Bouncer::new(s, 0.8, st);
    let t0 = std::time::Instant::now();
    for _ in 0..2_000_000 {
        b.next_impact();
    }
    println!("{:?}", t0.elapsed());
}
