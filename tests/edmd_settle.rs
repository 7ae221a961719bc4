//! Wall settling (`run.settle_speed`): a dense, strongly inelastic layer on a violently
//! asymmetric drive keeps a bounded wall-impact rate instead of an inelastic collapse against
//! the walls; a lone grain is untouched; bad values are rejected naming the key.
use shallowbox::edmd::{start, Counts, Scene, System, WallHit};
use shallowbox::impact::Solver;
use shallowbox::kernel::Tangential;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Side;
use shallowbox::with_solver;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_shallowbox");

/// 46 grains in 6σ × 4.65σ (1.65 grains/σ², the density of the clusters of the Fig. 7 sweep,
/// whose strips reach area fractions ~1.7): the whole box is one buckled cluster. Parabolic
/// drive of the Fig. 7 sweep (ω̃ = 3, A = 0.29σ) at extreme β, r_n = 0.5. The pressed-contact
/// speed is the earlier default 0.01 √(gσ): there, without settling, the layer collapses
/// against the walls (760 and 2100 wall impacts per grain per period); the default 0.1 keeps the
/// free grains farther from the riders and softens that collapse (125 at β = 0.08), so the rule
/// is tested where it is needed most.
fn dense(beta: f64, settle: Option<f64>) -> String {
    let settle = settle.map_or(String::new(), |s| format!("settle_speed = {s}\n"));
    format!(
        r#"
[box]
lx = 6.0
ly = 4.65
height = 1.8
[drive]
profile = "parabolic"
beta = {beta}
omega = 3.0
amp = 0.29
[grains]
n = 46
seed = 3
[grain_grain]
rn = 0.5
rt = 0.5
mu_s = 0.17
mu_d = 0.10
[grain_wall]
rn = 0.5
rt = 0.5
mu_s = 0.17
mu_d = 0.10
[run]
periods = 6.0
warmup = 0.0
samples_per_period = 1
snapshot_every = 0
xyz_every = 0
checkpoint_every = 0
strip_width = 1.0
tc = 1e-5
chatter_window = 1e-9
press_speed = 0.01
{settle}"#
    )
}

struct Window {
    /// simulated time reached (periods)
    t_end: f64,
    counts: Counts,
    /// wall impacts per grain per period over the measured window
    wall_rate: f64,
    overlap: f64,
}

/// Run `warm` periods, then measure `span` periods, with at most `max_events` events in all.
fn measure(text: &str, warm: i64, span: i64, max_events: u64) -> Window {
    let sc = Scene::from_toml(text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let period = s.period();
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let n = sys.n() as f64;
        let k = sys.run_until(PhaseTime { n: warm, tau: 0.0 }, max_events);
        let c0 = sys.counts;
        sys.run_until(PhaseTime { n: warm + span, tau: 0.0 }, max_events - k);
        let c = sys.counts;
        let walls = (c.wall_bottom + c.wall_top - c0.wall_bottom - c0.wall_top) as f64;
        Window {
            t_end: sys.now.periods(period),
            counts: c,
            wall_rate: walls / (n * span as f64),
            overlap: c.max_overlap.max(sys.max_overlap_at(sys.now)),
        }
    })
}

#[test]
fn dense_inelastic_cluster_at_extreme_beta_keeps_a_bounded_wall_rate() {
    // Bound. Each period two violent arcs (|Aα″| = 8A/(β²T²) ≈ 83 g over βT/2) slam every grain
    // into a wall at a relative speed u ≲ 4A/(βT) ≈ 7 √(gσ). A lone rebound series from there
    // down to settle_speed = 0.01 costs ln(700)/ln(1/r_n) ≈ 10 impacts: ~20 per period. In the
    // buckled layer a grain's series is restarted by its partner on the other wall and ~6
    // neighbours; 400 per grain per period (20× the lone estimate) allows for that, and lies
    // far below the collapse: ~1000 per grain per period in the Fig. 7 sweep at β = 0.08, and
    // 760 (β = 0.08) and 2100 (β = 0.92) in this box with the rule off (measured 120 and 230
    // with it). The rule must also cut the rate at least 3× against settle_speed = 0.
    const BOUND: f64 = 400.0;
    for beta in [0.08, 0.92] {
        let on = measure(&dense(beta, None), 2, 4, 20_000_000);
        let off = measure(&dense(beta, Some(0.0)), 2, 4, 20_000_000);
        let c = &on.counts;
        println!(
            "β = {beta}: t = {:.3} T, {:.1} wall impacts per grain per period ({:.1} with the rule off), \
             {} events ({} off), {} settled, {} wedged, {} riding pairs, {} pressed",
            on.t_end,
            on.wall_rate,
            off.wall_rate,
            c.events,
            off.counts.events,
            c.wall_settle,
            c.wedge,
            c.pair_riding,
            c.pair_pressed
        );
        for w in [&on, &off] {
            assert!(w.t_end >= 6.0, "β = {beta}: stalled at t = {} T after {} events", w.t_end, w.counts.events);
            assert!(w.overlap < 1e-10, "β = {beta}: overlap {}", w.overlap);
        }
        assert!(on.wall_rate < BOUND, "β = {beta}: {} wall impacts per grain per period", on.wall_rate);
        assert!(
            3.0 * on.wall_rate < off.wall_rate,
            "β = {beta}: {} wall impacts per grain per period, {} without the rule",
            on.wall_rate,
            off.wall_rate
        );
        assert!(c.wall_settle > 0, "β = {beta}: the rule never fired (the scene does not probe it)");
        assert_eq!(off.counts.wall_settle, 0);
    }
}

