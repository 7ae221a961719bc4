//! x–y figures: scatter (fast 1-px points for 10⁵–10⁶ points), lines, error bars; panel grids.
use super::canvas::{self, Area, DrawResult, Margins, Sizes, PANEL, SINGLE};
use super::legend::{self, Entry, Mark};
use super::paint::{Coverage, Mapper};
use super::Axis;
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// Markers; above `DENSE` points they become single pixels (bifurcation diagrams).
    Points,
    Line,
    /// A dashed line (unstable branches).
    Dashed,
    /// Markers with vertical error bars of the given half-widths, one per point.
    PointsWithErrors(Vec<f64>),
    LineWithPoints,
    /// Open rings around points, to flag them (drawn over the markers of another series).
    Rings,
}

/// One data series; an empty `label` keeps it out of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub color: [u8; 3],
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

/// One panel of [`xy_panels`].
#[derive(Debug, Clone, PartialEq)]
pub struct XyPanel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
}

/// Point count above which `Style::Points` draws pixels instead of discs.
const DENSE: usize = 3000;

/// An x–y plot of `series` over `x` × `y`; points outside the ranges or non-finite are skipped,
/// lines are clipped. The legend (labelled series only) sits right of the plot.
pub fn xy_plot(path: &Path, title: &str, x: &Axis, y: &Axis, series: &[Series]) -> Result<()> {
    x.check("x")?;
    y.check("y")?;
    check_series(series, "")?;
    let entries = entries(series.iter());
    let (width, plot_w) = if entries.is_empty() {
        (900, 900)
    } else {
        legend::single_layout(legend::width(&entries, SINGLE.legend) + 10)
    };
    canvas::render(path, (width, 700), |root| {
        let body = canvas::titled(root, title, SINGLE)?;
        let (left, _) = body.split_horizontally(plot_w);
        let top = draw_panel(root, &left, "", x, y, series, SINGLE)?;
        legend::draw(root, &entries, SINGLE.legend, (plot_w as i32, top))
    })
}

/// Several x–y panels in a grid of `cols` columns with one legend (union of the labelled
/// series of all panels, by label and colour) on the right.
pub fn xy_panels(path: &Path, title: &str, panels: &[XyPanel], cols: usize) -> Result<()> {
    legend::check_grid(panels.len(), cols)?;
    for (i, p) in panels.iter().enumerate() {
        p.x.check(&format!("panels[{i}].x"))?;
        p.y.check(&format!("panels[{i}].y"))?;
        check_series(&p.series, &format!("panels[{i}]."))?;
    }
    let entries = entries(panels.iter().flat_map(|p| p.series.iter()));
    legend::panel_grid(path, title, panels.len(), cols, (540, 440), &entries, |root, area, k| {
        let p = &panels[k];
        draw_panel(root, area, &p.title, &p.x, &p.y, &p.series, PANEL)
    })
}

fn check_series(series: &[Series], pre: &str) -> Result<()> {
    for (i, s) in series.iter().enumerate() {
        if let Style::PointsWithErrors(e) = &s.style {
            if e.len() != s.points.len() {
                return Err(Error::invalid(
                    &format!("{pre}series[{i}].style"),
                    format!("{} error bars for {} points", e.len(), s.points.len()),
                ));
            }
        }
    }
    Ok(())
}

pub(crate) fn entries<'a>(series: impl Iterator<Item = &'a Series>) -> Vec<Entry> {
    let mut out: Vec<Entry> = Vec::new();
    for s in series.filter(|s| !s.label.is_empty()) {
        let color = canvas::rgb(s.color);
        if out.iter().any(|e| e.label == s.label && e.color == color) {
            continue;
        }
        let mark = match s.style {
            Style::Points => Mark::Point,
            Style::Line => Mark::Line,
            Style::Dashed => Mark::Dashed,
            Style::PointsWithErrors(_) => Mark::ErrorBar,
            Style::LineWithPoints => Mark::LinePoint,
            Style::Rings => Mark::Ring,
        };
        out.push(Entry { label: s.label.clone(), color, mark });
    }
    out
}

