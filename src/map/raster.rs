//! Regime maps: a grid of parameter points classified in parallel (rayon), streamed to CSV row by
//! row in a fixed order so the bytes do not depend on the thread count; resumable after a kill.
use super::overlay::{boundaries, Boundary, BoundarySpec};
use super::spec::{check_corners, AxisSpec, Fixed, Param};
use crate::error::{check_range, Error, Result};
use crate::map::classify::{classify_point, Attractor, ClassifyParams, Exponents, Regime};
use crate::output::{partial_path, SealedRows};
use crate::render::{self, Axis, CatPanel, Category};
use crate::seed::mix;
use crate::with_solver;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Palette {
    /// The paper's: red bottom_T, blue both_T, green both_2T, white everything else.
    #[default]
    Paper,
    /// Higher periods, chaos, sticking and multistability (lighter tint) told apart.
    Rich,
}

/// Several maps side by side, one per value of `param` (e.g. the nine β panels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Panels {
    pub param: Param,
    pub values: Vec<f64>,
    #[serde(default = "three")]
    pub cols: usize,
}
fn three() -> usize {
    3
}

/// Most pixels a map (all panels together) may have: 10⁸, 100 MB of pixel codes.
pub const MAX_PIXELS: u64 = 100_000_000;

/// Initial conditions per pixel when a spec gives no `ics`.
const DEFAULT_ICS: u64 = 4;

/// Largest budget of impacts for a chaotic run's exponents (`classify.lyap_impacts`,
/// `classify --lyapunov-impacts`): about a minute of one sine run.
pub const MAX_LYAP_IMPACTS: u64 = 1_000_000_000;

/// A regime-map spec file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    pub title: Option<String>,
    /// Output prefix: PREFIX.csv and PREFIX.png (relative to the working directory).
    pub out: Option<String>,
    pub palette: Option<Palette>,
    /// Initial conditions per pixel (default 4).
    pub ics: Option<u64>,
    pub seed: Option<u64>,
    pub x: AxisSpec,
    pub y: AxisSpec,
    #[serde(default)]
    pub fixed: Fixed,
    pub panels: Option<Panels>,
    pub classify: Option<ClassifyParams>,
    /// Exact boundaries drawn over the raster (two-parameter continuation), PREFIX.curves.csv.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<BoundarySpec>,
}

