//! Cost per impact of one sine run at (A, ζ), h = 1.8σ, r_n = 0.8, from rest at mid-gap, and
//! the periods a flight spans: `band_one A ZETA N` (N impacts; callgrind counts it too).
use shallowbox::impact::{Column, SineSolver, Solver};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    let [amp, zeta, n] = a[..] else {
        eprintln!("usage: band_one A ZETA N (A > 0, ζ > 0, N impacts)");
        std::process::exit(2);
    };
    let n = n as u64;
    let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
    let st = s.state_at(PhaseTime::ZERO, 0.0, 0.3);
    let mut b = Bouncer::new(s, 0.8, st);
    let t0 = std::time::Instant::now();
    let (mut acc, mut k) = (0.0, 0u64);
    let mut periods = 0i64;
    let mut last_n = 0i64;
    for _ in 0..n {
        match b.next_impact() {
            Some(shallowbox::map::Event::Impact { u_out, t, .. }) => {
                acc += u_out;
                k += 1;
                periods += t.n - last_n;
                last_n = t.n;
            }
            Some(_) => {}
            None => break,
        }
    }
    let el = t0.elapsed();
    println!(
        "{k} impacts in {el:?} ({:.0} ns/impact), {:.2} periods/impact, checksum {acc:.6e}",
        el.as_secs_f64() * 1e9 / k as f64,
        periods as f64 / k as f64
    );
}