/// Draw one panel into `area`; returns the plot's top edge (absolute pixels).
fn draw_panel(
    root: &Area,
    area: &Area,
    title: &str,
    x: &Axis,
    y: &Axis,
    series: &[Series],
    s: Sizes,
) -> std::result::Result<i32, canvas::DrawErr> {
    let m = Margins::new(x, y, s, !title.is_empty(), area.dim_in_pixel());
    let chart = canvas::chart(area, x, y, m)?;
    let rect = chart.plotting_area().get_pixel_range();
    canvas::grid(root, &chart, x, y)?;
    paint_series(root, &chart, x, y, series)?;
    canvas::frame(root, &chart, x, y, s, title)?;
    Ok(rect.1.start)
}

/// Draw `series` in data coordinates into the plotting area of `chart` (also used for curves
/// drawn over a raster).
pub(crate) fn paint_series(root: &Area, chart: &canvas::Chart, x: &Axis, y: &Axis, series: &[Series]) -> DrawResult {
    let rect = chart.plotting_area().get_pixel_range();
    let b = Bounds { x, y, map: Mapper::new(chart, (x.min, x.max), (y.min, y.max)) };
    let mut cov = Coverage::new(&rect);
    for ser in series {
        let c = canvas::rgb(ser.color);
        let pts = &ser.points;
        match &ser.style {
            Style::Points => {
                let n = pts.iter().filter(|&&p| b.inside(p)).count();
                if n > DENSE {
                    dense_points(root, &rect, &b, pts, c, n)?;
                } else {
                    markers(&mut cov, &b, pts, if n <= 300 { 4.5 } else { 3.0 });
                }
            }
            Style::Line => polyline(&mut cov, &b, pts, LINE_W),
            Style::Dashed => dashed(&mut cov, &b, pts, LINE_W),
            Style::LineWithPoints => {
                polyline(&mut cov, &b, pts, LINE_W);
                markers(&mut cov, &b, pts, 4.5);
            }
            Style::PointsWithErrors(e) => {
                error_bars(&mut cov, &b, pts, e);
                markers(&mut cov, &b, pts, 4.5);
            }
            Style::Rings => {
                for &p in pts.iter().filter(|&&p| b.inside(p)) {
                    cov.ring(b.map.px(p), RING_R, 1.8);
                }
            }
        }
        cov.paint(root, c)?;
    }
    Ok(())
}

const LINE_W: f64 = 2.2;

/// Radius (px) of a flagging ring: clear of a 4.5 px marker.
const RING_R: f64 = 8.0;

struct Bounds<'a> {
    x: &'a Axis,
    y: &'a Axis,
    map: Mapper,
}

impl Bounds<'_> {
    fn inside(&self, (px, py): (f64, f64)) -> bool {
        px >= self.x.min && px <= self.x.max && py >= self.y.min && py <= self.y.max
    }
}

/// 2 × 2 blocks up to 10⁵ points, single pixels beyond (bifurcation diagrams). Where the points
/// stand on a grid of x values (a parameter axis) a little coarser than the pixels, each block
/// is as wide as the grid's step (up to 3 px), so that a dense cloud shows no pixel columns left
/// white between the grid's values; a sparser grid keeps its columns apart.
fn dense_points(
    root: &Area,
    rect: &(Range<i32>, Range<i32>),
    b: &Bounds,
    pts: &[(f64, f64)],
    c: RGBColor,
    n: usize,
) -> DrawResult {
    let block = if n <= 100_000 { 2 } else { 1 };
    let wide = column_width(b, pts).filter(|&w| w > block).unwrap_or(block);
    for &p in pts.iter().filter(|&&p| b.inside(p)) {
        let (fx, fy) = b.map.px(p);
        let (px, py) = ((fx - wide as f64 / 2.0).round() as i32, (fy - block as f64 / 2.0).round() as i32);
        for dy in 0..block {
            for dx in 0..wide {
                let q = (px + dx, py + dy);
                if rect.0.contains(&q.0) && rect.1.contains(&q.1) {
                    root.draw_pixel(q, &c)?;
                }
            }
        }
    }
    Ok(())
}

