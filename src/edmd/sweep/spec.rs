//! Contrast-sweep specs (TOML): a base EDMD scene, overrides, axes over any scene key, figures.
//! Every point is a complete scene; all of them are built and validated before any run.
use crate::edmd::Scene;
use crate::error::{check_range, short, Error, Result};
use crate::seed::mix;
use crate::spec_file::{spec_error, spec_error_at};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;
use toml::{Table, Value};

/// Areal density of a monolayer (grains/σ²): MODEL.md's N = 410 ↔ 0.93 in 90.01σ × 4.65σ.
pub const MONOLAYER_DENSITY: f64 = 1.054;

/// The pseudo-key giving N as a fraction of N_monolayer = density · lx · ly (N is rounded).
pub const N_FRACTION_KEY: &str = "grains.n_over_monolayer";

/// The pseudo-key numbering independent repeats of a point (values 0, 1, …): points that differ
/// only in it differ only in their seed. With `same_seed`, replica r starts every point from the
/// placement of seed index r (so a scan over another key repeats the same r starts).
pub const REPLICA_KEY: &str = "replica";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub title: Option<String>,
    /// Output prefix: PREFIX.csv, PREFIX.timing.csv (relative to the working directory).
    pub out: Option<String>,
    /// Sweep seed; point p runs with grains.seed = mix(seed, p) >> 1 (63 bits: TOML integers).
    #[serde(default = "one")]
    pub seed: u64,
    /// Blocks for the standard error of the time averages.
    #[serde(default = "ten")]
    pub blocks: usize,
    /// Also measure the contrast of strips along y (columns cy, cy_se).
    #[serde(default)]
    pub y_strips: bool,
    /// Every point starts from the same placement (the seed of point 0): for studies of a
    /// model parameter at one physical point, where a change of seed would blur the effect.
    #[serde(default)]
    pub same_seed: bool,
    /// Grains per σ² in a monolayer (N_monolayer = density · lx · ly).
    #[serde(default = "density")]
    pub monolayer_density: f64,
    /// Stop a point after this many events (columns t_end, truncated say where it stopped).
    pub max_events_per_point: Option<u64>,
    /// Converged points: a point whose contrast has not converged by run.periods (the means of
    /// c over the two halves of its averaging window differ by more than two standard errors)
    /// runs on, its length doubling and its warm-up growing in proportion, up to this time
    /// (columns converged, t_avg_from, t_end). Absent: every point runs run.periods.
    pub max_periods: Option<f64>,
    /// Random placements of each N whose mean contrast is the column c_rand (c_excess = c − c_rand).
    #[serde(default = "hundred")]
    pub random_samples: u64,
    /// Base scene file (relative to the working directory); or give it inline as [scene].
    pub scene_file: Option<String>,
    pub scene: Option<Table>,
    /// Overrides of the base scene, by dotted key ("run.periods" = 800) or as sub-tables.
    #[serde(default)]
    pub set: Table,
    #[serde(default)]
    pub axis: Vec<AxisDef>,
    #[serde(default)]
    pub figure: Vec<FigureSpec>,
    /// Per-point time series and top views (for a few points, e.g. the sawtooth scene).
    pub trace: Option<TraceSpec>,
    /// The full-resolution variant (`--full`): replaces `out` and `max_periods`, adds `set`,
    /// replaces axes by key.
    pub full: Option<FullSpec>,
}

fn one() -> u64 {
    1
}
fn ten() -> usize {
    10
}
fn hundred() -> u64 {
    100
}
fn density() -> f64 {
    MONOLAYER_DENSITY
}

