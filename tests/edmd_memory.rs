//! Peak resident memory of the engine with 10⁵ grains (ignored by default; run with
//! `cargo test --release --test edmd_memory -- --ignored --nocapture`). Reads VmHWM from
//! /proc/self/status: the whole test process, engine and test harness together.
use shallowbox::edmd::{start, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

fn vm_hwm_kb() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

#[test]
#[ignore]
fn peak_memory_per_grain_1e5() {
    let base = vm_hwm_kb();
    let text = std::fs::read_to_string("maps/scene_square_1e5.toml").unwrap();
    let sc = Scene::from_toml(&text, "scene_square_1e5").unwrap();
    let n = sc.grains.n;
    let st = start(&sc).unwrap();
    let t0 = std::time::Instant::now();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let built = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        sys.run_until(PhaseTime { n: 1, tau: 0.0 }, u64::MAX);
        let ev = sys.counts.events;
        let secs = t1.elapsed().as_secs_f64();
        let snap = sys.snapshot(sys.now);
        let peak = vm_hwm_kb();
        println!(
            "N = {n}: init {built:.2} s; 1 period = {ev} events in {secs:.2} s ({:.2} M events/s); t = {:.3} T; \
             peak RSS {:.1} MB (baseline {:.1} MB): {:.0} bytes per grain incl. the initial arrays and one snapshot ({} grains)",
            ev as f64 / secs / 1e6,
            sys.now.periods(period),
            peak as f64 / 1024.0,
            base as f64 / 1024.0,
            (peak - base) as f64 * 1024.0 / n as f64,
            snap.len()
        );
        assert!(peak < 100 * 1024, "peak RSS {} kB", peak);
    });
}
