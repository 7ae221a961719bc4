//! Categorical rasters (regime maps), single or as a grid of panels with one shared legend.
use super::canvas::{self, Area, Frame, Sizes, NO_DATA_GRAY, PANEL, SINGLE};
use super::legend::{self, Entry, Mark};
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
    let panel = CatPanel { title: String::new(), x: x.clone(), y: y.clone(), nx, ny, cells: Vec::new() };
    check(&panel, cells, palette, "")?;
    let entries = entries(palette, &present(cells));
    let legend_w = legend::probe_width(&entries, None);
    let (width, map_w) = legend::single_layout(legend_w);
    canvas::render(path, (width, 700), |root| {
        let body = root.titled(title, canvas::bold(SINGLE.title))?;
        let (left, right) = body.split_horizontally(map_w);
        let mut f = Frame::for_sizes(SINGLE);
        f.caption = false;
        let top = draw_panel(root, &left, "", x, y, nx, ny, cells, palette, SINGLE, f)?;
        legend::draw(&right, &entries, None, SINGLE.legend, (0, top))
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
    if panels.is_empty() {
        return Err(Error::invalid("panels", "at least one panel is needed"));
    }
    if cols == 0 {
        return Err(Error::range("cols", cols, "≥ 1"));
    }
    let mut seen = [false; 256];
    for (i, p) in panels.iter().enumerate() {
        check(p, &p.cells, palette, &format!("panels[{i}]."))?;
        for (s, q) in seen.iter_mut().zip(present(&p.cells)) {
            *s |= q;
        }
    }
    let entries = entries(palette, &seen);
    let legend_w = legend::panel_column(legend::probe_width(&entries, None));
    let cols = cols.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let (pw, ph) = (470u32, 430u32);
    let title_h = 60u32;
    let size = (cols as u32 * pw + legend_w, title_h + rows as u32 * ph);
    canvas::render(path, size, |root| {
        let body = root.titled(title, canvas::bold(SINGLE.title))?;
        let (grid, right) = body.split_horizontally(cols as u32 * pw);
        let cells_areas = grid.split_evenly((rows, cols));
        let f = Frame::for_sizes(PANEL);
        let mut top = 0;
        for (p, area) in panels.iter().zip(cells_areas.iter()) {
            let t = draw_panel(root, area, &p.title, &p.x, &p.y, p.nx, p.ny, &p.cells, palette, PANEL, f)?;
            if top == 0 {
                top = t;
            }
        }
        legend::draw(&right, &entries, None, SINGLE.legend, (0, top))
    })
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

/// Draw one raster with axes into `area`; returns the plot's top edge in `area`'s pixels
/// (where the legend starts).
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
    s: Sizes,
    f: Frame,
) -> std::result::Result<i32, canvas::DrawErr> {
    let mut chart = canvas::chart(area, title, x, y, s, f)?;
    let pixels = chart.plotting_area().get_pixel_range();
    let top = pixels.1.start - area.get_pixel_range().1.start;
    let colors: Vec<RGBColor> = palette.iter().map(|c| canvas::rgb(c.color)).collect();
    canvas::fill_raster(root, pixels, |u, v| {
        let c = cells[canvas::cell(v, ny) * nx + canvas::cell(u, nx)];
        colors.get(c as usize).copied().unwrap_or(NO_DATA_GRAY)
    })?;
    canvas::axes(&mut chart, x, y, s, false)?;
    Ok(top)
}
