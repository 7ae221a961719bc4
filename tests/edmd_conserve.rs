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
         riding pairs {}, settled {}, tc {}, max overlap {:.1e}",
        d.events,
        d.t_end,
        d.drift[0],
        d.drift[1],
        d.scale,
        d.counts.pair_pressed,
        d.counts.wedge,
        d.counts.pair_riding,
        d.counts.wall_settle,
        d.counts.pair_tc,
        d.counts.max_overlap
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
    for (profile, extra) in [("sine", ""), ("parabolic", ""), ("sine", "press_speed = 0.0\n")] {
        let label = format!("{profile} {}", extra.trim());
        let d = run(&layer(800, profile, extra), 1_000_000);
        check(&label, &d, 1_000_000);
        if extra.is_empty() {
            assert!(d.counts.pair_pressed > 0 && d.counts.wedge > 0, "{label}: the valve or the wedge never fired");
        } else {
            // the valve off: enduring contacts, and the valve's kicks only in contact networks
            assert!(d.counts.lean > 1000 && d.counts.lean_network > 0, "{label}: {:?}", d.counts);
            assert_eq!(d.counts.pair_pressed, d.counts.lean_network, "{label}");
        }
        // a grain freed on a wall by a collision once landed a rounding error outside the gap,
        // its flight ended at once and a riding neighbour was passed through (overlap 9e-4)
        assert!(d.counts.max_overlap < 1e-10, "{label}: overlap {}", d.counts.max_overlap);
    }
}

/// Momentum, angular momentum (about the origin, I = 1/10) of grains at `t`, and their kinetic
/// energy in the walls' frame (where a riding grain is at rest vertically: the walls do no work
/// there; for a free pair the frame makes no difference to an energy change).
fn pair_laws<S: Solver>(sys: &System<S>, k: &[usize], t: PhaseTime) -> ([f64; 3], [f64; 3], f64) {
    let mut p = [0.0; 3];
    let mut l = [0.0; 3];
    let mut e = 0.0;
    // the second grain's image nearest to the first (the pair may straddle a periodic seam)
    let (r0, _) = sys.pos_at(k[0], t);
    for &i in k {
        let (mut r, v) = sys.pos_at(i, t);
        let (lx, ly) = (sys.cfg.lx, sys.cfg.ly);
        r[0] -= lx * ((r[0] - r0[0]) / lx).round();
        r[1] -= ly * ((r[1] - r0[1]) / ly).round();
        let w = sys.grains[i].w;
        for a in 0..3 {
            p[a] += v[a];
        }
        l[0] += r[1] * v[2] - r[2] * v[1] + 0.1 * w[0];
        l[1] += r[2] * v[0] - r[0] * v[2] + 0.1 * w[1];
        l[2] += r[0] * v[1] - r[1] * v[0] + 0.1 * w[2];
        let u = v[2] - sys.solver.wall_velocity(t.tau);
        e += 0.5 * (v[0] * v[0] + v[1] * v[1] + u * u) + 0.05 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    }
    (p, l, e)
}

#[test]
fn every_pair_event_in_a_dense_layer_keeps_its_conservation_laws() {
    for profile in ["sine", "parabolic"] {
        every_pair_event_in_a_dense_layer_keeps_its_conservation_laws_in(profile);
    }
}

