//! No hang and a bounded event rate: a dense, strongly inelastic, rough layer keeps advancing
//! in time (TC model); every wall motion at extreme asymmetry and large Γ runs 10⁶ events.
use shallowbox::edmd::{start, Scene, System};
use shallowbox::impact::Solver;
use shallowbox::time::PhaseTime;
use shallowbox::with_solver;

fn scene(profile: &str, drive: &str, n: usize, rn: f64, tc: f64) -> Scene {
    let text = format!(
        r#"
[box]
lx = 20.0
ly = 10.0
height = 1.8
[drive]
profile = "{profile}"
{drive}
[grains]
n = {n}
seed = 9
[grain_grain]
rn = {rn}
rt = 0.5
mu_s = 0.5
mu_d = 0.4
[grain_wall]
rn = {rn}
rt = 0.5
mu_s = 0.5
mu_d = 0.4
[run]
periods = 1.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = {tc}
chatter_window = 1e-9
"#
    );
    Scene::from_toml(&text, "test").unwrap()
}

struct Outcome {
    periods: f64,
    events: u64,
    pair: u64,
    tc: u64,
    overlap: f64,
}

fn run_events(sc: &Scene, events: u64) -> Outcome {
    let st = start(sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let far = PhaseTime { n: i64::MAX / 4, tau: 0.0 };
        sys.run_until(far, events);
        println!("{:?}", sys.counts);
        Outcome {
            periods: sys.now.periods(period),
            events: sys.counts.events,
            pair: sys.counts.pair,
            tc: sys.counts.pair_tc,
            overlap: sys.counts.max_overlap.max(sys.max_overlap_at(sys.now)),
        }
    })
}

#[test]
fn dense_strongly_inelastic_layer_keeps_advancing() {
    // r_n = 0.2, rough; 0.9 of a monolayer shaken at Γ = 2 (ω = 10): clusters that would
    // collapse inelastically without the TC model (t_c = 1e-4 T)
    let n = (0.9 * 1.054 * 200.0) as usize;
    let sc = scene("sine", "omega = 10.0\ngamma = 2.0", n, 0.2, 1e-4);
    let o = run_events(&sc, 2_000_000);
    println!(
        "{} events, {} pair ({} TC-elastic), t = {:.3} T, {:.0} events per grain per period",
        o.events,
        o.pair,
        o.tc,
        o.periods,
        o.events as f64 / (n as f64 * o.periods)
    );
    // bounded rate: the TC model caps a grain's pair collisions near 1/t_c per unit time
    assert!(o.periods > 5.0, "stalled at t = {} T", o.periods);
    assert!(o.overlap < 1e-10, "overlap {}", o.overlap);
}

#[test]
fn every_profile_at_extreme_beta_and_large_gamma_runs_without_hanging() {
    let n = 150;
    let cases = [
        ("parabolic", "beta = 0.02\nomega = 10.0\ngamma = 100.0"),
        ("parabolic", "beta = 0.98\nomega = 10.0\ngamma = 100.0"),
        ("parabolic", "beta = 0.02\nomega = 3.0\ngamma = 30.0"),
        ("sine", "omega = 10.0\ngamma = 100.0"),
        ("sine", "omega = 3.0\ngamma = 1.5"),
        ("sawtooth", "v0_wall = 3.0"),
    ];
    for (p, d) in cases {
        let sc = scene(p, d, n, 0.91, 1e-5);
        let o = run_events(&sc, 1_000_000);
        println!("{p} {:?}: t = {:.2} T, {} pair, overlap {:e}", d.replace('\n', " "), o.periods, o.pair, o.overlap);
        assert_eq!(o.events, 1_000_000, "{p} {d}: ran dry");
        assert!(o.periods > 0.01, "{p} {d}: no progress");
        assert!(o.overlap < 1e-10, "{p} {d}: overlap {}", o.overlap);
    }
}

/// Horizontal motion that has decayed to ~1e-21 √(gσ) gives cell-crossing delays of ~5e20
/// periods: they must be "never", not a period count wrapped negative (a crossing in the past,
/// fired for ever at one instant).
#[test]
fn a_crossing_delay_of_1e21_periods_is_never() {
    let sc = scene("sine", "omega = 3.0\ngamma = 0.5", 2, 0.5, 1e-5);
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let v: Vec<[f64; 3]> = st.v.iter().map(|_| [1e-21, -3e-22, 0.0]).collect();
        let w = vec![[0.0; 3]; v.len()];
        let mut sys = System::new(s, st.cfg, &st.r, &v, &w);
        // Γ < 1: both grains come to rest on the floor and ride it for ever
        let k = sys.run_until(PhaseTime { n: 20, tau: 0.0 }, 1_000_000);
        assert!(k < 10_000, "{k} events in 20 periods");
        assert!(sys.counts.cross == 0, "{} crossings", sys.counts.cross);
        let k2 = sys.run_until(PhaseTime { n: 1_000_000_000, tau: 0.0 }, 1_000_000);
        assert_eq!(k2, 0, "events after the grains came to rest");
        assert!(sys.now.periods(period) < 20.0);
    })
}

