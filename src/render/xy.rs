//! x–y figures: scatter (fast 1-px points for 10⁵–10⁶ points), lines, error bars; panel grids.
use super::canvas::{self, Area, Chart, DrawResult, Frame, Sizes, PANEL, SINGLE};
use super::legend::{self, Entry, Mark};
use super::Axis;
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// Markers; above `DENSE` points they become single pixels (bifurcation diagrams).
    Points,
    Line,
    /// Markers with vertical error bars of the given half-widths, one per point.
    PointsWithErrors(Vec<f64>),
    LineWithPoints,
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
    let legend_w = if entries.is_empty() { 0 } else { legend::probe_width(&entries, None) };
    let (width, plot_w) = if entries.is_empty() { (900, 900) } else { legend::single_layout(legend_w) };
    canvas::render(path, (width, 700), |root| {
        let body = root.titled(title, canvas::bold(SINGLE.title))?;
        let (left, right) = body.split_horizontally(plot_w);
        let mut f = Frame::for_sizes(SINGLE);
        f.caption = false;
        let top = draw_panel(root, &left, "", x, y, series, SINGLE, f)?;
        legend::draw(&right, &entries, None, SINGLE.legend, (0, top))
    })
}

/// Several x–y panels in a grid of `cols` columns with one legend (union of the labelled
/// series of all panels, by label and colour) on the right.
pub fn xy_panels(path: &Path, title: &str, panels: &[XyPanel], cols: usize) -> Result<()> {
    if panels.is_empty() {
        return Err(Error::invalid("panels", "at least one panel is needed"));
    }
    if cols == 0 {
        return Err(Error::range("cols", cols, "≥ 1"));
    }
    for (i, p) in panels.iter().enumerate() {
        p.x.check(&format!("panels[{i}].x"))?;
        p.y.check(&format!("panels[{i}].y"))?;
        check_series(&p.series, &format!("panels[{i}]."))?;
    }
    let entries = entries(panels.iter().flat_map(|p| p.series.iter()));
    let legend_w = if entries.is_empty() { 0 } else { legend::panel_column(legend::probe_width(&entries, None)) };
    let cols = cols.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let (pw, ph, title_h) = (540u32, 440u32, 60u32);
    let size = (cols as u32 * pw + legend_w, title_h + rows as u32 * ph);
    canvas::render(path, size, |root| {
        let body = root.titled(title, canvas::bold(SINGLE.title))?;
        let (grid, right) = body.split_horizontally(cols as u32 * pw);
        let areas = grid.split_evenly((rows, cols));
        let f = Frame::for_sizes(PANEL);
        let mut top = None;
        for (p, area) in panels.iter().zip(areas.iter()) {
            let t = draw_panel(root, area, &p.title, &p.x, &p.y, &p.series, PANEL, f)?;
            top.get_or_insert(t);
        }
        legend::draw(&right, &entries, None, SINGLE.legend, (0, top.unwrap_or(0)))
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

fn entries<'a>(series: impl Iterator<Item = &'a Series>) -> Vec<Entry> {
    let mut out: Vec<Entry> = Vec::new();
    for s in series.filter(|s| !s.label.is_empty()) {
        let color = canvas::rgb(s.color);
        if out.iter().any(|e| e.label == s.label && e.color == color) {
            continue;
        }
        let mark = match s.style {
            Style::Points => Mark::Point,
            Style::Line => Mark::Line,
            Style::PointsWithErrors(_) => Mark::ErrorBar,
            Style::LineWithPoints => Mark::LinePoint,
        };
        out.push(Entry { label: s.label.clone(), color, mark });
    }
    out
}

/// Draw one panel into `area`; returns the plot's top edge in `area`'s pixels.
#[allow(clippy::too_many_arguments)]
fn draw_panel(
    root: &Area,
    area: &Area,
    title: &str,
    x: &Axis,
    y: &Axis,
    series: &[Series],
    s: Sizes,
    f: Frame,
) -> std::result::Result<i32, canvas::DrawErr> {
    let mut chart = canvas::chart(area, title, x, y, s, f)?;
    let top = chart.plotting_area().get_pixel_range().1.start - area.get_pixel_range().1.start;
    canvas::axes(&mut chart, x, y, s, true)?;
    let b = Bounds { x, y };
    for ser in series {
        let c = canvas::rgb(ser.color);
        match &ser.style {
            Style::Points => points(root, &chart, &b, &ser.points, c)?,
            Style::Line => lines(&mut chart, &b, &ser.points, c)?,
            Style::LineWithPoints => {
                lines(&mut chart, &b, &ser.points, c)?;
                discs(&mut chart, &b, &ser.points, c, 4)?;
            }
            Style::PointsWithErrors(e) => {
                error_bars(&mut chart, &b, &ser.points, e, c)?;
                discs(&mut chart, &b, &ser.points, c, 4)?;
            }
        }
    }
    canvas::outline(&chart)?;
    Ok(top)
}

struct Bounds<'a> {
    x: &'a Axis,
    y: &'a Axis,
}

impl Bounds<'_> {
    fn inside(&self, (px, py): (f64, f64)) -> bool {
        px >= self.x.min && px <= self.x.max && py >= self.y.min && py <= self.y.max
    }
}

