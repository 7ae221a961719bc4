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

pub use categorical::{
    categorical_map, categorical_map_with, categorical_panels, categorical_panels_with, check_panels_fit, CatPanel,
    Category, NO_DATA,
};
pub use heatmap::{heatmap, heatmap_flagged};
pub use top_view::{animated_top_view, top_view, Frame, MAX_SIDE as MAX_TOP_VIEW_SIDE};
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

/// Join two PNG figures of the same height side by side into `out` (a two-panel figure).
pub fn side_by_side(a: &std::path::Path, b: &std::path::Path, out: &std::path::Path) -> crate::error::Result<()> {
    use crate::error::Error;
    let read = |p: &std::path::Path| -> crate::error::Result<(u32, u32, Vec<u8>)> {
        let fail = |e: &dyn std::fmt::Display| Error::io(p.display(), format!("could not read the panel: {e}"));
        let f = std::fs::File::open(p).map_err(|e| fail(&e))?;
        let mut dec = png::Decoder::new(f);
        dec.set_transformations(png::Transformations::EXPAND);
        let mut rd = dec.read_info().map_err(|e| fail(&e))?;
        let mut buf = vec![0u8; rd.output_buffer_size()];
        let info = rd.next_frame(&mut buf).map_err(|e| fail(&e))?;
        if info.color_type != png::ColorType::Rgb || info.bit_depth != png::BitDepth::Eight {
            return Err(fail(&"not an 8-bit RGB image"));
        }
        buf.truncate(info.buffer_size());
        Ok((info.width, info.height, buf))
    };
    let (wa, ha, pa) = read(a)?;
    let (wb, hb, pb) = read(b)?;
    let h = ha.max(hb);
    let w = wa + wb;
    let mut img = vec![255u8; (w * h * 3) as usize];
    for (x0, wi, hi, px) in [(0, wa, ha, &pa), (wa, wb, hb, &pb)] {
        for y in 0..hi {
            let src = &px[(y * wi * 3) as usize..((y + 1) * wi * 3) as usize];
            let at = ((y * w + x0) * 3) as usize;
            img[at..at + src.len()].copy_from_slice(src);
        }
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let fail = |e: png::EncodingError| Error::io(out.display(), format!("could not encode the figure: {e}"));
        let mut wr = enc.write_header().map_err(fail)?;
        wr.write_image_data(&img).map_err(fail)?;
        wr.finish().map_err(fail)?;
    }
    crate::output::write_atomic(out, &bytes)
}

#[cfg(test)]
mod side_by_side_tests {
    fn write(path: &std::path::Path, w: u32, h: u32, rgb: [u8; 3]) {
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().unwrap();
            wr.write_image_data(&rgb.repeat((w * h) as usize)).unwrap();
        }
        std::fs::write(path, bytes).unwrap();
    }

    /// The joined figure holds the left panel at x < its width and the right one after it; the
    /// shorter panel is padded with white.
    #[test]
    fn two_panels_are_joined_left_to_right() {
        let dir = std::env::temp_dir().join(format!("shallowbox_pair_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b, out) = (dir.join("a.png"), dir.join("b.png"), dir.join("ab.png"));
        write(&a, 30, 20, [200, 0, 0]);
        write(&b, 10, 15, [0, 0, 200]);
        super::side_by_side(&a, &b, &out).unwrap();
        let mut rd = png::Decoder::new(std::fs::File::open(&out).unwrap()).read_info().unwrap();
        let mut buf = vec![0u8; rd.output_buffer_size()];
        let info = rd.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (40, 20));
        let px = |x: u32, y: u32| &buf[((y * 40 + x) * 3) as usize..((y * 40 + x) * 3 + 3) as usize];
        assert_eq!(px(29, 19), [200, 0, 0]);
        assert_eq!(px(30, 0), [0, 0, 200]);
        assert_eq!(px(39, 14), [0, 0, 200]);
        assert_eq!(px(35, 17), [255, 255, 255]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