/// The wall impacts of the dense cluster at `beta` over its first 3 periods, and the walls'
/// friction coefficients (μ_s, μ_d).
fn dense_wall_log(beta: f64) -> (Vec<WallHit>, f64, f64) {
    let sc = Scene::from_toml(&dense(beta, None), "test").unwrap();
    let st = start(&sc).unwrap();
    let log = with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        sys.wall_log = Some(Vec::new());
        sys.run_until(PhaseTime { n: 3, tau: 0.0 }, 5_000_000);
        sys.wall_log.take().unwrap()
    });
    (log, sc.grain_wall.mu_s, sc.grain_wall.mu_d)
}

/// A settling impact is plastic: the normal relative speed goes to zero, so the normal impulse
/// per unit mass is |u_in|, and Coulomb friction is bounded by that impulse: a sliding impact
/// changes the horizontal velocity by exactly μ_d|u_in|, a sticking one by at most μ_s|u_in|
/// (an ordinary rebound's impulse is (1 + r_n)|u_in|). Checked on every settling impact of the
/// dense cluster at β = 0.08.
#[test]
fn settling_impacts_are_plastic_with_coulomb_friction_on_their_impulse() {
    let (log, mu_s, mu_d) = dense_wall_log(0.08);
    let (mut slid, mut stuck) = (0, 0);
    for h in log.iter().filter(|h| h.settled) {
        assert_eq!(h.u_out, 0.0, "{h:?}");
        let dv = (h.vh_out[0] - h.vh_in[0]).hypot(h.vh_out[1] - h.vh_in[1]);
        match h.branch {
            Some(Tangential::Slide) => {
                slid += 1;
                assert!(
                    (dv - mu_d * h.u_in.abs()).abs() <= 1e-12 * (1.0 + dv),
                    "{dv} against {}: {h:?}",
                    mu_d * h.u_in.abs()
                );
            }
            Some(Tangential::Stick) => {
                stuck += 1;
                assert!(
                    dv <= mu_s * h.u_in.abs() * (1.0 + 1e-12) + 1e-15,
                    "{dv} against {}: {h:?}",
                    mu_s * h.u_in.abs()
                );
            }
            None => {}
        }
    }
    println!("{slid} sliding and {stuck} sticking settling impacts of {} wall impacts", log.len());
    assert!(slid > 0 && stuck > 0, "the scene does not probe both branches: {slid} sliding, {stuck} sticking");
}