fn points(root: &Area, chart: &Chart, b: &Bounds, pts: &[(f64, f64)], c: RGBColor) -> DrawResult {
    let n = pts.iter().filter(|&&p| b.inside(p)).count();
    if n <= DENSE {
        let r = if n <= 300 { 4 } else { 3 };
        for &p in pts.iter().filter(|&&p| b.inside(p)) {
            chart.plotting_area().draw(&Circle::new(p, r, c.filled()))?;
        }
        return Ok(());
    }
    // Dense: 2 × 2 blocks up to 10⁵ points, single pixels beyond.
    let block = if n <= 100_000 { 2 } else { 1 };
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    for &p in pts.iter().filter(|&&p| b.inside(p)) {
        let (px, py) = chart.backend_coord(&p);
        for dy in 0..block {
            for dx in 0..block {
                let q = (px + dx, py + dy);
                if xr.contains(&q.0) && yr.contains(&q.1) {
                    root.draw_pixel(q, &c)?;
                }
            }
        }
    }
    Ok(())
}

fn discs(chart: &mut Chart, b: &Bounds, pts: &[(f64, f64)], c: RGBColor, r: i32) -> DrawResult {
    for &p in pts.iter().filter(|&&p| b.inside(p)) {
        chart.plotting_area().draw(&Circle::new(p, r, c.filled()))?;
    }
    Ok(())
}

/// Polylines of `pts` clipped to the axes; a non-finite point breaks the line.
fn lines(chart: &mut Chart, b: &Bounds, pts: &[(f64, f64)], c: RGBColor) -> DrawResult {
    let style = c.stroke_width(2);
    let mut run: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        let seg = clip(w[0], w[1], b);
        match seg {
            Some((p, q)) => {
                if run.last() != Some(&p) {
                    flush(chart, &mut run, style)?;
                    run.push(p);
                }
                run.push(q);
            }
            None => flush(chart, &mut run, style)?,
        }
    }
    flush(chart, &mut run, style)
}

fn flush(chart: &mut Chart, run: &mut Vec<(f64, f64)>, style: ShapeStyle) -> DrawResult {
    if run.len() >= 2 {
        chart.plotting_area().draw(&PathElement::new(std::mem::take(run), style))?;
    }
    run.clear();
    Ok(())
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
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            (p.0 + t * dx, p.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

fn error_bars(chart: &mut Chart, b: &Bounds, pts: &[(f64, f64)], err: &[f64], c: RGBColor) -> DrawResult {
    let style = c.stroke_width(2);
    for (&(px, py), &e) in pts.iter().zip(err) {
        if !b.inside((px, py)) || !e.is_finite() || e <= 0.0 {
            continue;
        }
        let lo = (py - e).max(b.y.min);
        let hi = (py + e).min(b.y.max);
        chart.plotting_area().draw(&PathElement::new(vec![(px, lo), (px, hi)], style))?;
        let area = chart.plotting_area();
        for (yy, shown) in [(lo, py - e >= b.y.min), (hi, py + e <= b.y.max)] {
            if shown {
                let (cx, cy) = chart.backend_coord(&(px, yy));
                let root = area.strip_coord_spec();
                let (ox, oy) = (area.get_pixel_range().0.start, area.get_pixel_range().1.start);
                root.draw(&PathElement::new(vec![(cx - 5 - ox, cy - oy), (cx + 5 - ox, cy - oy)], style))?;
            }
        }
    }
    Ok(())
}