fn every_pair_event_in_a_dense_layer_keeps_its_conservation_laws_in(profile: &str) {
    use shallowbox::edmd::state::Mode;
    let sc = Scene::from_toml(&layer(800, profile, ""), "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        let (mut free_pairs, mut riding, mut pressed, mut wedged, mut tc_pairs) = (0u64, 0u64, 0u64, 0u64, 0u64);
        for _ in 0..1_000_000 {
            let Some((i, j, t)) = sys.next_pair() else {
                assert!(sys.step(end));
                continue;
            };
            let modes = [sys.grains[i].mode, sys.grains[j].mode];
            let before = pair_laws(&sys, &[i, j], t);
            let (ri, vi) = sys.pos_at(i, t);
            let (rj, vj) = sys.pos_at(j, t);
            let spins = [sys.grains[i].w, sys.grains[j].w];
            let c0 = sys.counts;
            assert!(sys.step(end));
            let after = pair_laws(&sys, &[i, j], t);
            let (vi2, vj2) = (sys.pos_at(i, t).1, sys.pos_at(j, t).1);
            let c = sys.counts;
            let scale = 1e-12 * (1.0 + before.2);
            // the contact normal from j to i (nearest image across the periodic seams)
            let mut dr = [ri[0] - rj[0], ri[1] - rj[1], ri[2] - rj[2]];
            dr[0] -= sys.cfg.lx * (dr[0] / sys.cfg.lx).round();
            dr[1] -= sys.cfg.ly * (dr[1] / sys.cfg.ly).round();
            let dist = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
            let n = dr.map(|x| x / dist);
            let dot = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| (0..3).map(|k| (a[k] - b[k]) * c[k]).sum::<f64>();
            let tc = c.pair_tc > c0.pair_tc;
            if tc {
                tc_pairs += 1;
                // the TC model: elastic and smooth, so the energy is kept and the spins stay
                assert!((after.2 - before.2).abs() <= scale, "TC collision: energy {} → {}", before.2, after.2);
                assert!([sys.grains[i].w, sys.grains[j].w] == spins, "TC collision changed a spin");
            }
            let both_free = modes == [Mode::Free, Mode::Free];
            // horizontal momentum always (walls are smooth here); all of it for two free grains
            let axes = if both_free { 3 } else { 2 };
            for a in 0..axes {
                assert!((after.0[a] - before.0[a]).abs() < scale, "momentum {a}: {:?} → {:?} {modes:?}", before.0, after.0);
            }
            if c.pair_pressed > c0.pair_pressed {
                // the valve sets the normal separation speed to v_p = press_speed·√(|y″|/g)
                // (at least press_speed) from below it: it may add energy, at most ½ v_p²
                pressed += 1;
                let y2 = sys.solver.rel_accel(sys.solver.piece_of(t.tau), t.tau).abs();
                let vp2 = sys.cfg.press_speed.powi(2) * y2.max(1.0);
                assert!(after.2 <= before.2 + 0.5 * vp2 + scale, "valve energy {} → {}", before.2, after.2);
                if c.wedge > c0.wedge {
                    wedged += 1;
                    assert!(after.2 <= before.2 + scale, "wedge raised the energy");
                } else {
                    // exactly v_p along the normal from the riding grain to the free one,
                    // (v_f − v_r)·n_rf = (v_i − v_j)·n whichever is which; the riding one's wall
                    // takes the vertical part (its v_z unchanged)
                    let (vr, vr2) = if modes[0] == Mode::Free { (vj, vj2) } else { (vi, vi2) };
                    let wn = dot(vi2, vj2, n);
                    let vp = vp2.sqrt();
                    assert!((wn - vp).abs() <= 1e-12 * (1.0 + vp + before.2.sqrt()), "valve: separation {wn} against v_p {vp}");
                    assert!(vr2[2] == vr[2], "valve: the riding grain's v_z changed");
                }
                continue;
            }
            // no valve: the energy never rises
            assert!(after.2 <= before.2 + scale, "energy {} → {} {modes:?}", before.2, after.2);
            if both_free {
                free_pairs += 1;
                for a in 0..3 {
                    assert!((after.1[a] - before.1[a]).abs() < scale * 100.0, "angular momentum {a}: {:?} → {:?}", before.1, after.1);
                }
            } else if c.pair_riding > c0.pair_riding {
                riding += 1;
                // in the plane, frictionless: the normal relative speed w = Δv_h·n reverses to
                // −e w (e = r(|w|), 1 under the TC model); vertical velocities and spins stay
                let nh = [n[0], n[1], 0.0];
                let (w, w2) = (dot(vi, vj, nh), dot(vi2, vj2, nh));
                let e = if tc { 1.0 } else { sys.cfg.gg.at_speed(-w, sys.cfg.v0).rn };
                assert!((w2 + e * w).abs() <= 1e-12 * (1.0 + w.abs()), "riding pair: w {w} → {w2}, e = {e}");
                assert!(vi2[2] == vi[2] && vj2[2] == vj[2], "riding pair: a vertical velocity changed");
                assert!([sys.grains[i].w, sys.grains[j].w] == spins, "riding pair: a spin changed");
            }
        }
        println!("checked {free_pairs} free pairs, {riding} riding pairs, {pressed} pressed ({wedged} wedged), {tc_pairs} under the TC model");
        assert!(free_pairs > 1000 && riding > 100 && pressed > 100 && tc_pairs > 100);
    })
}

