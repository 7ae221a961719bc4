//! The tables of a contrast sweep: its CSV columns and rows, reading and writing them, and the
//! check that each figure reads columns the CSV has.
use super::spec::{value_text, FigureKind, FigureSpec, Resolved};
use crate::edmd::batch::BatchResult;
use crate::error::{check_range, Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Column names of the CSV.
pub fn header(r: &Resolved) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(r.axes.iter().map(|a| a.0.clone()));
    for c in ["n", "n_over_monolayer", "seed", "samples", "averaged", "c", "c_se"] {
        h.push(c.into());
    }
    if r.y_strips {
        h.push("cy".into());
        h.push("cy_se".into());
    }
    for c in [
        "e_horizontal",
        "e_vertical",
        "e_rotational",
        "events",
        "pair_collisions",
        "wall_impacts",
        "t_end",
        "truncated",
    ] {
        h.push(c.into());
    }
    for w in crate::edmd::observe::STRIP_WIDTH_NAMES {
        h.push(w.into());
        h.push(format!("{w}_se"));
    }
    for c in ["c_rand", "c_excess", "a1", "a1_se", "converged", "t_avg_from"] {
        h.push(c.into());
    }
    h
}

/// `,x`, or `,` alone where `x` is not finite: an undefined value is an empty field, never
/// NaN or inf.
pub(super) fn push_num(s: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(s, ",{x}");
    } else {
        s.push(',');
    }
}

/// The CSV row of a finished point (without the timing columns). A standard error needs two
/// blocks: averaged over one sample, every `*_se` field is empty.
pub fn row(r: &Resolved, p: u64, values: &[toml::Value], sc: &crate::edmd::Scene, b: &BatchResult) -> String {
    let mut s = String::with_capacity(256);
    let _ = write!(s, "{p}");
    for v in values {
        let _ = write!(s, ",{}", value_text(v));
    }
    let n = sc.grains.n;
    let se_defined = b.c.blocks >= 2;
    let se = |x: f64| if se_defined { x } else { f64::NAN };
    let _ = write!(s, ",{n}");
    push_num(&mut s, n as f64 / r.n_monolayer(sc));
    let _ = write!(s, ",{},{},{}", r.seed_of(p), b.samples, b.averaged);
    push_num(&mut s, b.c.mean);
    push_num(&mut s, se(b.c.se));
    if let Some(cy) = b.cy {
        push_num(&mut s, cy.mean);
        push_num(&mut s, se(cy.se));
    }
    let c = &b.counts;
    for x in [b.e_h, b.e_v, b.e_rot] {
        push_num(&mut s, x);
    }
    let _ = write!(s, ",{},{},{}", c.events, c.pair, c.wall_bottom + c.wall_top);
    push_num(&mut s, b.t_end);
    let _ = write!(s, ",{}", b.truncated as u8);
    for w in &b.c_widths {
        push_num(&mut s, w.mean);
        push_num(&mut s, se(w.se));
    }
    // a1's s.e. from one block is undefined too (the estimator reports it as 0 at a1 = 0)
    for x in [b.c_rand, b.c.mean - b.c_rand, b.a1, se(b.a1_se)] {
        push_num(&mut s, x);
    }
    let _ = write!(s, ",{}", b.converged as u8);
    push_num(&mut s, b.t_avg_from);
    s
}

/// A CSV read back: header line and rows by point index.
pub fn read_csv(path: &Path) -> Result<(String, BTreeMap<u64, String>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path.display(), e))?;
    let name = path.display().to_string();
    let mut lines = text.lines();
    let head = lines.next().ok_or_else(|| Error::invalid(&name, "empty file"))?.to_string();
    if !head.starts_with("index,") {
        return Err(Error::invalid(&name, "not a sweep CSV (first column must be `index`)"));
    }
    if !text.ends_with('\n') {
        return Err(Error::invalid(&name, "the last row is cut (no line end): the file is incomplete"));
    }
    let ncol = head.split(',').count();
    let mut rows = BTreeMap::new();
    for l in lines.filter(|l| !l.is_empty()) {
        if l.split(',').count() != ncol {
            return Err(Error::invalid(&name, format!("row `{l}` has {} of {ncol} columns", l.split(',').count())));
        }
        let idx: u64 = l
            .split(',')
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| Error::invalid(&name, format!("bad row `{l}`")))?;
        if rows.insert(idx, l.to_string()).is_some_and(|old| old != l) {
            return Err(Error::invalid(&name, format!("point {idx} appears twice with different values")));
        }
    }
    Ok((head, rows))
}

