//! Figures of a contrast sweep, drawn from its CSV (so a merged cluster run draws the same), and
//! per-point traces (time series, top views) for the few points a spec asks them for.
use super::spec::{FigureKind, FigureSpec, Point, Resolved, TraceSpec};
use super::table::{push_num, Table};
use crate::edmd::batch::BatchResult;
use crate::error::{Error, Result};
use crate::render::{self, Axis, Series, Style};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Default curve colours (the paper's Fig. 7 order: red, blue, green, then more).
const PALETTE: [[u8; 3]; 10] = [
    [214, 39, 40],
    [31, 80, 200],
    [44, 160, 44],
    [0, 0, 0],
    [140, 86, 40],
    [230, 120, 0],
    [148, 52, 170],
    [0, 170, 200],
    [128, 128, 128],
    [220, 0, 160],
];

fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Axis spanning the cell edges of evenly spaced cell centres `v`.
fn cell_axis(label: &str, v: &[f64]) -> Axis {
    let (a, b) = (v[0], v[v.len() - 1]);
    let half = if v.len() > 1 { 0.5 * (b - a) / (v.len() - 1) as f64 } else { 0.5 * a.abs().max(1.0) };
    Axis::new(label, a - half, b + half)
}

fn padded(label: &str, v: &[f64], lo: Option<f64>, hi: Option<f64>) -> Axis {
    let fin: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let (mut a, mut b) =
        (fin.iter().copied().fold(f64::INFINITY, f64::min), fin.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if !a.is_finite() {
        (a, b) = (0.0, 1.0);
    }
    let pad = if b > a { 0.05 * (b - a) } else { 0.5 * a.abs().max(1.0) };
    Axis::new(label, lo.unwrap_or(a - pad), hi.unwrap_or(b + pad))
}

/// Draw every figure of the spec from `csv`; returns the files written.
pub fn draw_all(r: &Resolved, csv: &Path) -> Result<Vec<PathBuf>> {
    if r.figures.is_empty() {
        return Ok(vec![]);
    }
    draw_table(r, &Table::read(csv)?)
}

/// [`draw_all`] from the text of a CSV (`name` in errors), for a CSV written to a stream.
pub fn draw_all_text(r: &Resolved, name: &str, text: &str) -> Result<Vec<PathBuf>> {
    if r.figures.is_empty() {
        return Ok(vec![]);
    }
    draw_table(r, &Table::parse(name, text)?)
}

fn draw_table(r: &Resolved, t: &Table) -> Result<Vec<PathBuf>> {
    let mut out = vec![];
    for f in &r.figures {
        let file = PathBuf::from(&f.file);
        if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
        }
        let title = f.title.clone().unwrap_or_else(|| r.title.clone());
        match f.kind {
            FigureKind::Heatmap => heatmap(t, f, &file, &title)?,
            FigureKind::Curves => match &f.y2 {
                None => curves(t, f, &file, &title)?,
                Some(y2) => {
                    let second = FigureSpec {
                        y: Some(y2.clone()),
                        err: Some(f.y2_err.clone().unwrap_or_default()),
                        y_label: f.y2_label.clone(),
                        ymin: f.y2min,
                        ymax: f.y2max,
                        ..f.clone()
                    };
                    let t2 = f.y2_title.clone().unwrap_or_else(|| y2.clone());
                    pair(&file, |a| curves(t, f, a, &title), |b| curves(t, &second, b, &t2))?
                }
            },
        }
        out.push(file);
    }
    Ok(out)
}

fn heatmap(t: &Table, f: &FigureSpec, file: &Path, title: &str) -> Result<()> {
    let Some(z2) = &f.z2 else {
        return heatmap_panel(t, f, file, title);
    };
    let second =
        FigureSpec { z: Some(z2.clone()), z_label: f.z2_label.clone(), zmin: f.z2min, zmax: f.z2max, ..f.clone() };
    let t2 = f.z2_title.as_deref().unwrap_or(z2);
    pair(file, |a| heatmap_panel(t, f, a, title), |b| heatmap_panel(t, &second, b, t2))
}

/// Two panels side by side in `file`: each drawn as a figure of its own, then joined.
fn pair(file: &Path, left: impl FnOnce(&Path) -> Result<()>, right: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let stem = crate::output::partial_path(file).display().to_string();
    let (a, b) = (PathBuf::from(format!("{stem}.a.png")), PathBuf::from(format!("{stem}.b.png")));
    let joined = left(&a).and_then(|_| right(&b)).and_then(|_| render::side_by_side(&a, &b, file));
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
    joined
}

fn heatmap_panel(t: &Table, f: &FigureSpec, file: &Path, title: &str) -> Result<()> {
    let (cx, cy) = (t.column(&f.x)?, t.column(f.y.as_deref().unwrap_or(""))?);
    let zname = f.z.as_deref().unwrap_or("c");
    let cz = t.column(zname)?;
    let xs = distinct(t.rows.iter().map(|r| r[cx]).collect());
    let ys = distinct(t.rows.iter().map(|r| r[cy]).collect());
    if xs.is_empty() || ys.is_empty() {
        return Err(Error::invalid(&f.file, "no finite x or y values"));
    }
    let (nx, ny) = (xs.len(), ys.len());
    let mut vals = vec![f64::NAN; nx * ny];
    // points whose contrast failed the two-halves test by max_periods are ringed
    let cconv = t.column("converged").ok();
    let mut flags = vec![false; nx * ny];
    for r in &t.rows {
        let (Ok(ix), Ok(iy)) =
            (xs.binary_search_by(|v| v.total_cmp(&r[cx])), ys.binary_search_by(|v| v.total_cmp(&r[cy])))
        else {
            continue;
        };
        if vals[iy * nx + ix].is_finite() {
            return Err(Error::invalid(
                &f.file,
                format!("several points at {} = {}, {} = {}", f.x, r[cx], f.y.as_deref().unwrap_or(""), r[cy]),
            ));
        }
        vals[iy * nx + ix] = r[cz];
        flags[iy * nx + ix] = cconv.is_some_and(|c| r[c] == 0.0);
    }
    let zs: Vec<f64> = vals.iter().copied().filter(|v| v.is_finite()).collect();
    let zmin = f.zmin.unwrap_or_else(|| zs.iter().copied().fold(f64::INFINITY, f64::min));
    let mut zmax = f.zmax.unwrap_or_else(|| zs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    if !(zmax > zmin) {
        zmax = zmin + 1.0;
    }
    let xl = f.x_label.clone().unwrap_or_else(|| f.x.clone());
    let yl = f.y_label.clone().unwrap_or_else(|| f.y.clone().unwrap_or_default());
    let zl = f.z_label.clone().unwrap_or_else(|| zname.to_string());
    let flags = cconv.map(|_| (&flags[..], "not converged"));
    render::heatmap_flagged(
        file,
        title,
        &cell_axis(&xl, &xs),
        &cell_axis(&yl, &ys),
        nx,
        ny,
        &vals,
        flags,
        &zl,
        zmin,
        zmax,
    )
}

fn curves(t: &Table, f: &FigureSpec, file: &Path, title: &str) -> Result<()> {
    let cx = t.column(&f.x)?;
    let cy = t.column(f.y.as_deref().unwrap_or("c"))?;
    let ename = f.err.as_deref().unwrap_or("c_se");
    let ce = if ename.is_empty() { None } else { Some(t.column(ename)?) };
    let cs = match &f.series {
        Some(s) => Some(t.column(s)?),
        None => None,
    };
    let mut keys = match cs {
        Some(c) => distinct(t.rows.iter().map(|r| r[c]).collect()),
        None => vec![f64::NAN],
    };
    if let Some(only) = &f.only {
        keys.retain(|k| only.iter().any(|o| (o - k).abs() <= 1e-9 * k.abs().max(1.0)));
    }
    let slabel = f.series_label.clone().unwrap_or_else(|| f.series.clone().unwrap_or_default());
    let cconv = t.column("converged").ok();
    let mut series = vec![];
    let mut rings = vec![];
    let mut all_x = vec![];
    let mut all_y = vec![];
    for (i, k) in keys.iter().enumerate() {
        // the series' rows; an undefined value (an empty field) is no point
        let rows: Vec<&Vec<f64>> =
            t.rows.iter().filter(|r| cs.is_none_or(|c| r[c] == *k) && r[cx].is_finite() && r[cy].is_finite()).collect();
        let mut pts: Vec<(f64, f64, f64)> = rows
            .iter()
            .map(|r| (r[cx], r[cy], ce.map_or(0.0, |c| if r[c].is_finite() { r[c] } else { 0.0 })))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let color = f.colors.as_ref().and_then(|c| c.get(i).copied()).unwrap_or(PALETTE[i % PALETTE.len()]);
        let label = if cs.is_some() { format!("{slabel} = {k}") } else { String::new() };
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
        all_x.extend(pts.iter().map(|p| p.0));
        all_y.extend(pts.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]));
        series.push(Series { label: String::new(), color, points: xy.clone(), style: Style::Line });
        let style =
            if ce.is_some() { Style::PointsWithErrors(pts.iter().map(|p| p.2).collect()) } else { Style::Points };
        series.push(Series { label, color, points: xy, style });
        if let Some(c) = cconv {
            rings.extend(rows.iter().filter(|r| r[c] == 0.0).map(|r| (r[cx], r[cy])));
        }
    }
    if !rings.is_empty() {
        series.push(Series { label: NOT_CONVERGED.into(), color: [0, 0, 0], points: rings, style: Style::Rings });
    }
    let xl = f.x_label.clone().unwrap_or_else(|| f.x.clone());
    let yl = f.y_label.clone().unwrap_or_else(|| f.y.clone().unwrap_or_else(|| "c".into()));
    let x = padded(&xl, &all_x, None, None);
    let y = padded(&yl, &all_y, f.ymin, f.ymax);
    render::xy_plot(file, title, &x, &y, &series)
}