impl MapSpec {
    /// Everything checked before any work.
    pub fn validate(&self) -> Result<()> {
        if self.x.param == self.y.param {
            return Err(Error::invalid("y.param", "must differ from x.param"));
        }
        if self.ics == Some(0) {
            return Err(Error::range("ics", 0, "[1, 1000]"));
        }
        if let Some(k) = self.ics.filter(|k| *k > 1000) {
            return Err(Error::range("ics", k, "[1, 1000]"));
        }
        // one byte per pixel is held for the figure
        let pixels = (self.x.n as u64) * (self.y.n as u64) * self.panels.as_ref().map_or(1, |p| p.values.len() as u64);
        if pixels > MAX_PIXELS {
            return Err(Error::range("x.n × y.n × panels", pixels, &format!("[1, {MAX_PIXELS}] pixels")));
        }
        let panels: Vec<Option<f64>> = match &self.panels {
            Some(p) => {
                if p.values.is_empty() {
                    return Err(Error::invalid("panels.values", "empty list"));
                }
                if let Some(k) = (1..p.values.len()).find(|&k| p.values[..k].contains(&p.values[k])) {
                    return Err(Error::invalid(
                        &format!("panels.values[{k}]"),
                        format!("{} is given twice (a panel would be computed again)", p.values[k]),
                    ));
                }
                if p.cols == 0 {
                    return Err(Error::range("panels.cols", 0, "[1, 100]"));
                }
                if p.param == self.x.param || p.param == self.y.param {
                    return Err(Error::invalid("panels.param", "must differ from the map axes"));
                }
                if p.values.len() > 1000 {
                    return Err(Error::range(
                        "panels.values",
                        format!("{} values", p.values.len()),
                        "1 to 1000 values",
                    ));
                }
                render::check_panels_fit(p.values.len(), p.cols, &palette(self.palette.unwrap_or_default()).0)
                    .map_err(|e| Error::invalid("panels.cols", e.to_string()))?;
                p.values.iter().map(|v| Some(*v)).collect()
            }
            None => vec![None],
        };
        for (i, c) in self.curves.iter().enumerate() {
            c.check(i, &self.x, &self.y)?;
        }
        for v in panels {
            let f = match (v, &self.panels) {
                (Some(v), Some(p)) => {
                    if self.fixed.get(p.param).is_some() {
                        return Err(Error::invalid(p.param.key(), "is given by panels and also fixed"));
                    }
                    self.fixed.with(p.param, v)
                }
                _ => self.fixed.clone(),
            };
            check_corners(&f, &[("x", self.x), ("y", self.y)])?;
            for (i, c) in self.curves.iter().enumerate() {
                c.check_in(i, &f, &self.x, &self.y)?;
            }
        }
        if let Some(o) = &self.out {
            let o = Path::new(o);
            crate::output::check_prefix(
                "out",
                o,
                &[crate::output::with_ext(o, "csv"), crate::output::with_ext(o, "png")],
            )?;
        }
        if let Some(c) = &self.classify {
            if !(c.tol > 0.0 && c.tol < 1e-3) {
                return Err(Error::range("classify.tol", c.tol, "(0, 1e-3)"));
            }
            if c.probe < c.warmup {
                return Err(Error::invalid(
                    "classify.warmup",
                    format!("{} is more than classify.probe = {}: need warmup ≤ probe ≤ cap", c.warmup, c.probe),
                ));
            }
            if c.cap < c.probe {
                return Err(Error::invalid(
                    "classify.cap",
                    format!("{} is less than classify.probe = {}: need warmup ≤ probe ≤ cap", c.cap, c.probe),
                ));
            }
            if !(c.lyap_rel_se >= 0.0 && c.lyap_rel_se < 1.0) {
                return Err(Error::range("classify.lyap_rel_se", c.lyap_rel_se, "[0, 1)"));
            }
            if c.confirm > 100_000_000 {
                return Err(Error::range("classify.confirm", c.confirm, "[0, 1e8]"));
            }
            // as `classify --lyapunov-impacts`: fewer impacts give no standard error worth a target
            // and at most 1e9, as every other bound on a run's work (minutes per run at most)
            if !(1000..=MAX_LYAP_IMPACTS).contains(&c.lyap_impacts) {
                return Err(Error::range("classify.lyap_impacts", c.lyap_impacts, "[1000, 1e9]"));
            }
            if c.cap > 10_000_000 {
                return Err(Error::range("classify.cap", c.cap, "[probe, 1e7] impacts"));
            }
            if c.max_cycle == 0 || c.max_cycle > 10_000 {
                return Err(Error::range("classify.max_cycle", c.max_cycle, "[1, 10000] impacts"));
            }
            if c.max_period == 0 || c.max_period > 10_000 {
                return Err(Error::range("classify.max_period", c.max_period, "[1, 10000] periods"));
            }
            check_range("classify.lyap_threshold", c.lyap_threshold, 0.0, true, 10.0, false)?;
            check_range("classify.chatter_window", c.chatter_window, 0.0, false, 0.01, false)?;
        }
        Ok(())
    }

    fn panel_values(&self) -> Vec<Option<f64>> {
        match &self.panels {
            Some(p) => p.values.iter().map(|v| Some(*v)).collect(),
            None => vec![None],
        }
    }

    fn header(&self) -> String {
        let mut h = String::new();
        if let Some(p) = &self.panels {
            h.push_str(p.param.key());
            h.push(',');
        }
        h.push_str(&format!(
            "{},{},ix,iy,dominant,regimes,attractors,period,impacts_per_cycle,lyapunov,top_v_out,bottom_v_out,lyapunov_se,lyapunov2,lyapunov2_se,sum_rule_residual",
            self.x.param.key(),
            self.y.param.key()
        ));
        h
    }
}

/// What a finished (or resumed) map reports.
#[derive(Debug, Clone)]
pub struct MapSummary {
    pub csv: PathBuf,
    pub png: PathBuf,
    pub pixels: usize,
    pub resumed_from: usize,
    /// Pixel count per dominant regime.
    pub counts: Vec<(Regime, usize)>,
    /// Time of the pixels (the rate's).
    pub seconds: f64,
    /// Time of the exact boundaries, after the pixels (0 without `[[curves]]`).
    pub curve_seconds: f64,
    /// The exact boundaries' CSV, if the spec has `[[curves]]`, and notes on entries that drew
    /// nothing in some panel.
    pub curves_csv: Option<PathBuf>,
    pub notes: Vec<String>,
}