/// Every wall impact with friction in the dense cluster at β = 0.08 (rough walls): the wall's
/// impulse acts at the contact point, ½σ from the centre towards the wall, so with I = mσ²/10
/// the spin changes by Δω = −5 n̂ × Δv_h (angular momentum about the contact point kept) and not
/// about n̂; a sliding impact's friction opposes the incoming slip g = v_h − ½ (ω × n̂)_h and
/// has the size μ_d times the normal impulse |u_out − u_in| (per unit mass); a sticking one at
/// most μ_s times it. The tolerances are the rounding of the differences taken.
#[test]
fn wall_friction_acts_at_the_contact_point_against_the_slip() {
    let (log, mu_s, mu_d) = dense_wall_log(0.08);
    let (mut slid, mut stuck) = (0, 0);
    for h in log.iter().filter(|h| h.branch.is_some()) {
        let nz = if h.side == Side::Bottom { 1.0 } else { -1.0 };
        let dv = [h.vh_out[0] - h.vh_in[0], h.vh_out[1] - h.vh_in[1]];
        let dw = [h.w_out[0] - h.w_in[0], h.w_out[1] - h.w_in[1], h.w_out[2] - h.w_in[2]];
        // −5 n̂ × Δv with n̂ = (0, 0, nz): (5 nz Δv_y, −5 nz Δv_x, 0)
        let want = [5.0 * nz * dv[1], -5.0 * nz * dv[0], 0.0];
        let size = 1.0 + h.w_in.iter().chain(&h.w_out).fold(0.0f64, |m, x| m.max(x.abs()));
        for a in 0..3 {
            assert!((dw[a] - want[a]).abs() <= 1e-12 * size, "spin {a}: Δω {dw:?} against {want:?}: {h:?}");
        }
        let jn = (h.u_out - h.u_in).abs();
        let dvn = dv[0].hypot(dv[1]);
        match h.branch {
            Some(Tangential::Slide) => {
                slid += 1;
                // the slip at the contact point: v_h − ½ (ω × n̂)_h = v_h − ½ nz (ω_y, −ω_x)
                let g = [h.vh_in[0] - 0.5 * nz * h.w_in[1], h.vh_in[1] + 0.5 * nz * h.w_in[0]];
                let gn = g[0].hypot(g[1]);
                let cross = dv[0] * g[1] - dv[1] * g[0];
                let along = dv[0] * g[0] + dv[1] * g[1];
                assert!(
                    along < 0.0 && cross.abs() <= 1e-12 * (1.0 + dvn * gn),
                    "friction not against the slip {g:?}: {h:?}"
                );
                assert!((dvn - mu_d * jn).abs() <= 1e-12 * (1.0 + dvn), "{dvn} against μ_d J = {}: {h:?}", mu_d * jn);
            }
            Some(Tangential::Stick) => {
                stuck += 1;
                assert!(dvn <= mu_s * jn * (1.0 + 1e-12) + 1e-15, "{dvn} against μ_s J = {}: {h:?}", mu_s * jn);
            }
            None => {}
        }
    }
    println!("{slid} sliding and {stuck} sticking wall impacts checked of {}", log.len());
    assert!(slid > 1000 && stuck > 100, "{slid} sliding, {stuck} sticking");
}

#[test]
fn a_lone_grain_never_settles() {
    // one grain dropped on a vibrating floor: its chatter is the single-grain map's, so the
    // settling rule (which needs a pair contact) must not change a single bit
    let one = |settle: f64| {
        let text = dense(0.08, Some(settle)).replace("n = 46", "n = 1");
        let sc = Scene::from_toml(&text, "test").unwrap();
        let st = start(&sc).unwrap();
        with_solver!(st.solver, s => {
            let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
            sys.wall_log = Some(Vec::new());
            sys.run_until(PhaseTime { n: 20, tau: 0.0 }, 10_000_000);
            (sys.counts, sys.wall_log.take().unwrap())
        })
    };
    let (c0, log0) = one(0.0);
    let (c1, log1) = one(1.0);
    assert!(c0.ride > 0, "the grain should chatter into riding: {c0:?}");
    assert_eq!(c1.wall_settle, 0);
    assert_eq!(c0, c1);
    assert_eq!(log0, log1);
}

