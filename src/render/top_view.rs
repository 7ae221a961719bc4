//! Top view of the grains in the periodic box, drawn to scale (the paper's snapshot convention).
use super::canvas::{self, Frame, SINGLE};
use super::legend::{self, Entry, Mark};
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
    let f = Frame::for_sizes(s);
    let entries = [
        Entry { label: "below mid-height".into(), color: BELOW, mark: Mark::Point },
        Entry { label: "above mid-height".into(), color: ABOVE, mark: Mark::Point },
    ];
    // Title left and legend right on one line when they fit above the plot, else two lines.
    let (title_w, legend_w) = {
        super::init_fonts();
        let mut buf = [0u8; 3];
        let probe = BitMapBackend::with_buffer(&mut buf, (1, 1)).into_drawing_area();
        let tw = probe.estimate_text_size(title, &canvas::bold(s.title)).map(|t| t.0).unwrap_or(0);
        (tw, legend::row_width(&probe, &entries, s.legend))
    };
    let line_h = s.title + 22;
    let one_line = title_w + legend_w + 40 <= plot_w;
    let strip = if one_line { line_h } else { 2 * line_h };
    let (right_margin, bottom_margin) = (s.tick + 14, 8);
    let width = f.y_label_area + plot_w + right_margin;
    let height = strip + plot_h + f.x_label_area + bottom_margin;
    let x = Axis::new("x (σ)", 0.0, lx);
    let y = Axis::new("y (σ)", 0.0, ly);
    canvas::render(path, (width, height), |root| {
        let mut chart = ChartBuilder::on(root)
            .margin_top(strip)
            .margin_bottom(bottom_margin)
            .margin_right(right_margin)
            .x_label_area_size(f.x_label_area)
            .y_label_area_size(f.y_label_area)
            .build_cartesian_2d(0.0..lx, 0.0..ly)?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let left = xr.start;
        root.draw(&Text::new(title.to_string(), (left, (line_h as i32 - s.title as i32) / 2), canvas::bold(s.title)))?;
        let lx0 = if one_line { xr.end - legend_w as i32 } else { left };
        let ly0 = if one_line { line_h as i32 / 2 } else { line_h as i32 * 3 / 2 };
        legend::draw_row(root, &entries, s.legend, (lx0 - 12, ly0))?;

        let sx = (xr.end - xr.start) as f64 / lx;
        let sy = (yr.end - yr.start) as f64 / ly;
        let r = 0.5;
        for pass_below in [true, false] {
            for &(gx, gy, below) in discs.iter().filter(|d| d.2 == pass_below) {
                if !(gx.is_finite() && gy.is_finite()) {
                    continue;
                }
                let (gx, gy) = (gx.rem_euclid(lx), gy.rem_euclid(ly));
                for ox in [-lx, 0.0, lx] {
                    for oy in [-ly, 0.0, ly] {
                        let (cx, cy) = (gx + ox, gy + oy);
                        if cx + r < 0.0 || cx - r > lx || cy + r < 0.0 || cy - r > ly {
                            continue;
                        }
                        // Disc centre and radius in pixels (y grows downwards).
                        let pcx = xr.start as f64 + cx * sx;
                        let pcy = yr.end as f64 - cy * sy;
                        let (rx, ry) = (r * sx, r * sy);
                        let i0 = ((pcx - rx).floor() as i32).max(xr.start);
                        let i1 = ((pcx + rx).ceil() as i32).min(xr.end - 1);
                        let j0 = ((pcy - ry).floor() as i32).max(yr.start);
                        let j1 = ((pcy + ry).ceil() as i32).min(yr.end - 1);
                        for j in j0..=j1 {
                            for i in i0..=i1 {
                                let du = (i as f64 + 0.5 - pcx) / rx;
                                let dv = (j as f64 + 0.5 - pcy) / ry;
                                let d2 = du * du + dv * dv;
                                if d2 > 1.0 {
                                    continue;
                                }
                                let rim = d2.sqrt() > 1.0 - 1.3 / rx.min(ry).max(1.3);
                                let c = match (below, rim) {
                                    (true, _) => BELOW,
                                    (false, true) => ABOVE_RIM,
                                    (false, false) => ABOVE,
                                };
                                root.draw_pixel((i, j), &c)?;
                            }
                        }
                    }
                }
            }
        }
        let xfmt = |v: &f64| canvas::tick(*v, lx);
        let yfmt = |v: &f64| canvas::tick(*v, ly);
        let mut mesh = chart.configure_mesh();
        mesh.disable_mesh()
            .x_desc(x.label.as_str())
            .y_desc(y.label.as_str())
            .label_style(canvas::text(s.tick))
            .axis_desc_style(canvas::text(s.label))
            .x_labels(((plot_w / 90) as usize).clamp(3, 21))
            .y_labels(((plot_h / 45) as usize).clamp(2, 11))
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt);
        mesh.draw()?;
        canvas::outline(&chart)
    })
}
