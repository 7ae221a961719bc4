//! Shared plumbing: atomic PNG output, sizes, plot margins, axes with ticks, raster filling.
use super::text::{self, Font, H, V};
use super::{init_fonts, Axis};
use crate::error::{Error, Result};
use crate::output::partial_path;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
pub(crate) type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(crate) type DrawErr = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;
pub(crate) type DrawResult = std::result::Result<(), DrawErr>;

/// Light gray of "no data" cells.
pub(crate) const NO_DATA_GRAY: RGBColor = RGBColor(215, 215, 215);
const GRID: RGBColor = RGBColor(228, 228, 228);
const TICK_LEN: i32 = 6;

/// Em sizes in pixels: title, axis label, tick labels, legend.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sizes {
    pub title: u32,
    pub label: u32,
    pub tick: u32,
    pub legend: u32,
}

/// A one-panel figure (~1000 × 700 px); also the figure title and legend of a panel grid.
pub(crate) const SINGLE: Sizes = Sizes { title: 25, label: 21, tick: 18, legend: 18 };
/// Sub-panels of a grid figure.
pub(crate) const PANEL: Sizes = Sizes { title: 20, label: 18, tick: 16, legend: 18 };

/// Largest image drawn: 10⁸ pixels (300 MB of RGB while encoding).
pub(crate) const MAX_PIXELS: u64 = 100_000_000;

/// Refuse an empty image or one above [`MAX_PIXELS`].
pub(crate) fn check_size(size: (u64, u64)) -> Result<()> {
    if size.0 == 0 || size.1 == 0 || size.0.saturating_mul(size.1) > MAX_PIXELS || size.0.max(size.1) > u32::MAX as u64
    {
        return Err(Error::invalid(
            "image size",
            format!("{} × {} px is empty or above {MAX_PIXELS} pixels (fewer panels or columns)", size.0, size.1),
        ));
    }
    Ok(())
}

/// Render a `size` white canvas with `draw`, encode it as PNG and move it to `path` atomically.
pub(crate) fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<()>
where
    F: FnOnce(&Area) -> DrawResult,
{
    init_fonts();
    check_size((size.0 as u64, size.1 as u64))?;
    crate::output::check_target("output", path)?;
    let staging = partial_path(path);
    // create the staging file first, so that an unwritable place is reported as a plain I/O
    // error rather than as the encoder's
    let file = std::fs::File::create(&staging).map_err(|e| Error::io(staging.display(), e))?;
    let (w, h) = size;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    let outcome = {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).and_then(|_| draw(&root)).and_then(|_| root.present())
    };
    if let Err(e) = outcome {
        drop(file);
        let _ = std::fs::remove_file(&staging);
        let msg = match e {
            DrawingAreaErrorKind::BackendError(_) => "could not draw into the image".to_string(),
            other => format!("could not draw the figure: {other}"),
        };
        return Err(Error::io(path.display(), msg));
    }
    match write_png(file, w, h, &rgb) {
        Ok(()) => crate::output::commit(&staging, path),
        Err(e) => {
            let _ = std::fs::remove_file(&staging);
            Err(Error::io(path.display(), format!("could not encode or write the PNG image: {e}")))
        }
    }
}

/// Encode an RGB image as PNG into `file`, compressed as it is written: rows filtered by their
/// left neighbour (PNG's Sub filter), deflated by `fdeflate` (the fast compressor of the png
/// crate) and framed into 64 kB IDAT chunks, so that neither the filtered nor the compressed
/// image is held in memory (a 2000 × 2000 top view is 12 MB).
fn write_png(file: std::fs::File, w: u32, h: u32, rgb: &[u8]) -> std::io::Result<()> {
    let png_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(e) => e,
        e => std::io::Error::other(e.to_string()),
    };
    let mut enc = png::Encoder::new(std::io::BufWriter::with_capacity(1 << 16, file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(png_err)?;
    let mut idat = Idat { writer: &mut writer, buf: Vec::with_capacity(IDAT_BYTES), err: None };
    let mut z = fdeflate::Compressor::new(&mut idat)?;
    let stride = 3 * w as usize;
    let mut row = vec![0u8; 1 + stride];
    row[0] = 1; // Sub
    for line in rgb.chunks_exact(stride) {
        row[1..4].copy_from_slice(&line[..3]);
        for i in 3..stride {
            row[1 + i] = line[i].wrapping_sub(line[i - 3]);
        }
        z.write_data(&row)?;
    }
    z.finish()?;
    idat.emit();
    if let Some(e) = idat.err.take() {
        return Err(png_err(e));
    }
    writer.finish().map_err(png_err)
}

/// Compressed bytes per IDAT chunk.
const IDAT_BYTES: usize = 1 << 16;

/// The compressor's output, framed into IDAT chunks. It never fails a write (the compressor
/// does not expect one to): the first error is kept, and reported once the image is done.
struct Idat<'a, W: std::io::Write> {
    writer: &'a mut png::Writer<W>,
    buf: Vec<u8>,
    err: Option<png::EncodingError>,
}