/// Legend of the points whose contrast has not converged by max_periods (column `converged` 0).
const NOT_CONVERGED: &str = "not converged (c's two halves differ by > 2 s.e.)";

/// The time series of point `p`'s trace, in `t.dir`.
fn trace_csv(t: &TraceSpec, p: u64) -> PathBuf {
    PathBuf::from(&t.dir).join(format!("point_{p:04}_timeseries.csv"))
}

/// Whether point `p` has its trace (its time series, which [`write_trace`] writes last).
pub fn traced(t: &TraceSpec, p: u64) -> bool {
    trace_csv(t, p).is_file()
}

/// Per-point outputs of a traced sweep: DIR/point_PPPP_timeseries.csv, _contrast.png, _top_K.png;
/// the time series last, so that its presence marks a whole trace.
pub fn write_trace(r: &Resolved, t: &TraceSpec, pt: &Point, b: &BatchResult) -> Result<()> {
    let dir = PathBuf::from(&t.dir);
    crate::output::make_dir(&dir)?;
    let stem = format!("point_{:04}", pt.index);
    let periodic = pt.scene.setup().map(|s| s.period().is_finite()).unwrap_or(true);
    // c_y is empty without y strips (as any value that is not finite)
    let mut s = String::from("t,c_x,c_y,e_horizontal,e_vertical,e_rotational,events\n");
    for q in &b.series {
        let mut l = String::new();
        for x in [q.t, q.c, q.cy, q.e_h, q.e_v, q.e_rot] {
            push_num(&mut l, x);
        }
        let _ = writeln!(s, "{},{}", &l[1..], q.events);
    }
    let pts: Vec<(f64, f64, f64)> = b.series.iter().map(|q| (q.t, q.c, q.cy)).collect();
    plot_trace(r, pt, &dir, &stem, &pts)?;
    let sc = &pt.scene;
    let what = r.describe(&pt.values);
    let head = format!("N = {}, N/N_monolayer = {:.3}", sc.grains.n, sc.grains.n as f64 / r.n_monolayer(sc));
    for sn in &b.snapshots {
        let tt = if periodic { format!("t = {:.0} T", sn.t) } else { format!("t = {:.0} σ/V0", sn.t) };
        let title = format!(
            "{}: {head}, {tt}, c_x = {:.2}{}",
            r.title,
            sn.c,
            if what == "the scene" { String::new() } else { format!(" ({what})") }
        );
        render::top_view(&dir.join(format!("{stem}_top_{:06}.png", sn.k)), &title, sc.bx.lx, sc.bx.ly, &sn.discs)?;
    }
    crate::output::write_atomic(&trace_csv(t, pt.index), s.as_bytes())
}

