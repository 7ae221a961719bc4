//! The tables of a contrast sweep: its CSV columns and rows, reading and writing them, and the
//! check that each figure reads columns the CSV has.
use super::spec::{value_text, FigureKind, FigureSpec, Resolved};
use crate::edmd::batch::BatchResult;
use crate::error::{check_range, Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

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

pub(super) use crate::output::push_num;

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

/// What a column of a sweep CSV (or of its partial file or timing sidecar) may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// an axis value: a number, a string or a boolean (not empty, not NaN or inf)
    Value,
    /// a whole number ≥ 0
    Count,
    /// 0 or 1
    Flag,
    /// a finite number
    Number,
    /// a finite number; empty only in a row that averaged no sample
    Mean,
    /// a finite number ≥ 0 (a standard error), or empty where undefined (fewer than two blocks)
    Se,
    /// a finite number, or empty where undefined (c_rand where no random placement was made,
    /// a contrast over fewer than two strips, a1 of one grain, the CPU time where the OS gives
    /// none)
    Optional,
}

/// The kinds of the columns of `header`: the axis columns are those between `index` and `n`
/// (a timing sidecar has none).
fn kinds(header: &[&str]) -> Vec<Kind> {
    let n_at = header.iter().position(|h| *h == "n").unwrap_or(1);
    header
        .iter()
        .enumerate()
        .map(|(i, h)| match *h {
            _ if i == 0 => Kind::Count,
            _ if i < n_at => Kind::Value,
            "n" | "seed" | "samples" | "averaged" | "events" | "pair_collisions" | "wall_impacts" => Kind::Count,
            "truncated" | "converged" => Kind::Flag,
            "n_over_monolayer" | "wall_seconds" => Kind::Number,
            "c" | "e_horizontal" | "e_vertical" | "e_rotational" | "t_end" | "t_avg_from" => Kind::Mean,
            h if h.ends_with("_se") => Kind::Se,
            // c_y, the contrast by strip width and a1 are undefined (empty) also where fewer
            // than two strips fit or there is one grain
            _ => Kind::Optional,
        })
        .collect()
}

/// Check the fields of one row against the column kinds: `Err` names the column, its text and
/// what it may hold.
fn check_fields(header: &[&str], kinds: &[Kind], line: &str) -> std::result::Result<(), String> {
    let fields: Vec<&str> = line.split(',').collect();
    let none_averaged = header.iter().position(|h| *h == "averaged").is_some_and(|i| fields.get(i) == Some(&"0"));
    for ((name, kind), v) in header.iter().zip(kinds).zip(fields) {
        let finite = v.parse::<f64>().is_ok_and(f64::is_finite);
        let ok = match kind {
            Kind::Value => !v.is_empty() && v.parse::<f64>().map_or(true, f64::is_finite),
            Kind::Count => !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit()),
            Kind::Flag => v == "0" || v == "1",
            Kind::Number => finite,
            Kind::Mean => finite || (v.is_empty() && none_averaged),
            Kind::Se => v.is_empty() || (finite && !v.starts_with('-')),
            Kind::Optional => v.is_empty() || finite,
        };
        if !ok {
            let allowed = match kind {
                Kind::Value => "an axis value (a number, a string or a boolean; not empty, NaN or inf)",
                Kind::Count => "a whole number ≥ 0",
                Kind::Flag => "0 or 1",
                Kind::Number => "a finite number",
                Kind::Mean => "a finite number (empty only where no sample was averaged)",
                Kind::Se => "a finite number ≥ 0, or empty where undefined",
                Kind::Optional => "a finite number, or empty where undefined",
            };
            let shown: String = v.chars().take(40).collect();
            let more = if shown.len() < v.len() { "…" } else { "" };
            return Err(format!("column `{name}` is `{shown}{more}`: allowed {allowed}"));
        }
    }
    Ok(())
}

/// A checker of the rows of a table with `header`: each row has its columns, and each field
/// holds what its column may hold.
pub(super) struct RowCheck<'a> {
    header: Vec<&'a str>,
    kinds: Vec<Kind>,
}

impl<'a> RowCheck<'a> {
    pub fn new(header: &'a str) -> Self {
        let header: Vec<&str> = header.split(',').collect();
        let kinds = kinds(&header);
        RowCheck { header, kinds }
    }
    /// `Err`: what is wrong with `line`, naming the column.
    pub fn check(&self, line: &str) -> std::result::Result<(), String> {
        let n = line.split(',').count();
        if n != self.header.len() {
            return Err(format!("{n} of {} columns", self.header.len()));
        }
        check_fields(&self.header, &self.kinds, line)
    }
}