/// Static walls (sine, A = 0) without gravity, rough and inelastic: a cooling layer whose grains
/// end up with flights far longer than a period. The flights are closed form over any time, so
/// the run needs no horizon re-checks (with a one-period window they were most of its events),
/// and it still reaches its end with the wall impacts of a cooling gas.
#[test]
fn static_walls_need_no_horizon_rechecks() {
    let mut sc = scene("sine", "amp = 0.0\nomega = 6.283185307179586", 300, 0.7, 1e-5);
    sc.bx.gravity = 0.0;
    let st = start(&sc).unwrap();
    assert!(st.cfg.horizon.is_infinite());
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime { n: 200, tau: 0.0 };
        let k = sys.run_until(end, 50_000_000);
        let c = sys.counts;
        println!("{k} events: pair {} wall {} cross {} stale {} horizon {}", c.pair, c.wall_bottom + c.wall_top, c.cross, c.stale, c.horizon);
        // it stopped because its next event lies after the end, not at the event cap
        assert!(k < 50_000_000 && sys.now <= end && sys.now.periods(sys.period()) > 150.0, "{:?}", sys.now);
        assert_eq!(c.horizon, 0);
        assert!(c.wall_bottom > 1000 && c.wall_top > 1000 && c.pair > 1000);
    })
}

/// A dense sine layer at Γ = 0.9 whose grains lean on riders (press_speed = 0), let go and fly
/// over a period and more: no pair may pass through another unseen. Checked over every pair
/// every 0.01 T for 5 T. Once a grain let go of its rider, the pair was left out until either
/// had another event (a rider riding for good has none): 0.022σ by 4 T; and a free grain whose
/// flight ran past the search horizon (to the sine's next joint) was timed against riders only
/// up to the horizon: 0.073σ by 4 T.
#[test]
fn grains_that_let_go_or_fly_long_meet_their_riders_again() {
    let text = r#"
[box]
lx = 12.0
ly = 6.0
height = 1.65
[drive]
profile = "sine"
omega = 20.0
gamma = 0.9
[grains]
n = 84
seed = 766
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 1.0
rt = 1.0
mu_s = 0.5
mu_d = 0.3
[grain_wall]
rn = 0.05
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 5.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-07
chatter_window = 1e-09
press_speed = 0.0
"#;
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let mut worst = (0.0f64, 0.0);
        for k in 1..=500 {
            let t = PhaseTime::from_time(0.01 * k as f64 * period, period);
            sys.run_checked(t, 10_000_000).expect("no stall");
            let o = sys.max_overlap_at(t);
            if o > worst.0 {
                worst = (o, t.periods(period));
            }
        }
        println!("{:?}; worst overlap {:e} at {:.3} T", sys.counts, worst.0, worst.1);
        assert!(sys.counts.lean > 10, "the scene no longer probes enduring contacts");
        assert!(worst.0 < 1e-10, "overlap {:e} at {:.3} T", worst.0, worst.1);
        assert!(sys.counts.max_overlap < 1e-10);
    });
}

/// A grain pressed onto an elastic wall (r_n = 1: no settling, and no chatter sum) by a free
/// neighbour bounces ever faster, creeping by 1.6·10⁻⁹ T per 10⁶ events. The series converges:
/// its rebounds fall below the rest speed (`System::rest_speed`), where the grain rests on its
/// wall (the wall-rest rule), and the run goes on at a few 10³ events per grain and period.
#[test]
fn a_grain_pressed_onto_an_elastic_wall_comes_to_rest() {
    let text = r#"
[box]
lx = 20.0
ly = 4.65
height = 1.95
[drive]
profile = "parabolic"
beta = 0.01
omega = 3.0
gamma = 0.9
[grains]
n = 192
seed = 786
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.2
rt = 0.91
mu_s = 0.1
mu_d = 0.06
[grain_wall]
rn = 1.0
rt = 0.5
mu_s = 0.1
mu_d = 0.06
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 0.0
v0 = 0.01
chatter_window = 1e-09
press_speed = 1.0
settle_speed = 1.0
"#;
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        // the series stalled the run at 1.0034573 T
        let end = PhaseTime::from_time(1.05 * period, period);
        sys.run_checked(PhaseTime::from_time(1.003 * period, period), 5_000_000).expect("no stall");
        sys.wall_log = Some(Vec::new());
        let mut rested = false;
        while sys.run_checked(end, 1).expect("no stall") == 1 {
            let hits: Vec<_> = sys.wall_log.as_mut().unwrap().drain(..).collect();
            for h in hits {
                // the series' end: grain 52 rests on its wall, with no settling (r_n = 1)
                if h.grain == 52 && !h.settled && h.u_out.abs() < sys.rest_speed(h.side, h.t) {
                    assert_eq!(sys.grains[52].mode, shallowbox::edmd::state::Mode::Ride(h.side));
                    rested = true;
                }
            }
            assert!(sys.counts.events < 3_000_000, "stuck at {} T", sys.now.periods(period));
        }
        println!("{:?}", sys.counts);
        assert!(rested, "grain 52 did not come to rest");
        assert!(sys.now.periods(period) > 1.04, "{}", sys.now.periods(period));
    });
}

