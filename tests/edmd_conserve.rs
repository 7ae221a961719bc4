//! Conservation laws of the EDMD in dense driven layers, with every contact rule on. Smooth
//! walls take only vertical impulse and x, y are periodic, so the total horizontal momentum
//! is a constant of the motion: every pair rule (collisions, the TC model, the pressed-contact
//! valve, riding pairs, wedging, settling) must give each impulse its opposite.
use shallowbox::edmd::{start, Counts, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

/// N grains in the Fig. 5 box, smooth walls, strongly inelastic rough grains, Γ = 3.
fn layer(n: usize, profile: &str, run_extra: &str) -> String {
    let beta = if profile == "parabolic" { "beta = 0.2\n" } else { "" };
    format!(
        r#"
[box]
lx = 90.01
ly = 4.65
height = 1.8
[drive]
profile = "{profile}"
{beta}omega = 3.0
gamma = 3.0
[grains]
n = {n}
seed = 7
[grain_grain]
rn = 0.5
rt = 0.91
mu_s = 0.17
mu_d = 0.10
[grain_wall]
rn = 0.5
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 100.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-5
chatter_window = 1e-9
{run_extra}"#
    )
}

struct Drift {
    events: u64,
    t_end: f64,
    /// largest |P(t) − P(0)| over the run, per horizontal axis
    drift: [f64; 2],
    /// Σ|p| at the end (the scale of the drift)
    scale: f64,
    counts: Counts,
}

fn horizontal_momentum<S: Solver>(sys: &System<S>) -> ([f64; 2], f64) {
    let snap = sys.snapshot(sys.now);
    let mut p = [0.0; 2];
    let mut a = 0.0;
    for (_, v, _) in &snap {
        p[0] += v[0];
        p[1] += v[1];
        a += v[0].abs() + v[1].abs();
    }
    (p, a)
}

fn run(text: &str, events: u64) -> Drift {
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let (p0, _) = horizontal_momentum(&sys);
        let mut drift = [0.0f64; 2];
        let mut done = 0;
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        while done < events {
            let k = sys.run_until(end, 10_000);
            done += k;
            let (p, _) = horizontal_momentum(&sys);
            for a in 0..2 {
                drift[a] = drift[a].max((p[a] - p0[a]).abs());
            }
            if k == 0 {
                break;
            }
        }
        let (_, scale) = horizontal_momentum(&sys);
        Drift { events: done, t_end: sys.now.periods(period), drift, scale, counts: sys.counts }
    })
}

fn check(label: &str, d: &Drift, min_events: u64) {
    println!(
        "{label}: {} events to t = {:.3} T, drift {:.2e} {:.2e} of Σ|p| = {:.1}; pressed {}, wedged {}, \
         riding pairs {}, settled {}, tc {}",
        d.events,
        d.t_end,
        d.drift[0],
        d.drift[1],
        d.scale,
        d.counts.pair_pressed,
        d.counts.wedge,
        d.counts.pair_riding,
        d.counts.wall_settle,
        d.counts.pair_tc
    );
    assert!(d.events >= min_events, "{label}: only {} events", d.events);
    // round-off: ~10⁶ events each adding ε·|v| ≈ 1e-16·5 with random signs, summed over the
    // grains: far below 1e-9
    for a in 0..2 {
        assert!(d.drift[a] < 1e-9, "{label}: horizontal momentum drifts by {} (axis {a})", d.drift[a]);
    }
}

#[test]
fn horizontal_momentum_is_conserved_in_a_dense_layer_with_every_rule() {
    for profile in ["sine", "parabolic"] {
        let d = run(&layer(800, profile, ""), 1_000_000);
        check(profile, &d, 1_000_000);
        assert!(d.counts.pair_pressed > 0, "{profile}: the pressed-contact valve never fired");
    }
}