/// Code of a pixel: dominant regime index (Regime::index) | 0x80 if several attractors.
fn code_of(att: &[Attractor]) -> u8 {
    let dom = att.first().map_or(Regime::Unresolved, |a| a.regime);
    dom.index() | if att.len() > 1 { 0x80 } else { 0 }
}

fn regime_from_name(s: &str) -> Option<Regime> {
    Regime::ALL.iter().copied().find(|r| r.name() == s)
}

fn fmt_opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

fn fmt_list(v: &[f64]) -> String {
    v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(";")
}

fn row(prefix: &str, att: &[Attractor]) -> String {
    let regimes = att.iter().map(|a| format!("{}:{}", a.regime.name(), a.basin_fraction)).collect::<Vec<_>>().join(";");
    let d = &att[0];
    let fin = |v: Option<f64>| fmt_opt(v.filter(|l| l.is_finite()));
    format!(
        "{prefix}{},{regimes},{},{},{},{},{},{},{},{},{},{}",
        d.regime.name(),
        att.len(),
        fmt_opt(d.period),
        fmt_opt(d.impacts_per_cycle),
        fin(d.lyap.lyapunov),
        fmt_list(&d.top_v_out),
        fmt_list(&d.bottom_v_out),
        fin(d.lyap.lyapunov_se),
        fin(d.lyap.lyapunov2),
        fin(d.lyap.lyapunov2_se),
        fin(d.lyap.sum_rule_residual)
    )
}

/// Pixels classified in one parallel batch: from `done` to the end of the raster row (of
/// `nx` pixels) in which the batch reaches `BATCH_PIXELS`, and not past `total`.
fn batch_end(done: usize, nx: usize, total: usize) -> usize {
    let want = done + BATCH_PIXELS.max(1);
    let row_end = want.div_ceil(nx) * nx;
    row_end.min(total)
}

/// Pixels at least in one parallel batch of a map (a few raster rows of a 400-pixel map).
const BATCH_PIXELS: usize = 2048;

/// Classify one pixel.
fn pixel(fixed: &Fixed, spec: &MapSpec, params: &ClassifyParams, x: f64, y: f64, index: u64) -> Vec<Attractor> {
    let f = fixed.with(spec.x.param, x).with(spec.y.param, y);
    // validated before the run (corners), so a setup error here cannot happen; map it to an
    // unresolved pixel rather than panicking in a worker
    let Ok(setup) = f.setup() else {
        return vec![Attractor {
            regime: Regime::Unresolved,
            period: None,
            impacts_per_cycle: None,
            lyap: Exponents::UNDEFINED,
            multipliers: vec![],
            basin_fraction: 1.0,
            top_v_out: vec![],
            bottom_v_out: vec![],
        }];
    };
    let seed = mix(spec.seed.unwrap_or(1), index);
    let ics = spec.ics.unwrap_or(DEFAULT_ICS);
    with_solver!(&setup.solver(), s => classify_point(s, setup.rn, ics, seed, params))
}

