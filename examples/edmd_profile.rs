//! Fixed-work EDMD runs for instruction counts (callgrind) and quick timings: the scenes of
//! `benches/edmd.rs` (`benches/common`), warmed up the same way, then a fixed number of events in
//! `measured` (callgrind: `--collect-atstart=no --toggle-collect='*measured*'`).
//!
//! Usage: edmd_profile CASE [events] [repeats] (CASE: a key of `benches/common`, or `crystal0`, the
//! crystal with the enduring contacts of `press_speed = 0`): with repeats, each repeat runs
//! a clone of the warmed state (as the bench does) and the fastest is reported.
use shallowbox::edmd::{start, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

#[path = "../benches/common/mod.rs"]
mod common;

#[inline(never)]
fn measured<S: Solver>(sys: &mut System<S>, events: u64) -> u64 {
    let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
    sys.run_until(far, events)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map(String::as_str).unwrap_or("fig5");
    let events: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let repeats: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let Some((sc, warm)) = common::case(case) else {
        let keys: Vec<&str> = common::CASES.iter().map(|c| c.0).collect();
        panic!("unknown case {case}; one of {}", keys.join(", "))
    };
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        sys.run_until(PhaseTime { n: warm, tau: 0.0 }, u64::MAX);
        let warm_events = sys.counts.events;
        let c0 = sys.counts;
        let (mut k, mut dt, mut c) = (0, f64::INFINITY, c0);
        for _ in 0..repeats {
            let mut s = sys.clone();
            let t0 = std::time::Instant::now();
            k = measured(&mut s, events);
            dt = dt.min(t0.elapsed().as_secs_f64());
            c = s.counts;
        }
        println!(
            "{case}: warm {warm_events} events; {k} events in {dt:.3} s = {:.3} M/s; pair {} cross {} wall {} stale {} recheck {} horizon {} ride {}",
            k as f64 / dt / 1e6,
            c.pair - c0.pair,
            c.cross - c0.cross,
            c.wall_bottom + c.wall_top - c0.wall_bottom - c0.wall_top,
            c.stale - c0.stale,
            c.recheck - c0.recheck,
            c.horizon - c0.horizon,
            c.ride - c0.ride,
        );
    });
}
