//! Scene files (TOML) for the EDMD: box, drive, grains, materials, run settings. Unknown keys
//! are rejected naming the key; every range error names `table.key`.
use crate::error::{check_range, short, Error, Result};
use crate::kernel::Material;
use crate::units::{DriveInput, Names, Profile, Setup};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Longest scene title (characters): it heads every figure of the run.
pub const MAX_TITLE: usize = 200;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// What the figures are titled with (default: the scene file's name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub title: Option<String>,
    #[serde(rename = "box")]
    pub bx: BoxSpec,
    pub drive: DriveSpec,
    pub grains: GrainSpec,
    pub grain_grain: Material,
    pub grain_wall: Material,
    #[serde(default)]
    pub run: RunSpec,
}

/// Periodic box Lx × Ly (σ) between walls a height h apart; gravity in units of g.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub lx: f64,
    pub ly: f64,
    pub height: f64,
    #[serde(default = "one")]
    pub gravity: f64,
}

/// Wall motion; give exactly two of amp, omega, gamma, zeta (sawtooth: v0_wall instead).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    pub profile: Profile,
    pub beta: Option<f64>,
    pub amp: Option<f64>,
    pub omega: Option<f64>,
    pub gamma: Option<f64>,
    pub zeta: Option<f64>,
    pub v0_wall: Option<f64>,
}

/// N grains placed without overlap from `seed`; Gaussian velocities with rms `init_speed` per
/// component (√(gσ)) and spins with rms `init_spin` per component (√(g/σ)). With `from`, the
/// grains start instead from an extended-XYZ frame (positions, velocities, spins; see
/// `edmd::frame`) and `seed`, `init_speed`, `init_spin` are not used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainSpec {
    pub n: usize,
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "one")]
    pub init_speed: f64,
    #[serde(default)]
    pub init_spin: f64,
    /// Extended-XYZ frame to start from (a path relative to the scene file's directory).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
}

/// Run length and outputs. Times in box periods (sawtooth: internal time units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Simulated time.
    pub periods: f64,
    /// Time before the contrast and profile averages start.
    pub warmup: f64,
    /// Samples (CSV rows) per period.
    pub samples_per_period: u32,
    /// Samples between top-view PNG snapshots (0: only the last sample).
    pub snapshot_every: u32,
    /// Samples between extended-XYZ frames (0: only the last sample).
    pub xyz_every: u32,
    /// Samples between checkpoints (0: none).
    pub checkpoint_every: u32,
    /// Samples between the frames of the animated top view `animation.png` (APNG), written
    /// at the end of the run with the last sample as its last frame (0: no animation).
    #[serde(default)]
    pub animation_every: u32,
    /// Strip width along x for the density profile (σ); the box holds round(Lx/w) equal strips.
    pub strip_width: f64,
    /// TC model: a pair collision within `tc` periods of either grain's last pair collision is
    /// elastic and smooth (r_n = 1, no friction).
    pub tc: f64,
    /// TC model as Luding & McNamara (1998) define it: wall impacts count as collisions too
    /// (a pair collision within `tc` of either grain's last pair collision or wall impact is
    /// elastic); false: only pair collisions count.
    #[serde(default)]
    pub tc_walls: bool,
    /// Velocity-dependent restitution (Bizon et al., PRL 80, 57, 1998), √(gσ): below this
    /// normal impact speed v_n, r(v_n) = 1 − (1 − r_n)(v_n/v0)^(3/4), for pair collisions and
    /// the wall impacts of grains in contact with others (as wall settling; a lone grain keeps
    /// the constant r_n of the single-grain map); 0 disables it.
    #[serde(default)]
    pub v0: f64,
    /// Floor chatter: a rebound whose remaining impact series ends within this many periods is
    /// replaced by riding the wall (as `map::Bouncer`).
    pub chatter_window: f64,
    /// Pressed-contact valve (√(gσ), for a relative field |y″| ≤ g; × √(|y″|/g) above): a
    /// free grain meeting a wall-riding grain slower than this leaves it at this normal speed;
    /// 0 disables it.
    #[serde(default = "press_default")]
    pub press_speed: f64,
    /// Wall settling (√(gσ), for a relative field |y″| ≤ g; × √(|y″|/g) above): a grain that
    /// touched a neighbour since its last wall impact and meets a wall pushing it slower than
    /// this stops on it and rides; 0 disables it.
    #[serde(default = "settle_default")]
    pub settle_speed: f64,
}

fn settle_default() -> f64 {
    0.01
}

/// 0.1 √(gσ): the largest speed of the replica study (`scripts/press_replicas.sh`) at which c
/// is unchanged within its standard error, at 2.4–4.6× less cost than 0.01 in the crystal.
fn press_default() -> f64 {
    0.1
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            periods: 100.0,
            warmup: 20.0,
            samples_per_period: 1,
            snapshot_every: 0,
            xyz_every: 0,
            checkpoint_every: 10,
            animation_every: 0,
            strip_width: 1.0,
            tc: 1e-5,
            tc_walls: false,
            v0: 0.0,
            chatter_window: crate::map::bounce::CHATTER_WINDOW,
            press_speed: press_default(),
            settle_speed: settle_default(),
        }
    }
}

