//! Continuous heat map (viridis) with a colour bar, e.g. the contrast c over the β – N plane.
use super::canvas::{self, Margins, NO_DATA_GRAY, SINGLE};
use super::legend::{self, Entry, Mark};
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
    let any_missing = values.iter().any(|v| !v.is_finite());
    let z = Axis::new(zlabel, zmin, zmax);
    let bar_w = 30;
    canvas::render(path, (1000, 700), |root| {
        let body = canvas::titled(root, title, SINGLE)?;
        let (bw, bh) = body.dim_in_pixel();
        let map_w = bw - bar_w - canvas::right_axis_width(&z, SINGLE, bh as f64 * 0.8) - 14;
        let (left, _) = body.split_horizontally(map_w);
        let m = Margins::new(x, y, SINGLE, false, left.dim_in_pixel());
        let chart = canvas::chart(&left, x, y, m)?;
        let pixels = chart.plotting_area().get_pixel_range();
        canvas::fill_raster(root, pixels.clone(), |u, v| {
            color(values[canvas::cell(v, ny) * nx + canvas::cell(u, nx)], zmin, zmax)
        })?;
        canvas::frame(root, &chart, x, y, SINGLE, "")?;
        // Colour bar: same vertical extent as the plot.
        let bx = map_w as i32 + 4;
        let bar = (bx..bx + bar_w as i32, pixels.1.clone());
        canvas::fill_raster(root, bar.clone(), |_, v| color(zmin + v * (zmax - zmin), zmin, zmax))?;
        canvas::right_axis(root, bar, &z, SINGLE)?;
        if any_missing {
            let entry = Entry { label: "no data".into(), color: NO_DATA_GRAY, mark: Mark::Swatch };
            legend::draw(root, &[entry], SINGLE.tick, (bx - 12, pixels.1.end + 12))?;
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