/// Run (or resume) the map; `progress(done, total)` is called after every row.
pub fn run_map(
    spec: &MapSpec,
    prefix: &Path,
    fresh: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MapSummary> {
    spec.validate()?;
    crate::output::check_prefix(
        "--out",
        prefix,
        &[crate::output::with_ext(prefix, "csv"), crate::output::with_ext(prefix, "png")],
    )?;
    let t0 = std::time::Instant::now();
    let params = spec.classify.unwrap_or_default();
    let csv = crate::output::with_ext(prefix, "csv");
    let png = crate::output::with_ext(prefix, "png");
    // every file the run creates: the rows, their seal (rewritten through a stage on resume),
    // the spec marker, the figure's stage, the lock
    let files = [
        partial_path(&crate::output::seal_path(&partial_path(&csv))),
        partial_path(&crate::output::with_ext(prefix, "spec.toml")),
        partial_path(&png),
        crate::output::lock_path(&csv),
    ];
    crate::output::check_writable("--out", prefix.parent().unwrap_or(Path::new("")), &files)?;
    if let Some(dir) = csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::output::make_dir(dir)?;
    }
    let _lock = crate::output::lock(&csv)?;
    let tmp = partial_path(&csv);
    let spec_path = partial_path(&crate::output::with_ext(prefix, "spec.toml"));
    let spec_text = toml::to_string(spec).map_err(|e| Error::invalid("spec", e.to_string()))?;
    let header = spec.header();
    let (nx, ny) = (spec.x.n, spec.y.n);
    let panels = spec.panel_values();
    let per_panel = nx * ny;
    let total = per_panel * panels.len();
    let mut codes = vec![render::NO_DATA; total];

    // resume: same spec, complete lines only
    let mut done = 0usize;
    let marker = if !fresh && tmp.exists() { crate::output::read_side(&spec_path)? } else { None };
    let same_spec = marker.as_deref() == Some(spec_text.as_str());
    if !fresh && !same_spec && tmp.exists() {
        // a partial run of a changed spec: say which key changed instead of discarding it
        let old: Option<serde_json::Value> = marker
            .as_deref()
            .and_then(|t| toml::from_str::<toml::Value>(t).ok())
            .and_then(|v| serde_json::to_value(v).ok());
        let new = toml::from_str::<toml::Value>(&spec_text).ok().and_then(|v| serde_json::to_value(v).ok());
        let what = match (old, new) {
            (Some(o), Some(n)) => match crate::spec_file::changed_key(&o, &n) {
                Some(k) => format!("a partial run of this output was made with another `{k}`"),
                None => "a partial run of this output has an unreadable spec marker".to_string(),
            },
            _ => "a partial run of this output has no readable spec marker".to_string(),
        };
        return Err(Error::invalid(&tmp.display().to_string(), format!("{what}; rerun with --fresh to discard it")));
    }
    let mut file = if !fresh && same_spec && tmp.exists() {
        crate::output::check_seal(&tmp)?;
        done = read_partial(spec, &tmp, &header, &mut codes)?;
        SealedRows::reopen(&tmp)?
    } else {
        // the partial first: a kill in between leaves a header-only partial beside the old
        // spec marker, which is refused as another spec's, never the old rows under the new one
        let f = SealedRows::create(&tmp, format!("{header}\n").as_bytes())?;
        // (whatever stood there is replaced: writing into a FIFO would wait for a reader)
        let _ = std::fs::remove_file(&spec_path);
        std::fs::write(&spec_path, &spec_text).map_err(|e| Error::io(spec_path.display(), e))?;
        f
    };
    let resumed_from = done;
    progress(done, total);
    let fixed: Vec<Fixed> = panels
        .iter()
        .map(|v| match (v, &spec.panels) {
            (Some(v), Some(pp)) => spec.fixed.with(pp.param, *v),
            _ => spec.fixed.clone(),
        })
        .collect();
    while done < total {
        // whole raster rows, pixels in parallel, written in order: enough rows at a time that
        // the workers are not left waiting on the row's costliest pixel at every row's end,
        // few enough that a kill loses little
        let end = batch_end(done, nx, total);
        // every pixel its own task: the costliest pixels (chaotic, re-run) cluster in a few
        // columns, and ranges split only on demand leave one worker idle at a batch's end
        let results: Vec<(String, u8)> = (done..end)
            .into_par_iter()
            .with_max_len(1)
            .map(|n| {
                let (p, iy, ix) = (n / per_panel, (n % per_panel) / nx, n % nx);
                let (xv, yv) = (spec.x.value(ix), spec.y.value(iy));
                let att = pixel(&fixed[p], spec, &params, xv, yv, n as u64);
                let pre = match panels[p] {
                    Some(v) => format!("{v},{xv},{yv},{ix},{iy},"),
                    None => format!("{xv},{yv},{ix},{iy},"),
                };
                (row(&pre, &att), code_of(&att))
            })
            .collect();
        let mut buf = String::with_capacity(results.len() * 96);
        for (k, (line, code)) in results.into_iter().enumerate() {
            buf.push_str(&line);
            buf.push('\n');
            codes[done + k] = code;
        }
        file.append(buf.as_bytes())?;
        done = end;
        progress(done, total);
    }
    drop(file);
    let (seconds, t1) = (t0.elapsed().as_secs_f64(), std::time::Instant::now());
    let (curves, curves_csv, notes) = spec_curves(spec, prefix)?;
    let curve_seconds = if spec.curves.is_empty() { 0.0 } else { t1.elapsed().as_secs_f64() };
    draw(spec, &png, &codes, &curves)?;
    crate::output::commit(&tmp, &csv).inspect_err(|_| crate::output::discard(&png))?;
    let _ = std::fs::remove_file(crate::output::seal_path(&tmp));
    let _ = std::fs::remove_file(&spec_path);
    let mut counts: Vec<(Regime, usize)> = Regime::ALL.iter().map(|r| (*r, 0)).collect();
    for c in &codes {
        counts[(c & 0x7f) as usize].1 += 1;
    }
    counts.retain(|c| c.1 > 0);
    Ok(MapSummary { csv, png, pixels: total, resumed_from, counts, seconds, curve_seconds, curves_csv, notes })
}

