//! Continuous heat map (viridis) with a colour bar, e.g. the contrast c over the β – N plane.
use super::canvas::{self, Margins, NO_DATA_GRAY, SINGLE};
use super::legend::{self, Entry, Mark};
use super::paint::Coverage;
use super::Axis;
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Heat map of `values` (row-major, `nx * ny`, row 0 at y = y.min; axes span the cell edges)
/// coloured by viridis over [zmin, zmax] (values outside are clamped), with a colour bar
/// labelled `zlabel`. Non-finite values mean "no data" and are drawn light gray.
#[allow(clippy::too_many_arguments)]
pub fn heatmap(
    path: &Path,
    title: &str,
    x: &Axis,
    y: &Axis,
    nx: usize,
    ny: usize,
    values: &[f64],
    zlabel: &str,
    zmin: f64,
    zmax: f64,
) -> Result<()> {
    heatmap_flagged(path, title, x, y, nx, ny, values, None, zlabel, zmin, zmax)
}

/// [`heatmap`] with the cells where `flags.0` is true ringed in black, named `flags.1` in a
/// legend (e.g. points whose average has not converged).
#[allow(clippy::too_many_arguments)]
pub fn heatmap_flagged(
    path: &Path,
    title: &str,
    x: &Axis,
    y: &Axis,
    nx: usize,
    ny: usize,
    values: &[f64],
    flags: Option<(&[bool], &str)>,
    zlabel: &str,
    zmin: f64,
    zmax: f64,
) -> Result<()> {
    x.check("x")?;
    y.check("y")?;
    if nx == 0 || ny == 0 || nx.checked_mul(ny) != Some(values.len()) {
        return Err(Error::invalid("values", format!("{} values for a {nx} × {ny} raster", values.len())));
    }
    if !(zmin.is_finite() && zmax.is_finite() && zmin < zmax) {
        return Err(Error::invalid(
            "zmin, zmax",
            format!("colour range needs finite zmin < zmax, got [{zmin}, {zmax}]"),
        ));
    }
    if let Some((f, _)) = flags {
        if f.len() != values.len() {
            return Err(Error::invalid("flags", format!("{} flags for {} values", f.len(), values.len())));
        }
    }
    let flagged = flags.filter(|(f, _)| f.iter().any(|&b| b));
    let mut entries = vec![];
    if values.iter().any(|v| !v.is_finite()) {
        entries.push(Entry { label: "no data".into(), color: NO_DATA_GRAY, mark: Mark::Swatch });
    }
    if let Some((_, label)) = flagged {
        entries.push(Entry { label: label.to_string(), color: BLACK, mark: Mark::Ring });
    }
    let z = Axis::new(zlabel, zmin, zmax);
    let bar_w = 30;
    canvas::render(path, (1000, 700), |root| {
        let body = canvas::titled(root, title, SINGLE)?;
        let (bw, bh) = body.dim_in_pixel();
        let mut map_w = bw - bar_w - canvas::right_axis_width(&z, SINGLE, bh as f64 * 0.8) - 14;
        if flagged.is_some() {
            // the legend, from 12 px left of the colour bar, ends inside the image
            let legend_w = legend::width(&entries, SINGLE.tick) + 8;
            map_w = map_w.min((bw + 8).saturating_sub(legend_w));
        }
        let (left, _) = body.split_horizontally(map_w);
        let m = Margins::new(x, y, SINGLE, false, left.dim_in_pixel());
        let chart = canvas::chart(&left, x, y, m)?;
        let pixels = chart.plotting_area().get_pixel_range();
        canvas::fill_raster(root, pixels.clone(), |u, v| {
            color(values[canvas::cell(v, ny) * nx + canvas::cell(u, nx)], zmin, zmax)
        })?;
        if let Some((f, _)) = flagged {
            // a ring at the centre of each flagged cell (row 0 at the bottom)
            let (w, h) = ((pixels.0.end - pixels.0.start) as f64, (pixels.1.end - pixels.1.start) as f64);
            let r = (0.3 * (w / nx as f64).min(h / ny as f64)).clamp(3.0, 9.0);
            let mut cov = Coverage::new(&pixels);
            for (k, _) in f.iter().enumerate().filter(|(_, &b)| b) {
                let (i, j) = (k % nx, k / nx);
                let cx = pixels.0.start as f64 + (i as f64 + 0.5) * w / nx as f64;
                let cy = pixels.1.end as f64 - (j as f64 + 0.5) * h / ny as f64;
                cov.ring((cx, cy), r, 1.6);
            }
            cov.paint(root, BLACK)?;
        }
        canvas::frame(root, &chart, x, y, SINGLE, "")?;
        // Colour bar: same vertical extent as the plot.
        let bx = map_w as i32 + 4;
        let bar = (bx..bx + bar_w as i32, pixels.1.clone());
        canvas::fill_raster(root, bar.clone(), |_, v| color(zmin + v * (zmax - zmin), zmin, zmax))?;
        canvas::right_axis(root, bar, &z, SINGLE)?;
        if !entries.is_empty() {
            legend::draw(root, &entries, SINGLE.tick, (bx - 12, pixels.1.end + 12))?;
        }
        Ok(())
    })
}

fn color(v: f64, zmin: f64, zmax: f64) -> RGBColor {
    if !v.is_finite() {
        return NO_DATA_GRAY;
    }
    ViridisRGB::get_color(((v - zmin) / (zmax - zmin)).clamp(0.0, 1.0))
}
