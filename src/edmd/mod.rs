//! 3D event-driven MD of rough inelastic spheres in the vibrated shallow box.
//!
//! Layout: `scene` (TOML spec), `init` (placement), `frame` (a start state read from an extended-XYZ frame), `cells` (2D grid), `queue` (calendar of
//! slot lists over one period with a small indexed 4-ary heap for the current slot, one event
//! per grain), `predict` (pair contact times), `lanes` (the vectorised pair-scan lanes),
//! `schedule` (each grain's next wall, pair and crossing events), `rules` (what each event does
//! to the grains, with a table of what each rule conserves), `state` (per-grain data), `system`
//! (the event loop, stall detection), `observe` (energies, strip profile, contrast),
//! `checkpoint` (exact binary state), `sample` (the sampling loop of a run), `run` (a scene
//! run with outputs), `batch` (a scene run in memory, for sweeps), `sweep` (contrast sweeps
//! over scene parameters).
//!
//! Design, in one line each:
//! - Particle-local times: a grain is moved only at its own events; its vertical motion is the
//!   core's 1D problem (`impact::Solver`, wall frame), its horizontal motion is linear.
//! - Wall events: `Solver::flight_cached` on a copy of the vertical state with a one-period
//!   window (no window for static walls; `Solver::horizon_from` rounds it up to the next joint
//!   of the sine drive, as `map::Bouncer` does) and the grain's own phase cache (a `Horizon`
//!   result schedules a re-check); the cached state is applied when the event fires, so one grain
//!   without horizontal motion reproduces `map::Bouncer` bit for bit when both search one
//!   period at a time (the map searches longer windows when T is below the fall time across
//!   the gap, see `Config::horizon`; `Bouncer::with_window` aligns them), from the same start,
//!   but for a flight without gravity that outlasts the map's idle limit, which the map searches
//!   on in doubling windows. The flight is deferred behind a rigorous lower bound of its time
//!   until that bound is due.
//! - Pair times: two free grains share gravity and the walls' offset cancels, so their
//!   separation is linear in time (a quadratic root); a free grain against one riding a wall
//!   uses a conservative search with per-piece curvature bounds.
//! - Cells: columns of ≥ σ in x and y over the whole height (valid for 1σ < h < 2σ: no grain
//!   fits above another); periodic images from the cell offsets; cell crossings are events and
//!   rescan only the newly adjacent row of cells.
//! - Queue: one entry per grain (its earliest event), ties broken by grain index (the pop order
//!   does not depend on the calendar's slots); a pair event
//!   stores the partner's stamp and is dropped lazily if the partner changed since.
//! - Floor chatter: after a rebound, `map::plan_stick` decides whether the remaining impact
//!   series ends within `chatter_window`; the grain then rides the wall (horizontal velocity
//!   and spin frozen while riding) until the exact release instant.
//! - Inelastic collapse: TC model — a pair collision within `tc` of either grain's last pair
//!   collision (or wall impact, with `tc_walls`) is elastic and smooth; optionally a
//!   restitution that rises to 1 below `v0` (pair and wall impacts). A free grain pushed by a
//!   wall-riding grain slower than `press_speed` leaves it at that speed, the rider recoiling
//!   in the plane (pressed-contact valve). With the valve off (`press_speed = 0`) it leans on
//!   it instead, an enduring frictionless contact integrated along its exact equations
//!   (`lean`). A run whose time stops advancing stops (`Stall`).
//! - Wall settling (dense clusters): a grain with a pair contact since it last left a wall
//!   faster than `settle_speed` that meets a pushing wall slower than that stops on it and
//!   rides until the exact release instant; one pressed into a wall by a grain riding the
//!   other wall rides its wall too (wedged) until its wall or its support lets go; two riding
//!   grains collide in the plane and keep riding. Never fires for a grain that meets no other.
//! - Checkpoints: every f64 as bits plus the scene text; the queue is rebuilt from the stored
//!   per-grain predictions, whose pop order depends only on (time, index).
pub mod batch;
pub mod cells;
pub mod checkpoint;
pub mod frame;
pub mod init;
pub mod lanes;
pub mod lean;
pub mod observe;
pub mod predict;
pub mod queue;
pub mod rules;
pub mod run;
pub mod sample;
pub mod scene;
pub mod schedule;
pub mod state;
pub mod sweep;
pub mod system;

pub use scene::Scene;
pub use system::{
    stall_span, Config, Counts, Stall, StallContact, System, WallHit, SPIN_PROBE, SPIN_STRIKES, STALL_EVENTS,
    STALL_RATE, STALL_SPAN,
};

use crate::error::Result;
use crate::impact::{AnySolver, Solver};
use crate::with_solver;

/// The initial state of a scene: solver, constants, lab positions, velocities, spins at t = 0.
pub struct Start {
    pub solver: AnySolver,
    pub cfg: Config,
    pub r: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub w: Vec<[f64; 3]>,
}

/// Build the constants and initial state of a validated scene.
pub fn start(sc: &Scene) -> Result<Start> {
    start_from(sc, true)
}

/// [`start`], with `state = false` for a run resumed from a checkpoint, which holds its whole
/// state: the grains are then only put on a grid (overlapping at high density, at rest), to be
/// replaced by the checkpoint's, so that a start frame is not read again (it may have moved or
/// changed since) and no placement is drawn.
pub fn start_from(sc: &Scene, state: bool) -> Result<Start> {
    let setup = sc.setup()?;
    let solver = setup.solver();
    let period = setup.period();
    let unit = if period.is_finite() { period } else { 1.0 };
    let d = 0.5 * (sc.bx.height - 1.0);
    let cfg = Config {
        lx: sc.bx.lx,
        ly: sc.bx.ly,
        // static walls: a flight is closed form over any time, so it needs no re-checks
        horizon: if with_solver!(&solver, s => s.static_walls()) { f64::INFINITY } else { unit },
        tc: sc.run.tc * unit,
        tc_walls: sc.run.tc_walls,
        v0: sc.run.v0,
        chatter_window: sc.run.chatter_window,
        press_speed: sc.run.press_speed,
        settle_speed: sc.run.settle_speed,
        gg: sc.grain_grain,
        gw: sc.grain_wall,
    };
    let off0 = with_solver!(&solver, s => s.wall_offset(0.0));
    let g = &sc.grains;
    if !state {
        let nx = (g.n as f64 * sc.bx.lx / sc.bx.ly).sqrt().ceil().max(1.0) as usize;
        let ny = g.n.div_ceil(nx).max(1);
        let r = (0..g.n)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                [(i as f64 + 0.5) * sc.bx.lx / nx as f64, (j as f64 + 0.5) * sc.bx.ly / ny as f64, off0]
            })
            .collect();
        return Ok(Start { solver, cfg, r, v: vec![[0.0; 3]; g.n], w: vec![[0.0; 3]; g.n] });
    }
    if let Some(f) = &g.from {
        let st = frame::read_frame(std::path::Path::new(f), sc.bx.lx, sc.bx.ly, d, off0, g.n)?;
        return Ok(Start { solver, cfg, r: st.r, v: st.v, w: st.w });
    }
    let r = init::place(g.n, sc.bx.lx, sc.bx.ly, d, off0, g.seed)?;
    let v = init::gaussian(g.n, g.init_speed, g.seed ^ 0x9E37_79B9_7F4A_7C15);
    let w = init::gaussian(g.n, g.init_spin, g.seed ^ 0xD1B5_4A32_D192_ED03);
    Ok(Start { solver, cfg, r, v, w })
}