fn one() -> f64 {
    1.0
}

/// Field names for the drive as they appear in scene files.
pub const SCENE_NAMES: Names = Names {
    amp: "drive.amp",
    omega: "drive.omega",
    gamma: "drive.gamma",
    zeta: "drive.zeta",
    beta: "drive.beta",
    rn: "grain_wall.rn",
    height: "box.height",
    gravity: "box.gravity",
    v0_wall: "drive.v0_wall",
};

/// Check a material's coefficients; `table` names it in errors.
pub fn check_material(table: &str, m: &Material) -> Result<()> {
    check_range(&format!("{table}.rn"), m.rn, 0.0, false, 1.0, false)?;
    check_range(&format!("{table}.rt"), m.rt, -1.0, false, 1.0, false)?;
    check_range(&format!("{table}.mu_s"), m.mu_s, 0.0, false, f64::INFINITY, true)?;
    check_range(&format!("{table}.mu_d"), m.mu_d, 0.0, false, m.mu_s, false).map_err(|e| {
        if m.mu_d.is_finite() && m.mu_d > m.mu_s {
            Error::invalid(&format!("{table}.mu_d"), format!("{} exceeds mu_s = {}: allowed [0, mu_s]", m.mu_d, m.mu_s))
        } else {
            e
        }
    })?;
    Ok(())
}

impl Scene {
    /// Parse and validate a scene from TOML text; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let sc: Scene = toml::from_str(text).map_err(|e| crate::spec_file::spec_error(origin, text, &e))?;
        sc.validate()?;
        Ok(sc)
    }

    pub fn load(path: &Path) -> Result<Scene> {
        let text = crate::output::read_spec_text(path)?;
        Scene::from_toml(&text, &path.display().to_string())
    }

    /// The drive and column as the core's `Setup` (validated).
    pub fn setup(&self) -> Result<Setup> {
        let d = &self.drive;
        Setup::new(
            d.profile,
            DriveInput { amp: d.amp, omega: d.omega, gamma: d.gamma, zeta: d.zeta },
            d.beta,
            d.v0_wall,
            self.bx.height,
            self.bx.gravity,
            self.grain_wall.rn,
            &SCENE_NAMES,
        )
    }

    /// Period T (internal units), or 1 for the sawtooth: the unit reported times are given in.
    pub fn time_unit(&self) -> Result<f64> {
        let p = self.setup()?.period();
        Ok(if p.is_finite() { p } else { 1.0 })
    }

    pub fn validate(&self) -> Result<()> {
        let b = &self.bx;
        for (key, side) in [("box.lx", b.lx), ("box.ly", b.ly)] {
            check_range(key, side, 3.0, false, crate::render::MAX_TOP_VIEW_SIDE, false).map_err(|e| {
                with_note(
                    e,
                    "at least 3σ: the cell grid needs 3 cells of ≥ σ; at most 10⁴σ, the largest top view drawn",
                )
            })?;
        }
        check_range("box.height", b.height, 1.0, true, 2.0, true).map_err(|e| {
            with_note(
                e,
                "the EDMD needs 1σ < h < 2σ (a monolayer: no grain fits above another, so 2D cells in x, y suffice)",
            )
        })?;
        self.setup()?;
        check_material("grain_grain", &self.grain_grain)?;
        check_material("grain_wall", &self.grain_wall)?;
        let g = &self.grains;
        if g.n == 0 {
            return Err(Error::range("grains.n", 0, "[1, capacity of the box]"));
        }
        super::init::check_capacity(g.n, b.lx, b.ly, 0.5 * (b.height - 1.0), b.height)?;
        // the fastest wall allowed (ζ, V₀ ≤ 1e3): rms speeds and spins above it only overflow energies
        check_range("grains.init_speed", g.init_speed, 0.0, false, 1e3, false)?;
        check_range("grains.init_spin", g.init_spin, 0.0, false, 1e3, false)?;
        if g.from.as_deref().is_some_and(|f| f.trim().is_empty()) {
            return Err(Error::invalid("grains.from", "empty path: give an extended-XYZ file, or leave the key out"));
        }
        let r = &self.run;
        check_range("run.periods", r.periods, 0.0, true, 1e9, false)?;
        check_range("run.warmup", r.warmup, 0.0, false, r.periods, true)
            .map_err(|e| with_note(e, "the warm-up must end before run.periods"))?;
        if r.samples_per_period == 0 || r.samples_per_period > 100_000 {
            return Err(Error::range("run.samples_per_period", r.samples_per_period, "[1, 100000]"));
        }
        // every sample is a time-series row kept in memory (about 100 B); the run ends at its
        // last sample, so a run shorter than one sample, or between two, would end elsewhere
        // than run.periods
        let samples = r.periods * r.samples_per_period as f64;
        if !(1.0..=1e7).contains(&samples) {
            return Err(Error::range(
                "run.periods × run.samples_per_period",
                crate::error::short(samples),
                "[1, 1e7] samples (each a row of the time series kept in memory)",
            ));
        }
        if (samples - samples.round()).abs() > 1e-9 * samples {
            return Err(Error::invalid(
                "run.periods × run.samples_per_period",
                format!(
                    "{} is not a whole number of samples: the run ends at a sample, so give run.periods \
                     as a multiple of 1/run.samples_per_period",
                    crate::error::short(samples)
                ),
            ));
        }
        if r.animation_every > 0 {
            // frames are kept (in memory and in checkpoints) until the run ends: 17 B per grain
            let frames = (samples / r.animation_every as f64).floor() + 1.0;
            if frames > MAX_FRAMES || frames * g.n as f64 > MAX_FRAME_GRAINS {
                return Err(Error::range(
                    "run.animation_every",
                    r.animation_every,
                    &format!(
                        "a value giving at most {MAX_FRAMES} frames and {MAX_FRAME_GRAINS:e} grains over all frames \
                         (now {frames} frames of {} grains)",
                        g.n
                    ),
                ));
            }
        }
        // at least two strips (round(lx/w) ≥ 2) for a contrast to compare; strips far finer than
        // a grain resolve nothing of the profile and only multiply its values (one per strip and
        // sample in profile.csv and the checkpoint)
        let w_max = b.lx / 1.5;
        if !(r.strip_width >= MIN_STRIP && r.strip_width <= w_max) {
            return Err(Error::range(
                "run.strip_width",
                short(r.strip_width),
                &format!(
                    "[{}, {}]: two strips in box.lx = {} at least, none narrower than a thousandth of a grain",
                    short(MIN_STRIP),
                    short(w_max),
                    short(b.lx)
                ),
            ));
        }
        check_range("run.tc", r.tc, 0.0, false, 1.0, false)?;
        check_range("run.v0", r.v0, 0.0, false, 10.0, false)?;
        check_range("run.press_speed", r.press_speed, 0.0, false, 1.0, false)?;
        check_range("run.settle_speed", r.settle_speed, 0.0, false, 1.0, false)?;
        // at 0 a grain never rides: any inelastic series of rebounds under gravity stalls
        check_range("run.chatter_window", r.chatter_window, 0.0, true, 0.01, false)?;
        if let Some(t) = &self.title {
            // it heads every figure, whose width follows it
            let n = t.chars().count();
            if n > MAX_TITLE {
                return Err(Error::invalid(
                    "title",
                    format!("{n} characters; allowed at most {MAX_TITLE} (it heads every figure)"),
                ));
            }
        }
        check_memory(b.lx, b.ly, g.n, r.strip_width)
    }
}