/// Riding freezes a grain's horizontal velocity and spin: from the wall impact that put it on
/// its wall (the chatter's friction applied impact by impact up to there, none after) to its
/// next own event (a release, a crossing, a collision), they are the impact's outcome bit for
/// bit, unless a collision with another grain acted on it in between. Checked on every landing
/// of the dense layer over 10⁶ events.
#[test]
fn a_riding_grain_keeps_its_landing_velocity_and_spin() {
    for profile in ["sine", "parabolic"] {
        a_riding_grain_keeps_its_landing_velocity_and_spin_in(profile);
    }
}

fn a_riding_grain_keeps_its_landing_velocity_and_spin_in(profile: &str) {
    use shallowbox::edmd::state::Mode;
    let sc = Scene::from_toml(&layer(800, profile, ""), "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        sys.wall_log = Some(Vec::new());
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        let mut landed: Vec<Option<([f64; 2], [f64; 3])>> = vec![None; sys.n()];
        let (mut checked, mut landings) = (0u64, 0u64);
        for _ in 0..1_000_000 {
            let i = sys.queue.peek().0 as usize;
            if let (Some((vh, w)), Mode::Ride(_)) = (landed[i], sys.grains[i].mode) {
                let g = &sys.grains[i];
                assert!([g.v[0], g.v[1]] == vh && g.w == w, "grain {i} rides with v {:?}, w {:?}; it landed with {vh:?}, {w:?}", g.v, g.w);
                checked += 1;
            }
            let pair = sys.next_pair();
            assert!(sys.step(end));
            if let Some((a, b, _)) = pair {
                landed[a] = None;
                landed[b] = None;
            }
            for h in sys.wall_log.as_mut().unwrap().drain(..) {
                let k = h.grain as usize;
                let rides = matches!(sys.grains[k].mode, Mode::Ride(_));
                landings += rides as u64;
                landed[k] = rides.then_some((h.vh_out, h.w_out));
            }
        }
        println!("{landings} landings, {checked} events of riding grains checked");
        assert!(landings > 1000 && checked > 1000, "{landings} landings, {checked} checked");
    })
}

