//! Text layout on top of plotters' `ab_glyph` renderer. plotters drops each glyph's left side
//! bearing and truncates pen positions, which makes words look unevenly spaced ("bott om"); so we
//! place every character ourselves from the font's own advance widths and bearings (hmtx, cmap).
//! Sizes here are em sizes in pixels.
use super::canvas::{Area, DrawResult};
use super::FONT;
use plotters::prelude::*;
use plotters::style::{FontStyle, FontTransform};
use std::sync::OnceLock;

/// Horizontal metrics of one bundled TTF, in font units.
struct Metrics {
    upem: f64,
    /// ab_glyph's pixel "scale" per em pixel: plotters' font size = em × this.
    scale_per_em: f64,
    advance: Vec<u16>,
    lsb: Vec<i16>,
    /// cmap format 4 segments: (start, end, id_delta, id_range_offset position or 0).
    segments: Vec<(u32, u32, u16, usize)>,
    data: &'static [u8],
}

fn u16_at(d: &[u8], i: usize) -> u16 {
    d.get(i..i + 2).map_or(0, |b| u16::from_be_bytes([b[0], b[1]]))
}
fn u32_at(d: &[u8], i: usize) -> u32 {
    d.get(i..i + 4).map_or(0, |b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
}

impl Metrics {
    /// Parse head, hhea, hmtx and the Windows BMP cmap (format 4) of a TrueType font.
    fn parse(d: &'static [u8]) -> Metrics {
        let table = |tag: &[u8; 4]| {
            (0..u16_at(d, 4) as usize)
                .map(|i| 12 + 16 * i)
                .find(|&r| d.get(r..r + 4) == Some(&tag[..]))
                .map_or(0, |r| u32_at(d, r + 8) as usize)
        };
        let (head, hhea, hmtx, cmap) = (table(b"head"), table(b"hhea"), table(b"hmtx"), table(b"cmap"));
        let upem = u16_at(d, head + 18).max(1) as f64;
        let ascent = u16_at(d, hhea + 4) as i16 as f64;
        let descent = u16_at(d, hhea + 6) as i16 as f64;
        let n_metrics = u16_at(d, hhea + 34) as usize;
        let mut advance = Vec::with_capacity(n_metrics);
        let mut lsb = Vec::with_capacity(n_metrics);
        for g in 0..n_metrics {
            advance.push(u16_at(d, hmtx + 4 * g));
            lsb.push(u16_at(d, hmtx + 4 * g + 2) as i16);
        }
        let mut segments = Vec::new();
        for i in 0..u16_at(d, cmap + 2) as usize {
            let rec = cmap + 4 + 8 * i;
            let sub = cmap + u32_at(d, rec + 4) as usize;
            if (u16_at(d, rec), u16_at(d, rec + 2)) == (3, 1) && u16_at(d, sub) == 4 {
                let n = u16_at(d, sub + 6) as usize / 2;
                let (ends, starts) = (sub + 14, sub + 16 + 2 * n);
                let (deltas, ranges) = (starts + 2 * n, starts + 4 * n);
                for s in 0..n {
                    let ro = u16_at(d, ranges + 2 * s) as usize;
                    segments.push((
                        u16_at(d, starts + 2 * s) as u32,
                        u16_at(d, ends + 2 * s) as u32,
                        u16_at(d, deltas + 2 * s),
                        if ro == 0 { 0 } else { ranges + 2 * s + ro },
                    ));
                }
            }
        }
        // ab_glyph scales so that ascent − descent spans the requested pixel size.
        let scale_per_em = (ascent - descent) / upem;
        Metrics { upem, scale_per_em, advance, lsb, segments, data: d }
    }

    fn glyph(&self, c: char) -> usize {
        let c = c as u32;
        for &(start, end, delta, ro) in &self.segments {
            if c >= start && c <= end {
                let g = if ro == 0 {
                    c as u16
                } else {
                    let g = u16_at(self.data, ro + 2 * (c - start) as usize);
                    if g == 0 {
                        return 0;
                    }
                    g
                };
                return g.wrapping_add(delta) as usize;
            }
        }
        0
    }

    /// (advance, left side bearing) in ems.
    fn h_metrics(&self, c: char) -> (f64, f64) {
        let g = self.glyph(c);
        let a = self.advance.get(g).or(self.advance.last()).copied().unwrap_or(0);
        let l = self.lsb.get(g).copied().unwrap_or(0);
        (a as f64 / self.upem, l as f64 / self.upem)
    }
}

fn metrics(bold: bool) -> &'static Metrics {
    static REGULAR: OnceLock<Metrics> = OnceLock::new();
    static BOLD: OnceLock<Metrics> = OnceLock::new();
    if bold {
        BOLD.get_or_init(|| Metrics::parse(notosans::BOLD_TTF))
    } else {
        REGULAR.get_or_init(|| Metrics::parse(notosans::REGULAR_TTF))
    }
}

/// A text style: em size in pixels, weight, colour.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Font {
    pub em: f64,
    pub bold: bool,
    pub color: RGBColor,
}

impl Font {
    pub(crate) fn regular(em: u32) -> Font {
        Font { em: em as f64, bold: false, color: BLACK }
    }
    pub(crate) fn bold(em: u32) -> Font {
        Font { em: em as f64, bold: true, color: BLACK }
    }
    /// Advance width of `s` in pixels.
    pub(crate) fn width(&self, s: &str) -> f64 {
        let m = metrics(self.bold);
        s.chars().map(|c| m.h_metrics(c).0).sum::<f64>() * self.em
    }
    /// Distance from the top of capitals to the baseline, and below it to the descender (px).
    pub(crate) fn cap(&self) -> f64 {
        0.72 * self.em
    }
    pub(crate) fn descent(&self) -> f64 {
        0.24 * self.em
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum H {
    Left,
    Center,
    Right,
}

/// Vertical anchor: top of capitals, their middle, or the baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum V {
    Top,
    Middle,
    Baseline,
}

/// Draw `s` anchored at `(x, y)` of `area`; `upright = false` rotates it to read bottom-to-top
/// (y-axis labels), the anchor then applying along the rotated text.
pub(crate) fn draw(area: &Area, s: &str, (x, y): (i32, i32), f: Font, h: H, v: V, upright: bool) -> DrawResult {
    let m = metrics(f.bold);
    let w = f.width(s);
    let along = match h {
        H::Left => 0.0,
        H::Center => -w / 2.0,
        H::Right => -w,
    };
    // Offset of the baseline from the anchor, measured "downwards" in the text's own frame.
    let base = match v {
        V::Top => f.cap(),
        V::Middle => f.cap() / 2.0,
        V::Baseline => 0.0,
    };
    let size = f.em * m.scale_per_em;
    // plotters draws a glyph's ink from its pen position with the baseline size/2 below it.
    let drop = (size / 2.0).trunc();
    let style = TextStyle::from((FONT, size, if f.bold { FontStyle::Bold } else { FontStyle::Normal }).into_font())
        .color(&f.color);
    let style = if upright { style } else { style.transform(FontTransform::Rotate270) };
    let mut pen = along;
    for c in s.chars() {
        let (adv, lsb) = m.h_metrics(c);
        if !c.is_whitespace() {
            let ink = (pen + (lsb * f.em).floor()).round() as i32;
            let b = base.round() as i32;
            let pos = if upright { (x + ink, y + b - drop as i32) } else { (x + b - drop as i32, y - ink) };
            let mut buf = [0u8; 4];
            area.draw(&Text::new(c.encode_utf8(&mut buf).to_string(), pos, style.clone()))?;
        }
        pen += adv * f.em;
    }
    Ok(())
}
