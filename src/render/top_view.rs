//! Top view of the grains in the periodic box, drawn to scale (the paper's snapshot convention).
use super::canvas::{self, Margins, SINGLE};
use super::legend::{self, Entry, Mark};
use super::paint::{Coverage, Mapper};
use super::text::{self, Font, H, V};
use super::Axis;
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Grains below mid-height: black; above: gray with a darker rim (drawn on top, as seen from above).
const BELOW: RGBColor = RGBColor(0, 0, 0);
const ABOVE: RGBColor = RGBColor(160, 160, 160);
const ABOVE_RIM: RGBColor = RGBColor(70, 70, 70);

/// Pixels per σ of a still top view: 20 by default, larger for small boxes, smaller so that no
/// side exceeds 2000 px (12 MB of RGB while drawing).
fn still_scale(lx: f64, ly: f64) -> f64 {
    (900.0 / lx.max(ly)).clamp(20.0, 40.0).min(2000.0 / lx.max(ly)).max(0.5)
}

/// Pixels per σ of an animation frame: about 900 px along the longer side, 4–20 px per σ.
fn frame_scale(lx: f64, ly: f64) -> f64 {
    (900.0 / lx.max(ly)).clamp(4.0, 20.0).min(4000.0 / lx.max(ly)).max(0.5)
}

/// Longest box side (σ) drawn: to scale, at least 0.5 px per σ.
pub const MAX_SIDE: f64 = 1e4;

fn check_box(lx: f64, ly: f64) -> Result<()> {
    for (name, v) in [("lx", lx), ("ly", ly)] {
        if !(v.is_finite() && v > 0.0 && v <= MAX_SIDE) {
            return Err(Error::range(name, v, "(0, 10000] σ"));
        }
    }
    Ok(())
}

/// Top view of spheres of diameter 1 σ at `discs` = (x, y, below mid-height) in the periodic
/// box [0, lx) × [0, ly) (positions are wrapped; discs crossing a seam appear on both sides),
/// to scale: ~20 px per σ, so lx = 90 gives an 1800 px wide plot.
pub fn top_view(path: &Path, title: &str, lx: f64, ly: f64, discs: &[(f64, f64, bool)]) -> Result<()> {
    check_box(lx, ly)?;
    let lay = Layout::new(title, lx, ly, still_scale(lx, ly));
    canvas::render(path, lay.size, |root| lay.draw(root, title, discs))
}

/// One frame of an animated top view: its title (time, contrast) and discs as for [`top_view`].
pub struct Frame {
    pub title: String,
    pub discs: Vec<(f64, f64, bool)>,
}

/// An animated top view (APNG: browsers and most viewers animate it; others show the first
/// frame) of `frames`, each shown `delay_ms`, looping; ~10 px per σ. Frames are drawn in gray
/// levels and stored as 4-bit grayscale (16 levels); later frames hold only the rectangle
/// that changed.
pub fn animated_top_view(path: &Path, lx: f64, ly: f64, frames: &[Frame], delay_ms: u16) -> Result<()> {
    check_box(lx, ly)?;
    if frames.is_empty() {
        return Err(Error::invalid("animation", "no frames to draw"));
    }
    let widest = frames.iter().max_by_key(|f| f.title.len()).map_or("", |f| f.title.as_str());
    let lay = Layout::new(widest, lx, ly, frame_scale(lx, ly));
    let (w, h) = lay.size;
    canvas::check_size((w as u64, h as u64 * frames.len() as u64))?;
    crate::output::check_target("output", path)?;
    super::init_fonts();
    let mut gray = Vec::with_capacity((w * h) as usize * frames.len());
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    for f in frames {
        rgb.fill(255);
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            root.fill(&WHITE)
                .and_then(|_| lay.draw(&root, &f.title, &f.discs))
                .and_then(|_| root.present())
                .map_err(|e| Error::io(path.display(), format!("could not draw an animation frame: {e}")))?;
        }
        // every colour of a top view is a gray level (R = G = B); 16 levels keep the
        // anti-aliased edges and text smooth
        gray.extend(rgb.chunks_exact(3).map(|p| (((p[0] as u32 + p[1] as u32 + p[2] as u32) * 15 + 382) / 765) as u8));
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Four);
        enc.set_compression(png::Compression::Best);
        let fail = |e: png::EncodingError| Error::io(path.display(), format!("could not encode the animation: {e}"));
        enc.set_animated(frames.len() as u32, 0).map_err(fail)?;
        enc.set_frame_delay(delay_ms, 1000).map_err(fail)?;
        enc.set_dispose_op(png::DisposeOp::None).map_err(fail)?;
        enc.set_blend_op(png::BlendOp::Source).map_err(fail)?;
        let mut wr = enc.write_header().map_err(fail)?;
        let npx = (w * h) as usize;
        let mut prev: Option<&[u8]> = None;
        for fr in gray.chunks_exact(npx) {
            // after the first frame, only the rectangle that changed (axes and legend stay)
            let (x0, y0, x1, y1) = match prev {
                None => (0, 0, w, h),
                Some(p) => changed_rect(p, fr, w, h),
            };
            wr.reset_frame_position().map_err(fail)?;
            wr.set_frame_dimension(x1 - x0, y1 - y0).map_err(fail)?;
            wr.set_frame_position(x0, y0).map_err(fail)?;
            // rows of 4-bit samples, two to a byte, high nibble first, padded to whole bytes
            let mut sub = Vec::with_capacity((((x1 - x0) as usize).div_ceil(2)) * (y1 - y0) as usize);
            for row in y0..y1 {
                let at = (row * w) as usize;
                for pair in fr[at + x0 as usize..at + x1 as usize].chunks(2) {
                    sub.push(pair[0] << 4 | pair.get(1).copied().unwrap_or(0));
                }
            }
            wr.write_image_data(&sub).map_err(fail)?;
            prev = Some(fr);
        }
        wr.finish().map_err(fail)?;
    }
    crate::output::write_atomic(path, &bytes)
}