/// A CSV read back: header line and rows by point index. Every row is checked (its column
/// count, each field's kind, no point twice); an error names the file, the line and the column.
/// The CSV must be a regular file (or a link to one): a FIFO or device is refused, never read.
pub fn read_csv(path: &Path) -> Result<(String, BTreeMap<u64, String>)> {
    let (head, rows) = read_csv_lines(path)?;
    Ok((head, rows.into_iter().map(|(k, (_, l))| (k, l)).collect()))
}

/// Rows of a CSV by point index, each with its line number: (line, row).
pub type NumberedRows = BTreeMap<u64, (usize, String)>;

/// [`read_csv`] with the line number of each row.
pub fn read_csv_lines(path: &Path) -> Result<(String, NumberedRows)> {
    let text = crate::output::read_regular(path)?;
    parse_csv_lines(&path.display().to_string(), &text)
}

/// [`read_csv_lines`] of the text of a CSV (`name` in errors).
pub fn parse_csv_lines(name: &str, text: &str) -> Result<(String, NumberedRows)> {
    let name = name.to_string();
    let mut lines = text.lines();
    let head = lines.next().ok_or_else(|| Error::invalid(&name, "empty file"))?.to_string();
    if !head.starts_with("index,") {
        return Err(Error::invalid(&name, "not a sweep CSV (first column must be `index`)"));
    }
    if !text.ends_with('\n') {
        return Err(Error::invalid(&name, "the last row is cut (no line end): the file is incomplete"));
    }
    let check = RowCheck::new(&head);
    let mut rows = NumberedRows::new();
    for (k, l) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let at = format!("{name} line {}", k + 2);
        check.check(l).map_err(|m| Error::invalid(&at, m))?;
        let idx: u64 = l
            .split(',')
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| Error::invalid(&at, "column `index` is not a point index"))?;
        if let Some((first, _)) = rows.get(&idx) {
            return Err(Error::invalid(&at, format!("point {idx} appears twice (also on line {first})")));
        }
        rows.insert(idx, (k + 2, l.to_string()));
    }
    Ok((head, rows))
}

