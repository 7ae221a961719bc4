//! `shallowbox continue SPEC.toml --out DIR`: follow a periodic orbit of the impact map in one
//! parameter (stable and unstable parts), locate its bifurcations and non-smooth ends, switch
//! onto the doubled orbits at period doublings; writes DIR/branch.csv and DIR/branch.png.
use super::bifurcation::{padded_range, runs_at, BifSpec, PALETTE};
use clap::Args;
use serde::Deserialize;
use shallowbox::error::{check_order, check_range, short, Error, Result};
use shallowbox::map::classify::{ClassifyParams, Regime};
use shallowbox::map::continuation::{Branch, EventKind, Options, Problem};
use shallowbox::map::cycle::{classified_cycle, cycle_from_state, Cycle, Family, OrbitFilter};
use shallowbox::map::spec::{Fixed, Param};
use shallowbox::output::write_atomic;
use shallowbox::render::{xy_panels, Axis, Series, Style, XyPanel};
use shallowbox::spec_file::read_spec;
use shallowbox::time::PhaseTime;
use shallowbox::wall::Side;
use shallowbox::{impact::Solver, with_solver};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Args)]
pub struct ContinueArgs {
    /// Continuation spec (TOML), see maps/continue_*.toml.
    pub spec: PathBuf,
    /// Output directory (DIR/branch.csv, DIR/branch.png); default: the spec's file stem.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The continued parameter, its start value and the range it is followed in.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    pub name: Param,
    pub start: f64,
    pub min: f64,
    pub max: f64,
}

/// Where the branch starts: an attractor found by the classifier, or a given initial condition.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// "classify" or "state".
    pub from: String,
    /// classify: the attractor's regime (bottom_T, both_T, both_2T, periodic), period (box
    /// periods), impacts per cycle and top-wall impacts per cycle; unset ones are not checked.
    pub regime: Option<String>,
    pub period: Option<u32>,
    pub impacts: Option<u32>,
    pub top_hits: Option<u32>,
    /// classify: seeded initial conditions tried in order (default 16), and their seed (default 1).
    pub ics: Option<u64>,
    pub seed: Option<u64>,
    /// state: phase τ/T ∈ [0, 1), lab height z (σ, from the box's mid-plane) and velocity v.
    pub phase: Option<f64>,
    pub z: Option<f64>,
    pub v: Option<f64>,
}

impl StartSpec {
    fn ics(&self) -> u64 {
        self.ics.unwrap_or(16)
    }
    fn seed(&self) -> u64 {
        self.seed.unwrap_or(1)
    }
}

/// Step control (scaled arclength: phase in periods, velocity in 1 + Aω, parameter in |start|).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepSpec {
    pub max_points: usize,
    pub step: f64,
    pub max_step: f64,
    pub min_step: f64,
    pub switch_depth: u32,
}

impl Default for StepSpec {
    fn default() -> Self {
        let o = Options::default();
        StepSpec {
            max_points: o.max_points,
            step: o.step,
            max_step: o.max_step,
            min_step: o.min_step,
            switch_depth: o.switch_depth,
        }
    }
}

/// A bifurcation spec whose cloud is drawn under the branches.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverlaySpec {
    /// Path of the bifurcation spec (relative to the working directory).
    pub spec: PathBuf,
    /// Label of its curve to draw (default: the first).
    pub curve: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContinueSpec {
    pub title: Option<String>,
    #[serde(default)]
    pub fixed: Fixed,
    pub param: ParamSpec,
    pub start: StartSpec,
    #[serde(default)]
    pub steps: StepSpec,
    pub overlay: Option<OverlaySpec>,
}