/// The smallest rectangle [x0, x1) × [y0, y1) holding every pixel that differs between two
/// `w` × `h` frames (a 1 × 1 one when none does).
fn changed_rect(a: &[u8], b: &[u8], w: u32, h: u32) -> (u32, u32, u32, u32) {
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        let at = (y * w) as usize;
        let (ra, rb) = (&a[at..at + w as usize], &b[at..at + w as usize]);
        if ra == rb {
            continue;
        }
        let first = ra.iter().zip(rb).position(|(p, q)| p != q).unwrap_or(0) as u32;
        let last = w - 1 - ra.iter().rev().zip(rb.iter().rev()).position(|(p, q)| p != q).unwrap_or(0) as u32;
        x0 = x0.min(first);
        x1 = x1.max(last + 1);
        y0 = y0.min(y);
        y1 = y + 1;
    }
    if x1 <= x0 {
        (0, 0, 1, 1)
    } else {
        (x0, y0, x1, y1)
    }
}

/// Where everything of a top view goes, for a title and a scale in px per σ.
struct Layout {
    size: (u32, u32),
    m: Margins,
    one_line: bool,
    line_h: u32,
    legend_w: u32,
    lx: f64,
    ly: f64,
}

fn entries() -> [Entry; 2] {
    [
        Entry { label: "below mid-height".into(), color: BELOW, mark: Mark::Point },
        Entry { label: "above mid-height".into(), color: ABOVE, mark: Mark::Point },
    ]
}

impl Layout {
    fn new(title: &str, lx: f64, ly: f64, scale: f64) -> Layout {
        let (plot_w, plot_h) = ((lx * scale).round() as u32, (ly * scale).round().max(1.0) as u32);
        let s = SINGLE;
        // Title left and legend right on one line when they fit above the plot, else two lines.
        let title_font = Font::bold(s.title);
        let legend_w = legend::row_width(&entries(), s.legend);
        let line_h = canvas::title_height(s);
        let one_line = title_font.width(title) as u32 + legend_w + 40 <= plot_w;
        let strip = if one_line { line_h } else { 2 * line_h };
        let x = Axis::new("x (σ)", 0.0, lx);
        let y = Axis::new("y (σ)", 0.0, ly);
        let mut m = Margins::new(&x, &y, s, false, (plot_w + 200, plot_h + 150));
        m.top = strip;
        // a title longer than the plot is wide widens the figure to its right, never clipped
        m.right = m.right.max((title_font.width(title) as u32 + 24).saturating_sub(plot_w));
        let size = (m.left + plot_w + m.right, m.top + plot_h + m.bottom);
        Layout { size, m, one_line, line_h, legend_w, lx, ly }
    }

