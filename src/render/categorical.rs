//! Categorical rasters (regime maps), single or as a grid of panels with one shared legend.
use super::canvas::{self, Area, Margins, Sizes, NO_DATA_GRAY, PANEL, SINGLE};
use super::legend::{self, Entry, Mark};
use super::xy::{self, Series};
use super::Axis;
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Cell value meaning "no data" (drawn light gray).
pub const NO_DATA: u8 = 255;

/// One category of a regime map: its colour and its legend label.
#[derive(Debug, Clone, PartialEq)]
pub struct Category {
    pub color: [u8; 3],
    pub label: String,
}

/// One panel of [`categorical_panels`]; `cells` as in [`categorical_map`].
#[derive(Debug, Clone, PartialEq)]
pub struct CatPanel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub nx: usize,
    pub ny: usize,
    pub cells: Vec<u8>,
}

/// Categorical raster (regime map). `cells` is row-major, `nx * ny`, row `iy = 0` at the bottom
/// (y = y.min); the axis ranges span the cell edges, so cell (ix, iy) covers
/// [x.min + ix·Δx, x.min + (ix+1)·Δx]. A value indexes `palette`; [`NO_DATA`] is light gray.
/// The legend, right of the plot, lists the palette entries that occur (and "no data" if any).
#[allow(clippy::too_many_arguments)]
pub fn categorical_map(
    path: &Path,
    title: &str,
    x: &Axis,
    y: &Axis,
    nx: usize,
    ny: usize,
    cells: &[u8],
    palette: &[Category],
) -> Result<()> {
    categorical_map_with(path, title, x, y, nx, ny, cells, palette, &[])
}

/// [`categorical_map`] with `curves` (data coordinates) drawn over the raster; their labelled
/// series join the legend.
#[allow(clippy::too_many_arguments)]
pub fn categorical_map_with(
    path: &Path,
    title: &str,
    x: &Axis,
    y: &Axis,
    nx: usize,
    ny: usize,
    cells: &[u8],
    palette: &[Category],
    curves: &[Series],
) -> Result<()> {
    let panel = CatPanel { title: String::new(), x: x.clone(), y: y.clone(), nx, ny, cells: Vec::new() };
    check(&panel, cells, palette, "")?;
    let mut entries = entries(palette, &present(cells));
    entries.extend(xy::entries(curves.iter()));
    let (width, map_w) = legend::single_layout(legend::width(&entries, SINGLE.legend) + 10);
    let height = 700.max(legend::column_height(&entries, SINGLE.legend));
    canvas::render(path, (width, height), |root| {
        let body = canvas::titled(root, title, SINGLE)?;
        let (left, _) = body.split_horizontally(map_w);
        let top = draw_panel(root, &left, "", x, y, nx, ny, cells, palette, curves, SINGLE)?;
        legend::draw(root, &entries, SINGLE.legend, (map_w as i32, top))
    })
}

/// Several categorical panels in a grid of `cols` columns, one shared legend on the right
/// listing the palette entries that occur in any panel.
pub fn categorical_panels(
    path: &Path,
    title: &str,
    panels: &[CatPanel],
    cols: usize,
    palette: &[Category],
) -> Result<()> {
    categorical_panels_with(path, title, panels, cols, palette, &[])
}

/// [`categorical_panels`] with `curves[k]` drawn over panel k (missing entries: none).
pub fn categorical_panels_with(
    path: &Path,
    title: &str,
    panels: &[CatPanel],
    cols: usize,
    palette: &[Category],
    curves: &[Vec<Series>],
) -> Result<()> {
    legend::check_grid(panels.len(), cols)?;
    let mut seen = [false; 256];
    for (i, p) in panels.iter().enumerate() {
        check(p, &p.cells, palette, &format!("panels[{i}]."))?;
        for (s, q) in seen.iter_mut().zip(present(&p.cells)) {
            *s |= q;
        }
    }
    let mut entries = entries(palette, &seen);
    for e in xy::entries(curves.iter().flatten()) {
        if !entries.iter().any(|f| f.label == e.label && f.color == e.color) {
            entries.push(e);
        }
    }
    legend::panel_grid(path, title, panels.len(), cols, (470, 430), &entries, |root, area, k| {
        let p = &panels[k];
        let c = curves.get(k).map_or(&[][..], |c| &c[..]);
        draw_panel(root, area, &p.title, &p.x, &p.y, p.nx, p.ny, &p.cells, palette, c, PANEL)
    })
}