/// A swept key: explicit `values`, or `n` evenly spaced values from `min` to `max` inclusive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisDef {
    pub key: String,
    pub values: Option<Vec<Value>>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub n: Option<usize>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullSpec {
    pub out: Option<String>,
    /// The full run's `max_periods` (default: the spec's; at least the full run's run.periods).
    pub max_periods: Option<f64>,
    #[serde(default)]
    pub set: Table,
    #[serde(default)]
    pub axis: Vec<AxisDef>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceSpec {
    /// Directory for DIR/point_PPPP_timeseries.csv, contrast PNG and top views.
    pub dir: String,
    /// Samples between top views (0: only the last).
    #[serde(default)]
    pub snapshot_every: u64,
    /// Trace only these points (indices); absent: every point.
    pub points: Option<Vec<u64>>,
}

impl TraceSpec {
    /// Whether point `p` is traced.
    pub fn traces(&self, p: u64) -> bool {
        self.points.as_ref().is_none_or(|v| v.contains(&p))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FigureKind {
    /// A value (default c) over two columns.
    Heatmap,
    /// A value (default c ± c_se) against one column, one curve per value of `series`.
    Curves,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    pub kind: FigureKind,
    /// PNG path (relative to the working directory).
    pub file: String,
    pub title: Option<String>,
    pub x: String,
    /// heatmap: the second column; curves: the plotted value (default c)
    pub y: Option<String>,
    /// heatmap value (default c)
    pub z: Option<String>,
    /// curves: error-bar column (default c_se; "" for none)
    pub err: Option<String>,
    pub series: Option<String>,
    /// curves: only these values of `series`
    pub only: Option<Vec<f64>>,
    /// curves: one RGB colour per curve, in order
    #[serde(default, deserialize_with = "crate::spec_file::exact_list")]
    pub colors: Option<Vec<[u8; 3]>>,
    pub series_label: Option<String>,
    pub x_label: Option<String>,
    pub y_label: Option<String>,
    pub z_label: Option<String>,
    pub zmin: Option<f64>,
    pub zmax: Option<f64>,
    /// heatmap: a second panel, to the right, of this column (its own title, label and range)
    pub z2: Option<String>,
    pub z2_title: Option<String>,
    pub z2_label: Option<String>,
    pub z2min: Option<f64>,
    pub z2max: Option<f64>,
    /// curves: a second panel, to the right, of this column (error bars `y2_err`, default none)
    pub y2: Option<String>,
    pub y2_err: Option<String>,
    pub y2_title: Option<String>,
    pub y2_label: Option<String>,
    pub y2min: Option<f64>,
    pub y2max: Option<f64>,
    pub ymin: Option<f64>,
    pub ymax: Option<f64>,
}

/// A spec with its base scene read, overrides applied and axes expanded: all a run depends on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Resolved {
    pub title: String,
    pub out: String,
    pub seed: u64,
    pub blocks: usize,
    pub y_strips: bool,
    pub same_seed: bool,
    pub monolayer_density: f64,
    pub max_events: Option<u64>,
    pub max_periods: Option<f64>,
    pub random_samples: u64,
    pub base: Table,
    pub axes: Vec<(String, Vec<Value>)>,
    /// The base scene's file, if it has one (an input no output may overwrite).
    #[serde(skip)]
    pub scene_file: Option<String>,
    #[serde(skip)]
    pub figures: Vec<FigureSpec>,
    #[serde(skip)]
    pub trace: Option<TraceSpec>,
}

/// One point of a sweep: its index, coordinates and scene.
#[derive(Debug, Clone)]
pub struct Point {
    pub index: u64,
    pub values: Vec<Value>,
    pub scene: Scene,
}

fn one_line(s: String) -> String {
    s.replace('\n', " ")
}

/// Set `path` (dotted) in `t` to `v`, creating tables; a float with an integral value becomes an
/// integer where the table already holds an integer.
fn set_path(t: &mut Table, path: &str, v: &Value) -> std::result::Result<(), String> {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().filter(|s| !s.is_empty()).ok_or_else(|| "empty key".to_string())?;
    let mut cur = t;
    for p in parts {
        if p.is_empty() {
            return Err("empty key segment".into());
        }
        let e = cur.entry(p.to_string()).or_insert_with(|| Value::Table(Table::new()));
        cur = e.as_table_mut().ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    let val = match (cur.get(last), v) {
        (Some(Value::Integer(_)), Value::Float(f)) => {
            if f.fract() != 0.0 || !f.is_finite() || f.abs() > 9e15 {
                return Err(format!("needs an integer, got {f}"));
            }
            Value::Integer(*f as i64)
        }
        _ => v.clone(),
    };
    cur.insert(last.to_string(), val);
    Ok(())
}

/// Apply an override table (dotted keys or nested tables) to `t`.
fn apply_set(t: &mut Table, set: &Table, prefix: &str) -> Result<()> {
    for (k, v) in set {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(sub) => apply_set(t, sub, &key)?,
            _ => set_path(t, &key, v).map_err(|m| Error::invalid(&format!("set.{key}"), m))?,
        }
    }
    Ok(())
}

/// The dotted keys of the values an override table sets ("drive.beta"), sub-tables flattened.
fn set_keys(set: &Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in set {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(sub) => set_keys(sub, &key, out),
            _ => out.push(key),
        }
    }
}

/// Keys that set the same thing: grains.n_over_monolayer replaces grains.n.
fn same_key(a: &str, b: &str) -> bool {
    fn n(k: &str) -> &str {
        if k == N_FRACTION_KEY {
            "grains.n"
        } else {
            k
        }
    }
    n(a) == n(b)
}

/// An output prefix names a file to come: PREFIX.csv next to PREFIX.timing.csv. Refused: a
/// prefix without a file name (ending in `/`, `.` or `..`) and an existing directory.
fn check_prefix(key: &str, out: &str) -> Result<()> {
    if out.trim().is_empty() {
        // an empty `out` is refused where it is used (it may be replaced by --out)
        return Ok(());
    }
    let last = out.rsplit('/').next().unwrap_or("");
    if last.is_empty() || last == "." || last == ".." {
        return Err(Error::invalid(
            key,
            format!("`{out}` has no file name: give a prefix such as results/sweeps/name (for name.csv)"),
        ));
    }
    if Path::new(out).is_dir() {
        return Err(Error::invalid(
            key,
            format!("`{out}` is a directory: give a prefix of a file in it, e.g. {out}/sweep (for sweep.csv)"),
        ));
    }
    Ok(())
}

impl AxisDef {
    fn expand(&self, name: &str) -> Result<Vec<Value>> {
        match (&self.values, self.min, self.max, self.n) {
            (Some(v), None, None, None) => {
                if v.is_empty() {
                    return Err(Error::invalid(&format!("{name}.values"), "empty list"));
                }
                for x in v {
                    if let Value::String(s) = x {
                        if s.contains(',') || s.contains('"') || s.contains('\n') {
                            return Err(Error::invalid(
                                &format!("{name}.values"),
                                format!("{s:?} contains , \" or a newline"),
                            ));
                        }
                    }
                    if matches!(x, Value::Table(_) | Value::Array(_) | Value::Datetime(_)) {
                        return Err(Error::invalid(&format!("{name}.values"), "numbers, strings or booleans only"));
                    }
                }
                Ok(v.clone())
            }
            (None, Some(lo), Some(hi), Some(n)) => {
                check_range(&format!("{name}.min"), lo, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
                check_range(&format!("{name}.max"), hi, lo, false, f64::INFINITY, true).map_err(|_| {
                    Error::range(&format!("{name}.max"), hi, &format!("[min = {lo}, inf) (empty range)"))
                })?;
                if n == 0 || n > 100_000 {
                    return Err(Error::range(&format!("{name}.n"), n, "[1, 100000]"));
                }
                if n > 1 && hi == lo {
                    return Err(Error::invalid(&format!("{name}.max"), format!("equals min = {lo} with n = {n} > 1")));
                }
                if n == 1 && hi != lo {
                    return Err(Error::invalid(
                        &format!("{name}.max"),
                        format!("differs from min = {lo} with n = 1 (the axis would hold min alone): give max = min, or n ≥ 2"),
                    ));
                }
                Ok((0..n)
                    .map(|i| {
                        let x = if n == 1 { lo } else { lo + i as f64 * (hi - lo) / (n - 1) as f64 };
                        // 12 significant digits keep grid values like 0.22 exact in the CSV
                        Value::Float(format!("{x:.12e}").parse().unwrap_or(x))
                    })
                    .collect())
            }
            _ => Err(Error::invalid(
                name,
                format!("key `{}`: give either values = [...] or all of min, max, n", self.key),
            )),
        }
    }
}

/// grains.seed of point `p`: the sweep seed mixed with the point index, kept to 63 bits.
pub fn point_seed(seed: u64, p: u64) -> u64 {
    mix(seed, p) >> 1
}

/// Text of a value as it appears in the CSV.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::Float(f) => f.to_string(),
        Value::Integer(i) => i.to_string(),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// The `--full` name of a figure: a.png → a_full.png.
fn full_name(file: &str) -> String {
    match file.rsplit_once('.').filter(|(stem, ext)| !stem.is_empty() && !ext.contains('/')) {
        Some((stem, ext)) => format!("{stem}_full.{ext}"),
        None => format!("{file}_full"),
    }
}

impl SweepSpec {
    /// Read the base scene, apply `set` (and the `full` variant), expand and check the axes.
    pub fn resolve(&self, full: bool) -> Result<Resolved> {
        check_range("blocks", self.blocks as f64, 2.0, false, 10_000.0, false)?;
        check_range("monolayer_density", self.monolayer_density, 0.0, true, 10.0, false)?;
        if self.max_events_per_point == Some(0) {
            return Err(Error::range("max_events_per_point", 0, "[1, 2^64)"));
        }
        let mut max_periods = self.max_periods;
        if let Some(m) = max_periods {
            check_range("max_periods", m, 0.0, true, 1e9, false)?;
        }
        check_range("random_samples", self.random_samples as f64, 1.0, false, 1e5, false)?;
        let mut base = match (&self.scene_file, &self.scene) {
            (Some(p), None) => {
                let text = crate::output::read_spec_text(std::path::Path::new(p))
                    .map_err(|e| Error::invalid("scene_file", e.to_string()))?;
                toml::from_str::<Table>(&text).map_err(|e| spec_error(&format!("scene_file {p}"), &text, &e))?
            }
            (None, Some(t)) => t.clone(),
            _ => {
                return Err(Error::invalid(
                    "scene_file",
                    "give exactly one of scene_file = \"PATH\" and an inline [scene] table",
                ))
            }
        };
        apply_set(&mut base, &self.set, "")?;
        let mut defs = self.axis.clone();
        let mut out = self.out.clone();
        if let Some(o) = &out {
            check_prefix("out", o)?;
        }
        let mut set_by = Vec::new();
        set_keys(&self.set, "", &mut set_by);
        let mut set_by: Vec<(String, String)> = set_by.into_iter().map(|k| (format!("set.\"{k}\""), k)).collect();
        if full {
            let f = self
                .full
                .as_ref()
                .ok_or_else(|| Error::invalid("full", "--full given but the spec has no [full] table"))?;
            apply_set(&mut base, &f.set, "").map_err(|e| Error::invalid("full", e.to_string()))?;
            let mut full_keys = Vec::new();
            set_keys(&f.set, "", &mut full_keys);
            set_by.extend(full_keys.into_iter().map(|k| (format!("full.set.\"{k}\""), k)));
            if let Some(m) = f.max_periods {
                check_range("full.max_periods", m, 0.0, true, 1e9, false)?;
                max_periods = Some(m);
            }
            if let Some(o) = &f.out {
                check_prefix("full.out", o)?;
            }
            for a in &f.axis {
                match defs.iter_mut().find(|d| d.key == a.key) {
                    Some(d) => *d = a.clone(),
                    None => defs.push(a.clone()),
                }
            }
            out = f.out.clone().or_else(|| out.map(|o| format!("{o}_full")));
            if out.is_some() && out == self.out {
                return Err(Error::invalid(
                    "full.out",
                    "is the default-resolution `out`: give the full run its own prefix",
                ));
            }
        }
        let mut keys = BTreeSet::new();
        let mut axes = Vec::new();
        for (i, a) in defs.iter().enumerate() {
            let name = format!("axis[{i}]");
            if a.key == "grains.seed" {
                return Err(Error::invalid(&format!("{name}.key"), "grains.seed is set per point from the sweep seed"));
            }
            if !keys.insert(a.key.clone()) {
                return Err(Error::invalid(&format!("{name}.key"), format!("`{}` is swept twice", a.key)));
            }
            // an axis sets its key at every point: a fixed value of it in `set` would be lost
            if let Some((what, _)) = set_by.iter().find(|(_, k)| same_key(k, &a.key)) {
                return Err(Error::invalid(
                    &format!("{name}.key"),
                    format!("`{}` is swept and also fixed by {what}: remove one of them", a.key),
                ));
            }
            axes.push((a.key.clone(), a.expand(&name)?));
        }
        if axes.iter().any(|a| a.0 == N_FRACTION_KEY) && axes.iter().any(|a| a.0 == "grains.n") {
            return Err(Error::invalid("axis", "sweep grains.n or grains.n_over_monolayer, not both"));
        }
        let total = axes.iter().try_fold(1u64, |acc, a| acc.checked_mul(a.1.len() as u64)).unwrap_or(u64::MAX);
        if total > 1_000_000 {
            return Err(Error::range("axis", total, "[1, 1000000] points"));
        }
        if let Some(t) = &self.trace {
            if t.dir.is_empty() {
                return Err(Error::invalid("trace.dir", "empty"));
            }
            if let Some(k) = t.points.iter().flatten().find(|&&k| k >= total) {
                return Err(Error::range("trace.points", k, &format!("[0, {}] (the point indices)", total - 1)));
            }
        }
        Ok(Resolved {
            title: self.title.clone().unwrap_or_else(|| "contrast sweep".into()),
            out: out.ok_or_else(|| Error::invalid("out", "missing: give out = \"PREFIX\" or --out"))?,
            seed: self.seed,
            blocks: self.blocks,
            y_strips: self.y_strips,
            same_seed: self.same_seed,
            monolayer_density: self.monolayer_density,
            max_events: self.max_events_per_point,
            max_periods,
            random_samples: self.random_samples,
            base,
            axes,
            scene_file: self.scene_file.clone(),
            // the full variant draws next to its own CSV, never over the default-resolution figures
            figures: self
                .figure
                .iter()
                .map(|f| FigureSpec { file: if full { full_name(&f.file) } else { f.file.clone() }, ..f.clone() })
                .collect(),
            trace: self
                .trace
                .as_ref()
                .map(|t| TraceSpec { dir: if full { format!("{}_full", t.dir) } else { t.dir.clone() }, ..t.clone() }),
        })
    }
}

impl Resolved {
    pub fn total(&self) -> u64 {
        self.axes.iter().map(|a| a.1.len() as u64).product()
    }

    /// Coordinates of point `p` (first axis slowest).
    pub fn coords(&self, p: u64) -> Vec<Value> {
        let mut rest = p;
        let mut c = vec![Value::Boolean(false); self.axes.len()];
        for (j, a) in self.axes.iter().enumerate().rev() {
            let m = a.1.len() as u64;
            c[j] = a.1[(rest % m) as usize].clone();
            rest /= m;
        }
        c
    }

    /// "drive.beta = 0.22, grains.n = 410"
    pub fn describe(&self, values: &[Value]) -> String {
        let parts: Vec<String> =
            self.axes.iter().zip(values).map(|(a, v)| format!("{} = {}", a.0, value_text(v))).collect();
        if parts.is_empty() {
            "the scene".into()
        } else {
            parts.join(", ")
        }
    }

    /// grains.seed of point `p`: from its index, or with `same_seed` from its replica (0 without
    /// a replica axis).
    pub fn seed_of(&self, p: u64) -> u64 {
        let index = if self.same_seed {
            let values = self.coords(p);
            self.axes
                .iter()
                .zip(&values)
                .find(|(a, _)| a.0 == REPLICA_KEY)
                .and_then(|(_, v)| v.as_integer().or_else(|| v.as_float().map(|f| f as i64)))
                .map_or(0, |r| r as u64)
        } else {
            p
        };
        point_seed(self.seed, index)
    }

    /// The scene of point `p` (validated).
    pub fn point(&self, p: u64) -> Result<Point> {
        let values = self.coords(p);
        let mut t = self.base.clone();
        let at = || format!("point {p} ({})", self.describe(&values));
        for ((key, _), v) in self.axes.iter().zip(&values) {
            if key != REPLICA_KEY {
                set_path(&mut t, key, v).map_err(|m| Error::invalid(&format!("{} ({key})", at()), m))?;
            }
        }
        set_path(&mut t, "grains.seed", &Value::Integer(self.seed_of(p) as i64))
            .map_err(|m| Error::invalid("scene.grains", m))?;
        self.fraction_to_n(&mut t).map_err(|m| Error::invalid(&at(), m))?;
        let text = toml::to_string(&t).map_err(|e| Error::invalid(&at(), e.to_string()))?;
        let scene: Scene = toml::from_str(&text).map_err(|e| spec_error_at(&at(), &text, &e, false))?;
        scene.validate().map_err(|e| Error::invalid(&at(), one_line(e.to_string())))?;
        self.check_max_periods(scene.run.periods, || format!(" at {}", at()))?;
        Ok(Point { index: p, values, scene })
    }

    /// Replace grains.n_over_monolayer by grains.n = round(f · density · lx · ly).
    fn fraction_to_n(&self, t: &mut Table) -> std::result::Result<(), String> {
        let f = match t.get_mut("grains").and_then(|g| g.as_table_mut()).and_then(|g| g.remove("n_over_monolayer")) {
            None => return Ok(()),
            Some(Value::Float(f)) => f,
            Some(Value::Integer(i)) => i as f64,
            Some(v) => return Err(format!("{N_FRACTION_KEY} = {v} is not a number")),
        };
        let get = |k: &str| t.get("box").and_then(|b| b.get(k)).and_then(number);
        let (lx, ly) = (get("lx").ok_or("box.lx missing")?, get("ly").ok_or("box.ly missing")?);
        if !(f.is_finite() && f > 0.0) {
            return Err(format!("{N_FRACTION_KEY} = {f} is out of range: allowed (0, inf)"));
        }
        let n = self.n_of_fraction(f, lx, ly);
        if n < 1.0 {
            return Err(format!(
                "{N_FRACTION_KEY} = {} gives grains.n = round({} × {} × {}) = 0 in this box: allowed ≥ {}",
                short(f),
                short(f),
                short(self.monolayer_density),
                short(lx * ly),
                short(0.5 / (self.monolayer_density * lx * ly))
            ));
        }
        set_path(t, "grains.n", &Value::Integer(n as i64))
    }

    /// grains.n for N/N_monolayer = `f` in an lx × ly box (before the check that it is ≥ 1).
    fn n_of_fraction(&self, f: f64, lx: f64, ly: f64) -> f64 {
        (f * self.monolayer_density * lx * ly).round()
    }

    /// Two values of a grains.n_over_monolayer axis that round to the same grains.n in one of the
    /// swept boxes would run one density twice under two labels.
    fn check_fraction_rounding(&self) -> Result<()> {
        let Some(i) = self.axes.iter().position(|a| a.0 == N_FRACTION_KEY) else {
            return Ok(());
        };
        let side = |k: &str| -> Vec<f64> {
            match self.axes.iter().find(|a| a.0 == format!("box.{k}")) {
                Some(a) => a.1.iter().filter_map(number).collect(),
                None => self.base.get("box").and_then(|b| b.get(k)).and_then(number).into_iter().collect(),
            }
        };
        for lx in side("lx") {
            for ly in side("ly") {
                let mut seen: Vec<(i64, f64)> = Vec::new();
                for f in self.axes[i].1.iter().filter_map(number) {
                    let n = self.n_of_fraction(f, lx, ly) as i64;
                    if let Some(&(_, g)) = seen.iter().find(|&&(m, _)| m == n) {
                        return Err(Error::invalid(
                            &format!("axis[{i}] ({N_FRACTION_KEY})"),
                            format!(
                                "values {} and {} both give grains.n = {n} in the {} × {} box",
                                short(g),
                                short(f),
                                short(lx),
                                short(ly)
                            ),
                        ));
                    }
                    seen.push((n, f));
                }
            }
        }
        Ok(())
    }

    /// A point runs at least run.periods: a `max_periods` below it would never be reached.
    fn check_max_periods(&self, periods: f64, at: impl Fn() -> String) -> Result<()> {
        match self.max_periods {
            Some(m) if m < periods => {
                let swept = self.axes.iter().any(|a| a.0 == "run.periods");
                Err(Error::range(
                    "max_periods",
                    short(m),
                    &format!("[run.periods = {}, 1e9]{}", short(periods), if swept { at() } else { String::new() }),
                ))
            }
            _ => Ok(()),
        }
    }

    /// N_monolayer of a scene.
    pub fn n_monolayer(&self, sc: &Scene) -> f64 {
        self.monolayer_density * sc.bx.lx * sc.bx.ly
    }

    /// The scenes checked before any work: the base scene, each axis key alone, no value swept
    /// twice. (`validate`, in `run.rs`, adds the figures and the placements.)
    pub fn check_scenes(&self) -> Result<()> {
        let mut t = self.base.clone();
        self.fraction_to_n(&mut t).map_err(|m| Error::invalid("set", m))?;
        let text = toml::to_string(&t).map_err(|e| Error::invalid("scene", e.to_string()))?;
        match toml::from_str::<Scene>(&text) {
            Err(e) => return Err(spec_error_at("scene (base scene with set applied)", &text, &e, false)),
            Ok(sc) if !self.axes.iter().any(|a| a.0 == "run.periods") => {
                self.check_max_periods(sc.run.periods, String::new)?;
            }
            Ok(_) => {}
        }
        for (i, (key, vals)) in self.axes.iter().enumerate() {
            let mut t = self.base.clone();
            let name = format!("axis[{i}].key = \"{key}\"");
            set_path(&mut t, key, &vals[0]).map_err(|m| Error::invalid(&name, m))?;
            if key == REPLICA_KEY {
                let ok = vals.iter().all(|v| {
                    v.as_integer().is_some_and(|i| (0..=1_000_000).contains(&i))
                        || v.as_float().is_some_and(|f| f.fract() == 0.0 && (0.0..=1e6).contains(&f))
                });
                if !ok {
                    return Err(Error::invalid(&name, "replica values are whole numbers in [0, 1000000]"));
                }
                continue;
            }
            if key != N_FRACTION_KEY {
                let text = toml::to_string(&t).map_err(|e| Error::invalid(&name, e.to_string()))?;
                if let Err(e) = toml::from_str::<Scene>(&text) {
                    return Err(spec_error_at(&name, &text, &e, false));
                }
            }
        }
        for (i, (key, vals)) in self.axes.iter().enumerate() {
            for (j, v) in vals.iter().enumerate() {
                if vals[..j].contains(v) {
                    return Err(Error::invalid(
                        &format!("axis[{i}] ({key})"),
                        format!("value {} appears twice", value_text(v)),
                    ));
                }
            }
        }
        self.check_fraction_rounding()
    }

    /// The placement of the grains for each distinct (N, box) among `points`.
    pub fn check_placements(&self, points: &[u64]) -> Result<()> {
        let mut seen = BTreeSet::new();
        for &p in points {
            let pt = self.point(p)?;
            let b = &pt.scene.bx;
            let key = (pt.scene.grains.n, b.lx.to_bits(), b.ly.to_bits(), b.height.to_bits());
            if seen.insert(key) {
                crate::edmd::start(&pt.scene).map_err(|e| {
                    Error::invalid(&format!("point {p} ({})", self.describe(&pt.values)), one_line(e.to_string()))
                })?;
            }
        }
        Ok(())
    }
}

/// A TOML number (float or integer) as f64.
fn number(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Load a sweep spec file (unknown keys rejected by name, one-line errors).
pub fn load(path: &Path) -> Result<SweepSpec> {
    crate::spec_file::read_spec(path)
}