/// Without the TC model (t_c = 0, no r(v_n)) three free grains at r_n = 0.5 collapse
/// inelastically in free flight: their collisions accumulate at one instant, which no event rule
/// can pass. The run must stop and say so, naming the grains and the event kinds, instead of
/// spinning.
#[test]
fn a_run_whose_time_stops_advancing_stops_and_names_the_grains() {
    let text = layer(800, "sine", "tc = 0.0\n").replace("tc = 1e-5\n", "");
    let sc = Scene::from_toml(&text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime { n: 100, tau: 0.0 };
        match sys.run_checked(end, 5_000_000) {
            Ok(k) => panic!("{k} events to t = {} T without a stall", sys.now.periods(period)),
            Err(stall) => {
                let msg = stall.describe(period);
                println!("{msg}");
                assert!(stall.t.periods(period) < 1.0);
                assert!(!stall.grains.is_empty() && stall.counts.events == 10_000, "{msg}");
                assert!(msg.contains("simulated time stopped advancing") && msg.contains("grains: "), "{msg}");
                // the report names the contacts: free grains touching, in collisions, or in
                // grazes once the collapse has brought their normal speeds down to round-off
                let collisions = stall.counts.pair > 0 && msg.contains("pair collisions");
                let grazes = stall.counts.pair_graze > 0 && msg.contains("grazes");
                assert!(collisions || grazes, "{msg}");
                assert!(!stall.contacts.is_empty() && msg.contains("touching: "), "{msg}");
                use shallowbox::edmd::state::Mode;
                assert!(stall.contacts.iter().all(|c| c.modes == [Mode::Free, Mode::Free]), "{msg}");
                // at most 5·10⁶ events, and the stall is caught within two checks of it
                assert!(sys.counts.events <= 5_000_000 + 10_000, "{} events", sys.counts.events);
            }
        }
    })
}

/// Static walls (sine with A = 0), no gravity, h = 1.8σ, a 10σ × 10σ box, smooth grains
/// (r_n = 0.5) and smooth walls of restitution `wall_rn`: the solver and constants.
fn static_box(
    tc: f64,
    tc_walls: bool,
    v0: f64,
    wall_rn: f64,
) -> (shallowbox::impact::SineSolver, shallowbox::edmd::Config) {
    use shallowbox::edmd::Config;
    use shallowbox::impact::{Column, SineSolver};
    use shallowbox::kernel::Material;
    use shallowbox::wall::Sine;
    let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(1.8, 0.0));
    let cfg = Config {
        lx: 10.0,
        ly: 10.0,
        horizon: s.period(),
        tc,
        tc_walls,
        v0,
        chatter_window: 1e-9,
        press_speed: 0.01,
        settle_speed: 0.01,
        gg: Material::smooth(0.5),
        gw: Material::smooth(wall_rn),
    };
    (s, cfg)
}

/// Two grains between static walls without gravity: grain 0 bounces off the floor at s = 0.001
/// and meets grain 1 (at rest) at s ≈ 0.02. Returns (TC-elastic collisions, pair collisions,
/// normal relative speed after / before, approach speed).
fn floor_then_pair(tc: f64, tc_walls: bool, v0: f64) -> (u64, u64, f64, f64) {
    let (s, cfg) = static_box(tc, tc_walls, v0, 1.0);
    let r = [[2.0, 5.0, -0.399], [3.01, 5.0, -0.39]];
    let v = [[0.5, 0.0, -1.0], [0.0, 0.0, 0.0]];
    let w = [[0.0; 3]; 2];
    let mut sys = System::new(s, cfg, &r, &v, &w);
    let mut rel = (0.0, 0.0);
    let end = PhaseTime { n: 0, tau: 0.05 };
    while sys.counts.pair == 0 {
        // the approach speed at the next event's instant (the collision, on the last pass)
        let t = sys.queue.peek().1.time();
        let (r0, v0) = sys.pos_at(0, t);
        let (r1, v1) = sys.pos_at(1, t);
        let n = [r0[0] - r1[0], r0[1] - r1[1], r0[2] - r1[2]];
        rel.0 = (0..3).map(|a| (v0[a] - v1[a]) * n[a]).sum::<f64>();
        assert!(sys.step(end), "no collision");
    }
    let (r0, v0) = sys.pos_at(0, sys.now);
    let (r1, v1) = sys.pos_at(1, sys.now);
    let n = [r0[0] - r1[0], r0[1] - r1[1], r0[2] - r1[2]];
    rel.1 = (0..3).map(|a| (v0[a] - v1[a]) * n[a]).sum::<f64>();
    assert_eq!(sys.counts.wall_bottom, 1);
    (sys.counts.pair_tc, sys.counts.pair, -rel.1 / rel.0, -rel.0)
}

