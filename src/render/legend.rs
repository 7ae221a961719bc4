//! Legends drawn beside a plot (never over the data): a column of marks and labels.
use super::canvas::{bold, text, Area, DrawResult};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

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

fn row_height(size: u32) -> i32 {
    (size as f64 * 1.6).round() as i32
}

/// Pixel width a legend of `entries` (and an optional bold heading) needs, padding included.
pub(crate) fn width(area: &Area, entries: &[Entry], heading: Option<&str>, size: u32) -> u32 {
    let style = text(size);
    let mut w = 0u32;
    for e in entries {
        let (tw, _) = area.estimate_text_size(&e.label, &style).unwrap_or((8 * size, size));
        w = w.max(tw + (MARK_W + 3 * PAD) as u32);
    }
    if let Some(h) = heading {
        let (tw, _) = area.estimate_text_size(h, &bold(size)).unwrap_or((8 * size, size));
        w = w.max(tw + 2 * PAD as u32);
    }
    w
}

/// Draw the legend with its top-left corner at `(left, top)` of `area` (area pixels).
pub(crate) fn draw(
    area: &Area,
    entries: &[Entry],
    heading: Option<&str>,
    size: u32,
    (left, top): (i32, i32),
) -> DrawResult {
    let rh = row_height(size);
    let mut y = top + rh / 2;
    let anchor = Pos::new(HPos::Left, VPos::Center);
    if let Some(h) = heading {
        area.draw(&Text::new(h.to_string(), (left + PAD, y), bold(size).pos(anchor)))?;
        y += rh;
    }
    let half = (size as i32 * 6) / 10;
    for e in entries {
        let x0 = left + PAD;
        let xm = x0 + MARK_W / 2;
        let c = e.color;
        match e.mark {
            Mark::Swatch => {
                area.draw(&Rectangle::new([(x0, y - half), (x0 + MARK_W, y + half)], c.filled()))?;
                area.draw(&Rectangle::new([(x0, y - half), (x0 + MARK_W, y + half)], BLACK.stroke_width(1)))?;
            }
            Mark::Line | Mark::LinePoint => {
                area.draw(&PathElement::new(vec![(x0, y), (x0 + MARK_W, y)], c.stroke_width(3)))?;
                if e.mark == Mark::LinePoint {
                    area.draw(&Circle::new((xm, y), 5, c.filled()))?;
                }
            }
            Mark::Point => area.draw(&Circle::new((xm, y), 5, c.filled()))?,
            Mark::ErrorBar => {
                area.draw(&PathElement::new(vec![(xm, y - half), (xm, y + half)], c.stroke_width(2)))?;
                for yy in [y - half, y + half] {
                    area.draw(&PathElement::new(vec![(xm - 5, yy), (xm + 5, yy)], c.stroke_width(2)))?;
                }
                area.draw(&Circle::new((xm, y), 5, c.filled()))?;
            }
        }
        area.draw(&Text::new(e.label.clone(), (x0 + MARK_W + PAD, y), text(size).pos(anchor)))?;
        y += rh;
    }
    Ok(())
}

/// Legend width measured on a throw-away 1 × 1 canvas (text metrics need a backend), plus a
/// right margin.
pub(crate) fn probe_width(entries: &[Entry], heading: Option<&str>) -> u32 {
    super::init_fonts();
    let mut buf = [0u8; 3];
    let area = BitMapBackend::with_buffer(&mut buf, (1, 1)).into_drawing_area();
    width(&area, entries, heading, super::canvas::SINGLE.legend) + 16
}

/// Width of the legend laid out in one row by [`draw_row`].
pub(crate) fn row_width(area: &Area, entries: &[Entry], size: u32) -> u32 {
    let style = text(size);
    entries
        .iter()
        .map(|e| {
            let (tw, _) = area.estimate_text_size(&e.label, &style).unwrap_or((8 * size, size));
            tw + (MARK_W + 3 * PAD) as u32
        })
        .sum()
}

/// Draw the legend as one row, its left edge at `left`, vertically centred on `y`.
pub(crate) fn draw_row(area: &Area, entries: &[Entry], size: u32, (left, y): (i32, i32)) -> DrawResult {
    let mut x = left;
    for e in entries {
        draw(area, std::slice::from_ref(e), None, size, (x, y - row_height(size) / 2))?;
        let (tw, _) = area.estimate_text_size(&e.label, &text(size)).unwrap_or((8 * size, size));
        x += tw as i32 + MARK_W + 3 * PAD;
    }
    Ok(())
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