impl ContinueSpec {
    /// Every check that can fail before any work; errors name the key and the allowed range.
    pub fn check(&self) -> Result<()> {
        let p = &self.param;
        check_range("param.min", p.min, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        check_range("param.max", p.max, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        check_order("param.min", p.min, "param.max", p.max)?;
        check_range("param.start", p.start, p.min, false, p.max, false)?;
        if self.fixed.get(p.name).is_some() {
            return Err(Error::invalid(
                &format!("fixed.{}", p.name.key()),
                format!("is continued by param.name = \"{}\" and also fixed", p.name.key()),
            ));
        }
        let ends = [("param.min", p.min), ("param.start", p.start), ("param.max", p.max)];
        let bad: Vec<_> =
            ends.iter().filter_map(|&(key, v)| self.fixed.with(p.name, v).setup().err().map(|e| (key, e))).collect();
        if bad.len() == ends.len() {
            // invalid whatever the continued parameter: a fixed key is at fault
            return Err(Error::invalid("fixed", bad[0].1.to_string()));
        }
        if let Some((key, e)) = bad.into_iter().next() {
            return Err(Error::invalid(key, format!("gives no valid setup: {e}")));
        }
        let s = &self.steps;
        if s.max_points < 2 || s.max_points > 1_000_000 {
            return Err(Error::range("steps.max_points", s.max_points, "[2, 1000000]"));
        }
        check_range("steps.max_step", s.max_step, 1e-12, false, 1.0, false)?;
        check_range("steps.min_step", s.min_step, 1e-12, false, 1.0, false)?;
        check_range("steps.step", s.step, 1e-12, false, 1.0, false)?;
        // the order of the three, any of which may be a default: all three named with their values
        if !(s.min_step <= s.step && s.step <= s.max_step) {
            let d = Options::default();
            let first_bad = if s.min_step > s.max_step {
                if s.max_step != d.max_step {
                    "steps.max_step"
                } else {
                    "steps.min_step"
                }
            } else if s.step < s.min_step {
                if s.step != d.step {
                    "steps.step"
                } else {
                    "steps.min_step"
                }
            } else if s.step != d.step {
                "steps.step"
            } else {
                "steps.max_step"
            };
            return Err(Error::invalid(
                first_bad,
                format!(
                    "need min_step ≤ step ≤ max_step, got min_step = {}, step = {}, max_step = {} (defaults {}, {}, {})",
                    short(s.min_step),
                    short(s.step),
                    short(s.max_step),
                    short(d.min_step),
                    short(d.step),
                    short(d.max_step)
                ),
            ));
        }
        if s.switch_depth > 8 {
            return Err(Error::range("steps.switch_depth", s.switch_depth, "[0, 8]"));
        }
        let st = &self.start;
        match st.from.as_str() {
            "classify" => {
                if let Some(r) = &st.regime {
                    if !Regime::ALL.iter().any(|x| x.name() == r && x.is_periodic()) {
                        return Err(Error::invalid(
                            "start.regime",
                            format!("\"{r}\" is not a periodic regime: bottom_T, both_T, both_2T or periodic"),
                        ));
                    }
                }
                if st.ics() == 0 || st.ics() > 10_000 {
                    return Err(Error::range("start.ics", st.ics(), "[1, 10000]"));
                }
                OrbitFilter::check_counts(st.period, st.impacts, st.top_hits, |k| format!("start.{k}"))?;
                if st.phase.is_some() || st.z.is_some() || st.v.is_some() {
                    return Err(Error::invalid("start.phase", "phase, z and v belong to from = \"state\""));
                }
            }
            "state" => {
                // the classifier's keys would be ignored: refused, as phase, z and v are above
                let given = [
                    ("start.regime", st.regime.is_some()),
                    ("start.period", st.period.is_some()),
                    ("start.impacts", st.impacts.is_some()),
                    ("start.top_hits", st.top_hits.is_some()),
                    ("start.ics", st.ics.is_some()),
                    ("start.seed", st.seed.is_some()),
                ];
                if let Some((k, _)) = given.iter().find(|g| g.1) {
                    return Err(Error::invalid(
                        k,
                        "belongs to from = \"classify\" (from = \"state\" starts from phase, z, v)",
                    ));
                }
                let need = |v: Option<f64>, k: &str| v.ok_or_else(|| Error::invalid(k, "missing (from = \"state\")"));
                let phase = check_range("start.phase", need(st.phase, "start.phase")?, 0.0, false, 1.0, true)?;
                let setup = self.fixed.with(p.name, p.start).setup()?;
                let d = setup.column().d;
                // the centre between the walls as they stand at that phase
                let off = shallowbox::with_solver!(&setup.solver(), s => s.wall_offset(phase * s.period()));
                check_range("start.z", need(st.z, "start.z")?, off - d, false, off + d, false)?;
                check_range("start.v", need(st.v, "start.v")?, -1e3, false, 1e3, false)?;
            }
            other => {
                return Err(Error::invalid("start.from", format!("\"{other}\": allowed \"classify\" or \"state\"")));
            }
        }
        Ok(())
    }

    fn options(&self) -> Options {
        let s = &self.steps;
        Options {
            range: [self.param.min, self.param.max],
            max_points: s.max_points,
            step: s.step,
            max_step: s.max_step,
            min_step: s.min_step,
            switch_depth: s.switch_depth,
            watch_gaps: true,
        }
    }

    /// The cycle and converged start at param.start.
    pub fn start_problem(&self) -> Result<(Problem, [f64; 3])> {
        let lam = self.param.start;
        let family = Family { fixed: self.fixed.clone(), params: vec![self.param.name] };
        let setup = family.setup(&[lam])?;
        let st = &self.start;
        let cp = ClassifyParams::default();
        let found: Option<(Cycle, [f64; 2])> = with_solver!(&setup.solver(), s => {
            if st.from == "state" {
                let t = PhaseTime { n: 0, tau: st.phase.unwrap_or(0.0) * s.period() };
                let vs = s.state_at(t, st.z.unwrap_or(0.0), st.v.unwrap_or(0.0));
                let d = s.column().d;
                let vs = shallowbox::impact::VState { y: vs.y.clamp(-d, d), ..vs };
                cycle_from_state(s, setup.rn, vs, &cp)
            } else {
                let f = OrbitFilter {
                    regime: st.regime.clone(),
                    period: st.period,
                    impacts: st.impacts,
                    top_hits: st.top_hits,
                };
                classified_cycle(s, setup.rn, st.ics(), st.seed(), &f)
            }
        });
        let (cycle, x) = found.ok_or_else(|| {
            Error::invalid(
                "start",
                format!(
                    "no periodic orbit free of sticking {} at {} = {lam}",
                    if st.from == "state" {
                        "reached from the given state"
                    } else {
                        "matching the filters found by the classifier"
                    },
                    self.param.name.key()
                ),
            )
        })?;
        let prob = Problem::new(family, cycle, lam).map_err(|e| Error::invalid("start", format!("{e:?}")))?;
        let z0 = prob
            .converge_at(x, lam)
            .map_err(|e| Error::invalid("start", format!("Newton's method did not converge on the orbit ({e:?})")))?;
        Ok((prob, z0))
    }
}

/// Marker colours of the located events.
fn event_color(k: EventKind) -> Option<[u8; 3]> {
    match k {
        EventKind::PeriodDoubling => Some([0, 0, 0]),
        EventKind::Fold => Some([230, 140, 0]),
        EventKind::BranchPoint => Some([0, 150, 70]),
        EventKind::NeimarkSacker => Some([140, 60, 170]),
        EventKind::Grazing => Some([0, 170, 180]),
        EventKind::Chatter => Some([150, 90, 40]),
        EventKind::Sticking => Some([120, 120, 120]),
        EventKind::Border => Some([210, 0, 210]),
        EventKind::RangeEnd | EventKind::Stopped => None,
    }
}

/// The CSV of all branches: one row per point, impacts in cycle order (rows of shorter cycles
/// leave the later impact columns empty).
pub fn branch_csv(key: &str, branches: &[Branch]) -> String {
    let mmax = branches.iter().map(|b| b.cycle.sides.len()).max().unwrap_or(0);
    let mut csv = String::from(key);
    for k in 1..=mmax {
        let _ = write!(csv, ",phase_{k},side_{k},v_out_{k}");
    }
    csv.push_str(",mu1_re,mu1_im,mu2_re,mu2_im,stable,event,min_gap,min_u_in,branch,parent,period,impacts\n");
    for (i, b) in branches.iter().enumerate() {
        for p in &b.points {
            let _ = write!(csv, "{}", p.lam);
            for k in 0..mmax {
                match p.eval.hits.get(k) {
                    Some(h) if k < b.cycle.sides.len() => {
                        let _ = write!(csv, ",{},{},{}", h.phase, h.side.name(), h.v_out);
                    }
                    _ => csv.push_str(",,,"),
                }
            }
            let [(a, b2), (c, d)] = p.mult;
            let ev = p.event.map_or("", |e| e.name());
            let parent = b.parent.map_or(String::new(), |x| x.to_string());
            // no interior turning point in any flight (or gaps not watched): undefined, empty
            let min_gap = if p.eval.min_gap.is_finite() { p.eval.min_gap.to_string() } else { String::new() };
            let _ = writeln!(
                csv,
                ",{a},{b2},{c},{d},{},{ev},{min_gap},{},{i},{parent},{},{}",
                p.stable as u8,
                p.eval.min_u_in,
                b.cycle.periods,
                b.cycle.sides.len()
            );
        }
    }
    csv
}

pub fn run(a: &ContinueArgs) -> Result<()> {
    let spec: ContinueSpec = read_spec(&a.spec)?;
    spec.check()?;
    // the outputs, checked before the overlay is read
    let dir = match &a.out {
        Some(d) => d.clone(),
        None => PathBuf::from(a.spec.file_stem().ok_or_else(|| Error::invalid("SPEC", "has no file name"))?),
    };
    let (csv_path, png_path) = (dir.join("branch.csv"), dir.join("branch.png"));
    let overlay_spec = spec.overlay.as_ref().map(|o| Path::new(&o.spec));
    let mut inputs = vec![("the spec file", a.spec.as_path())];
    inputs.extend(overlay_spec.map(|p| ("overlay.spec", p)));
    shallowbox::output::check_apart("--out", &[csv_path.clone(), png_path.clone()], &inputs)?;
    let overlay = match &spec.overlay {
        Some(o) => {
            // errors of the overlay's own spec name the key and its file
            if o.spec.as_os_str().is_empty() {
                return Err(Error::invalid("overlay.spec", "empty path: give a bifurcation spec file"));
            }
            // (the reader's errors name the file already; the check's do not)
            let b: BifSpec = read_spec(&o.spec).map_err(|e| Error::invalid("overlay.spec", e.to_string()))?;
            b.check().map_err(|e| Error::invalid("overlay.spec", format!("{}: {e}", o.spec.display())))?;
            if b.axis.param != spec.param.name {
                return Err(Error::invalid(
                    "overlay.spec",
                    format!(
                        "its axis.param is {}, the continuation follows {}",
                        b.axis.param.key(),
                        spec.param.name.key()
                    ),
                ));
            }
            let idx = match &o.curve {
                Some(l) => b.curves.iter().position(|c| &c.label == l).ok_or_else(|| {
                    let all: Vec<&str> = b.curves.iter().map(|c| c.label.as_str()).collect();
                    Error::invalid("overlay.curve", format!("\"{l}\" is not a curve of the spec: {}", all.join(", ")))
                })?,
                None => 0,
            };
            // the cloud must be of the same box and drive: compared at the continuation's start
            let p = &spec.param;
            let (mine, theirs) = (spec.fixed.with(p.name, p.start).setup()?, b.setup_at(idx, p.start)?);
            let differ = |x: f64, y: f64| (x - y).abs() > 1e-12 * x.abs().max(y.abs());
            let keys = [
                ("amp", mine.amp, theirs.amp),
                ("omega", mine.omega, theirs.omega),
                ("beta", mine.beta, theirs.beta),
                ("v0_wall", mine.v0_wall, theirs.v0_wall),
                ("height", mine.height, theirs.height),
                ("gravity", mine.gravity, theirs.gravity),
                ("rn", mine.rn, theirs.rn),
            ];
            if mine.profile != theirs.profile {
                return Err(Error::invalid("overlay.spec", "its curve has another profile than the continuation"));
            }
            if let Some((k, x, y)) = keys.iter().find(|(_, x, y)| differ(*x, *y)) {
                return Err(Error::invalid(
                    "overlay.spec",
                    format!("its curve is computed at {k} = {y}, the continuation at {k} = {x}: another setup"),
                ));
            }
            if !(b.axis.min < p.max && b.axis.max > p.min) {
                return Err(Error::invalid(
                    "overlay.spec",
                    format!(
                        "its axis [{}, {}] does not overlap the continuation's [{}, {}]",
                        b.axis.min, b.axis.max, p.min, p.max
                    ),
                ));
            }
            Some((b, idx))
        }
        None => None,
    };
    shallowbox::output::make_dir(&dir)?;
    // one run per output (the CSV's lock, held while the run writes)
    let _lock = shallowbox::output::lock(&csv_path)?;
    let t0 = std::time::Instant::now();
    let (prob, z0) = spec.start_problem()?;
    let branches = prob
        .branches(z0, &spec.options())
        .map_err(|e| Error::invalid("start", format!("the branch could not be started ({e:?})")))?;
    let secs = t0.elapsed().as_secs_f64();
    let key = spec.param.name.key();
    write_atomic(&csv_path, branch_csv(key, &branches).as_bytes())?;
    let cloud = match &overlay {
        Some((b, i)) => Some(cloud_of(b, *i)?),
        None => None,
    };
    draw(&png_path, &spec, &branches, cloud.as_ref()).inspect_err(|_| shallowbox::output::discard(&csv_path))?;
    let points: usize = branches.iter().map(|b| b.points.len()).sum();
    say!("{} branch(es), {points} points in {secs:.3} s", branches.len());
    for (i, b) in branches.iter().enumerate() {
        for p in b.points.iter().filter(|p| p.event.is_some()) {
            say!(
                "  branch {i} (period {}T, {} impacts): {} at {key} = {}",
                b.cycle.periods,
                b.cycle.sides.len(),
                p.event.unwrap().name(),
                p.lam
            );
        }
    }
    say!("wrote {} and {}", csv_path.display(), png_path.display());
    Ok(())
}

/// The bifurcation cloud of curve `i` of `b`: (parameter, v_out) at the top and bottom walls.
type Cloud = (Vec<(f64, f64)>, Vec<(f64, f64)>);

fn cloud_of(b: &BifSpec, i: usize) -> Result<Cloud> {
    use rayon::prelude::*;
    let cells: Vec<Result<_>> = (0..b.axis.n).into_par_iter().map(|j| runs_at(b, i, j)).collect();
    let (mut top, mut bot) = (Vec::new(), Vec::new());
    for (j, runs) in cells.into_iter().enumerate() {
        let x = b.axis.value(j);
        for r in runs? {
            top.extend(r.top.v.iter().map(|(v, _)| (x, *v)));
            bot.extend(r.bottom.v.iter().map(|(v, _)| (x, *v)));
        }
    }
    Ok((top, bot))
}

fn draw(path: &Path, spec: &ContinueSpec, branches: &[Branch], cloud: Option<&Cloud>) -> Result<()> {
    let p = &spec.param;
    let x = Axis::new(p.name.label(), p.min, p.max);
    let mut panels = Vec::new();
    for (side, name) in [(Side::Top, "top wall"), (Side::Bottom, "bottom wall")] {
        let mut series = Vec::new();
        if let Some((top, bot)) = cloud {
            let pts = if side == Side::Top { top } else { bot };
            series.push(Series {
                label: "bifurcation diagram".into(),
                color: [185, 185, 185],
                points: pts.clone(),
                style: Style::Points,
            });
        }
        for (i, b) in branches.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let mut label = format!("branch {i}: period {}T, {} impacts", b.cycle.periods, b.cycle.sides.len());
            // a branch too short to see at the axis' scale says where it is
            let (lo, hi) =
                b.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| (l.min(q.lam), h.max(q.lam)));
            if lo <= hi && hi - lo < 0.01 * (p.max - p.min) {
                let sym = p.name.label().split(' ').next().unwrap_or("");
                let _ = write!(label, " (only {sym} = {:.5}–{:.5})", lo, hi);
            }
            let mut first = true;
            for k in (0..b.cycle.sides.len()).filter(|&k| b.cycle.sides[(k + 1) % b.cycle.sides.len()] == side) {
                // runs of equal stability, each drawn solid (stable) or dashed (unstable)
                let mut run: Vec<(f64, f64)> = Vec::new();
                let mut stable = None;
                let flush = |run: &mut Vec<(f64, f64)>, st: bool, series: &mut Vec<Series>, first: &mut bool| {
                    if run.len() >= 2 {
                        series.push(Series {
                            label: if *first && st { label.clone() } else { String::new() },
                            color,
                            points: std::mem::take(run),
                            style: if st { Style::Line } else { Style::Dashed },
                        });
                        if st {
                            *first = false;
                        }
                    }
                    run.clear();
                };
                for q in &b.points {
                    let pt = (q.lam, q.eval.hits[k].v_out);
                    if stable.is_some_and(|s| s != q.stable) {
                        let last = *run.last().unwrap();
                        flush(&mut run, stable.unwrap(), &mut series, &mut first);
                        run.push(last);
                    }
                    stable = Some(q.stable);
                    run.push(pt);
                }
                if let Some(st) = stable {
                    flush(&mut run, st, &mut series, &mut first);
                }
            }
            if first {
                // no stable part on this panel: the label goes with the dashes
                if let Some(s) = series.iter_mut().rev().find(|s| s.color == color && s.label.is_empty()) {
                    s.label = label.clone();
                }
            }
        }
        series.push(Series {
            label: "unstable (dashed)".into(),
            color: [60, 60, 60],
            points: vec![(f64::NAN, f64::NAN); 2],
            style: Style::Dashed,
        });
        for kind in [
            EventKind::PeriodDoubling,
            EventKind::Fold,
            EventKind::BranchPoint,
            EventKind::NeimarkSacker,
            EventKind::Grazing,
            EventKind::Chatter,
            EventKind::Sticking,
            EventKind::Border,
        ] {
            let pts: Vec<(f64, f64)> = branches
                .iter()
                .flat_map(|b| {
                    let m = b.cycle.sides.len();
                    b.points.iter().filter(move |q| q.event == Some(kind)).flat_map(move |q| {
                        (0..m)
                            .filter(move |&k| b.cycle.sides[(k + 1) % m] == side)
                            .map(move |k| (q.lam, q.eval.hits[k].v_out))
                    })
                })
                .collect();
            if let (false, Some(c)) = (pts.is_empty(), event_color(kind)) {
                series.push(Series {
                    label: kind.name().replace('_', " "),
                    color: c,
                    points: pts,
                    style: Style::Points,
                });
            }
        }
        let ys = series.iter().filter(|s| s.label != "bifurcation diagram").flat_map(|s| s.points.iter().map(|p| p.1));
        let cl = cloud.map(|(t, b)| if side == Side::Top { t } else { b });
        let y = padded_range(ys.chain(cl.into_iter().flatten().map(|p| p.1)));
        panels.push(XyPanel {
            title: name.into(),
            x: x.clone(),
            y: Axis::new("v after impact (√(gσ))", y.0, y.1),
            series,
        });
    }
    let title = spec.title.clone().unwrap_or_else(|| format!("Continuation in {}", p.name.key()));
    xy_panels(path, &title, &panels, 2)
}