/// Narrowest density strip (σ).
pub const MIN_STRIP: f64 = 1e-3;

/// Most frames of an animated top view, and most grains over all its frames (170 MB kept).
pub const MAX_FRAMES: f64 = 5000.0;
pub const MAX_FRAME_GRAINS: f64 = 1e7;

/// Largest memory a scene may need, estimated before anything is allocated: 8 GB, 100× the
/// 10⁵-grain scene (65 MB measured).
pub const MAX_SCENE_BYTES: f64 = 8e9;

/// Refuse a scene whose cell grid, grains or density strips would not fit: about 700 B per grain
/// (648 B measured at 10⁵), 4 B per cell of ≥ σ, 16 B per strip; cell and grain indices are u32.
fn check_memory(lx: f64, ly: f64, n: usize, strip: f64) -> Result<()> {
    let cells = lx.floor().max(3.0) * ly.floor().max(3.0);
    let strips = (lx / strip).round().max(1.0);
    let bytes = 700.0 * n as f64 + 4.0 * cells + 16.0 * strips;
    if !(cells < u32::MAX as f64 && (n as f64) < u32::MAX as f64 && bytes <= MAX_SCENE_BYTES) {
        return Err(Error::range(
            "box.lx × box.ly, grains.n, run.strip_width",
            format!(
                "{} × {}, {n}, {} (about {:.3e} bytes: {cells:e} cells, {strips:e} strips)",
                short(lx),
                short(ly),
                short(strip),
                bytes
            ),
            &format!("at most {MAX_SCENE_BYTES:e} bytes (700 B per grain, 4 B per σ² cell, 16 B per strip)"),
        ));
    }
    Ok(())
}

fn with_note(e: Error, note: &str) -> Error {
    match e {
        Error::OutOfRange { field, value, allowed } => {
            Error::OutOfRange { field, value, allowed: format!("{allowed} ({note})") }
        }
        other => other,
    }
}