/// A grain that hops at round-off height on an elastic floor (r_n = 1, u = 10⁻¹⁰ √(gσ), no
/// pair contact, so no rule ends it) makes 5·10⁹ impacts per unit time: simulated time still
/// advances, but at over 10⁸ events per grain and time unit the run stops with a stall naming
/// the grain, after 10⁶ events.
#[test]
fn a_run_at_over_1e8_events_per_grain_and_period_is_a_stall() {
    let sc = scene("sine", "amp = 0.0\nomega = 6.283185307179586", 1, 1.0, 0.0);
    let mut st = start(&sc).unwrap();
    let d = 0.5 * (sc.bx.height - 1.0);
    st.r[0][2] = -d;
    st.v[0] = [0.0, 0.0, 1e-10];
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let stall = sys.run_checked(PhaseTime { n: 1, tau: 0.0 }, 5_000_000).expect_err("the hops stall the run");
        let msg = stall.describe(period);
        println!("{msg}");
        // caught by the rate, not by the least advance: 10⁶ hops of 2·10⁻¹⁰ each
        assert!((stall.advanced - 2e-4).abs() < 1e-6, "{}", stall.advanced);
        assert!(stall.advanced > shallowbox::edmd::STALL_SPAN && stall.advanced < stall.least, "{msg}");
        assert_eq!(stall.grains[0].0, 0, "{msg}");
        assert!(sys.counts.events < 1_100_000);
    });
}

/// Wall rest: a grain with pair contacts that meets an elastic wall (r_n = 1) pushing it, at a
/// normal speed within round-off of zero, rests on it. Before the rule its rebound of
/// 1.4·10⁻¹⁷ met the wall again at once, for ever (a stall at t = 3.396 T). The rule changes
/// only the normal speed, by under 10⁻⁸ √(gσ) per √g of field: the tangential velocity and
/// spin are those of the ordinary rough rebound, and the grain then rides at the wall's
/// velocity.
#[test]
fn a_grain_at_rest_on_an_elastic_wall_rides_it() {
    let text = r#"
[box]
lx = 8.0
ly = 4.65
height = 1.9
[drive]
profile = "sine"
omega = 5.0
gamma = 0.9
[grains]
n = 64
seed = 202
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.05
rt = -1.0
mu_s = 1.0
mu_d = 0.6
[grain_wall]
rn = 1.0
rt = 0.91
mu_s = 1.0
mu_d = 0.6
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-05
tc_walls = true
v0 = 0.1
chatter_window = 1e-09
"#;
    use shallowbox::edmd::state::Mode;
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        sys.wall_log = Some(Vec::new());
        let end = PhaseTime { n: 4, tau: 0.0 };
        let mut rests = 0;
        loop {
            let done = sys.run_checked(end, 1).expect("no stall");
            let hits: Vec<_> = sys.wall_log.as_mut().unwrap().drain(..).collect();
            for h in hits {
                // the rule's speed at this impact
                let slow = sys.rest_speed(h.side, h.t);
                if h.settled || h.u_out.abs() >= slow {
                    continue;
                }
                // a rebound at round-off speed: the grain now rides that wall
                let g = &sys.grains[h.grain as usize];
                assert_eq!(g.mode, Mode::Ride(h.side), "grain {} after u_in = {:e}", h.grain, h.u_in);
                assert_eq!([g.v[0], g.v[1]], h.vh_out);
                assert_eq!(g.w, h.w_out);
                assert!(h.u_in.abs() < slow && h.u_in * h.side.normal() < 0.0, "{h:?}");
                rests += 1;
            }
            if done == 0 {
                break;
            }
            assert!(sys.counts.events < 1_000_000, "stuck at {} T", sys.now.periods(period));
        }
        println!("{:?}; {rests} wall rests", sys.counts);
        assert!(sys.now.periods(period) > 3.99, "ended at {} T", sys.now.periods(period));
        assert!(rests > 0, "the scene no longer reaches a wall rest");
        assert!(sys.counts.max_overlap < 1e-10);
    });
}