/// The whole number of pixels (2 or 3) that covers the step of the grid of x values the points
/// inside stand on, where that median step is over 1 px and at most 3 px; None for fewer than
/// 8 distinct values, a finer grid or a coarser one.
fn column_width(b: &Bounds, pts: &[(f64, f64)]) -> Option<i32> {
    let mut xs: Vec<f64> = pts.iter().filter(|&&p| b.inside(p)).map(|p| p.0).collect();
    xs.sort_unstable_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < 8 {
        return None;
    }
    let mut gaps: Vec<f64> = xs.windows(2).map(|w| ((w[1] - w[0]) * b.map.scale().0).abs()).collect();
    let mid = gaps.len() / 2;
    let (_, &mut step, _) = gaps.select_nth_unstable_by(mid, f64::total_cmp);
    (step > 1.0 && step <= 3.0).then(|| step.ceil() as i32)
}

fn markers(cov: &mut Coverage, b: &Bounds, pts: &[(f64, f64)], r: f64) {
    for &p in pts.iter().filter(|&&p| b.inside(p)) {
        cov.disc(b.map.px(p), r);
    }
}

/// Polyline of `pts` clipped to the axes; a non-finite point breaks the line.
fn polyline(cov: &mut Coverage, b: &Bounds, pts: &[(f64, f64)], width: f64) {
    for w in pts.windows(2) {
        if let Some((p, q)) = clip(w[0], w[1], b) {
            cov.segment(b.map.px(p), b.map.px(q), width);
        }
    }
}

/// Dash and gap lengths (pixels) of a dashed line.
const DASH: (f64, f64) = (9.0, 6.0);

/// `polyline` drawn in dashes; the pattern runs on across the points of the series.
fn dashed(cov: &mut Coverage, b: &Bounds, pts: &[(f64, f64)], width: f64) {
    let period = DASH.0 + DASH.1;
    let mut phase = 0.0f64;
    for w in pts.windows(2) {
        let Some((p, q)) = clip(w[0], w[1], b) else { continue };
        let (p, q) = (b.map.px(p), b.map.px(q));
        let len = (q.0 - p.0).hypot(q.1 - p.1);
        let mut at = 0.0;
        while at < len {
            let in_dash = phase < DASH.0;
            let left = if in_dash { DASH.0 - phase } else { period - phase };
            let step = left.min(len - at);
            if in_dash && step > 0.0 {
                let f = |x: f64| (p.0 + (q.0 - p.0) * x / len, p.1 + (q.1 - p.1) * x / len);
                cov.segment(f(at), f(at + step), width);
            }
            at += step;
            phase = (phase + step) % period;
        }
    }
}

/// Liang–Barsky clipping of the segment p–q to the axis rectangle; None if outside or not finite.
fn clip(p: (f64, f64), q: (f64, f64), b: &Bounds) -> Option<((f64, f64), (f64, f64))> {
    if !(p.0.is_finite() && p.1.is_finite() && q.0.is_finite() && q.1.is_finite()) {
        return None;
    }
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (den, num) in [(-dx, p.0 - b.x.min), (dx, b.x.max - p.0), (-dy, p.1 - b.y.min), (dy, b.y.max - p.1)] {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    Some(((p.0 + t0 * dx, p.1 + t0 * dy), (p.0 + t1 * dx, p.1 + t1 * dy)))
}

/// Vertical bars of half-width `err` (data units) with caps where a bar ends inside the axes.
fn error_bars(cov: &mut Coverage, b: &Bounds, pts: &[(f64, f64)], err: &[f64]) {
    for (&(px, py), &e) in pts.iter().zip(err) {
        if !b.inside((px, py)) || !e.is_finite() || e <= 0.0 {
            continue;
        }
        let lo = b.map.px((px, (py - e).max(b.y.min)));
        let hi = b.map.px((px, (py + e).min(b.y.max)));
        cov.segment(lo, hi, 1.8);
        for (end, shown) in [(lo, py - e >= b.y.min), (hi, py + e <= b.y.max)] {
            if shown {
                cov.segment((end.0 - 5.0, end.1), (end.0 + 5.0, end.1), 1.8);
            }
        }
    }
}
