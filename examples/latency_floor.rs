//! What one core allows one trajectory at the parabolic bench point (A = 0.3σ, ω̃ = 8, β = ½,
//! r_n = 0.8, h = 1.82σ): each impact's time depends on the one before, so the rate of a single
//! trajectory is bounded by the latency of its chain of dependent operations, not by the
//! instruction count.
//!
//! 1. The latency of the operations on that chain, from loops of dependent operations.
//! 2. A bare bouncer: the same walls, and per arc only the wall-frame gap's quadratic root
//!    (`first_wall_contact`, as the solver takes it) and the wall rule u_out = −r_n·u_in, with no
//!    horizon, clock, cache, sticking, wall velocity or event. It is checked against the
//!    solver's impacts (the same sides, times to 1e-9 of a period) before it is timed.
//! 3. The solver's flight alone, with the wall rule: what the EDMD and the bounce map share.
//! 4. The solver through `Bouncer`, as `count_evals parabolic` and the maps run it.
//!
//! Rates 2–4 are timed in turn, fifteen rounds, and the fastest and median rounds printed (on a
//! shared machine the fastest is the least disturbed). `cargo run --release --example
//! latency_floor`; `latency_floor count bare|flight|bouncer N` runs one loop alone, for
//! instruction counts under callgrind.
use shallowbox::impact::quadratic::first_wall_contact;
use shallowbox::impact::{Column, Flight, ParabolicSolver, Solver, VState};
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, WallMotion};
use std::hint::black_box;
use std::time::Instant;

const RN: f64 = 0.8;

/// Nanoseconds per step of `n` steps of `f`, each fed the result of the one before.
fn chain(n: u64, x0: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut x = black_box(x0);
    let t0 = Instant::now();
    for _ in 0..n {
        x = f(x);
    }
    let el = t0.elapsed().as_secs_f64();
    black_box(x);
    el * 1e9 / n as f64
}

/// The bare bouncer: arc `k`, phase `tau` within the period, wall-frame height and velocity.
struct Bare {
    bounds: [f64; 5],
    /// y″ = −g − Aα″ on each arc
    rel: [f64; 4],
    d: f64,
    k: usize,
    n: i64,
    tau: f64,
    y: f64,
    u: f64,
}

impl Bare {
    fn new(w: &Parabolic, col: &Column) -> Self {
        let rel = std::array::from_fn(|k| -col.g - w.arc_accel(k));
        Bare { bounds: *w.bounds(), rel, d: col.d, k: 0, n: 0, tau: 0.0, y: col.d - w.offset(0.0), u: 0.0 }
    }

    /// The next impact: its side and phase time.
    #[inline(always)]
    fn next(&mut self) -> (Side, i64, f64) {
        loop {
            let a = self.rel[self.k];
            let s_max = self.bounds[self.k + 1] - self.tau;
            if let Some((s, side)) = first_wall_contact(self.y, self.u, a, self.d, s_max) {
                self.tau += s;
                self.y = if side == Side::Bottom { -self.d } else { self.d };
                self.u = -RN * (self.u + a * s);
                return (side, self.n, self.tau);
            }
            self.y = (self.y + s_max * (self.u + 0.5 * a * s_max)).clamp(-self.d, self.d);
            self.u += a * s_max;
            self.k += 1;
            if self.k == 4 {
                self.k = 0;
                self.n += 1;
            }
            self.tau = self.bounds[self.k];
        }
    }
}

/// `m` impacts of the bare bouncer; returns a checksum.
fn run_bare(wall: &Parabolic, col: &Column, m: u64) -> f64 {
    let mut bare = Bare::new(wall, col);
    let mut acc = 0.0;
    for _ in 0..m {
        acc += bare.next().2;
    }
    acc
}

/// `m` impacts of the solver's flight with the wall rule and nothing else.
fn run_flight(solver: &ParabolicSolver, start: VState, window: f64, m: u64) -> f64 {
    let (mut st, mut acc, mut k) = (start, 0.0, 0);
    while k < m {
        if let Flight::Impact { u_in, .. } = solver.flight(&mut st, window) {
            st.u = -RN * u_in;
            acc += st.t.tau;
            k += 1;
        }
    }
    acc
}