/// The wall rest allows for the round-off of the lab height. Under the sine drive at Γ = 29,
/// ω̃ = 1.5 the amplitude is 12.9σ, so the lid stands at 13.3σ at τ = 0, where an ulp of a lab
/// height is 1.8·10⁻¹⁵σ, and pushes a grain at it with 28 g. A grain with a pair contact has
/// its wall-frame height rebuilt from its lab height at each collision, so a hop of 3·10⁻⁷
/// √(gσ) there (1.6·10⁻¹⁵σ high, under one ulp) is round-off: it rests at its first rebound,
/// and rides the lid while the lid pushes. Before, the rest speed was 10⁻⁸ √(gσ) per √g of field
/// (5.3·10⁻⁸ here), and such a grain in a dense layer (r_n = 1 lid, h = 1.9σ) hopped 3·10⁸ times
/// a period until the run stopped ("grain 20 spins"). The same hop of a grain without a pair
/// contact is the single-grain map's, kept bit for bit: it hops on, elastically, and the run
/// stops as a stall; one 10 times faster (a hop 100 times higher) hops on with a contact too.
#[test]
fn a_hop_below_the_round_off_of_the_lab_height_is_a_wall_rest() {
    use shallowbox::edmd::state::Mode;
    use shallowbox::wall::Side;
    let text = r#"
[box]
lx = 8.0
ly = 8.0
height = 1.8
[drive]
profile = "sine"
omega = 1.5
gamma = 29.0
[grains]
n = 1
seed = 1
[grain_grain]
rn = 1.0
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[grain_wall]
rn = 1.0
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 1.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 0.0
v0 = 0.0
chatter_window = 1e-09
"#;
    let sc = Scene::from_toml(text, "test").unwrap();
    let d = 0.5 * (sc.bx.height - 1.0);
    // (contact, hop speed) → the wall hits up to 0.05 T, the grain's mode, and a stall
    let run = |contact: bool, u: f64| {
        let mut st = start(&sc).unwrap();
        with_solver!(st.solver, s => {
            let period = s.period();
            // at the lid at τ = 0 (its highest, at rest), moving into it at u
            st.r[0] = [4.0, 4.0, d + s.wall_offset(0.0)];
            st.v[0] = [0.0, 0.0, s.wall_velocity(0.0) + u];
            let field = s.rel_accel(s.piece_of(0.0), 0.0);
            assert!((field - 28.0).abs() < 1e-9, "{field}");
            let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            sys.grains[0].contact = contact;
            sys.wall_log = Some(Vec::new());
            let res = sys.run_checked(PhaseTime { n: 0, tau: 0.05 * period }, 2_000_000);
            let rest = sys.rest_speed(Side::Top, PhaseTime { n: 0, tau: 0.0 });
            let hits = sys.wall_log.take().unwrap();
            // the time of the next event
            let next = sys.queue.peek().1.time().periods(period);
            (hits, sys.grains[0].mode, res.is_err(), rest, next)
        })
    };
    let old = shallowbox::edmd::rules::REST_SPEED * 28f64.sqrt();

    let (hits, mode, stalled, rest, next) = run(true, 3e-7);
    // 2·28·4ε·(13.3 + 0.4): 8.3·10⁻⁷, against the old 5.3·10⁻⁸
    assert!((rest - 8.3e-7).abs() < 0.05e-7 && old < 3e-7 && 3e-7 < rest, "{rest:e}");
    // riding on until the lid lets go, where 1 + ζ cos ωτ turns negative (0.2445 T)
    assert!(!stalled && (next - 0.2445).abs() < 1e-3, "next event at {next} T");
    assert_eq!(hits.len(), 1, "{hits:?}");
    let h = &hits[0];
    // an elastic rebound, then at rest on the lid
    assert_eq!(h.side, Side::Top);
    assert!((h.u_in - 3e-7).abs() < 1e-12 && (h.u_out + h.u_in).abs() < 1e-15, "{h:?}");
    assert_eq!(mode, Mode::Ride(Side::Top));

    // no pair contact: the single-grain map's elastic hops, for ever (a stall)
    let (hits, mode, stalled, _, next) = run(false, 3e-7);
    assert!(stalled && mode == Mode::Free && next < 0.01, "{next}");
    assert!(hits.len() > 100_000);
    assert!(hits.iter().all(|h| h.side == Side::Top && (h.u_out + h.u_in).abs() < 1e-15 && h.u_in > 2.9e-7));

    // ten times faster, with a pair contact: a hop 100 times higher, resolved, hops on (10⁶
    // hops to 0.05 T, within the stall check's rate)
    let (hits, mode, stalled, _, _) = run(true, 3e-6);
    assert!(!stalled && mode == Mode::Free, "{mode:?}");
    assert!(hits.len() > 100_000);
    assert!(hits.iter().all(|h| h.side == Side::Top && h.u_out.abs() > rest));
}

