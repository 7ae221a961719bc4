//! Publication figures as PNG: regime maps, x–y plots, heat maps, top views of the box.
//! Text uses Noto Sans registered from bytes (`ab_glyph`), so no system font is needed.
mod canvas;
mod categorical;
mod heatmap;
mod legend;
mod paint;
mod text;
mod top_view;
mod xy;

pub use categorical::{categorical_map, categorical_panels, check_panels_fit, CatPanel, Category, NO_DATA};
pub use heatmap::heatmap;
pub use top_view::{animated_top_view, top_view, Frame};
pub use xy::{xy_panels, xy_plot, Series, Style, XyPanel};

use crate::error::{Error, Result};
use plotters::style::{register_font, FontStyle};
use std::sync::Once;

/// Font family name under which Noto Sans is registered; the only family the figures use.
pub(crate) const FONT: &str = "sans-serif";

/// Register Noto Sans regular, bold and italic once; every renderer calls this.
pub fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are the crate's bundled, valid TTFs; a failure would only mean the font is
        // missing, which the text-pixel test catches.
        let _ = register_font(FONT, FontStyle::Normal, notosans::REGULAR_TTF);
        let _ = register_font(FONT, FontStyle::Bold, notosans::BOLD_TTF);
        let _ = register_font(FONT, FontStyle::Italic, notosans::ITALIC_TTF);
    });
}

/// One axis of a figure: its label with units (e.g. "A (σ)") and its data range.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub min: f64,
    pub max: f64,
}

impl Axis {
    pub fn new(label: impl Into<String>, min: f64, max: f64) -> Self {
        Axis { label: label.into(), min, max }
    }

    /// A finite range with `min < max`; `field` names the axis in the error.
    pub(crate) fn check(&self, field: &str) -> Result<()> {
        if self.min.is_finite() && self.max.is_finite() && self.min < self.max {
            Ok(())
        } else {
            Err(Error::invalid(
                field,
                format!("axis '{}' needs finite min < max, got [{}, {}]", self.label, self.min, self.max),
            ))
        }
    }
}