/// `m` impacts through `Bouncer`, as the maps take them.
fn run_bouncer(solver: &ParabolicSolver, start: VState, m: u64) -> f64 {
    let mut b = Bouncer::new(solver.clone(), RN, start);
    let mut acc = 0.0;
    for _ in 0..m {
        if let Some(Event::Impact { u_out, .. }) = b.next_impact() {
            acc += u_out;
        }
    }
    acc
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let col = Column::new(1.82, 1.0);
    let wall = Parabolic::new(0.3, 8.0, 0.5);
    let solver = ParabolicSolver::new(wall, col);
    // start at rest on the lid's height at τ = 0, as the bare bouncer does
    let start = solver.state_at(PhaseTime::ZERO, col.d, wall.velocity(0.0));
    let period = wall.period();
    // the window Bouncer searches a flight in: a period, or one free fall across the gap
    let window = period.max((4.0 * col.d / col.g).sqrt());
    // `latency_floor count bare|flight|bouncer N`: one loop alone, for instruction counts
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("count") {
        let m = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
        let acc = match args.get(2).map(String::as_str) {
            Some("bare") => run_bare(&wall, &col, m),
            Some("flight") => run_flight(&solver, start, window, m),
            Some("bouncer") => run_bouncer(&solver, start, m),
            _ => {
                eprintln!("usage: latency_floor [count bare|flight|bouncer N]");
                std::process::exit(2);
            }
        };
        println!("{m} impacts, checksum {acc:.12e}");
        return;
    }

    let n = 200_000_000;
    let ns = |f: &dyn Fn(f64) -> f64| chain(n / 4, 1.5, f);
    let add = ns(&|x| x + 1e-300);
    let mul = ns(&|x| x * 1.000_000_000_1);
    let sqrt = ns(&|x| (x + 2.25).sqrt());
    let div = ns(&|x| 1.0 / (x + 0.5));
    println!("latency (ns): add {add:.3}, mul {mul:.3}, add + sqrt {sqrt:.3}, add + div {div:.3}");

    // the bare bouncer makes the solver's impacts
    let (mut bare, mut b) = (Bare::new(&wall, &col), Bouncer::new(solver.clone(), RN, start));
    let mut compared = 0;
    while compared < 2000 {
        let Some(Event::Impact { side, t, .. }) = b.next_impact() else {
            panic!("the solver's trajectory stuck or went idle at the bench point");
        };
        let (s2, n2, tau2) = bare.next();
        let dt = (t.n - n2) as f64 * period + (t.tau - tau2);
        assert!(side == s2 && dt.abs() < 1e-9 * period, "impact {compared}: {side:?} {t:?} against {s2:?} {n2} {tau2}");
        compared += 1;
    }
    println!("bare bouncer = solver over the first {compared} impacts (sides, times to 1e-9 T)");

    let m = 2_000_000u64;
    let mut rates = [Vec::new(), Vec::new(), Vec::new()];
    let rate = |f: &dyn Fn() -> f64| {
        let t0 = Instant::now();
        black_box(f());
        m as f64 / t0.elapsed().as_secs_f64() / 1e6
    };
    for _ in 0..15 {
        rates[0].push(rate(&|| run_bare(&wall, &col, m)));
        rates[1].push(rate(&|| run_flight(&solver, start, window, m)));
        rates[2].push(rate(&|| run_bouncer(&solver, start, m)));
    }
    let best: Vec<f64> = rates.iter().map(|r| r.iter().copied().fold(0.0, f64::max)).collect();
    for (name, (r, b)) in
        ["bare bouncer", "the solver's flight", "through Bouncer"].iter().zip(rates.into_iter().zip(&best))
    {
        println!("{name}: fastest {b:.2} M/s ({:.1} ns per impact), median {:.2} M/s", 1e3 / b, median(r));
    }
    println!(
        "fastest rounds against the bare bouncer: flight {:.2}, through Bouncer {:.2}; at an add's 3 cycles the bare bouncer takes {:.0} cycles per impact",
        best[1] / best[0],
        best[2] / best[0],
        3.0 * 1e3 / best[0] / add
    );
}
