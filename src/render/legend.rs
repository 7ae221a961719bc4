//! Legends drawn beside a plot (never over the data): a column or a row of marks and labels.
use super::canvas::{self, Area, DrawErr, DrawResult, SINGLE};
use super::text::{self, Font, H, V};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// How an entry's key is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mark {
    /// A filled square with a black border (categories).
    Swatch,
    Line,
    Dashed,
    Point,
    LinePoint,
    ErrorBar,
    /// An open ring (flagged points).
    Ring,
}

#[derive(Debug, Clone)]
pub(crate) struct Entry {
    pub label: String,
    pub color: RGBColor,
    pub mark: Mark,
}

const MARK_W: i32 = 34;
const PAD: i32 = 12;

fn row_height(em: u32) -> i32 {
    (em as f64 * 1.7).round() as i32
}

fn entry_width(e: &Entry, em: u32) -> u32 {
    (Font::regular(em).width(&e.label).ceil() as i32 + MARK_W + 3 * PAD) as u32
}

/// Pixel width of a legend column of `entries`, padding included.
pub(crate) fn width(entries: &[Entry], em: u32) -> u32 {
    entries.iter().map(|e| entry_width(e, em)).max().unwrap_or(0) + 12
}

/// Figure height a legend column of `entries` needs below the title: its rows and a margin
/// for the plot's top edge, where the column starts (figures grow to it instead of cutting
/// the column off).
pub(crate) fn column_height(entries: &[Entry], em: u32) -> u32 {
    canvas::title_height(SINGLE) + 40 + (entries.len() as i32 * row_height(em) + PAD) as u32
}

/// Width of the legend laid out in one row by [`draw_row`].
pub(crate) fn row_width(entries: &[Entry], em: u32) -> u32 {
    entries.iter().map(|e| entry_width(e, em)).sum()
}

/// (figure width, plot-region width) of a one-panel figure with a legend column `legend_w`
/// wide: 1000 px in all, wider only when the labels are very long.
pub(crate) fn single_layout(legend_w: u32) -> (u32, u32) {
    let total = 1000.max(700 + legend_w);
    (total, total - legend_w)
}

/// Width of the shared legend column of a panel grid.
pub(crate) fn panel_column(legend_w: u32) -> u32 {
    legend_w.max(260)
}

/// The argument checks every panel grid shares: at least one panel, at least one column.
pub(crate) fn check_grid(n: usize, cols: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::invalid("panels", "at least one panel is needed"));
    }
    if cols == 0 {
        return Err(Error::range("cols", cols, "≥ 1"));
    }
    Ok(())
}

/// Pixel size of a panel grid and the width of its grid part; refused before any drawing when
/// the image would be too large (see [`canvas::check_size`]).
pub(crate) fn grid_size(n: usize, cols: usize, panel: (u32, u32), entries: &[Entry]) -> Result<((u32, u32), u32)> {
    check_grid(n, cols)?;
    let legend_w = if entries.is_empty() { 0 } else { panel_column(width(entries, SINGLE.legend) + 10) } as u64;
    let cols = cols.min(n) as u64;
    let rows = (n as u64).div_ceil(cols);
    let grid_w = cols * panel.0 as u64;
    let grid_h = canvas::title_height(SINGLE) as u64 + rows * panel.1 as u64;
    let size = (grid_w + legend_w, grid_h.max(column_height(entries, SINGLE.legend) as u64));
    canvas::check_size(size)?;
    Ok(((size.0 as u32, size.1 as u32), grid_w as u32))
}

/// A titled figure of `n` panels, each `panel` pixels, in `cols` columns, with `entries` as one
/// shared legend column on the right (none when empty). `draw(root, area, k)` draws panel k
/// into `area` and returns its plot's top edge; the legend starts level with the first.
pub(crate) fn panel_grid<F>(
    path: &Path,
    title: &str,
    n: usize,
    cols: usize,
    panel: (u32, u32),
    entries: &[Entry],
    mut draw_panel: F,
) -> Result<()>
where
    F: FnMut(&Area, &Area, usize) -> std::result::Result<i32, DrawErr>,
{
    let (size, grid_w) = grid_size(n, cols, panel, entries)?;
    let cols = cols.min(n);
    let rows = n.div_ceil(cols);
    canvas::render(path, size, |root| {
        let body = canvas::titled(root, title, SINGLE)?;
        let (grid, _) = body.split_horizontally(grid_w);
        let mut top = None;
        for (k, area) in grid.split_evenly((rows, cols)).iter().take(n).enumerate() {
            let t = draw_panel(root, area, k)?;
            top.get_or_insert(t);
        }
        draw(root, entries, SINGLE.legend, (grid_w as i32, top.unwrap_or(0)))
    })
}