/// A rider freed at rest leaves from its wall where its rebuilt height lies within the
/// round-off of its lab height. Under the sine drive at Γ = 100, ω̃ = 1.5 (amplitude 44σ) a
/// grain pressed at 44 g onto one riding the lid at 15.7σ met it at 1.5·10⁻⁷ √(gσ), elastic
/// under the TC model, and freed it 2.5·10⁻¹⁶σ inside the gap (an ulp of the lab height is
/// 3.6·10⁻¹⁵σ); the rider fell back through that round-off at the same speed and settled,
/// while the grain on it, falling as far, met it again: every 8·10⁻¹⁰ T for ever, a stall at
/// 0.1945 T ("grain 45 spins"). Put back on its wall, the freed rider meets it at once and the
/// series of the pair converges.
#[test]
fn a_rider_freed_at_rest_under_a_large_amplitude_leaves_from_its_wall() {
    let text = r#"
[box]
lx = 8.0
ly = 4.65
height = 1.95
[drive]
profile = "sine"
omega = 1.5
gamma = 100.0
[grains]
n = 57
seed = 622
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.91
rt = -1.0
mu_s = 0.17
mu_d = 0.102
[grain_wall]
rn = 0.05
rt = 1.0
mu_s = 0.17
mu_d = 0.102
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 0.0001
v0 = 0.01
chatter_window = 1e-09
press_speed = 0.0
settle_speed = 0.1
"#;
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime::from_time(0.25 * period, period);
        match sys.run_checked(end, 20_000_000) {
            Ok(_) => {}
            Err(stall) => panic!("{}", stall.describe(period)),
        }
        println!("{:?}", sys.counts);
        assert!(sys.queue.peek().1.time().periods(period) >= 0.25);
        assert!(sys.counts.max_overlap < 1e-10);
    });
}

/// A free grain sliding over a rider (`press_speed = 0`) reaches the point where its normal
/// force vanishes and touches the rider at zero normal speed: a graze, which changes nothing.
/// Taken as a collision (TC-elastic here) it freed the rider for an impulse of 10⁻¹⁷, its wall
/// put it back at once, and the pair met again at the same instant, for ever (a stall at
/// t = 1.862 T). Frictionless grains and walls: every rule conserves horizontal momentum, and
/// no pair may overlap (checked every 0.01 T).
#[test]
fn a_grain_leaving_its_rider_at_zero_normal_speed_grazes_it() {
    let text = r#"
[box]
lx = 20.0
ly = 6.0
height = 1.5
[drive]
profile = "sine"
omega = 35.0
gamma = 0.9
[grains]
n = 132
seed = 409
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.2
rt = 0.91
mu_s = 0.0
mu_d = 0.0
[grain_wall]
rn = 0.05
rt = 0.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-07
v0 = 0.0
chatter_window = 1e-09
press_speed = 0.0
"#;
    let (counts, worst) = run_smooth_walls(text, 0.01, 400);
    assert!(counts.lean > 100 && counts.pair_graze > 0, "the scene no longer reaches the graze");
    assert!(worst < 1e-10 && counts.max_overlap < 1e-10, "{worst:e}");
}

/// Two free grains leave one rider at zero normal speed at once (`press_speed = 0`, Γ = 100):
/// each graze re-timed the rider against the other grain, still touching, at once, and the two
/// grazes alternated for ever (a stall at t = 1.655 T). A pair that touches at zero normal speed
/// and is leaving (the field does not press it in) is timed again a little later, whichever
/// grain's search finds it. Frictionless grains and walls: horizontal momentum is kept.
#[test]
fn two_grains_leaving_one_rider_at_zero_normal_speed_both_part() {
    let text = r#"
[box]
lx = 20.0
ly = 6.0
height = 1.95
[drive]
profile = "parabolic"
beta = 0.01
omega = 20.0
gamma = 100.0
[grains]
n = 216
seed = 632
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.05
rt = 1.0
mu_s = 0.0
mu_d = 0.0
[grain_wall]
rn = 0.5
rt = 0.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-07
v0 = 0.0
chatter_window = 1e-09
press_speed = 0.0
settle_speed = 0.1
"#;
    let (counts, worst) = run_smooth_walls(text, 0.1, 17);
    assert!(counts.lean > 100 && counts.pair_graze > 0, "the scene no longer reaches the graze");
    assert!(worst < 1e-10 && counts.max_overlap < 1e-10, "{worst:e}");
}