#[test]
fn tc_counts_wall_impacts_when_asked_and_slow_pairs_follow_the_restitution_law() {
    // TC with walls (Luding & McNamara): the pair collision 0.02 after a wall impact is elastic
    let (tc, pair, e, _) = floor_then_pair(0.1, true, 0.0);
    assert_eq!((tc, pair), (1, 1));
    approx::assert_relative_eq!(e, 1.0, max_relative = 1e-12);
    // only pair collisions count: inelastic
    let (tc, pair, e, _) = floor_then_pair(0.1, false, 0.0);
    assert_eq!((tc, pair), (0, 1));
    approx::assert_relative_eq!(e, 0.5, max_relative = 1e-12);
    // a window shorter than the delay: inelastic
    assert_eq!(floor_then_pair(0.005, true, 0.0).0, 0);
    // velocity-dependent restitution below v₀ = 2 (smooth grains: the normal rule alone)
    let (tc, pair, e, vn) = floor_then_pair(0.0, false, 2.0);
    assert_eq!((tc, pair), (0, 1));
    assert!(vn > 0.1 && vn < 2.0, "v_n = {vn}");
    approx::assert_relative_eq!(e, 1.0 - 0.5 * (vn / 2.0).powf(0.75), max_relative = 1e-12);
    // above v₀: the constant r_n
    approx::assert_relative_eq!(floor_then_pair(0.0, false, 0.9 * vn).2, 0.5, max_relative = 1e-12);
}

/// A slow wall impact of a grain in contact with others follows r(v_n), v_n its normal speed
/// against the wall (a sawtooth wall's included); a lone grain keeps the constant r_n of the
/// single-grain map.
#[test]
fn a_slow_wall_impact_follows_the_restitution_law() {
    use shallowbox::edmd::{Config, WallHit};
    use shallowbox::impact::{Column, SawtoothSolver};
    use shallowbox::wall::Sawtooth;
    // the first wall impact, before `until`, of one grain at mid-height falling at `vz`, in
    // contact or not
    fn first_hit<S: Solver>(s: S, cfg: Config, vz: f64, contact: bool, until: f64) -> WallHit {
        let mut sys = System::new(s, cfg, &[[5.0, 5.0, 0.0]], &[[0.0, 0.0, vz]], &[[0.0; 3]]);
        sys.wall_log = Some(Vec::new());
        sys.grains[0].contact = contact;
        sys.run_until(PhaseTime { n: 0, tau: until }, 100);
        sys.wall_log.as_ref().unwrap()[0]
    }
    let cases = [(2.0, true, 1.0 - 0.5 * 0.5f64.powf(0.75)), (2.0, false, 0.5), (0.0, true, 0.5), (0.5, true, 0.5)];
    for (v0, contact, want) in cases {
        let (s, cfg) = static_box(0.0, false, v0, 0.5);
        let hit = first_hit(s, cfg, -1.0, contact, 0.5);
        approx::assert_relative_eq!(hit.u_in, -1.0, max_relative = 1e-15);
        approx::assert_relative_eq!(hit.u_out, want, max_relative = 1e-14);
    }
    // sawtooth walls approach at V₀: the normal impact speed is |u_in − V₀|, here 1.5 for a grain
    // falling at 0.5 onto the floor rising at 1, so u_out = V₀ + r(1.5)·1.5 with r below v₀ = 2
    let (_, cfg) = static_box(0.0, false, 2.0, 0.5);
    let saw = SawtoothSolver::new(Sawtooth { v0: 1.0 }, Column::new(1.8, 0.0));
    let hit = first_hit(saw, cfg, -0.5, true, 1.0);
    approx::assert_relative_eq!(hit.u_in, -0.5, max_relative = 1e-15);
    let r = 1.0 - 0.5 * (1.5f64 / 2.0).powf(0.75);
    approx::assert_relative_eq!(hit.u_out, 1.0 + r * 1.5, max_relative = 1e-14);
}

