//! 3D event-driven MD of rough inelastic spheres in the vibrated shallow box (issue 4).
//!
//! Layout: `scene` (TOML spec), `init` (placement), `cells` (2D grid), `queue` (indexed heap,
//! one event per grain), `predict` (pair contact times), `state` (per-grain data), `system`
//! (the event loop), `observe` (energies, strip profile, contrast), `checkpoint` (exact binary
//! state), `run` (a scene run with outputs).
pub mod batch;
pub mod cells;
pub mod checkpoint;
pub mod init;
pub mod observe;
pub mod predict;
pub mod queue;
pub mod run;
pub mod scene;
pub mod state;
pub mod system;

pub use scene::Scene;
pub use system::{Config, Counts, System, WallHit};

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
    let setup = sc.setup()?;
    let solver = setup.solver();
    let period = setup.period();
    let unit = if period.is_finite() { period } else { 1.0 };
    let d = 0.5 * (sc.bx.height - 1.0);
    let cfg = Config {
        lx: sc.bx.lx,
        ly: sc.bx.ly,
        g: sc.bx.gravity,
        d,
        period,
        horizon: unit,
        tc: sc.run.tc * unit,
        chatter_window: sc.run.chatter_window,
        press_speed: sc.run.press_speed,
        gg: sc.grain_grain,
        gw: sc.grain_wall,
    };
    let off0 = with_solver!(&solver, s => s.wall_offset(0.0));
    let g = &sc.grains;
    let r = init::place(g.n, sc.bx.lx, sc.bx.ly, d, off0, g.seed)?;
    let v = init::gaussian(g.n, g.init_speed, g.seed ^ 0x9E37_79B9_7F4A_7C15);
    let w = init::gaussian(g.n, g.init_spin, g.seed ^ 0xD1B5_4A32_D192_ED03);
    Ok(Start { solver, cfg, r, v, w })
}