/// Run a scene with smooth walls (every rule then keeps horizontal momentum) for `steps` steps
/// of `step` periods, checking at each step that no stall came, that horizontal momentum is
/// kept (to 10⁻¹² of the sum of the initial horizontal speeds) and the largest overlap; the
/// counters and that overlap.
fn run_smooth_walls(text: &str, step: f64, steps: usize) -> (shallowbox::edmd::Counts, f64) {
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let momentum = |sys: &System<_>, t| {
            sys.snapshot(t).iter().fold([0.0f64; 2], |p, (_, v, _)| [p[0] + v[0], p[1] + v[1]])
        };
        let p0 = momentum(&sys, sys.now);
        let speed: f64 = st.v.iter().map(|v| v[0].abs() + v[1].abs()).sum();
        let mut worst = 0.0f64;
        for k in 1..=steps {
            let t = PhaseTime::from_time(step * k as f64 * period, period);
            sys.run_checked(t, 10_000_000).expect("no stall");
            worst = worst.max(sys.max_overlap_at(t));
            let p = momentum(&sys, t);
            let off = (p[0] - p0[0]).abs().max((p[1] - p0[1]).abs());
            assert!(off < 1e-12 * speed, "{p:?} against {p0:?} at {} T", t.periods(period));
        }
        println!("{:?}; worst overlap {worst:e}", sys.counts);
        (sys.counts, worst)
    })
}

/// One grain that hops at round-off height on an elastic floor (u = 10⁻¹⁰ √(gσ), 5·10⁹
/// impacts per period) among 100 that run: the run as a whole stays under 10⁸ events per grain
/// and period, but probes of 10⁴ events find one grain taking nearly all of them, far faster
/// than that, `SPIN_STRIKES` times in a row 10⁶ events apart, and the run stops with a stall
/// naming it.
#[test]
fn one_grain_spinning_among_many_is_a_stall() {
    let sc = scene("sine", "amp = 0.0\nomega = 6.283185307179586", 100, 1.0, 0.0);
    let mut st = start(&sc).unwrap();
    let d = 0.5 * (sc.bx.height - 1.0);
    // the grain with the most room around it in the plane
    let room = |i: usize| {
        (0..st.r.len())
            .filter(|&j| j != i)
            .map(|j| {
                let dx = shallowbox::edmd::cells::min_image(st.r[i][0] - st.r[j][0], sc.bx.lx);
                let dy = shallowbox::edmd::cells::min_image(st.r[i][1] - st.r[j][1], sc.bx.ly);
                dx * dx + dy * dy
            })
            .fold(f64::INFINITY, f64::min)
    };
    let g = (0..st.r.len()).max_by(|&a, &b| room(a).total_cmp(&room(b))).unwrap();
    assert!(room(g) > 1.0);
    st.r[g][2] = -d;
    st.v[g] = [0.0, 0.0, 1e-10];
    with_solver!(st.solver, s => {
        let period = s.period();
        let end = PhaseTime { n: 10, tau: 0.0 };
        let fresh = || System::new(s.clone(), st.cfg, &st.r, &st.v, &st.w);
        let mut sys = fresh();
        let stall = sys.run_checked(end, 50_000_000).expect_err("the hops stall the run");
        let msg = stall.describe(period);
        println!("{msg}");
        // the checks' windows run on from call to call: the same stop, at the same event,
        // however the run is sliced
        for slice in [1_000_000, 1] {
            let mut other = fresh();
            let got = loop {
                match other.run_checked(end, slice) {
                    Err(stall) => break stall,
                    Ok(k) => assert!(k == slice && other.counts.events < 20_000_000, "{slice}: {k}"),
                }
            };
            assert_eq!(got.describe(period), msg, "slices of {slice} events");
            assert_eq!(other.counts.events, sys.counts.events);
        }
        // the hopper (the system numbers grains in its own order)
        let k = stall.spinning.expect("one grain spins").0 as usize;
        assert!((sys.grains[k].r[2] + d).abs() < 1e-15 && sys.grains[k].v[2].abs() <= 1e-10, "{msg}");
        assert!(msg.starts_with(&format!("grain {k} spins at t = ")), "{msg}");
        // tc = 0 here, but time advances: a rate, not a collapse
        assert!(!stall.collapse && !msg.contains("inelastic collapse"), "{msg}");
        let strikes = shallowbox::edmd::SPIN_STRIKES;
        assert_eq!(stall.spinning.unwrap().2, strikes);
        assert!(msg.contains(&format!("in each of {strikes} probes in a row")), "{msg}");
        // the whole run was within the rate: 10⁶ events took longer than 10⁶/(100·10⁸) T
        assert!(sys.now.periods(period) > strikes as f64 * shallowbox::edmd::stall_span(100), "{msg}");
        // the verdict came at the last probe, not later
        let per_strike = shallowbox::edmd::STALL_EVENTS + shallowbox::edmd::SPIN_PROBE;
        assert!(sys.counts.events < (strikes as u64 + 1) * per_strike + 10_000, "{}", sys.counts.events);
        assert!(sys.counts.events > strikes as u64 * per_strike, "{}", sys.counts.events);
        // a checkpoint amid the probes in a row keeps their count: resumed from it (the
        // windows restarting there, as at a sample), the run stops where the unbroken run
        // restarted at the same event does
        use shallowbox::edmd::checkpoint::{decode, encode, Dec, Enc};
        let mut a = fresh();
        a.run_checked(end, 4 * per_strike + per_strike / 2).unwrap();
        let mut e = Enc::default();
        encode(&a, "", &mut e);
        a.restart_checks();
        let mut b = fresh();
        decode(&mut b, &mut Dec::new(&e.buf, "test"), |_| Ok(())).unwrap();
        let (sa, sb) = (a.run_checked(end, 50_000_000).unwrap_err(), b.run_checked(end, 50_000_000).unwrap_err());
        assert_eq!(sb.describe(period), sa.describe(period));
        assert_eq!(b.counts.events, a.counts.events);
        assert_eq!(sa.spinning.unwrap().2, strikes);
    });
}

