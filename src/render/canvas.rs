//! Shared plumbing: atomic PNG output, text sizes, axes, and per-pixel raster filling.
use super::{init_fonts, Axis, FONT};
use crate::cli::output::partial_path;
use crate::error::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::ops::Range;
use std::path::{Path, PathBuf};

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
pub(crate) type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(crate) type DrawErr = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;
pub(crate) type DrawResult = std::result::Result<(), DrawErr>;

/// Light gray of "no data" cells.
pub(crate) const NO_DATA_GRAY: RGBColor = RGBColor(215, 215, 215);

/// Font sizes in pixels: title, axis label, tick labels, legend.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sizes {
    pub title: u32,
    pub label: u32,
    pub tick: u32,
    pub legend: u32,
}

/// A one-panel figure (~900 × 700 px).
pub(crate) const SINGLE: Sizes = Sizes { title: 28, label: 22, tick: 18, legend: 19 };
/// Sub-panels of a grid figure (panel titles, axes); the figure title uses `SINGLE.title`.
pub(crate) const PANEL: Sizes = Sizes { title: 21, label: 18, tick: 15, legend: 19 };

pub(crate) fn text(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font())
}

pub(crate) fn bold(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size, FontStyle::Bold).into_font())
}

/// The temporary the PNG is encoded into before the rename; it keeps a `.png` ending because
/// the encoder picks the format from the extension.
pub(crate) fn staging_path(path: &Path) -> PathBuf {
    let mut s = partial_path(path).into_os_string();
    s.push(".png");
    PathBuf::from(s)
}

/// Render a `size` white canvas with `draw`, encode it as PNG and move it to `path` atomically.
pub(crate) fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<()>
where
    F: FnOnce(&Area) -> DrawResult,
{
    init_fonts();
    if size.0 == 0 || size.1 == 0 || (size.0 as u64) * (size.1 as u64) > 100_000_000 {
        return Err(Error::invalid("image size", format!("{} × {} px is empty or too large", size.0, size.1)));
    }
    let staging = staging_path(path);
    let outcome = {
        let root = BitMapBackend::new(&staging, size).into_drawing_area();
        root.fill(&WHITE).and_then(|_| draw(&root)).and_then(|_| root.present())
    };
    match outcome {
        Ok(()) => std::fs::rename(&staging, path).map_err(|e| Error::io(path.display(), e)),
        Err(e) => {
            // The backend retries the write when dropped; leave no partial file behind.
            let _ = std::fs::remove_file(&staging);
            Err(Error::io(path.display(), e))
        }
    }
}

/// Pixel sizes of the label areas around a plot.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub caption: bool,
    pub x_label_area: u32,
    pub y_label_area: u32,
    pub margin: u32,
}

impl Frame {
    pub(crate) fn for_sizes(s: Sizes) -> Self {
        Frame {
            caption: true,
            x_label_area: s.tick + s.label + 22,
            y_label_area: s.tick * 4 + s.label + 10,
            margin: 14,
        }
    }
}

/// Build a Cartesian chart over `x` × `y` in `area` with a caption.
pub(crate) fn chart<'a, 'b>(
    area: &'a Area<'b>,
    title: &str,
    x: &Axis,
    y: &Axis,
    s: Sizes,
    f: Frame,
) -> std::result::Result<Chart<'a, 'b>, DrawErr> {
    let mut b = ChartBuilder::on(area);
    if f.caption && !title.is_empty() {
        b.caption(title, bold(s.title));
    }
    b.margin(f.margin)
        .margin_right(f.margin + s.tick) // room for the last x tick label
        .x_label_area_size(f.x_label_area)
        .y_label_area_size(f.y_label_area)
        .build_cartesian_2d(x.min..x.max, y.min..y.max)
}

/// Draw axes, ticks and the axis labels; `grid` adds light gray grid lines.
pub(crate) fn axes(chart: &mut Chart, x: &Axis, y: &Axis, s: Sizes, grid: bool) -> DrawResult {
    let grid_color = RGBColor(225, 225, 225);
    let (xspan, yspan) = (x.max - x.min, y.max - y.min);
    let xfmt = |v: &f64| tick(*v, xspan);
    let yfmt = |v: &f64| tick(*v, yspan);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x.label.as_str())
        .y_desc(y.label.as_str())
        .label_style(text(s.tick))
        .axis_desc_style(text(s.label))
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .axis_style(BLACK.stroke_width(1))
        .light_line_style(TRANSPARENT);
    if grid {
        mesh.bold_line_style(grid_color.stroke_width(1));
    } else {
        mesh.disable_mesh();
    }
    mesh.draw()?;
    outline(chart)
}

/// A black frame around the plotting area.
pub(crate) fn outline(chart: &Chart) -> DrawResult {
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    area.draw(&Rectangle::new([(0, 0), (w as i32 - 1, h as i32 - 1)], BLACK.stroke_width(1)))
}

/// Tick label with as many decimals as the axis span needs (no "0.30000000000000004").
pub(crate) fn tick(v: f64, span: f64) -> String {
    let step = span.abs() / 7.0;
    let decimals = if step >= 1.0 || step <= 0.0 || !step.is_finite() { 0 } else { (-step.log10().floor()) as usize };
    let mut s = format!("{:.*}", decimals.min(8), v);
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s.remove(0); // "-0.0" → "0.0"
    }
    s
}

/// Colour every pixel of `pixels` (absolute backend pixel ranges) with `color(u, v)`, where
/// (u, v) ∈ [0, 1)² is the pixel centre's position from the left and from the bottom.
pub(crate) fn fill_raster<F>(root: &Area, pixels: (Range<i32>, Range<i32>), color: F) -> DrawResult
where
    F: Fn(f64, f64) -> RGBColor,
{
    let (xr, yr) = pixels;
    let w = (xr.end - xr.start).max(1) as f64;
    let h = (yr.end - yr.start).max(1) as f64;
    for py in yr.clone() {
        let v = 1.0 - ((py - yr.start) as f64 + 0.5) / h;
        for px in xr.clone() {
            let u = ((px - xr.start) as f64 + 0.5) / w;
            root.draw_pixel((px, py), &color(u, v))?;
        }
    }
    Ok(())
}

/// Cell index along an axis of `n` cells for a fraction `u` ∈ [0, 1).
#[inline]
pub(crate) fn cell(u: f64, n: usize) -> usize {
    ((u * n as f64) as usize).min(n - 1)
}

pub(crate) fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}
