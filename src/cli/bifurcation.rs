//! `shallowbox bifurcation SPEC.toml`: post-impact lab velocities at the top and bottom walls
//! against one swept parameter, from several seeded initial conditions, several curves
//! (profiles, β, …) overlaid. After `transient` impacts the next `record` impacts are kept, so
//! periodic orbits show as points and chaotic bands as clouds.
use clap::Args;
use rayon::prelude::*;
use serde::Deserialize;
use shallowbox::error::{Error, Result};
use shallowbox::impact::Solver;
use shallowbox::map::classify::initial_state;
use shallowbox::map::spec::{check_corners, AxisSpec, Fixed};
use shallowbox::map::{Bouncer, Event};
use shallowbox::output::{with_ext, write_atomic, Lock};
use shallowbox::render::{xy_panels, Axis, Series, Style, XyPanel};
use shallowbox::seed::mix;
use shallowbox::spec_file::read_spec;
use shallowbox::units::Setup;
use shallowbox::wall::Side;
use shallowbox::with_solver;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Args)]
pub struct BifurcationArgs {
    /// Spec file (TOML): `[axis]`, `[fixed]`, `[[curves]]`, ics, seed, transient, record.
    pub spec: PathBuf,
    /// Output prefix: writes PREFIX.csv and PREFIX.png (default: the spec's file stem).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores); the output does not depend on it.
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<usize>,
}

/// One overlaid curve (or one trace panel): its own overrides of the common `[fixed]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveSpec {
    pub label: String,
    /// RGB colour; default from the paper's palette (red, blue, green, …) by position.
    #[serde(default, deserialize_with = "shallowbox::spec_file::exact")]
    pub color: Option<[u8; 3]>,
    #[serde(default)]
    pub fixed: Fixed,
}

/// A bifurcation (or validation) spec.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BifSpec {
    pub title: Option<String>,
    pub axis: AxisSpec,
    #[serde(default)]
    pub fixed: Fixed,
    pub curves: Vec<CurveSpec>,
    /// Seeded initial conditions per parameter value.
    #[serde(default = "default_ics")]
    pub ics: u64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Impacts discarded per run before recording.
    #[serde(default = "default_transient")]
    pub transient: u64,
    /// Impacts recorded per run after the transient.
    #[serde(default = "default_record")]
    pub record: u64,
    /// Displayed velocity ranges [min, max] of the top and bottom panels (default: all data);
    /// the CSV always has every point.
    #[serde(default, deserialize_with = "shallowbox::spec_file::exact")]
    pub top_range: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "shallowbox::spec_file::exact")]
    pub bottom_range: Option<[f64; 2]>,
    /// `shallowbox validate` only: relative differences whose first crossing is reported.
    pub thresholds: Option<Vec<f64>>,
}

fn default_ics() -> u64 {
    8
}
fn default_seed() -> u64 {
    1
}
fn default_transient() -> u64 {
    1000
}
fn default_record() -> u64 {
    64
}

/// Curve colours by position when a curve gives none: the paper's red, blue, green, then more.
pub const PALETTE: [[u8; 3]; 8] = [
    [215, 25, 28],
    [30, 80, 220],
    [20, 150, 60],
    [230, 140, 0],
    [140, 60, 170],
    [0, 160, 170],
    [120, 80, 40],
    [90, 90, 90],
];

impl CurveSpec {
    pub fn color_at(&self, i: usize) -> [u8; 3] {
        self.color.unwrap_or(PALETTE[i % PALETTE.len()])
    }
}

/// `over`'s keys where set, `base`'s otherwise.
pub fn overlay(base: &Fixed, over: &Fixed) -> Fixed {
    Fixed {
        profile: over.profile.or(base.profile),
        amp: over.amp.or(base.amp),
        omega: over.omega.or(base.omega),
        gamma: over.gamma.or(base.gamma),
        zeta: over.zeta.or(base.zeta),
        beta: over.beta.or(base.beta),
        rn: over.rn.or(base.rn),
        height: over.height.or(base.height),
        gravity: over.gravity.or(base.gravity),
        v0_wall: over.v0_wall.or(base.v0_wall),
    }
}