impl<W: std::io::Write> Idat<'_, W> {
    fn emit(&mut self) {
        if !self.buf.is_empty() && self.err.is_none() {
            if let Err(e) = self.writer.write_chunk(png::chunk::IDAT, &self.buf) {
                self.err = Some(e);
            }
        }
        self.buf.clear();
    }
}

impl<W: std::io::Write> std::io::Write for Idat<'_, W> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(b);
        if self.buf.len() >= IDAT_BYTES {
            self.emit();
        }
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Draw a figure title centred at the top of `root` and return the area below it.
pub(crate) fn titled<'a>(root: &Area<'a>, title: &str, s: Sizes) -> std::result::Result<Area<'a>, DrawErr> {
    let mut f = Font::bold(s.title);
    let h = title_height(s);
    if !title.is_empty() {
        let (w, _) = root.dim_in_pixel();
        // a title wider than the figure is set smaller (down to 12 px) rather than cut off
        let room = w as f64 - 20.0;
        let tw = f.width(title);
        if tw > room {
            f.em = (f.em * room / tw).floor().max(12.0);
        }
        text::draw(root, title, (w as i32 / 2, 14), f, H::Center, V::Top, true)?;
    }
    Ok(root.split_vertically(h).1)
}

pub(crate) fn title_height(s: Sizes) -> u32 {
    (Font::bold(s.title).cap() + Font::bold(s.title).descent()) as u32 + 28
}

/// "Nice" tick positions (steps 1, 2, 5 × 10ᵏ) inside [min, max], at most about `target` steps.
pub(crate) struct Ticks {
    pub values: Vec<f64>,
    decimals: usize,
}

impl Ticks {
    pub(crate) fn new(min: f64, max: f64, target: usize) -> Ticks {
        let span = max - min;
        let raw = span / target.max(1) as f64;
        let mag = 10f64.powf(raw.log10().floor());
        let mut step =
            [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|&st| st >= raw * (1.0 - 1e-9)).unwrap_or(10.0 * mag);
        let at = |step: f64| {
            let first = (min / step - 1e-9).ceil() as i64;
            let last = (max / step + 1e-9).floor() as i64;
            (first..=last).map(|k| k as f64 * step).collect::<Vec<f64>>()
        };
        let mut values = at(step);
        // a range just inside two nice values ([0.001, 0.999]) would get one tick: the next
        // smaller nice steps (5 → 2 → 1 × 10ᵏ) until two fit
        for _ in 0..6 {
            if values.len() >= 2 || !(span > 0.0) {
                break;
            }
            let m = step / 10f64.powf(step.log10().floor());
            step *= if m > 4.0 { 0.4 } else { 0.5 };
            values = at(step);
        }
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        Ticks { values, decimals }
    }
    pub(crate) fn label(&self, v: f64) -> String {
        let s = format!("{:.*}", self.decimals.min(10), v);
        match s.strip_prefix('-') {
            // "-0.0" → "0.0"; otherwise a typographic minus sign.
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            Some(rest) => format!("\u{2212}{rest}"),
            None => s,
        }
    }
    fn max_width(&self, f: Font) -> f64 {
        self.values.iter().map(|&v| f.width(&self.label(v))).fold(0.0, f64::max)
    }
}

fn x_ticks(x: &Axis, plot_w: f64) -> Ticks {
    Ticks::new(x.min, x.max, ((plot_w / 100.0) as usize).clamp(3, 10))
}
fn y_ticks(y: &Axis, plot_h: f64) -> Ticks {
    Ticks::new(y.min, y.max, ((plot_h / 50.0) as usize).clamp(3, 10))
}

/// Pixels between a plot and the edges of its area: room for title, ticks and axis labels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Margins {
    pub left: u32,
    pub right: u32,
    pub top: u32,
    pub bottom: u32,
}

