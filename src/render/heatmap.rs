//! Continuous heat map (viridis) with a colour bar, e.g. the contrast c over the β – N plane.
use super::canvas::{self, Frame, NO_DATA_GRAY, SINGLE};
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
    let (map_w, bar_w, h) = (810u32, 190u32, 700u32);
    let z = Axis::new(zlabel, zmin, zmax);
    canvas::render(path, (map_w + bar_w, h), |root| {
        let body = root.titled(title, canvas::bold(SINGLE.title))?;
        let (left, right) = body.split_horizontally(map_w);
        let mut f = Frame::for_sizes(SINGLE);
        f.caption = false;
        let mut chart = canvas::chart(&left, "", x, y, SINGLE, f)?;
        let pixels = chart.plotting_area().get_pixel_range();
        canvas::fill_raster(root, pixels.clone(), |u, v| {
            let c = values[canvas::cell(v, ny) * nx + canvas::cell(u, nx)];
            color(c, zmin, zmax)
        })?;
        canvas::axes(&mut chart, x, y, SINGLE, false)?;

        // Colour bar: same vertical extent as the plot.
        let body_top = body.get_pixel_range().1.start;
        let top = (pixels.1.start - body_top) as u32;
        let bottom = (body.get_pixel_range().1.end - pixels.1.end) as u32;
        let mut bar = ChartBuilder::on(&right)
            .margin_top(top)
            .margin_bottom(bottom)
            .margin_left(6)
            .margin_right(6)
            .set_label_area_size(LabelAreaPosition::Right, SINGLE.tick * 4 + SINGLE.label + 24)
            .build_cartesian_2d(0.0..1.0, zmin..zmax)?;
        let bar_pixels = bar.plotting_area().get_pixel_range();
        let bar_pixels = (bar_pixels.0.start..bar_pixels.0.start + 30, bar_pixels.1);
        canvas::fill_raster(root, bar_pixels.clone(), |_, v| color(zmin + v * (zmax - zmin), zmin, zmax))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(zlabel)
            .y_labels(7)
            .y_label_formatter(&|v| canvas::tick(*v, z.max - z.min))
            .label_style(canvas::text(SINGLE.tick))
            .axis_desc_style(canvas::text(SINGLE.label))
            .draw()?;
        let (bx, by) = (bar_pixels.0, bar_pixels.1);
        root.draw(&Rectangle::new([(bx.start, by.start), (bx.end, by.end - 1)], BLACK.stroke_width(1)))?;
        if any_missing {
            let entries = [Entry { label: "no data".into(), color: NO_DATA_GRAY, mark: Mark::Swatch }];
            let y0 = (pixels.1.end - body_top) + 14;
            legend::draw(&right, &entries, None, SINGLE.tick, (-6, y0))?;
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