#[test]
fn settle_speed_out_of_range_is_one_clear_error() {
    for bad in ["-0.01", "1.5", "nan"] {
        let e = Scene::from_toml(
            &dense(0.08, Some(0.0)).replace("settle_speed = 0", &format!("settle_speed = {bad}")),
            "s",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("run.settle_speed") && e.contains("[0, 1]"), "{bad}: {e}");
    }
    let d = std::env::temp_dir().join(format!("sbx_settle_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("bad.toml");
    std::fs::write(&p, dense(0.08, Some(2.0))).unwrap();
    let o = Command::new(BIN).arg("edmd").arg(&p).arg("--quiet").arg("--out").arg(d.join("out")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("run.settle_speed") && err.contains("[0, 1]") && !err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

/// The dense cluster at β = 0.02, r_n = 0.2 (seed 2, rougher walls) where a free grain gets
/// pinned by the pressed-contact valve between riders on the other wall.
fn pinned(settle: Option<f64>) -> String {
    dense(0.02, settle)
        .replace("seed = 3", "seed = 2")
        .replace("rn = 0.5", "rn = 0.2")
        .replace("mu_s = 0.17", "mu_s = 0.3")
        .replace("mu_d = 0.10", "mu_d = 0.2")
}

#[test]
fn pressed_grain_pinned_against_the_other_wall_does_not_stop_time() {
    // Regression: a free grain on the top wall between grains riding the bottom was kicked by
    // the pressed-contact valve into the top wall and back into them at one instant, for ever
    // (before the wedge rule this scene, β = 0.02, r_n = 0.2, froze at t = 0.54 T). With
    // settle_speed = 0 only the wedge is left.
    for settle in [None, Some(0.0)] {
        let text = pinned(settle);
        let w = measure(&text, 1, 9, 10_000_000);
        println!("settle {settle:?}: t = {:.3} T, {} events, {} wedged", w.t_end, w.counts.events, w.counts.wedge);
        assert!(w.t_end >= 10.0, "stalled at t = {} T after {} events", w.t_end, w.counts.events);
        assert!(w.counts.wedge > 0, "the scene no longer probes the wedge");
        assert!(w.overlap < 1e-10, "overlap {}", w.overlap);
    }
}

/// The wedge, event by event in that scene (β = 0.02, settle_speed = 0, so that only the wedge
/// is left): a free grain pressed into its wall by a riding grain on the other takes its wall's
/// vertical velocity exactly and meets the riding one plastically in the plane (their normal
/// relative speed along n_rf goes to zero if they were approaching, stays if not), with equal and
/// opposite horizontal impulses (their horizontal momentum kept), spins untouched, and no energy
/// gained in the wall's frame.
#[test]
fn a_wedge_is_plastic_in_the_plane_and_takes_the_walls_velocity() {
    use shallowbox::edmd::state::Mode;
    let text = pinned(Some(0.0));
    let sc = Scene::from_toml(&text, "test").unwrap();
    let st = start(&sc).unwrap();
    with_solver!(st.solver, s => {
        let mut sys = System::new(s, st.cfg, &st.r, &st.v, &st.w);
        let end = PhaseTime { n: 1_000_000, tau: 0.0 };
        let (lx, ly) = (sys.cfg.lx, sys.cfg.ly);
        let mut wedges = 0;
        for _ in 0..2_000_000 {
            let pair = sys.next_pair();
            let c0 = sys.counts;
            let Some((i, j, t)) = pair else {
                assert!(sys.step(end));
                continue;
            };
            let modes = [sys.grains[i].mode, sys.grains[j].mode];
            let ((ri, vi), (rj, vj)) = (sys.pos_at(i, t), sys.pos_at(j, t));
            let spins = [sys.grains[i].w, sys.grains[j].w];
            assert!(sys.step(end));
            if sys.counts.wedge == c0.wedge {
                continue;
            }
            wedges += 1;
            let (vi2, vj2) = (sys.pos_at(i, t).1, sys.pos_at(j, t).1);
            let wall_v = sys.solver.wall_velocity(t.tau);
            // f the grain that was free, r the riding one, n from r to f (nearest image)
            let (f, vf, vf2, vr, vr2, sgn) =
                if modes[0] == Mode::Free { (i, vi, vi2, vj, vj2, 1.0) } else { (j, vj, vj2, vi, vi2, -1.0) };
            let mut dr = [ri[0] - rj[0], ri[1] - rj[1], ri[2] - rj[2]];
            dr[0] -= lx * (dr[0] / lx).round();
            dr[1] -= ly * (dr[1] / ly).round();
            let dist = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
            let n = dr.map(|x| sgn * x / dist);
            assert!(matches!(sys.grains[f].mode, Mode::Ride(_)), "the wedged grain rides its wall");
            assert!(vf2[2] == wall_v && vr2[2] == vr[2], "vertical: {vf:?} → {vf2:?} (wall {wall_v}), rider {vr:?} → {vr2:?}");
            // the normal relative speed with f already on its wall's vertical velocity
            let wn = (vf[0] - vr[0]) * n[0] + (vf[1] - vr[1]) * n[1] + (wall_v - vr[2]) * n[2];
            let wn2 = (0..3).map(|k| (vf2[k] - vr2[k]) * n[k]).sum::<f64>();
            let size = 1.0 + vf.iter().chain(&vr).fold(0.0f64, |m, x| m.max(x.abs()));
            let want = if wn < 0.0 { 0.0 } else { wn };
            assert!((wn2 - want).abs() <= 1e-12 * size, "normal speed {wn} → {wn2}");
            for a in 0..2 {
                let (p0, p1) = (vf[a] + vr[a], vf2[a] + vr2[a]);
                assert!((p1 - p0).abs() <= 1e-12 * size, "horizontal momentum {a}: {p0} → {p1}");
            }
            assert!([sys.grains[i].w, sys.grains[j].w] == spins, "a wedge changed a spin");
            // kinetic energy in the wall's frame (spins unchanged)
            let ke = |v: [f64; 3]| 0.5 * (v[0] * v[0] + v[1] * v[1] + (v[2] - wall_v).powi(2));
            assert!(ke(vf2) + ke(vr2) <= ke(vf) + ke(vr) + 1e-12 * size * size, "a wedge gained energy");
        }
        println!("{wedges} wedges checked, t = {:?}", sys.now);
        assert!(wedges >= 10, "the scene no longer probes the wedge: {wedges}");
    })
}