impl Margins {
    /// Margins for axes `x`, `y` in an area of `area` pixels (with a panel title if `title`).
    pub(crate) fn new(x: &Axis, y: &Axis, s: Sizes, title: bool, area: (u32, u32)) -> Margins {
        let (tf, lf) = (Font::regular(s.tick), Font::regular(s.label));
        let top = if title { title_height(s) } else { 16 };
        let bottom = (TICK_LEN as f64 + 8.0 + tf.cap() + 16.0 + lf.cap() + lf.descent() + 16.0) as u32;
        let yt = y_ticks(y, area.1.saturating_sub(top + bottom) as f64);
        let left = (10.0 + lf.cap() + lf.descent() + 12.0 + yt.max_width(tf) + 8.0 + TICK_LEN as f64) as u32;
        let xt = x_ticks(x, area.0.saturating_sub(left + 20) as f64);
        let last = xt.values.last().map_or(0.0, |&v| tf.width(&xt.label(v)) / 2.0);
        Margins { left, right: (last as u32 + 10).max(20), top, bottom }
    }
}

/// A Cartesian chart over `x` × `y` inside `area`, with the given margins.
pub(crate) fn chart<'a, 'b>(
    area: &'a Area<'b>,
    x: &Axis,
    y: &Axis,
    m: Margins,
) -> std::result::Result<Chart<'a, 'b>, DrawErr> {
    ChartBuilder::on(area)
        .margin_left(m.left)
        .margin_right(m.right)
        .margin_top(m.top)
        .margin_bottom(m.bottom)
        .build_cartesian_2d(x.min..x.max, y.min..y.max)
}

/// Light grid lines at the tick positions (drawn before the data).
pub(crate) fn grid(root: &Area, chart: &Chart, x: &Axis, y: &Axis) -> DrawResult {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    for &v in &x_ticks(x, (xr.end - xr.start) as f64).values {
        let (px, _) = chart.backend_coord(&(v, y.min));
        root.draw(&PathElement::new(vec![(px, yr.start), (px, yr.end - 1)], GRID.stroke_width(1)))?;
    }
    for &v in &y_ticks(y, (yr.end - yr.start) as f64).values {
        let (_, py) = chart.backend_coord(&(x.min, v));
        root.draw(&PathElement::new(vec![(xr.start, py), (xr.end - 1, py)], GRID.stroke_width(1)))?;
    }
    Ok(())
}

/// Frame, outward ticks, tick labels, axis labels and the panel title (if not empty).
pub(crate) fn frame(root: &Area, chart: &Chart, x: &Axis, y: &Axis, s: Sizes, title: &str) -> DrawResult {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (x0, x1, y0, y1) = (xr.start, xr.end - 1, yr.start, yr.end - 1);
    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    let (tf, lf) = (Font::regular(s.tick), Font::regular(s.label));
    let xt = x_ticks(x, (x1 - x0) as f64);
    for &v in &xt.values {
        let (px, _) = chart.backend_coord(&(v, y.min));
        root.draw(&PathElement::new(vec![(px, y1), (px, y1 + TICK_LEN)], BLACK.stroke_width(1)))?;
        text::draw(root, &xt.label(v), (px, y1 + TICK_LEN + 8), tf, H::Center, V::Top, true)?;
    }
    let label_top = y1 + TICK_LEN + 8 + (tf.cap() + 16.0) as i32;
    text::draw(root, &x.label, ((x0 + x1) / 2, label_top), lf, H::Center, V::Top, true)?;
    let yt = y_ticks(y, (y1 - y0) as f64);
    for &v in &yt.values {
        let (_, py) = chart.backend_coord(&(x.min, v));
        root.draw(&PathElement::new(vec![(x0 - TICK_LEN, py), (x0, py)], BLACK.stroke_width(1)))?;
        text::draw(root, &yt.label(v), (x0 - TICK_LEN - 8, py), tf, H::Right, V::Middle, true)?;
    }
    // Rotated label: its descender side faces the tick labels.
    let base_x = x0 - TICK_LEN - 8 - yt.max_width(tf) as i32 - 12 - lf.descent() as i32;
    text::draw(root, &y.label, (base_x, (y0 + y1) / 2), lf, H::Center, V::Baseline, false)?;
    if !title.is_empty() {
        let f = Font::bold(s.title);
        let top = y0 - title_height(s) as i32 + 14;
        text::draw(root, title, ((x0 + x1) / 2, top), f, H::Center, V::Top, true)?;
    }
    Ok(())
}

/// A vertical axis on the right of the pixel rectangle (a colour bar): ticks, labels, title.
pub(crate) fn right_axis(root: &Area, rect: (Range<i32>, Range<i32>), z: &Axis, s: Sizes) -> DrawResult {
    let (xr, yr) = rect;
    let (x0, x1, y0, y1) = (xr.start, xr.end - 1, yr.start, yr.end - 1);
    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    let (tf, lf) = (Font::regular(s.tick), Font::regular(s.label));
    let zt = y_ticks(z, (y1 - y0) as f64);
    let to_px = |v: f64| y1 - ((v - z.min) / (z.max - z.min) * (y1 - y0) as f64).round() as i32;
    for &v in &zt.values {
        let py = to_px(v);
        root.draw(&PathElement::new(vec![(x1, py), (x1 + TICK_LEN, py)], BLACK.stroke_width(1)))?;
        text::draw(root, &zt.label(v), (x1 + TICK_LEN + 6, py), tf, H::Left, V::Middle, true)?;
    }
    let base_x = x1 + TICK_LEN + 6 + zt.max_width(tf) as i32 + 12 + lf.cap() as i32;
    text::draw(root, &z.label, (base_x, (y0 + y1) / 2), lf, H::Center, V::Baseline, false)
}