/// The spec's `[[curves]]` in every panel, written to PREFIX.curves.csv (panel value if any,
/// label, kind, segment, x, y); notes name the entries that drew nothing in a panel.
type Curves = (Vec<Boundary>, Option<PathBuf>, Vec<String>);

fn spec_curves(spec: &MapSpec, prefix: &Path) -> Result<Curves> {
    if spec.curves.is_empty() {
        return Ok((vec![], None, vec![]));
    }
    let values = spec.panel_values();
    let fixed: Vec<Fixed> = values
        .iter()
        .map(|v| match (v, &spec.panels) {
            (Some(v), Some(pp)) => spec.fixed.with(pp.param, *v),
            _ => spec.fixed.clone(),
        })
        .collect();
    let found = boundaries(&spec.curves, &fixed, &spec.x, &spec.y);
    let mut text = String::new();
    if let Some(pp) = &spec.panels {
        text.push_str(pp.param.key());
        text.push(',');
    }
    text.push_str(&format!("label,kind,segment,{},{}\n", spec.x.param.key(), spec.y.param.key()));
    let mut notes = Vec::new();
    // entries may share a label (one legend entry for one kind of curve from several starts):
    // their segments are numbered on from one entry to the next, so every polyline of a label
    // in a panel has its own number
    let mut next_segment: std::collections::HashMap<(usize, &str), usize> = std::collections::HashMap::new();
    for b in &found {
        let e = &spec.curves[b.entry];
        let pre = match values[b.panel] {
            Some(v) => format!("{v},"),
            None => String::new(),
        };
        let first = next_segment.entry((b.panel, e.label.as_str())).or_insert(0);
        let base = *first;
        *first += b.segments.len();
        for (k, seg) in b.segments.iter().enumerate().map(|(k, s)| (base + k, s)) {
            for (x, y) in seg {
                text.push_str(&format!("{pre}{},{},{k},{x},{y}\n", e.label, e.kind));
            }
        }
        if let Some(n) = &b.note {
            notes.push(format!(
                "curves \"{}\"{}: {n}",
                e.label,
                values[b.panel].map_or(String::new(), |v| format!(" (panel {v})"))
            ));
        }
    }
    let path = crate::output::with_ext(prefix, "curves.csv");
    crate::output::write_atomic(&path, text.as_bytes())?;
    Ok((found, Some(path), notes))
}

/// The leading columns of pixel `n` in raster order: [panel value,] x, y, ix, iy.
fn pixel_prefix(spec: &MapSpec, n: usize) -> String {
    let (nx, ny) = (spec.x.n, spec.y.n);
    let (p, iy, ix) = (n / (nx * ny), (n % (nx * ny)) / nx, n % nx);
    let (xv, yv) = (spec.x.value(ix), spec.y.value(iy));
    match &spec.panels {
        Some(pp) => format!("{},{xv},{yv},{ix},{iy},", pp.values[p]),
        None => format!("{xv},{yv},{ix},{iy},"),
    }
}