/// Each valve switched off in turn, in the dense layers: the run advances through 10⁶ events.
/// With the pressed-contact valve off a free grain that the field presses into a riding one
/// leans on it (an enduring contact) instead of collapsing onto it.
#[test]
fn every_valve_set_to_zero_advances() {
    for (profile, extra) in [
        ("parabolic", "settle_speed = 0.0\n"),
        ("parabolic", "tc = 0.0\n"),
        ("parabolic", "tc = 0.0\nsettle_speed = 0.0\n"),
        ("parabolic", "press_speed = 0.0\n"),
        ("sine", "press_speed = 0.0\n"),
    ] {
        let text =
            layer(800, profile, extra).replace("tc = 1e-5\n", if extra.contains("tc =") { "" } else { "tc = 1e-5\n" });
        let sc = Scene::from_toml(&text, "test").unwrap();
        let st = start(&sc).unwrap();
        with_solver!(st.solver, s => {
            let period = s.period();
            let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            let r = sys.run_checked(PhaseTime { n: 1000, tau: 0.0 }, 1_000_000);
            let t = sys.now.periods(period);
            let c = sys.counts;
            println!(
                "{profile}, {}: {:?} at t = {t:.4} T; {} enduring contacts ({} shared), {} networks; max overlap {:.1e}",
                extra.trim().replace('\n', ", "),
                r.as_ref().map_err(|s| s.describe(period)),
                c.lean,
                c.lean_shared,
                c.lean_network,
                c.max_overlap
            );
            assert_eq!(r, Ok(1_000_000), "{profile} {extra}");
            // far from a stall (1e-9 T per 10⁶ events): with tc = 0 a dense layer costs
            // ~2600 events per grain per period, but it moves on
            assert!(t > 0.01, "{profile} {extra}: t = {t}");
            assert!(c.max_overlap < 1e-10, "{profile} {extra}: overlap {}", c.max_overlap);
            if extra.starts_with("press_speed") && profile == "sine" {
                assert!(c.lean > 1000 && c.lean_shared > 10 && c.pair_pressed == c.lean_network, "{c:?}");
            }
        })
    }
}