/// Refuse, before any work, a grid of `n` panels in `cols` columns that would be too large to
/// draw (the legend counted with every palette entry, its widest case).
pub fn check_panels_fit(n: usize, cols: usize, palette: &[Category]) -> Result<()> {
    let all = [true; 256];
    legend::grid_size(n, cols, (470, 430), &entries(palette, &all)).map(|_| ())
}

fn check(p: &CatPanel, cells: &[u8], palette: &[Category], pre: &str) -> Result<()> {
    p.x.check(&format!("{pre}x"))?;
    p.y.check(&format!("{pre}y"))?;
    if p.nx == 0 || p.ny == 0 {
        return Err(Error::invalid(&format!("{pre}nx, {pre}ny"), format!("raster {} × {} is empty", p.nx, p.ny)));
    }
    if p.nx.checked_mul(p.ny) != Some(cells.len()) {
        return Err(Error::invalid(
            &format!("{pre}cells"),
            format!("{} values for a {} × {} raster", cells.len(), p.nx, p.ny),
        ));
    }
    if palette.len() > NO_DATA as usize {
        return Err(Error::range("palette", palette.len(), "at most 255 entries"));
    }
    if let Some(bad) = cells.iter().find(|&&c| c != NO_DATA && c as usize >= palette.len()) {
        return Err(Error::range(&format!("{pre}cells"), bad, &format!("[0, {}) or 255 (no data)", palette.len())));
    }
    Ok(())
}

fn present(cells: &[u8]) -> [bool; 256] {
    let mut seen = [false; 256];
    for &c in cells {
        seen[c as usize] = true;
    }
    seen
}

fn entries(palette: &[Category], seen: &[bool; 256]) -> Vec<Entry> {
    let mut out: Vec<Entry> = palette
        .iter()
        .enumerate()
        .filter(|(i, _)| seen[*i])
        .map(|(_, c)| Entry { label: c.label.clone(), color: canvas::rgb(c.color), mark: Mark::Swatch })
        .collect();
    if seen[NO_DATA as usize] {
        out.push(Entry { label: "no data".into(), color: NO_DATA_GRAY, mark: Mark::Swatch });
    }
    out
}

/// Draw one raster with axes into `area`; returns the plot's top edge (absolute pixels).
#[allow(clippy::too_many_arguments)]
fn draw_panel(
    root: &Area,
    area: &Area,
    title: &str,
    x: &Axis,
    y: &Axis,
    nx: usize,
    ny: usize,
    cells: &[u8],
    palette: &[Category],
    curves: &[Series],
    s: Sizes,
) -> std::result::Result<i32, canvas::DrawErr> {
    let m = Margins::new(x, y, s, !title.is_empty(), area.dim_in_pixel());
    let chart = canvas::chart(area, x, y, m)?;
    let pixels = chart.plotting_area().get_pixel_range();
    let colors: Vec<RGBColor> = palette.iter().map(|c| canvas::rgb(c.color)).collect();
    canvas::fill_raster(root, pixels.clone(), |u, v| {
        let c = cells[canvas::cell(v, ny) * nx + canvas::cell(u, nx)];
        colors.get(c as usize).copied().unwrap_or(NO_DATA_GRAY)
    })?;
    xy::paint_series(root, &chart, x, y, curves)?;
    canvas::frame(root, &chart, x, y, s, title)?;
    Ok(pixels.1.start)
}