/// Width `right_axis` needs right of the bar.
pub(crate) fn right_axis_width(z: &Axis, s: Sizes, bar_h: f64) -> u32 {
    let (tf, lf) = (Font::regular(s.tick), Font::regular(s.label));
    (TICK_LEN as f64 + 6.0 + y_ticks(z, bar_h).max_width(tf) + 12.0 + lf.cap() + lf.descent() + 10.0) as u32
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

#[cfg(test)]
mod tests {
    use super::super::{xy_plot, Axis, Series, Style};
    use super::Ticks;

    /// Ticks at 1, 2, 5 × 10ᵏ inside the range; a range just inside two such values gets the
    /// next smaller step rather than one tick.
    #[test]
    fn ticks_are_nice_and_never_alone() {
        let labels = |t: &Ticks| t.values.iter().map(|&v| t.label(v)).collect::<Vec<_>>();
        assert_eq!(labels(&Ticks::new(0.0, 0.5, 5)), ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5"]);
        assert_eq!(labels(&Ticks::new(0.5, 5.0, 4)), ["2", "4"]);
        // [0.001, 0.999] with three steps wanted: 0.5 alone before, now steps of 0.2
        assert_eq!(labels(&Ticks::new(0.001, 0.999, 3)), ["0.2", "0.4", "0.6", "0.8"]);
        assert_eq!(labels(&Ticks::new(0.01, 0.9999, 3)), ["0.2", "0.4", "0.6", "0.8"]);
    }

    /// An image written by `write_png` (spanning several IDAT chunks: noise barely compresses)
    /// decodes to the same bytes.
    #[test]
    fn png_round_trip_is_exact() {
        let dir = std::env::temp_dir().join(format!("shallowbox_png_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.png");
        let (w, h) = (301u32, 257u32);
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let rgb: Vec<u8> = (0..3 * w * h)
            .map(|k| {
                // noise in the left half, flat colour bands in the right one
                if (k / 3) % w < w / 2 {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x >> 56) as u8
                } else {
                    ((k / 3 / w) * 10 % 256) as u8
                }
            })
            .collect();
        super::write_png(std::fs::File::create(&path).unwrap(), w, h, &rgb).unwrap();
        let mut dec = png::Decoder::new(std::fs::File::open(&path).unwrap()).read_info().unwrap();
        let mut out = vec![0u8; dec.output_buffer_size()];
        let info = dec.next_frame(&mut out).unwrap();
        assert_eq!((info.width, info.height, info.color_type), (w, h, png::ColorType::Rgb));
        assert_eq!(&out[..info.buffer_size()], &rgb[..]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The ink of the title band (the first rows) lies inside the figure, away from its edges.
    #[test]
    fn a_long_title_is_set_smaller_not_cut() {
        let dir = std::env::temp_dir().join(format!("shallowbox_title_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.png");
        let title = "A very long figure title that would run past both edges of the figure at the usual size, \
                     N = 410, N/N_monolayer = 0.929, strips 1 σ";
        let s = [Series {
            label: String::new(),
            color: [0, 0, 0],
            points: vec![(0.0, 0.0), (1.0, 1.0)],
            style: Style::Line,
        }];
        xy_plot(&path, title, &Axis::new("x", 0.0, 1.0), &Axis::new("y", 0.0, 1.0), &s).unwrap();
        let mut dec = png::Decoder::new(std::fs::File::open(&path).unwrap());
        dec.set_transformations(png::Transformations::EXPAND);
        let mut rd = dec.read_info().unwrap();
        let mut buf = vec![0u8; rd.output_buffer_size()];
        let info = rd.next_frame(&mut buf).unwrap();
        let (w, ch) = (info.width as usize, info.color_type.samples());
        let (mut lo, mut hi) = (usize::MAX, 0);
        for y in 0..40 {
            for x in 0..w {
                if buf[(y * w + x) * ch] < 128 {
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
        }
        assert!(lo >= 5 && hi + 5 < w && hi > lo + w / 2, "title ink spans {lo}..{hi} of {w} px");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
