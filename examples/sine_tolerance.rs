//! Speed against error of the sine solver (README table): the tolerance of the last,
//! unevaluated step swept, each flight compared with the tolerance-free solver from the same
//! state.
//! `cargo run --release --example sine_tolerance`
use shallowbox::impact::{Column, Flight, SineSolver, Solver, VState};
use shallowbox::map::Bouncer;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Sine;
use std::time::Instant;

fn main() {
    let col = Column::new(1.82, 1.0);
    let base = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col);
    // states along a chaotic-free but irregular run: the transient from rest plus a chaotic point
    let mut states: Vec<VState> = Vec::new();
    for (amp, omega) in [(0.3, 8.0), (0.02, 25.0), (0.45, 8.0)] {
        let s = SineSolver::new(Sine { amp, omega }, col).with_tol(0.0);
        let mut b = Bouncer::new(s.clone(), 0.8, s.state_at(PhaseTime::ZERO, 0.0, 0.0));
        for _ in 0..20_000 {
            if b.next_impact().is_none() {
                break;
            }
            states.push(b.state);
        }
    }
    let _ = base;
    println!("| tolerance | max rel. error of impact time | max error of u_in (√(gσ)) | max rel. error of u_in | impacts/s (one core) |");
    println!("|---|---|---|---|---|");
    for acc in [1e-4, 1e-7, 1e-10, 1e-13, shallowbox::impact::sine::DEFAULT_TOL, 0.0] {
        let (mut et, mut eu, mut eur) = (0.0f64, 0.0f64, 0.0f64);
        let mut k = 0;
        for (amp, omega, n) in [(0.3, 8.0, 20_000usize), (0.02, 25.0, 20_000), (0.45, 8.0, 20_000)] {
            let r = SineSolver::new(Sine { amp, omega }, col).with_tol(0.0);
            let f = SineSolver::new(Sine { amp, omega }, col).with_tol(acc);
            for st in states[k..(k + n).min(states.len())].iter() {
                let (mut a, mut b) = (*st, *st);
                let fa = r.flight(&mut a, 10.0);
                let fb = f.flight(&mut b, 10.0);
                let u_in = |f: Flight| match f {
                    Flight::Impact { u_in, .. } | Flight::Unconverged { u_in, .. } => Some(u_in),
                    Flight::Horizon => None,
                };
                if let (Some(ua), Some(ub)) = (u_in(fa), u_in(fb)) {
                    let ta = a.t.since(&st.t, r.period());
                    let tb = b.t.since(&st.t, r.period());
                    et = et.max((ta - tb).abs() / ta);
                    eu = eu.max((ua - ub).abs());
                    // the tolerance is relative to the impact speed
                    eur = eur.max((ua - ub).abs() / ua.abs());
                }
            }
            k += n;
        }
        // speed: the bench setting (A = 0.3, ω = 8, r_n = 0.8, h = 1.82), median of 5
        let s = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, col).with_tol(acc);
        let mut rates = Vec::new();
        for _ in 0..5 {
            let mut b = Bouncer::new(s.clone(), 0.8, s.state_at(PhaseTime::ZERO, 0.0, 0.0));
            let t0 = Instant::now();
            for _ in 0..1_000_000 {
                b.next_impact();
            }
            rates.push(1e6 / t0.elapsed().as_secs_f64());
        }
        rates.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let label = if acc == 0.0 {
            "0 (reference)".to_string()
        } else if acc == shallowbox::impact::sine::DEFAULT_TOL {
            "ε/2 (default)".to_string()
        } else {
            format!("{acc:e}")
        };
        println!("| {label} | {et:.1e} | {eu:.1e} | {eur:.1e} | {:.2} M |", rates[2] / 1e6);
    }
}