/// With the pressed-contact valve off, the events of enduring contacts in the dense sine layer:
/// each start (the rest of the collision series as one plastic impulse, and a wall's plastic
/// stop for a grain sliding into its own wall) conserves the pair's horizontal momentum and
/// does not raise its energy; each end of a track (let-go, renewal, or the grain reaching its
/// own wall) keeps the pair's positions and horizontal momentum, and its energy does not rise;
/// a kick in a contact network adds at most ½v_p² at `lean::NETWORK_PRESS`.
#[test]
fn every_event_of_an_enduring_contact_keeps_its_conservation_laws() {
    use shallowbox::edmd::lean::NETWORK_PRESS;
    use shallowbox::edmd::state::{Mode, Next, WallKind};
    let sc = Scene::from_toml(&layer(800, "sine", "press_speed = 0.0\n"), "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        let (mut starts, mut ends, mut networks) = (0u64, 0u64, 0u64);
        for _ in 0..400_000 {
            let (i, key) = sys.queue.peek();
            let i = i as usize;
            let t = key.time();
            let p = sys.preds[i];
            let pair = if let Some((i, j, t)) = sys.next_pair() {
                // the pair and the grains touching either (a contact starting here may take in
                // grains at rest on the rider: the laws hold for all of them together)
                let (ri, _) = sys.pos_at(i, t);
                let (rj, _) = sys.pos_at(j, t);
                let touching = |g: usize| {
                    let (rg, _) = sys.pos_at(g, t);
                    [ri, rj].iter().any(|r| {
                        let mut d = [rg[0] - r[0], rg[1] - r[1], rg[2] - r[2]];
                        d[0] -= sys.cfg.lx * (d[0] / sys.cfg.lx).round();
                        d[1] -= sys.cfg.ly * (d[1] / sys.cfg.ly).round();
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 1.01 * 1.01
                    })
                };
                Some([i, j].into_iter().chain((0..sys.n()).filter(|&g| g != i && g != j && touching(g))).collect::<Vec<usize>>())
            } else if let (Next::Wall, WallKind::LeanEnd, Mode::Lean(k)) = (p.next, p.wall_kind, sys.grains[i].mode) {
                let l = sys.leans[k as usize].as_ref().unwrap();
                Some(l.leaners().iter().map(|&f| f as usize).chain([l.st.r as usize]).collect())
            } else {
                None
            };
            let Some(k) = pair else {
                assert!(sys.step(end));
                continue;
            };
            let lean_end = p.next == Next::Wall;
            let before = pair_laws(&sys, &k, t);
            let pos: Vec<[f64; 3]> = k.iter().map(|&g| sys.pos_at(g, t).0).collect();
            let c0 = sys.counts;
            assert!(sys.step(end));
            let after = pair_laws(&sys, &k, t);
            let c = sys.counts;
            let scale = 1e-12 * (1.0 + before.2);
            for a in 0..2 {
                assert!((after.0[a] - before.0[a]).abs() < scale, "momentum {a}: {:?} → {:?}", before.0, after.0);
            }
            if c.lean_network > c0.lean_network {
                networks += 1;
                let y2 = sys.solver.rel_accel(sys.solver.piece_of(t.tau), t.tau).abs();
                let vp2 = NETWORK_PRESS.powi(2) * y2.max(1.0);
                assert!(after.2 <= before.2 + 0.5 * vp2 + scale, "network kick: {} → {}", before.2, after.2);
                continue;
            }
            assert!(after.2 <= before.2 + scale, "energy {} → {} (lean end: {lean_end})", before.2, after.2);
            if lean_end {
                ends += 1;
                for (g, r0) in k.iter().zip(&pos) {
                    let r1 = sys.pos_at(*g, t).0;
                    for a in 0..3 {
                        assert!((r1[a] - r0[a]).abs() < 1e-12, "grain {g} moved at the end of its contact: {r0:?} → {r1:?}");
                    }
                }
            } else if c.lean > c0.lean {
                starts += 1;
            }
        }
        println!(
            "checked {starts} enduring contacts started ({} with two or more grains on one rider), {ends} track ends, \
             {networks} network kicks",
            sys.counts.lean_shared
        );
        assert!(starts > 1000 && ends > 100 && networks > 10);
    })
}

/// A checkpoint taken while grains lean on riders stores each contact's start and integrates
/// its track again on loading: the resumed run is the unbroken one bit for bit.
#[test]
fn a_checkpoint_inside_enduring_contacts_resumes_bit_for_bit() {
    use shallowbox::edmd::checkpoint::{decode, encode, Dec, Enc};
    let text = layer(800, "sine", "press_speed = 0.0\n");
    let sc = Scene::from_toml(&text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        let mut a = System::new(s.clone(), st.cfg, &st.r, &st.v, &st.w);
        // on to an instant with enduring contacts in progress
        a.run_until(end, 100_000);
        while a.leans.iter().flatten().count() < 2 {
            a.run_until(end, 1);
        }
        let live = a.leans.iter().flatten().count();
        let mut e = Enc::default();
        encode(&a, &text, &mut e);
        let mut b = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        decode(&mut b, &mut Dec::new(&e.buf, "test"), |_| Ok(())).unwrap();
        assert_eq!(b.leans, a.leans);
        a.run_until(end, 200_000);
        b.run_until(end, 200_000);
        println!("{live} enduring contacts at the checkpoint; {} started in the next 2·10⁵ events", a.counts.lean);
        assert_eq!(a.now, b.now);
        assert_eq!(a.counts, b.counts);
        for (ga, gb) in a.grains.iter().zip(&b.grains) {
            assert!(ga == gb, "{ga:?} against {gb:?}");
        }
    })
}