/// The text of a table: `header` and `rows` (sorted), one line each.
pub fn table_text<'a>(header: &str, rows: impl Iterator<Item = &'a String>) -> String {
    let mut s = String::with_capacity(1 << 16);
    s.push_str(header);
    s.push('\n');
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

/// Write `text` to `path` as every output is written ([`crate::output::write_atomic`]), through
/// `path.final.tmp`: a regular file is replaced atomically, a link's target is replaced (the
/// link stays), a FIFO or device is written in place.
pub fn write_table(path: &Path, text: &str) -> Result<()> {
    crate::output::write_atomic_staged(path, crate::output::final_tmp_path, |w| w.write_all(text.as_bytes()))
}

pub(super) fn col(name: &str, header: &[String], fig: usize, key: &str) -> Result<usize> {
    header.iter().position(|h| h == name).ok_or_else(|| {
        Error::invalid(&format!("figure[{fig}].{key}"), format!("no column `{name}`; columns: {}", header.join(" ")))
    })
}

/// Figure `i` reads columns the CSV has, and what it draws exists: a curves figure's `series`
/// is an axis, each value in `only` one of that axis's values, and `colors` has a colour for
/// every curve (checked before a sweep runs). Errors name the key as `figure[i].key`.
pub fn check_figure(i: usize, f: &FigureSpec, header: &[String], axes: &[(String, Vec<toml::Value>)]) -> Result<()> {
    let key = |k: &str| format!("figure[{i}].{k}");
    col(&f.x, header, i, "x")?;
    match f.kind {
        FigureKind::Heatmap => {
            let y = f.y.as_deref().ok_or_else(|| Error::invalid(&key("y"), "a heatmap needs y"))?;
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
            if let Some(y2) = &f.y2 {
                col(y2, header, i, "y2")?;
            }
            if let Some(e) = f.y2_err.as_deref().filter(|e| !e.is_empty()) {
                col(e, header, i, "y2_err")?;
            }
            check_curves(i, f, header, axes)?;
        }
    }
    if f.file.is_empty() {
        return Err(Error::invalid(&key("file"), "empty"));
    }
    crate::output::check_target(&key("file"), Path::new(&f.file))?;
    for (lo_key, lo, hi_key, hi) in [
        ("zmin", f.zmin, "zmax", f.zmax),
        ("y2min", f.y2min, "y2max", f.y2max),
        ("z2min", f.z2min, "z2max", f.z2max),
        ("ymin", f.ymin, "ymax", f.ymax),
    ] {
        let (lo_key, hi_key) = (key(lo_key), key(hi_key));
        if let Some(a) = lo {
            check_range(&lo_key, a, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        }
        if let Some(b) = hi {
            match lo {
                Some(a) => check_range(&hi_key, b, a, true, f64::INFINITY, true).map(|_| ()),
                None => check_range(&hi_key, b, f64::NEG_INFINITY, true, f64::INFINITY, true).map(|_| ()),
            }
            .map_err(|e| Error::invalid(&hi_key, format!("{e} (must exceed {lo_key})")))?;
        }
    }
    Ok(())
}

/// The curves of a curves figure: `series` names an axis (one curve per value), `only` picks
/// values of it, and `colors` covers every curve drawn.
fn check_curves(i: usize, f: &FigureSpec, header: &[String], axes: &[(String, Vec<toml::Value>)]) -> Result<()> {
    let key = |k: &str| format!("figure[{i}].{k}");
    let names = || axes.iter().map(|a| a.0.as_str()).collect::<Vec<_>>().join(" ");
    let axis = match &f.series {
        None => None,
        Some(s) => {
            col(s, header, i, "series")?;
            let a = axes.iter().find(|a| a.0 == *s).ok_or_else(|| {
                Error::invalid(
                    &key("series"),
                    format!("`{s}` is not an axis of this sweep (axes: {}): one curve per value of an axis", names()),
                )
            })?;
            Some(a)
        }
    };
    // the curves drawn: one per value of the series axis (those in `only`), or one
    let curves = match (&f.only, axis) {
        (Some(_), None) => {
            return Err(Error::invalid(
                &key("only"),
                "picks values of `series`: give series (an axis), or leave only out",
            ))
        }
        (Some(o), Some((name, values))) => {
            if o.is_empty() {
                return Err(Error::invalid(
                    &key("only"),
                    format!("empty: no curve would be drawn; give values of axis {name}, or leave only out"),
                ));
            }
            let numbers: Vec<Option<f64>> = values.iter().map(number_of).collect();
            let mut picked: Vec<usize> = Vec::new();
            for (k, v) in o.iter().enumerate() {
                check_range(&format!("{}[{k}]", key("only")), *v, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
                // as the figure matches them: to 1e-9 relative
                let at = numbers.iter().position(|x| x.is_some_and(|x| (v - x).abs() <= 1e-9 * x.abs().max(1.0)));
                let Some(at) = at else {
                    let mut shown: Vec<String> = values.iter().take(20).map(value_text).collect();
                    if values.len() > 20 {
                        shown.push("…".into());
                    }
                    return Err(Error::invalid(
                        &format!("{}[{k}]", key("only")),
                        format!("{v} is not a value of axis {name} (values: {})", shown.join(" ")),
                    ));
                };
                if !picked.contains(&at) {
                    picked.push(at);
                }
            }
            picked.len()
        }
        (None, Some((_, values))) => values.len(),
        (None, None) => 1,
    };
    if let Some(c) = f.colors.as_ref().filter(|c| c.len() < curves) {
        let of = match axis {
            Some((name, _)) => format!("{curves} curves (one per value of {name} drawn)"),
            None => "the one curve".to_string(),
        };
        return Err(Error::invalid(
            &key("colors"),
            format!(
                "{} colour{} for {of}: give one colour per curve, in order",
                c.len(),
                if c.len() == 1 { "" } else { "s" }
            ),
        ));
    }
    Ok(())
}

/// An axis value as a number, as the figures read it from the CSV (a string or boolean is none).
fn number_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(n) => Some(*n as f64),
        _ => None,
    }
}

/// Every figure of the spec reads columns the CSV has, and a heatmap over two axes has every
/// other axis fixed.
pub fn check_figures(r: &Resolved) -> Result<()> {
    let header = header(r);
    for (k, f) in r.figures.iter().enumerate() {
        check_figure(k, f, &header, &r.axes)?;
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
        let (head, rows) = read_csv_lines(csv)?;
        Ok(Table::of(&head, &rows))
    }
    /// The table of the text of a CSV (`name` in errors).
    pub fn parse(name: &str, text: &str) -> Result<Table> {
        let (head, rows) = parse_csv_lines(name, text)?;
        Ok(Table::of(&head, &rows))
    }
    fn of(head: &str, rows: &NumberedRows) -> Table {
        let header: Vec<String> = head.split(',').map(String::from).collect();
        let rows =
            rows.values().map(|(_, l)| l.split(',').map(|s| s.parse::<f64>().unwrap_or(f64::NAN)).collect()).collect();
        Table { header, rows }
    }
    pub fn column(&self, name: &str) -> Result<usize> {
        col(name, &self.header, 0, "column")
    }
}