/// A grain freed from riding its lid by a slow collision leaves from the lid itself. Here the
/// drive's amplitude is 13σ, so the lab height the freed grain's wall-frame state is rebuilt
/// from carries a round-off of 10⁻¹⁵σ: starting that far inside the gap in a field of
/// 1.5·10⁴ g, a grain that left at 7·10⁻⁷ came back at 4.5·10⁻⁶ √(gσ), settled, was freed by
/// the same neighbour, and the cycle repeated at one instant (a stall at 0.0014 T).
#[test]
fn a_rider_freed_slowly_leaves_from_its_wall() {
    let text = r#"
[box]
lx = 8.0
ly = 4.65
height = 1.9
[drive]
profile = "parabolic"
beta = 0.02
omega = 1.5
gamma = 29.0
[grains]
n = 57
seed = 505
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.2
rt = 0.91
mu_s = 0.5
mu_d = 0.3
[grain_wall]
rn = 0.91
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 1.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 0.0
v0 = 0.01
chatter_window = 1e-09
press_speed = 0.0
settle_speed = 1.0
"#;
    // smooth walls: horizontal momentum is kept throughout
    let (counts, worst) = run_smooth_walls(text, 0.0002, 10);
    assert!(counts.events < 1_000_000 && counts.max_overlap < 1e-10 && worst < 1e-10);
}

/// Wall rest with settling off (`settle_speed = 0`): the rebound of a grain with a pair contact
/// is tested against the rest speed with the contact it had when it met the wall. The impact
/// itself clears `contact` (with `settle_speed = 0` every rebound counts as a real hop), and
/// tested after that the rule never fired: a grain rebounding off its elastic floor at
/// 2.6·10⁻⁹ down to 1.3·10⁻¹⁰ √(gσ), between TC-elastic collisions with two neighbours, never
/// rested (a stall at 0.272 T).
#[test]
fn a_grain_rests_on_an_elastic_floor_with_settling_off() {
    let text = r#"
[box]
lx = 8.0
ly = 6.0
height = 1.2
[drive]
profile = "sine"
omega = 3.0
gamma = 0.5
[grains]
n = 48
seed = 910
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.1
rt = 1.0
mu_s = 1.0
mu_d = 0.6
[grain_wall]
rn = 1.0
rt = -1.0
mu_s = 0.0
mu_d = 0.0
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-7
v0 = 0.0
chatter_window = 1e-09
press_speed = 1.0
settle_speed = 0.0
"#;
    // smooth walls: horizontal momentum is kept throughout
    let (counts, worst) = run_smooth_walls(text, 0.1, 40);
    // no settling and no chatter sum on an elastic wall: every ride is a wall rest
    assert!(counts.ride > 0 && counts.wall_settle == 0);
    assert!(counts.max_overlap < 1e-10 && worst < 1e-10);
}