/// Write `header` and `rows` (sorted) to `path` atomically via `path.final.tmp`.
pub fn write_table<'a>(path: &Path, header: &str, rows: impl Iterator<Item = &'a String>) -> Result<()> {
    let mut s = String::with_capacity(1 << 16);
    s.push_str(header);
    s.push('\n');
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    let tmp = PathBuf::from(format!("{}.final.tmp", path.display()));
    std::fs::write(&tmp, s.as_bytes()).map_err(|e| Error::io(tmp.display(), e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path.display(), e))
}

pub(super) fn col(name: &str, header: &[String], fig: usize, key: &str) -> Result<usize> {
    header.iter().position(|h| h == name).ok_or_else(|| {
        Error::invalid(&format!("figure[{fig}].{key}"), format!("no column `{name}`; columns: {}", header.join(" ")))
    })
}

/// The figure's columns exist (checked before a sweep runs).
pub fn check_figure(f: &FigureSpec, header: &[String]) -> Result<()> {
    let i = 0;
    col(&f.x, header, i, "x")?;
    match f.kind {
        FigureKind::Heatmap => {
            let y = f.y.as_deref().ok_or_else(|| Error::invalid("figure.y", "a heatmap needs y"))?;
            col(y, header, i, "y")?;
            col(f.z.as_deref().unwrap_or("c"), header, i, "z")?;
            if let Some(z2) = &f.z2 {
                col(z2, header, i, "z2")?;
            }
        }
        FigureKind::Curves => {
            col(f.y.as_deref().unwrap_or("c"), header, i, "y")?;
            let e = f.err.as_deref().unwrap_or("c_se");
            if !e.is_empty() {
                col(e, header, i, "err")?;
            }
            if let Some(s) = &f.series {
                col(s, header, i, "series")?;
            }
            if let Some(y2) = &f.y2 {
                col(y2, header, i, "y2")?;
            }
            if let Some(e) = f.y2_err.as_deref().filter(|e| !e.is_empty()) {
                col(e, header, i, "y2_err")?;
            }
        }
    }
    if f.file.is_empty() {
        return Err(Error::invalid("figure.file", "empty"));
    }
    crate::output::check_target("figure.file", Path::new(&f.file))?;
    for (lo_key, lo, hi_key, hi) in [
        ("figure.zmin", f.zmin, "figure.zmax", f.zmax),
        ("figure.y2min", f.y2min, "figure.y2max", f.y2max),
        ("figure.z2min", f.z2min, "figure.z2max", f.z2max),
        ("figure.ymin", f.ymin, "figure.ymax", f.ymax),
    ] {
        if let Some(a) = lo {
            check_range(lo_key, a, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        }
        if let Some(b) = hi {
            match lo {
                Some(a) => check_range(hi_key, b, a, true, f64::INFINITY, true).map(|_| ()),
                None => check_range(hi_key, b, f64::NEG_INFINITY, true, f64::INFINITY, true).map(|_| ()),
            }
            .map_err(|e| Error::invalid(hi_key, format!("{e} (must exceed {lo_key})")))?;
        }
    }
    if let Some(o) = &f.only {
        for (k, v) in o.iter().enumerate() {
            check_range(&format!("figure.only[{k}]"), *v, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        }
    }
    Ok(())
}

/// Every figure of the spec reads columns the CSV has, and a heatmap over two axes has every
/// other axis fixed.
pub fn check_figures(r: &Resolved) -> Result<()> {
    let header = header(r);
    for (k, f) in r.figures.iter().enumerate() {
        check_figure(f, &header).map_err(|e| Error::invalid(&format!("figure[{k}]"), e.to_string()))?;
        // a heatmap over two axes needs every other axis fixed, or cells would hold several points
        let keys: Vec<&str> = r.axes.iter().map(|(k, _)| k.as_str()).collect();
        let y = f.y.as_deref().unwrap_or("");
        if f.kind == FigureKind::Heatmap && keys.contains(&f.x.as_str()) && keys.contains(&y) {
            if let Some((other, v)) = r.axes.iter().find(|(k, v)| *k != f.x && *k != y && v.len() > 1) {
                return Err(Error::invalid(
                    &format!("figure[{k}]"),
                    format!("a heatmap of {} and {y} with axis {other} also swept ({} values) puts several points in one cell", f.x, v.len()),
                ));
            }
        }
    }
    Ok(())
}

/// Numeric table of a sweep CSV.
pub(super) struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn read(csv: &Path) -> Result<Table> {
        let (head, rows) = read_csv(csv)?;
        let header: Vec<String> = head.split(',').map(String::from).collect();
        let rows =
            rows.values().map(|l| l.split(',').map(|s| s.parse::<f64>().unwrap_or(f64::NAN)).collect()).collect();
        Ok(Table { header, rows })
    }
    pub fn column(&self, name: &str) -> Result<usize> {
        col(name, &self.header, 0, "column")
    }
}
