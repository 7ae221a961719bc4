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

/// Top view of spheres of diameter 1 σ at `discs` = (x, y, below mid-height) in the periodic
/// box [0, lx) × [0, ly) (positions are wrapped; discs crossing a seam appear on both sides),
/// to scale: ~20 px per σ, so lx = 90 gives an 1800 px wide plot.
pub fn top_view(path: &Path, title: &str, lx: f64, ly: f64, discs: &[(f64, f64, bool)]) -> Result<()> {
    for (name, v) in [("lx", lx), ("ly", ly)] {
        if !(v.is_finite() && v > 0.0 && v <= 1e4) {
            return Err(Error::range(name, v, "(0, 10000] σ"));
        }
    }
    // Pixels per σ: 20 by default, larger for small boxes, smaller so no side exceeds 4000 px.
    let scale = (900.0 / lx.max(ly)).clamp(20.0, 40.0).min(4000.0 / lx.max(ly)).max(0.5);
    let (plot_w, plot_h) = ((lx * scale).round() as u32, (ly * scale).round().max(1.0) as u32);
    let s = SINGLE;
    let entries = [
        Entry { label: "below mid-height".into(), color: BELOW, mark: Mark::Point },
        Entry { label: "above mid-height".into(), color: ABOVE, mark: Mark::Point },
    ];
    // Title left and legend right on one line when they fit above the plot, else two lines.
    let title_font = Font::bold(s.title);
    let legend_w = legend::row_width(&entries, s.legend);
    let line_h = canvas::title_height(s);
    let one_line = title_font.width(title) as u32 + legend_w + 40 <= plot_w;
    let strip = if one_line { line_h } else { 2 * line_h };
    let x = Axis::new("x (σ)", 0.0, lx);
    let y = Axis::new("y (σ)", 0.0, ly);
    let mut m = Margins::new(&x, &y, s, false, (plot_w + 200, plot_h + 150));
    m.top = strip;
    let (width, height) = (m.left + plot_w + m.right, m.top + plot_h + m.bottom);
    canvas::render(path, (width, height), |root| {
        let chart = canvas::chart(root, &x, &y, m)?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let mid = line_h as i32 / 2;
        text::draw(root, title, (xr.start, mid), title_font, H::Left, V::Middle, true)?;
        let (lx0, ly0) = if one_line { (xr.end - legend_w as i32, mid) } else { (xr.start - 12, mid + line_h as i32) };
        legend::draw_row(root, &entries, s.legend, (lx0, ly0))?;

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
    })
}