/// A grain chattering on an elastic floor at over 10⁸ events a period for a while is not a
/// stall when it stops again. Under a parabolic drive of β = 0.99 the floor accelerates upward
/// at 10²g through the short piece, the last hundredth of each period; there it presses the
/// grains of a layer (grain–wall r_n = 1, TC model at t_c = 10⁻⁷) so hard that one of them
/// bounces between the floor and its neighbours every few 10⁻⁹ T, 10⁶ events of the layer
/// within 10⁻² T, and the piece ends. A probe of 10⁴ events finds one grain taking most of
/// them faster than 10⁸ a period, which on its own stopped such runs (seed 1 as "grain 1
/// spins" at 0.9962 T; seed 3, here, has such a probe within its 4 T); the run goes on
/// through every burst to 4 T (7.0·10⁶ events), its overlaps at round-off.
#[test]
fn a_grain_chattering_through_the_short_piece_of_a_drive_is_not_a_stall() {
    let text = r#"
[box]
lx = 8.0
ly = 4.65
height = 1.65
gravity = 1.0
[drive]
profile = "parabolic"
beta = 0.99
omega = 5.0
gamma = 1.5
[grains]
n = 48
seed = 3
init_speed = 1.0
init_spin = 0.0
[grain_grain]
rn = 0.2
rt = 0.91
mu_s = 0.5
mu_d = 0.3
[grain_wall]
rn = 1.0
rt = -1.0
mu_s = 0.5
mu_d = 0.3
[run]
periods = 4.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-07
tc_walls = false
v0 = 0.0
chatter_window = 1e-09
press_speed = 0.0
"#;
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let fresh = || System::new(s.clone(), st.cfg, &st.r, &st.v, &st.w);
        let mut sys = fresh();
        match sys.run_checked(PhaseTime { n: 4, tau: 0.0 }, 50_000_000) {
            Ok(k) => assert!(k < 50_000_000, "{k}"),
            Err(stall) => panic!("{}", stall.describe(period)),
        }
        assert!(sys.now.periods(period) > 3.999, "{}", sys.now.periods(period));
        assert!(sys.counts.max_overlap < 1e-11, "{:e}", sys.counts.max_overlap);
        println!("4 T in {} events, largest overlap {:e}", sys.counts.events, sys.counts.max_overlap);
        let end = PhaseTime { n: 4, tau: 0.0 };
        // the bursts are there: windows of 10⁶ events within 10⁻² T, and in a probe of the
        // 10⁴ events after one, one grain taking most of them faster than 10⁸ a period
        let mut other = fresh();
        let (mut slow, mut spinning) = (0, 0);
        while earlier(other.now, end) {
            let t0 = other.now;
            if other.run_until(end, shallowbox::edmd::STALL_EVENTS) < shallowbox::edmd::STALL_EVENTS {
                break;
            }
            if other.now.since(&t0, period) / period >= 1e-2 {
                continue;
            }
            slow += 1;
            let t1 = other.now;
            let mut per = std::collections::HashMap::<u32, u64>::new();
            for _ in 0..shallowbox::edmd::SPIN_PROBE {
                let (i, _) = other.queue.peek();
                let p = other.preds[i as usize];
                *per.entry(i).or_default() += 1;
                if p.next == shallowbox::edmd::state::Next::Pair && p.partner != u32::MAX {
                    *per.entry(p.partner).or_default() += 1;
                }
                other.run_until(end, 1);
            }
            let most = *per.values().max().unwrap();
            let adv = other.now.since(&t1, period) / period;
            if 2 * most >= shallowbox::edmd::SPIN_PROBE && adv < most as f64 / shallowbox::edmd::STALL_RATE {
                spinning += 1;
            }
        }
        println!("{slow} windows of 10⁶ events within 10⁻² T, {spinning} probes after them finding a grain spinning");
        assert!(spinning >= 1, "{slow} slow windows, {spinning} probes spinning");
        // the same trajectory (the probes only look)
        assert_eq!(other.counts.events, sys.counts.events);
    });
}

fn earlier(a: PhaseTime, b: PhaseTime) -> bool {
    a.n < b.n || (a.n == b.n && a.tau < b.tau)
}

/// The chattering window: 0 is refused by name (a grain would never ride, and any inelastic
/// series of rebounds under gravity would stall the run), and a window too small for the
/// series to end in (1e-300 periods) stalls with a line that names `run.chatter_window`, once
/// a grain's series of rebounds on the floor would end (within 100 periods: at 10 T when this
/// was written; the instant moves with the trajectory's rounding).
#[test]
fn a_chattering_window_that_never_ends_a_series_is_named() {
    // the Fig. 5 materials and drive (β = 0.1) in a small box
    let with = |w: &str| {
        format!(
            r#"
[box]
lx = 12.0
ly = 4.65
height = 1.8
[drive]
profile = "parabolic"
beta = 0.1
omega = 10.0
amp = 0.29
[grains]
n = 40
seed = 1
[grain_grain]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10
[grain_wall]
rn = 0.91
rt = 0.91
mu_s = 0.17
mu_d = 0.10
[run]
periods = 100.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-5
chatter_window = {w}
"#
        )
    };
    let e = Scene::from_toml(&with("0.0"), "test").unwrap_err().to_string();
    assert!(e.contains("run.chatter_window = 0 is out of range: allowed (0, 0.01]"), "{e}");
    let run = |w: &str| {
        let st = start(&Scene::from_toml(&with(w), "test").unwrap()).unwrap();
        with_solver!(st.solver, s => {
            let period = s.period();
            let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            sys.run_checked(PhaseTime { n: 100, tau: 0.0 }, 20_000_000).map_err(|stall| stall.describe(period))
        })
    };
    let msg = run("1e-300").expect_err("the rebounds stall the run");
    assert!(msg.contains("wall impacts"), "{msg}");
    assert!(msg.contains("run.chatter_window = 1e-300 periods, so raise it"), "{msg}");
    // the default window runs the same scene through
    assert!(run("1e-9").is_ok());
}