/// Read the complete rows of a partial CSV into `codes`; truncate a torn last line. Every
/// complete row must be the next pixel in raster order with the header's column count, or the
/// partial file is refused (a deleted or edited line would otherwise lose or repeat a pixel).
fn read_partial(spec: &MapSpec, tmp: &Path, header: &str, codes: &mut [u8]) -> Result<usize> {
    let mut r = BufReader::new(crate::output::open_regular(tmp)?);
    let mut line = String::new();
    let mut good_bytes = 0u64;
    let mut n = 0usize;
    let mut first = true;
    let names: Vec<&str> = header.split(',').collect();
    let dom_col = names.iter().position(|&c| c == "dominant").unwrap();
    let att_col = dom_col + 2;
    let box_period = spec.fixed.profile != Some(crate::units::Profile::Sawtooth);
    loop {
        line.clear();
        let k = r.read_line(&mut line).map_err(|e| Error::io(tmp.display(), e))?;
        if k == 0 || !line.ends_with('\n') {
            break;
        }
        if line.ends_with("\r\n") {
            // rows are written with \n alone: a converted file would end up with mixed endings
            return Err(Error::invalid(
                &tmp.display().to_string(),
                format!(
                    "partial output has a \\r\\n line ending at line {}; rerun with --fresh",
                    if first { 1 } else { n + 2 }
                ),
            ));
        }
        if first {
            if line.trim_end() != header {
                return Err(Error::invalid(
                    &tmp.display().to_string(),
                    "partial output has another header; rerun with --fresh",
                ));
            }
            first = false;
        } else {
            let cols: Vec<&str> = line.trim_end().split(',').collect();
            let reg = cols.get(dom_col).and_then(|s| regime_from_name(s));
            let natt: usize = cols.get(att_col).and_then(|s| s.parse().ok()).unwrap_or(0);
            let ok =
                n < codes.len() && cols.len() == names.len() && line.starts_with(&pixel_prefix(spec, n)) && natt >= 1;
            let (Some(reg), true) = (reg, ok) else {
                return Err(Error::invalid(
                    &tmp.display().to_string(),
                    format!(
                        "partial output is corrupt at line {} (expected pixel {} of {}); rerun with --fresh",
                        n + 2,
                        n,
                        codes.len()
                    ),
                ));
            };
            if let Some(bad) = bad_field(&cols, &names, dom_col, natt, spec.ics.unwrap_or(DEFAULT_ICS), box_period) {
                return Err(Error::invalid(
                    &tmp.display().to_string(),
                    format!("partial output is corrupt at line {}: {bad}; rerun with --fresh", n + 2),
                ));
            }
            codes[n] = reg.index() | if natt > 1 { 0x80 } else { 0 };
            n += 1;
        }
        good_bytes += k as u64;
    }
    let mut f = OpenOptions::new().write(true).open(tmp).map_err(|e| Error::io(tmp.display(), e))?;
    f.set_len(good_bytes).map_err(|e| Error::io(tmp.display(), e))?;
    if first {
        // not even the header line is complete (a kill as the file was created): start it again
        f.write_all(format!("{header}\n").as_bytes()).map_err(|e| Error::io(tmp.display(), e))?;
    }
    Ok(n)
}

/// What is wrong with the fields of a partial row after its pixel's own columns, if anything:
/// `regimes` must list `natt` known regimes with basin fractions in (0, 1], the first the
/// dominant one, and every later field must be empty or finite numbers separated by `;`.
fn bad_field(cols: &[&str], names: &[&str], dom_col: usize, natt: usize, ics: u64, box_period: bool) -> Option<String> {
    let what = |k: usize| format!("column `{}` is `{}`", names[k], cols[k]);
    let regimes: Vec<&str> = cols[dom_col + 1].split(';').collect();
    // the initial conditions that reached each attractor, from its basin fraction k/ics
    let count = |frac: &str| {
        let k = frac.parse::<f64>().ok()? * ics as f64;
        (k.round() >= 1.0 && (k - k.round()).abs() <= 1e-9).then_some(k.round() as u64)
    };
    let mut counts = Vec::with_capacity(natt);
    let regimes_ok = regimes.len() == natt
        && regimes.iter().enumerate().all(|(k, r)| match r.split_once(':') {
            Some((name, frac)) => {
                let c = count(frac);
                counts.extend(c);
                regime_from_name(name).is_some() && (k > 0 || name == cols[dom_col]) && c.is_some()
            }
            None => false,
        })
        // every initial condition counted once, the dominant attractor first (largest basin)
        && counts.iter().sum::<u64>() == ics
        && counts.windows(2).all(|w| w[0] >= w[1]);
    if !regimes_ok {
        return Some(what(dom_col + 1));
    }
    // a cycle's impacts per cycle, and its period where the drive has one (not the sawtooth),
    // are given exactly for the periodic regimes
    let periodic = regime_from_name(cols[dom_col]).is_some_and(Regime::is_periodic);
    let given = [(dom_col + 3, periodic && box_period), (dom_col + 4, periodic)];
    if let Some(&(k, _)) = given.iter().find(|&&(k, want)| cols[k].is_empty() == want) {
        return Some(format!("{} for a {} row", what(k), cols[dom_col]));
    }
    (dom_col + 3..cols.len())
        .find(|&k| !cols[k].is_empty() && !cols[k].split(';').all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)))
        .map(what)
}