/// The contrast time series of a traced point (x strips, and y strips when measured).
fn plot_trace(r: &Resolved, pt: &Point, dir: &Path, stem: &str, pts: &[(f64, f64, f64)]) -> Result<()> {
    let sc = &pt.scene;
    let periodic = sc.setup().map(|s| s.period().is_finite()).unwrap_or(true);
    let tl = if periodic { "t (periods)" } else { "t (σ/V0; V0 = wall speed)" };
    let head = format!("N = {}, N/N_monolayer = {:.3}", sc.grains.n, sc.grains.n as f64 / r.n_monolayer(sc));
    let mut series = vec![Series {
        label: "strips along x".into(),
        color: [31, 80, 200],
        points: pts.iter().map(|q| (q.0, q.1)).collect(),
        style: Style::Line,
    }];
    if r.y_strips {
        series.push(Series {
            label: "strips along y".into(),
            color: [214, 39, 40],
            points: pts.iter().map(|q| (q.0, q.2)).collect(),
            style: Style::Line,
        });
    }
    let tmax = pts.last().map_or(1.0, |q| q.0).max(1e-9);
    // which point of the sweep it is, as the top views say
    let what = r.describe(&pt.values);
    let what = if what == "the scene" { String::new() } else { format!(" ({what})") };
    render::xy_plot(
        &dir.join(format!("{stem}_contrast.png")),
        &format!("{}: contrast c(t), {head}, strips {} σ{what}", r.title, sc.run.strip_width),
        &Axis::new(tl, 0.0, tmax),
        &Axis::new("c", 0.0, 1.0),
        &series,
    )
}

/// Redraw the contrast plots of a traced sweep from its DIR/point_PPPP_timeseries.csv files.
pub fn redraw_traces(r: &Resolved) -> Result<Vec<PathBuf>> {
    let Some(t) = &r.trace else { return Ok(vec![]) };
    let dir = PathBuf::from(&t.dir);
    let mut out = vec![];
    // the points the spec traces (a trace left in the directory by another spec is not redrawn)
    for p in (0..r.total()).filter(|&p| t.traces(p)) {
        let stem = format!("point_{p:04}");
        let csv = trace_csv(t, p);
        let Some(text) = crate::output::read_side(&csv)? else { continue };
        let pts: Vec<(f64, f64, f64)> = text
            .lines()
            .skip(1)
            .filter_map(|l| {
                let v: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap_or(f64::NAN)).collect();
                (v.len() == 3).then(|| (v[0], v[1], v[2]))
            })
            .collect();
        plot_trace(r, &r.point(p)?, &dir, &stem, &pts)?;
        out.push(dir.join(format!("{stem}_contrast.png")));
    }
    Ok(out)
}
