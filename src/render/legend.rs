//! Legends drawn beside a plot (never over the data): a column or a row of marks and labels.
use super::canvas::{Area, DrawResult};
use super::text::{self, Font, H, V};
use plotters::prelude::*;

/// How an entry's key is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mark {
    /// A filled square with a black border (categories).
    Swatch,
    Line,
    Point,
    LinePoint,
    ErrorBar,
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
        Mark::Point => root.draw(&Circle::new((xm, y), 6, c.filled()))?,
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
