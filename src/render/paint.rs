//! Anti-aliased lines and discs: coverage accumulated per pixel (max, so joints of a polyline
//! are not painted twice), then blended once. Memory is one f32 per pixel of the covered box.
use super::canvas::{Area, Chart, DrawResult};
use plotters::prelude::*;
use std::ops::Range;

pub(crate) struct Coverage {
    x0: i32,
    y0: i32,
    w: usize,
    h: usize,
    a: Vec<f32>,
}

impl Coverage {
    /// A coverage buffer over the absolute pixel rectangle `rect` (drawing is clipped to it).
    pub(crate) fn new(rect: &(Range<i32>, Range<i32>)) -> Coverage {
        let w = (rect.0.end - rect.0.start).max(0) as usize;
        let h = (rect.1.end - rect.1.start).max(0) as usize;
        Coverage { x0: rect.0.start, y0: rect.1.start, w, h, a: vec![0.0; w * h] }
    }

    /// Pixel index range [lo, hi) of the buffer overlapping [a, b] along one axis.
    fn span(a: f64, b: f64, origin: i32, n: usize) -> Range<usize> {
        let lo = (a.floor() as i64 - origin as i64).clamp(0, n as i64) as usize;
        let hi = (b.ceil() as i64 - origin as i64 + 1).clamp(0, n as i64) as usize;
        lo..hi
    }

    fn cover(&mut self, xs: Range<usize>, ys: Range<usize>, f: impl Fn(f64, f64) -> f64) {
        for j in ys {
            let cy = (self.y0 + j as i32) as f64 + 0.5;
            for i in xs.clone() {
                let cx = (self.x0 + i as i32) as f64 + 0.5;
                let c = f(cx, cy) as f32;
                let slot = &mut self.a[j * self.w + i];
                if c > *slot {
                    *slot = c.min(1.0);
                }
            }
        }
    }

    /// A segment p–q (absolute pixel coordinates, continuous) of width `width` px.
    pub(crate) fn segment(&mut self, p: (f64, f64), q: (f64, f64), width: f64) {
        let r = width / 2.0 + 1.0;
        let xs = Self::span(p.0.min(q.0) - r, p.0.max(q.0) + r, self.x0, self.w);
        let ys = Self::span(p.1.min(q.1) - r, p.1.max(q.1) + r, self.y0, self.h);
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let len2 = dx * dx + dy * dy;
        self.cover(xs, ys, |cx, cy| {
            let t = if len2 > 0.0 { (((cx - p.0) * dx + (cy - p.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let (ex, ey) = (cx - p.0 - t * dx, cy - p.1 - t * dy);
            (width / 2.0 + 0.5 - (ex * ex + ey * ey).sqrt()).clamp(0.0, 1.0)
        });
    }

    /// A filled disc of radius `r` px centred at `c`.
    pub(crate) fn disc(&mut self, c: (f64, f64), r: f64) {
        let xs = Self::span(c.0 - r - 1.0, c.0 + r + 1.0, self.x0, self.w);
        let ys = Self::span(c.1 - r - 1.0, c.1 + r + 1.0, self.y0, self.h);
        self.cover(xs, ys, |cx, cy| {
            let d = ((cx - c.0).powi(2) + (cy - c.1).powi(2)).sqrt();
            (r + 0.5 - d).clamp(0.0, 1.0)
        });
    }

    /// A ring of radius `r` px and line width `width` px centred at `c`.
    pub(crate) fn ring(&mut self, c: (f64, f64), r: f64, width: f64) {
        let xs = Self::span(c.0 - r - width - 1.0, c.0 + r + width + 1.0, self.x0, self.w);
        let ys = Self::span(c.1 - r - width - 1.0, c.1 + r + width + 1.0, self.y0, self.h);
        self.cover(xs, ys, |cx, cy| {
            let d = ((cx - c.0).powi(2) + (cy - c.1).powi(2)).sqrt();
            (width / 2.0 + 0.5 - (d - r).abs()).clamp(0.0, 1.0)
        });
    }

    /// Blend `color` into `root` by the accumulated coverage, then clear the buffer. Runs of
    /// fully covered pixels along a row are filled as one rectangle (the backend's row fill),
    /// the others blended pixel by pixel: the same bytes as drawing every pixel.
    pub(crate) fn paint(&mut self, root: &Area, color: RGBColor) -> DrawResult {
        let fill = color.filled();
        for j in 0..self.h {
            let y = self.y0 + j as i32;
            let row = &mut self.a[j * self.w..(j + 1) * self.w];
            let mut i = 0;
            while i < row.len() {
                let a = std::mem::take(&mut row[i]);
                if a >= 1.0 {
                    let start = i;
                    i += 1;
                    while i < row.len() && row[i] >= 1.0 {
                        row[i] = 0.0;
                        i += 1;
                    }
                    let (x0, x1) = (self.x0 + start as i32, self.x0 + i as i32);
                    if i - start == 1 {
                        root.draw_pixel((x0, y), &color)?;
                    } else {
                        // the backend fills [x0, x1) × [y, y + 1)
                        root.draw(&Rectangle::new([(x0, y), (x1, y + 1)], fill))?;
                    }
                    continue;
                }
                if a > 0.0 {
                    root.draw_pixel((self.x0 + i as i32, y), &color.mix(a as f64))?;
                }
                i += 1;
            }
        }
        Ok(())
    }
}

/// Continuous pixel coordinates of data points, consistent with plotters' integer mapping
/// (linear between the mapped corners of the axes, at pixel centres).
pub(crate) struct Mapper {
    ax: f64,
    bx: f64,
    ay: f64,
    by: f64,
}

impl Mapper {
    pub(crate) fn new(chart: &Chart, (xmin, xmax): (f64, f64), (ymin, ymax): (f64, f64)) -> Mapper {
        let (px0, py0) = chart.backend_coord(&(xmin, ymin));
        let (px1, py1) = chart.backend_coord(&(xmax, ymax));
        let bx = (px1 - px0) as f64 / (xmax - xmin);
        let by = (py1 - py0) as f64 / (ymax - ymin);
        Mapper { ax: px0 as f64 + 0.5 - bx * xmin, bx, ay: py0 as f64 + 0.5 - by * ymin, by }
    }
    /// Pixels per data unit along x and y (y positive upwards).
    pub(crate) fn scale(&self) -> (f64, f64) {
        (self.bx, -self.by)
    }
    pub(crate) fn px(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (self.ax + self.bx * x, self.ay + self.by * y)
    }
}