    fn draw(&self, root: &canvas::Area, title: &str, discs: &[(f64, f64, bool)]) -> canvas::DrawResult {
        let s = SINGLE;
        let (lx, ly) = (self.lx, self.ly);
        let x = Axis::new("x (σ)", 0.0, lx);
        let y = Axis::new("y (σ)", 0.0, ly);
        let chart = canvas::chart(root, &x, &y, self.m)?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let line_h = self.line_h;
        let mid = line_h as i32 / 2;
        text::draw(root, title, (xr.start, mid), Font::bold(s.title), H::Left, V::Middle, true)?;
        let (lx0, ly0) =
            if self.one_line { (xr.end - self.legend_w as i32, mid) } else { (xr.start - 12, mid + line_h as i32) };
        legend::draw_row(root, &entries(), s.legend, (lx0, ly0))?;
        let map = Mapper::new(&chart, (0.0, lx), (0.0, ly));
        let (sx, sy) = map.scale();
        let rpx = 0.5 * sx.min(sy);
        for pass_below in [true, false] {
            for &(gx, gy, below) in discs.iter().filter(|d| d.2 == pass_below) {
                if !(gx.is_finite() && gy.is_finite()) {
                    continue;
                }
                let (gx, gy) = (gx.rem_euclid(lx), gy.rem_euclid(ly));
                // Periodic images of discs that cross a seam.
                for ox in [-lx, 0.0, lx] {
                    for oy in [-ly, 0.0, ly] {
                        let (cx, cy) = (gx + ox, gy + oy);
                        if cx + 0.5 < 0.0 || cx - 0.5 > lx || cy + 0.5 < 0.0 || cy - 0.5 > ly {
                            continue;
                        }
                        let c = map.px((cx, cy));
                        let clamp = |v: f64, r: &std::ops::Range<i32>| (v as i32).clamp(r.start, r.end);
                        let bx = clamp(c.0 - rpx - 2.0, &xr)..clamp(c.0 + rpx + 3.0, &xr);
                        let by = clamp(c.1 - rpx - 2.0, &yr)..clamp(c.1 + rpx + 3.0, &yr);
                        let mut cov = Coverage::new(&(bx, by));
                        cov.disc(c, rpx);
                        if below {
                            cov.paint(root, BELOW)?;
                        } else {
                            cov.paint(root, ABOVE_RIM)?;
                            cov.disc(c, rpx - 1.5);
                            cov.paint(root, ABOVE)?;
                        }
                    }
                }
            }
        }
        canvas::frame(root, &chart, &x, &y, s, "")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decode an APNG into full frames (each sub-frame composed over the previous).
    fn decode(path: &Path) -> (u32, u32, Vec<Vec<u8>>) {
        let mut dec = png::Decoder::new(std::fs::File::open(path).unwrap());
        dec.set_transformations(png::Transformations::EXPAND);
        let mut rd = dec.read_info().unwrap();
        let (w, h) = (rd.info().width, rd.info().height);
        let n = rd.info().animation_control.unwrap().num_frames;
        let mut canvas = vec![0u8; (w * h) as usize];
        let mut frames = vec![];
        let mut buf = vec![0u8; rd.output_buffer_size()];
        for _ in 0..n {
            rd.next_frame(&mut buf).unwrap();
            let fc = rd.info().frame_control.unwrap();
            for y in 0..fc.height {
                for x in 0..fc.width {
                    let (cx, cy) = (fc.x_offset + x, fc.y_offset + y);
                    canvas[(cy * w + cx) as usize] = buf[(y * fc.width + x) as usize];
                }
            }
            frames.push(canvas.clone());
        }
        (w, h, frames)
    }

    #[test]
    fn an_animation_holds_every_frame_with_its_grains_in_place() {
        let (lx, ly) = (30.0, 6.0);
        let dir = std::env::temp_dir().join(format!("shallowbox_anim_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.png");
        // one black grain moving from x = 5 to 20; a gray one staying at (25, 3)
        let frames: Vec<Frame> = [5.0, 12.5, 20.0]
            .iter()
            .enumerate()
            .map(|(k, &x)| Frame { title: format!("t = {k} T"), discs: vec![(x, 2.0, true), (25.0, 3.0, false)] })
            .collect();
        animated_top_view(&path, lx, ly, &frames, 100).unwrap();
        let (w, _, got) = decode(&path);
        assert_eq!(got.len(), 3);
        let lay = Layout::new("t = 0 T", lx, ly, frame_scale(lx, ly));
        assert_eq!(w, lay.size.0);
        let s = frame_scale(lx, ly);
        let px = |f: &Vec<u8>, x: f64, y: f64| {
            let (i, j) = ((lay.m.left as f64 + x * s) as u32, (lay.m.top as f64 + (ly - y) * s) as u32);
            f[(j * w + i) as usize]
        };
        for (k, f) in got.iter().enumerate() {
            for (j, &x) in [5.0, 12.5, 20.0].iter().enumerate() {
                let v = px(f, x, 2.0);
                if j == k {
                    assert!(v < 20, "frame {k}: the black grain at x = {x} is missing ({v})");
                } else {
                    assert!(v > 235, "frame {k}: x = {x} should be background, not {v}");
                }
            }
            // the gray grain (160 → level 9 of 15 = 153) never moves
            assert_eq!(px(f, 25.0, 3.0), 153, "frame {k}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