impl BifSpec {
    /// Every check that can fail, before any work; errors name the key.
    pub fn check(&self) -> Result<()> {
        if self.curves.is_empty() {
            return Err(Error::invalid("curves", "at least one [[curves]] entry is needed"));
        }
        if self.ics == 0 || self.ics > 10_000 {
            return Err(Error::range("ics", self.ics, "[1, 10000]"));
        }
        if self.record == 0 || self.record > 100_000 {
            return Err(Error::range("record", self.record, "[1, 100000]"));
        }
        if self.transient > 100_000_000 {
            return Err(Error::range("transient", self.transient, "[0, 1e8]"));
        }
        self.axis.check("axis")?;
        // every recorded impact may be a distinct velocity kept until the figure is drawn
        let recorded = self.curves.len() as f64 * self.axis.n as f64 * self.ics as f64 * self.record as f64;
        if recorded > 1e8 {
            return Err(Error::range(
                "curves × axis.n × ics × record",
                shallowbox::error::short(recorded),
                "[1, 1e8] recorded impacts (Fig. 2 right records 2.3e5)",
            ));
        }
        let work =
            self.curves.len() as f64 * self.axis.n as f64 * self.ics as f64 * (self.transient + self.record) as f64;
        if work > 1e10 {
            return Err(Error::range(
                "curves × axis.n × ics × (transient + record)",
                shallowbox::error::short(work),
                "[1, 1e10] impacts (about half an hour of one core; Fig. 2 right needs 5e6)",
            ));
        }
        for (name, r) in [("top_range", self.top_range), ("bottom_range", self.bottom_range)] {
            if let Some([lo, hi]) = r {
                // velocities (√(gσ)): start velocities are bounded by 1e4, and a span below
                // 1e-9 of the range's size leaves no room for distinct tick labels
                shallowbox::error::check_range(&format!("{name}[0]"), lo, -1e4, false, 1e4, false)?;
                shallowbox::error::check_range(&format!("{name}[1]"), hi, -1e4, false, 1e4, false)?;
                let floor = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
                if !(hi - lo >= floor) {
                    return Err(shallowbox::error::Error::invalid(
                        &format!("{name}[1]"),
                        format!(
                            "{} must exceed {name}[0] = {} by at least {}",
                            shallowbox::error::short(hi),
                            shallowbox::error::short(lo),
                            shallowbox::error::short(floor)
                        ),
                    ));
                }
            }
        }
        let labels: Vec<&str> = self.curves.iter().map(|c| c.label.as_str()).collect();
        for (i, c) in self.curves.iter().enumerate() {
            super::check_label("curves", "curve", &labels, i)?;
            check_corners(&self.curve_fixed(i), &[("axis", self.axis)])
                .map_err(|e| Error::invalid(&format!("curves[{i}] ({})", c.label), e.to_string()))?;
        }
        Ok(())
    }

    pub fn curve_fixed(&self, i: usize) -> Fixed {
        overlay(&self.fixed, &self.curves[i].fixed)
    }

    /// The setup of curve `i` with the axis parameter at `v`.
    pub fn setup_at(&self, i: usize, v: f64) -> Result<Setup> {
        self.curve_fixed(i).with(self.axis.param, v).setup()
    }

    /// The setup of curve `i` at axis cell `j`.
    pub fn setup(&self, i: usize, j: usize) -> Result<Setup> {
        self.setup_at(i, self.axis.value(j))
    }
}

/// Output prefix: `--out`, or the spec's file stem in the working directory; with the lock of
/// its CSV, held while the run writes (one run per output). Refused where an output would be
/// the spec file itself.
pub fn prefix_of(spec: &Path, out: Option<&Path>) -> Result<(PathBuf, Lock)> {
    let p = match out {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from(spec.file_stem().ok_or_else(|| Error::invalid("SPEC", "has no file name"))?),
    };
    let files: Vec<PathBuf> = ["csv", "png", "txt"].iter().map(|e| with_ext(&p, e)).collect();
    shallowbox::output::check_prefix("--out", &p, &files)?;
    shallowbox::output::check_apart("--out", &files, &[("the spec file", spec)])?;
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        shallowbox::output::make_dir(dir)?;
    }
    let lock = shallowbox::output::lock(&files[0])?;
    Ok((p, lock))
}

/// `x` rounded to 11 significant digits, so axis values print as written (0.171, not 0.17099…).
pub fn tidy(x: f64) -> f64 {
    format!("{x:.10e}").parse().unwrap_or(x)
}

/// Distinct recorded post-impact velocities of one run at one wall, with how often each came.
#[derive(Debug, Clone, Default)]
pub struct WallHits {
    pub v: Vec<(f64, u64)>,
}

/// One run (curve, parameter value, initial condition).
#[derive(Debug, Clone, Default)]
pub struct Run {
    pub top: WallHits,
    pub bottom: WallHits,
    /// Ended riding a wall for good (or idle) before `record` impacts were recorded.
    pub stuck: bool,
}

/// Iterate from initial condition `k` of stream `stream`: skip `transient` impacts, record the
/// lab post-impact velocity of the next `record`; equal values (to 1e-9 (1 + Aω)) are merged.
pub fn run_one<S: Solver>(s: &S, rn: f64, stream: u64, k: u64, transient: u64, record: u64) -> Run {
    let st = initial_state(s, stream, k);
    let mut b = Bouncer::new(s.clone(), rn, st);
    let vscale = 1.0 + s.wall_velocity(s.period() * 0.25).abs();
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    let mut n = 0u64;
    let mut stuck = false;
    while n < transient + record {
        let Some(ev) = b.next_impact() else {
            stuck = true;
            break;
        };
        n += 1;
        if n <= transient {
            continue;
        }
        if let Event::Impact { side, t, u_out, .. } = ev {
            let v = u_out + b.solver.wall_velocity(t.tau);
            match side {
                Side::Top => top.push(v),
                Side::Bottom => bottom.push(v),
            }
        }
    }
    let merge = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        let mut out: Vec<(f64, u64)> = Vec::new();
        for x in v {
            match out.last_mut() {
                Some((y, c)) if (x - *y).abs() <= 1e-9 * vscale => *c += 1,
                _ => out.push((x, 1)),
            }
        }
        WallHits { v: out }
    };
    Run { top: merge(top), bottom: merge(bottom), stuck }
}

