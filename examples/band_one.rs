//! Instructions per impact of single sine runs at one (A, ζ): `band_one A ZETA N`.
use shallowbox::impact::{Column, SineSolver, Solver};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (amp, zeta, n) = (a[0], a[1], a[2] as u64);
    let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.3);
    let mut b = Bouncer::new(s, 0.8, st);
    let t0 = std::time::Instant::now();
    let (mut acc, mut k) = (0.0, 0u64);
    let mut periods = 0i64;
    let mut last_n = 0i64;
    for _ in 0..n {
        match b.next_impact() {
            Some(shallowbox::map::Event::Impact { u_out, t, .. }) => { acc += u_out; k += 1; periods += t.n - last_n; last_n = t.n; }
            Some(_) => {}
            None => break,
        }
    }
    let el = t0.elapsed();
    println!("{k} impacts in {el:?} ({:.0} ns/impact), {:.2} periods/impact, checksum {acc:.6e}", el.as_secs_f64() * 1e9 / k as f64, periods as f64 / k as f64);
}