/// Draw the legend as a column with its top-left corner at absolute pixel `(left, top)`.
pub(crate) fn draw(root: &Area, entries: &[Entry], em: u32, (left, top): (i32, i32)) -> DrawResult {
    let rh = row_height(em);
    let mut y = top + rh / 2;
    for e in entries {
        draw_entry(root, e, em, (left, y))?;
        y += rh;
    }
    Ok(())
}

/// Draw the legend as one row, its left edge at `left`, vertically centred on `y`.
pub(crate) fn draw_row(root: &Area, entries: &[Entry], em: u32, (left, y): (i32, i32)) -> DrawResult {
    let mut x = left;
    for e in entries {
        draw_entry(root, e, em, (x, y))?;
        x += entry_width(e, em) as i32;
    }
    Ok(())
}

fn draw_entry(root: &Area, e: &Entry, em: u32, (left, y): (i32, i32)) -> DrawResult {
    let half = (em as i32 * 11) / 20;
    let x0 = left + PAD;
    let xm = x0 + MARK_W / 2;
    let c = e.color;
    match e.mark {
        Mark::Swatch => {
            let r = [(x0, y - half), (x0 + MARK_W, y + half)];
            root.draw(&Rectangle::new(r, c.filled()))?;
            root.draw(&Rectangle::new(r, BLACK.stroke_width(1)))?;
        }
        Mark::Line | Mark::LinePoint => {
            root.draw(&PathElement::new(vec![(x0, y), (x0 + MARK_W, y)], c.stroke_width(3)))?;
            if e.mark == Mark::LinePoint {
                root.draw(&Circle::new((xm, y), 5, c.filled()))?;
            }
        }
        Mark::Dashed => {
            for k in 0..3 {
                let a = x0 + k * 13;
                root.draw(&PathElement::new(vec![(a, y), (a + 8, y)], c.stroke_width(3)))?;
            }
        }
        Mark::Point => root.draw(&Circle::new((xm, y), 6, c.filled()))?,
        Mark::Ring => root.draw(&Circle::new((xm, y), 7, c.stroke_width(2)))?,
        Mark::ErrorBar => {
            root.draw(&PathElement::new(vec![(xm, y - half), (xm, y + half)], c.stroke_width(2)))?;
            for yy in [y - half, y + half] {
                root.draw(&PathElement::new(vec![(xm - 5, yy), (xm + 5, yy)], c.stroke_width(2)))?;
            }
            root.draw(&Circle::new((xm, y), 5, c.filled()))?;
        }
    }
    let f = Font::regular(em);
    text::draw(root, &e.label, (x0 + MARK_W + PAD, y), f, H::Left, V::Middle, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(n: usize) -> Vec<Entry> {
        (0..n).map(|k| Entry { label: format!("p{k}"), color: RGBColor(0, 0, 0), mark: Mark::Line }).collect()
    }

    /// A panel grid is as tall as its panels, or as its legend column where that is taller, so
    /// that no entry is cut off; the column's last row ends inside the figure.
    #[test]
    fn a_long_legend_column_makes_the_figure_taller() {
        let ((_, h_few), _) = grid_size(1, 1, (470, 430), &entries(8)).unwrap();
        assert_eq!(h_few, canvas::title_height(SINGLE) + 430);
        let many = entries(68);
        let ((_, h), _) = grid_size(1, 1, (470, 430), &many).unwrap();
        let last_row_end = canvas::title_height(SINGLE) as i32 + 40 + 68 * row_height(SINGLE.legend);
        assert!(h as i32 >= last_row_end && h == column_height(&many, SINGLE.legend), "{h} < {last_row_end}");
    }
}