/// All runs of curve `i` at cell `j`, ICs in order. Seeds: stream mix(seed, j), IC k.
pub fn runs_at(spec: &BifSpec, i: usize, j: usize) -> Result<Vec<Run>> {
    let setup = spec.setup(i, j)?;
    let stream = mix(spec.seed, j as u64);
    Ok(with_solver!(&setup.solver(), s => (0..spec.ics)
        .map(|k| run_one(s, setup.rn, stream, k, spec.transient, spec.record))
        .collect()))
}

pub fn run(a: &BifurcationArgs) -> Result<()> {
    let spec: BifSpec = read_spec(&a.spec)?;
    spec.check()?;
    let (prefix, _lock) = prefix_of(&a.spec, a.out.as_deref())?;
    let t0 = std::time::Instant::now();
    let nc = spec.curves.len();
    let nx = spec.axis.n;
    // parallel over (curve, value); collected in order, so the output is thread-count independent
    let pool = super::thread_pool(a.threads)?;
    let cells: Vec<Result<Vec<Run>>> =
        pool.install(|| (0..nc * nx).into_par_iter().map(|q| runs_at(&spec, q / nx, q % nx)).collect());
    let cells: Vec<Vec<Run>> = cells.into_iter().collect::<Result<_>>()?;

    let key = spec.axis.param.key();
    let mut csv = format!("curve,{key},ic,wall,v_out,count\n");
    let mut stuck = 0usize;
    let mut series_top: Vec<Vec<(f64, f64)>> = vec![Vec::new(); nc];
    let mut series_bot: Vec<Vec<(f64, f64)>> = vec![Vec::new(); nc];
    for (q, runs) in cells.iter().enumerate() {
        let (i, j) = (q / nx, q % nx);
        let x = tidy(spec.axis.value(j));
        let label = &spec.curves[i].label;
        for (k, r) in runs.iter().enumerate() {
            stuck += r.stuck as usize;
            for (wall, hits, ser) in [("top", &r.top, &mut series_top[i]), ("bottom", &r.bottom, &mut series_bot[i])] {
                for &(v, c) in &hits.v {
                    let _ = writeln!(csv, "{label},{x},{k},{wall},{v},{c}");
                    ser.push((x, v));
                }
            }
        }
    }
    let csv_path = with_ext(&prefix, "csv");
    write_atomic(&csv_path, csv.as_bytes())?;

    let png_path = with_ext(&prefix, "png");
    let x_axis = Axis::new(spec.axis.param.label(), spec.axis.min, spec.axis.max);
    let panel = |title: &str, data: &[Vec<(f64, f64)>], range: Option<[f64; 2]>| {
        let y = range.map_or_else(|| padded_range(data.iter().flatten().map(|p| p.1)), |[a, b]| (a, b));
        XyPanel {
            title: title.to_string(),
            x: x_axis.clone(),
            y: Axis::new("v after impact (√(gσ))", y.0, y.1),
            series: data
                .iter()
                .enumerate()
                .map(|(i, pts)| Series {
                    label: spec.curves[i].label.clone(),
                    color: spec.curves[i].color_at(i),
                    points: dense(pts),
                    style: Style::Points,
                })
                .collect(),
        }
    };
    let title = spec.title.clone().unwrap_or_else(|| "Post-impact velocities".to_string());
    xy_panels(
        &png_path,
        &title,
        &[panel("top wall", &series_top, spec.top_range), panel("bottom wall", &series_bot, spec.bottom_range)],
        2,
    )
    .inspect_err(|_| shallowbox::output::discard(&csv_path))?;
    say!(
        "wrote {} and {} ({} curves × {} values × {} ICs, {} impacts recorded each; {} runs stuck; {:.1} s)",
        csv_path.display(),
        png_path.display(),
        nc,
        nx,
        spec.ics,
        spec.record,
        stuck,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The renderer draws series of ≤ 3000 points as discs and larger ones as pixel blocks; a
/// bifurcation diagram wants the same pixel blocks in every panel, so a small series is repeated
/// (same pixels, same image) until it counts as dense.
fn dense(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    const DENSE: usize = 3001;
    if pts.is_empty() || pts.len() >= DENSE {
        return pts.to_vec();
    }
    pts.iter().cycle().take(DENSE.div_ceil(pts.len()) * pts.len()).copied().collect()
}

/// [min, max] of the finite values with 5% padding (a unit range around a constant or nothing).
pub fn padded_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}