/// Palette and the per-pixel category index for the figure.
fn palette(p: Palette) -> (Vec<Category>, Box<dyn Fn(u8) -> u8>) {
    let cat = |c: [u8; 3], l: &str| Category { color: c, label: l.to_string() };
    match p {
        Palette::Paper => (
            vec![
                cat([214, 39, 40], Regime::BottomT.words()),
                cat([31, 80, 200], Regime::BothT.words()),
                cat([44, 160, 44], Regime::Both2T.words()),
                cat([255, 255, 255], "other (longer period, chaos, sticking)"),
            ],
            Box::new(|c: u8| {
                if c == render::NO_DATA {
                    return c;
                }
                match Regime::ALL[(c & 0x7f) as usize] {
                    Regime::BottomT => 0,
                    Regime::BothT => 1,
                    Regime::Both2T => 2,
                    _ => 3,
                }
            }),
        ),
        Palette::Rich => {
            let base: [([u8; 3], &str); 8] = [
                ([214, 39, 40], "bottom only, T"),
                ([31, 80, 200], "top + bottom, T"),
                ([44, 160, 44], "top + bottom, 2T"),
                ([255, 140, 0], "other periodic (3T or longer, or bottom only 2T)"),
                ([20, 20, 20], "chaotic"),
                ([150, 100, 60], "stuck on a wall"),
                ([190, 160, 230], "unresolved"),
                ([240, 120, 200], "idle (no impacts)"),
            ];
            let mut cats = Vec::new();
            for (c, l) in base {
                cats.push(cat(c, l));
                // multistable: a lighter tint (chaotic: dark gray, distinct from stuck)
                let tint =
                    if c == [20, 20, 20] { [85, 85, 85] } else { [c[0] / 2 + 128, c[1] / 2 + 128, c[2] / 2 + 128] };
                cats.push(cat(tint, &format!("{l} + other attractors")));
            }
            (cats, Box::new(|c: u8| if c == render::NO_DATA { c } else { 2 * (c & 0x7f) + (c >> 7) }))
        }
    }
}

fn draw(spec: &MapSpec, png: &Path, codes: &[u8], curves: &[Boundary]) -> Result<()> {
    let series_of = |panel: usize| -> Vec<render::Series> {
        let mut out = Vec::new();
        for b in curves.iter().filter(|b| b.panel == panel) {
            let e = &spec.curves[b.entry];
            for (k, seg) in b.segments.iter().enumerate() {
                out.push(render::Series {
                    label: if k == 0 { e.label.clone() } else { String::new() },
                    color: e.color(),
                    points: seg.clone(),
                    style: render::Style::Line,
                });
            }
        }
        out
    };
    let (cats, idx) = palette(spec.palette.unwrap_or_default());
    let (nx, ny) = (spec.x.n, spec.y.n);
    let ax = |a: &AxisSpec| Axis { label: a.param.label().to_string(), min: a.min, max: a.max };
    let mut title = spec.title.clone().unwrap_or_else(|| "Steady states of one grain".to_string());
    if spec.palette == Some(Palette::Rich) {
        // told apart from the same map in the paper's palette
        title.push_str(", every regime");
    }
    let cells = |p: usize| -> Vec<u8> { codes[p * nx * ny..(p + 1) * nx * ny].iter().map(|c| idx(*c)).collect() };
    match &spec.panels {
        None => render::categorical_map_with(
            png,
            &title,
            &ax(&spec.x),
            &ax(&spec.y),
            nx,
            ny,
            &cells(0),
            &cats,
            &series_of(0),
        ),
        Some(pp) => {
            let panels: Vec<CatPanel> = pp
                .values
                .iter()
                .enumerate()
                .map(|(k, v)| CatPanel {
                    title: format!("{} = {v}", pp.param.key().replace("beta", "β")),
                    x: ax(&spec.x),
                    y: ax(&spec.y),
                    nx,
                    ny,
                    cells: cells(k),
                })
                .collect();
            let curves: Vec<Vec<render::Series>> = (0..panels.len()).map(series_of).collect();
            render::categorical_panels_with(png, &title, &panels, pp.cols, &cats, &curves)
        }
    }
}
