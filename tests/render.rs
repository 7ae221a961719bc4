//! Figures: each renderer writes a PNG of the expected size with real content and text, fails
//! with an error (not a panic) on an unwritable path, and skips non-finite data; a regime map
//! shows each cell's regime where its axes put it, and its legend lists the regimes present in
//! palette order. The PNGs are decoded with the `png` crate.
use approx::abs_diff_eq;
use shallowbox::error::Error;
use shallowbox::render::*;
use std::path::{Path, PathBuf};

/// A fresh directory under the system temp dir; kept if SHALLOWBOX_KEEP_PNG is set.
struct TempDir(PathBuf);
impl TempDir {
    fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("shallowbox-render-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("SHALLOWBOX_KEEP_PNG").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

// ---- decoded figures ----------------------------------------------------------------------

struct Image {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}
impl Image {
    fn px(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.w + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
    fn distinct_colours(&self) -> usize {
        let mut s: Vec<[u8; 3]> = self.rgb.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        s.sort_unstable();
        s.dedup();
        s.len()
    }
    /// Pixels darker than mid-gray in the rectangle [x0, x1) × [y0, y1).
    fn dark_in(&self, x0: usize, x1: usize, y0: usize, y1: usize) -> usize {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| self.px(x, y).iter().all(|&c| c < 100))
            .count()
    }
    /// Bounding box [x0, x1] × [y0, y1] of the columns and rows of [xa, xb) that hold at least
    /// `run` pixels of colour `c` (a filled region, not its few stray pixels elsewhere).
    fn block(&self, c: [u8; 3], run: usize, (xa, xb): (usize, usize)) -> Option<(usize, usize, usize, usize)> {
        let is = |x: usize, y: usize| self.px(x, y) == c;
        let cols: Vec<usize> = (xa..xb).filter(|&x| (0..self.h).filter(|&y| is(x, y)).count() >= run).collect();
        let rows: Vec<usize> = (0..self.h).filter(|&y| (xa..xb).filter(|&x| is(x, y)).count() >= run).collect();
        Some((*cols.first()?, *cols.last()?, *rows.first()?, *rows.last()?))
    }
}

/// Decode `path` (8-bit RGB, as plotters' bitmap backend writes it).
fn decode_png(path: &Path) -> Image {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut r = png::Decoder::new(std::io::BufReader::new(f)).read_info().expect("PNG header");
    let mut rgb = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut rgb).expect("PNG data");
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight), "8-bit RGB");
    rgb.truncate(info.buffer_size());
    Image { w: info.width as usize, h: info.height as usize, rgb }
}

/// The checks every figure passes: exists, decodes, has the size, is not blank, no partial left.
fn check_png(path: &Path, w: usize, h: usize) -> Image {
    let img = decode_png(path);
    assert_eq!((img.w, img.h), (w, h), "{}", path.display());
    assert!(img.distinct_colours() > 5, "{}: nearly one colour", path.display());
    let partial = format!("{}.partial.png", path.display());
    assert!(!Path::new(&partial).exists(), "staging file left behind");
    img
}

/// The title is centred in the top ~50 px: text pixels there prove the bundled font rendered.
fn assert_title_text(img: &Image) {
    let dark = img.dark_in(img.w / 4, 3 * img.w / 4, 0, 45);
    assert!(dark > 200, "only {dark} dark pixels in the title band");
}

// ---- fixtures ---------------------------------------------------------------------------

fn paper_palette() -> Vec<Category> {
    vec![
        Category { color: [220, 30, 30], label: "bottom_T".into() },
        Category { color: [30, 60, 220], label: "both_T".into() },
        Category { color: [20, 160, 40], label: "both_2T".into() },
        Category { color: [255, 255, 255], label: "other".into() },
    ]
}

/// A synthetic A–ζ regime map with bands and a no-data corner.
fn regime_cells(nx: usize, ny: usize) -> Vec<u8> {
    let mut c = vec![0u8; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let (u, v) = (ix as f64 / nx as f64, iy as f64 / ny as f64);
            c[iy * nx + ix] = if u > 0.9 && v > 0.9 {
                NO_DATA
            } else if (u * 3.0 + (v * 7.0).sin()) < 1.0 {
                0
            } else if u + 0.3 * v < 1.2 && (u * 11.0 + v * 5.0).sin() > -0.3 {
                1
            } else if v < 0.4 {
                2
            } else {
                3
            };
        }
    }
    c
}

fn a_axis() -> Axis {
    Axis::new("A (σ)", 0.0, 0.5)
}
fn zeta_axis() -> Axis {
    Axis::new("ζ", 0.5, 5.0)
}

// ---- tests ------------------------------------------------------------------------------

#[test]
fn categorical_map_writes_a_regime_map_with_legend_and_title() {
    let dir = TempDir::new("cat");
    let p = dir.file("regime_map.png");
    let cells = regime_cells(200, 150);
    categorical_map(
        &p,
        "Regimes, sine wall (r_n = 0.8, h = 1.8σ)",
        &a_axis(),
        &zeta_axis(),
        200,
        150,
        &cells,
        &paper_palette(),
    )
    .unwrap();
    let img = check_png(&p, 1000, 700);
    assert_title_text(&img);
    // The map's colours are in the image.
    let red = img.rgb.chunks(3).filter(|c| c == &[220, 30, 30]).count();
    assert!(red > 10_000, "red cells: {red}");
}

/// Quadrants: bottom-left 0, bottom-right 1, top-left 2, top-right 3 with a no-data corner.
fn quadrant_cells(nx: usize, ny: usize) -> Vec<u8> {
    let mut c = vec![0u8; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let (right, top) = (2 * ix >= nx, 2 * iy >= ny);
            c[iy * nx + ix] = match (right, top) {
                _ if 10 * ix >= 9 * nx && 10 * iy >= 9 * ny => NO_DATA,
                (false, false) => 0,
                (true, false) => 1,
                (false, true) => 2,
                (true, true) => 3,
            };
        }
    }
    c
}

/// What a reader takes from a regime map: cell (ix, iy) sits where the axes put it (row 0 at
/// the bottom, column 0 at the left) in its category's colour, no-data cells are light gray,
/// and the legend right of the plot shows a swatch and a label for each category present, in
/// palette order, and none for a category absent.
#[test]
fn categorical_map_puts_each_regime_where_its_axes_say() {
    let dir = TempDir::new("cat-quadrants");
    let p = dir.file("quadrants.png");
    let (nx, ny) = (200, 150);
    let cells = quadrant_cells(nx, ny);
    let mut palette = paper_palette();
    let unused = [200, 0, 200];
    palette.push(Category { color: unused, label: "unused".into() });
    categorical_map(&p, "Quadrants", &a_axis(), &zeta_axis(), nx, ny, &cells, &palette).unwrap();
    let img = check_png(&p, 1000, 700);
    assert_title_text(&img);
    let (red, blue, green, gray) = ([220, 30, 30], [30, 60, 220], [20, 160, 40], [215, 215, 215]);
    // the plot: red bottom-left, blue bottom-right, green top-left (regions ≥ 100 px across)
    let r = img.block(red, 100, (0, img.w)).expect("red quadrant");
    let b = img.block(blue, 100, (0, img.w)).expect("blue quadrant");
    let g = img.block(green, 100, (0, img.w)).expect("green quadrant");
    assert!(r.1 < b.0 && r.2.abs_diff(b.2) <= 1 && r.3.abs_diff(b.3) <= 1, "red {r:?} left of blue {b:?}");
    assert!(g.3 < r.2 && g.0.abs_diff(r.0) <= 1, "green {g:?} above red {r:?}");
    assert!(r.2 > 45, "the plot starts below the title band");
    // cell (ix, iy) at the pixel its axes give: the plot spans red's left to blue's right,
    // green's top to red's bottom
    let (x0, x1, y0, y1) = (r.0 as f64, b.1 as f64 + 1.0, g.2 as f64, r.3 as f64 + 1.0);
    let at = |ix: usize, iy: usize| {
        let x = x0 + (ix as f64 + 0.5) / nx as f64 * (x1 - x0);
        let y = y1 - (iy as f64 + 0.5) / ny as f64 * (y1 - y0);
        img.px(x as usize, y as usize)
    };
    for (ix, iy, want) in
        [(20, 20, red), (99, 74, red), (100, 10, blue), (170, 60, blue), (10, 140, green), (150, 100, [255; 3])]
    {
        assert_eq!(at(ix, iy), want, "cell ({ix}, {iy}) is regime {}", cells[iy * nx + ix]);
    }
    assert_eq!(at(195, 145), gray, "a no-data cell");
    // the legend: one swatch per category present, in palette order, one row apart
    let right = b.1 + 5;
    let rows: Vec<f64> = [red, blue, green, gray]
        .iter()
        .map(|&c| {
            let (x0, x1, y0, y1) = img.block(c, 10, (right, img.w)).unwrap_or_else(|| panic!("no swatch of {c:?}"));
            // the label is written right of its swatch
            assert!(img.dark_in(x1 + 4, (x1 + 120).min(img.w), y0, y1 + 1) > 20, "no label beside {c:?}");
            assert!(x1 - x0 >= 20 && y1 - y0 >= 10, "swatch of {c:?}: {:?}", (x0, x1, y0, y1));
            0.5 * (y0 + y1) as f64
        })
        .collect();
    let step = rows[1] - rows[0];
    assert!(step > 20.0, "legend rows {rows:?}");
    // red, blue, green, (white "other"), no data
    for (k, y) in rows.iter().enumerate() {
        let slot = if k == 3 { 4.0 } else { k as f64 };
        assert!(abs_diff_eq!(y - rows[0], slot * step, epsilon = 1.0), "legend rows {rows:?}");
    }
    assert!(!img.rgb.chunks(3).any(|c| c == unused), "an absent category in the legend");
}

#[test]
fn categorical_map_of_2000_by_2000_cells_renders() {
    let dir = TempDir::new("cat-big");
    let p = dir.file("big.png");
    let cells = regime_cells(2000, 2000);
    categorical_map(&p, "2000 × 2000 cells", &a_axis(), &zeta_axis(), 2000, 2000, &cells, &paper_palette()).unwrap();
    check_png(&p, 1000, 700);
}

#[test]
fn categorical_map_rejects_bad_input() {
    let dir = TempDir::new("cat-bad");
    let p = dir.file("bad.png");
    let pal = paper_palette();
    let e = categorical_map(&p, "t", &a_axis(), &zeta_axis(), 3, 3, &[0; 8], &pal).unwrap_err();
    assert!(matches!(e, Error::Invalid { .. }), "{e}");
    let e = categorical_map(&p, "t", &a_axis(), &zeta_axis(), 1, 1, &[7], &pal).unwrap_err();
    assert!(matches!(e, Error::OutOfRange { .. }), "{e}");
    let flat = Axis::new("A (σ)", 1.0, 1.0);
    assert!(categorical_map(&p, "t", &flat, &zeta_axis(), 1, 1, &[0], &pal).is_err());
    assert!(!p.exists());
}

#[test]
fn categorical_panels_make_a_three_by_three_grid() {
    let dir = TempDir::new("cat-panels");
    let p = dir.file("beta_maps.png");
    let panels: Vec<CatPanel> = (1..=9)
        .map(|k| CatPanel {
            title: format!("β = 0.{k}"),
            x: a_axis(),
            y: zeta_axis(),
            nx: 120,
            ny: 100,
            cells: regime_cells(120, 100).into_iter().map(|c| if c == 1 && k % 3 == 0 { 2 } else { c }).collect(),
        })
        .collect();
    categorical_panels(&p, "Regime maps for β = 0.1 … 0.9", &panels, 3, &paper_palette()).unwrap();
    let img = check_png(&p, 3 * 470 + 260, 52 + 3 * 430);
    assert_title_text(&img);
    assert!(categorical_panels(&p, "t", &[], 3, &paper_palette()).is_err());
    assert!(categorical_panels(&p, "t", &panels, 0, &paper_palette()).is_err());
}

fn bifurcation_series(n: usize) -> Vec<Series> {
    // A logistic-map cascade as a stand-in for post-impact velocities against A.
    let mut sine = Vec::with_capacity(n);
    let mut para = Vec::with_capacity(n);
    let per = 200;
    for i in 0..n / per {
        let a = 0.5 * i as f64 / (n / per) as f64;
        let r = 2.8 + 1.2 * a / 0.5;
        let mut x = 0.3;
        for k in 0..2 * per {
            x = r * x * (1.0 - x);
            if k >= per {
                if k % 2 == 0 {
                    sine.push((a, 4.0 * x));
                } else {
                    para.push((a, 4.0 * x * 0.9 - 0.2));
                }
            }
        }
    }
    vec![
        Series { label: "sine".into(), color: [220, 30, 30], points: sine, style: Style::Points },
        Series { label: "parabolic β = ½".into(), color: [30, 60, 220], points: para, style: Style::Points },
    ]
}

#[test]
fn xy_plot_draws_a_million_points_and_skips_non_finite() {
    let dir = TempDir::new("xy-big");
    let p = dir.file("bifurcation.png");
    let mut series = bifurcation_series(1_000_000);
    series[0].points.extend([(f64::NAN, 1.0), (0.2, f64::INFINITY), (f64::NEG_INFINITY, f64::NAN)]);
    let t = std::time::Instant::now();
    xy_plot(&p, "Post-impact velocity at the bottom wall", &a_axis(), &Axis::new("v_out (√(gσ))", -0.5, 4.2), &series)
        .unwrap();
    let secs = t.elapsed().as_secs_f64();
    let img = check_png(&p, 1000, 700);
    assert_title_text(&img);
    assert!(secs < 20.0, "10⁶ points took {secs:.1} s");
}

#[test]
fn xy_plot_lines_points_and_error_bars() {
    let dir = TempDir::new("xy");
    let p = dir.file("contrast.png");
    let xs: Vec<f64> = (0..12).map(|i| 0.1 + i as f64 * 0.15).collect();
    let mk = |beta: f64, c: [u8; 3]| {
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .map(|&n| (n, 0.9 / (1.0 + (-(n - 0.9 - (beta - 0.5).abs() + 0.3 * (beta - 0.5)) * 6.0).exp())))
            .collect();
        let err = pts.iter().map(|p| 0.02 + 0.03 * p.1).collect();
        Series { label: format!("β = {beta}"), color: c, points: pts, style: Style::PointsWithErrors(err) }
    };
    let mut series = vec![mk(0.22, [220, 30, 30]), mk(0.5, [30, 60, 220]), mk(0.78, [20, 160, 40])];
    series.push(Series {
        label: "fit".into(),
        color: [90, 90, 90],
        points: (0..200)
            .map(|i| {
                let n = i as f64 * 0.01;
                (n, 0.5 + 0.6 * (n - 1.0))
            })
            .chain([(f64::NAN, 0.0), (1.0, 0.1), (1.5, 0.2)])
            .collect(),
        style: Style::Line,
    });
    series.push(Series {
        label: "guide".into(),
        color: [200, 120, 0],
        points: vec![(0.2, 0.8), (1.0, 0.85), (1.8, 0.9)],
        style: Style::LineWithPoints,
    });
    xy_plot(
        &p,
        "Density contrast at ω̃ = 3",
        &Axis::new("N / N_monolayer", 0.0, 2.0),
        &Axis::new("contrast c", 0.0, 1.0),
        &series,
    )
    .unwrap();
    let img = check_png(&p, 1000, 700);
    assert_title_text(&img);

    // Mismatched error bars are an error.
    let bad = Series {
        label: String::new(),
        color: [0, 0, 0],
        points: vec![(0.0, 0.0)],
        style: Style::PointsWithErrors(vec![]),
    };
    let e = xy_plot(&p, "t", &a_axis(), &a_axis(), &[bad]).unwrap_err();
    assert!(matches!(e, Error::Invalid { .. }), "{e}");

    // Without labels there is no legend and the figure is 900 px wide.
    let q = dir.file("nolegend.png");
    let plain =
        Series { label: String::new(), color: [0, 0, 0], points: vec![(0.1, 0.1), (0.4, 0.3)], style: Style::Line };
    xy_plot(&q, "No legend", &a_axis(), &a_axis(), &[plain]).unwrap();
    check_png(&q, 900, 700);
}

#[test]
fn xy_panels_share_one_legend() {
    let dir = TempDir::new("xy-panels");
    let p = dir.file("traces.png");
    let panels: Vec<XyPanel> = [0.1, 0.5, 0.9]
        .iter()
        .map(|&beta| {
            let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
            let wall = |off: f64| t.iter().map(|&t| (t, off + 0.3 * (std::f64::consts::TAU * t).sin())).collect();
            let grain = t
                .iter()
                .map(|&t| {
                    (t, -0.5 + 1.4 * ((t * (1.0 + beta)).fract() * (1.0 - (t * (1.0 + beta)).fract())) * 4.0 * 0.5)
                })
                .collect();
            XyPanel {
                title: format!("β = {beta}"),
                x: Axis::new("t (T)", 0.0, 4.0),
                y: Axis::new("z (σ)", -1.4, 1.4),
                series: vec![
                    Series { label: "bottom wall".into(), color: [0, 0, 0], points: wall(-0.9), style: Style::Line },
                    Series { label: "top wall".into(), color: [120, 120, 120], points: wall(0.9), style: Style::Line },
                    Series { label: "grain".into(), color: [220, 30, 30], points: grain, style: Style::Line },
                ],
            }
        })
        .collect();
    xy_panels(&p, "Trajectories, Γ = 18.56, ζ = 2.32", &panels, 3).unwrap();
    let img = check_png(&p, 3 * 540 + 260, 52 + 440);
    assert_title_text(&img);
    assert!(xy_panels(&p, "t", &[], 2).is_err());
}

#[test]
fn heatmap_with_colour_bar_and_missing_cells() {
    let dir = TempDir::new("heat");
    let p = dir.file("contrast_map.png");
    let (nx, ny) = (9, 12);
    let values: Vec<f64> = (0..nx * ny)
        .map(|k| {
            let (ix, iy) = (k % nx, k / nx);
            if ix == 4 && iy == 11 {
                f64::NAN
            } else {
                let beta = (ix as f64 + 0.5) / nx as f64;
                let n = 0.2 + 1.6 * (iy as f64 + 0.5) / ny as f64;
                0.9 / (1.0 + (-(n - 1.1 + (beta - 0.5).abs()) * 5.0).exp())
            }
        })
        .collect();
    heatmap(
        &p,
        "Contrast c at ω̃ = 3",
        &Axis::new("β", 0.0, 1.0),
        &Axis::new("N / N_monolayer", 0.2, 1.8),
        nx,
        ny,
        &values,
        "contrast c",
        0.0,
        1.0,
    )
    .unwrap();
    let img = check_png(&p, 1000, 700);
    assert_title_text(&img);
    assert!(heatmap(&p, "t", &a_axis(), &a_axis(), 2, 2, &[0.0; 4], "c", 1.0, 0.0).is_err());
    let big = dir.file("big.png");
    let v: Vec<f64> = (0..2000 * 2000).map(|k| (k % 2000) as f64 / 2000.0).collect();
    heatmap(&big, "2000 × 2000 cells", &a_axis(), &a_axis(), 2000, 2000, &v, "c", 0.0, 1.0).unwrap();
    check_png(&big, 1000, 700);
}

/// Flagged cells get an open black ring at their centre (row 0 at the bottom) and a legend
/// entry; unflagged ones are untouched. Flagged points of a curve plot are ringed the same way.
#[test]
fn flagged_cells_and_points_are_ringed() {
    let dir = TempDir::new("flags");
    let (plain, flagged) = (dir.file("plain.png"), dir.file("flagged.png"));
    let (x, y) = (Axis::new("β", 0.0, 1.0), Axis::new("N / N_monolayer", 0.0, 1.0));
    let v = [0.5; 16];
    let mut f = [false; 16];
    f[4 + 1] = true; // column 1, row 1 from the bottom
    heatmap(&plain, "c", &x, &y, 4, 4, &v, "c", 0.0, 1.0).unwrap();
    heatmap_flagged(&flagged, "c", &x, &y, 4, 4, &v, Some((&f, "not converged")), "c", 0.0, 1.0).unwrap();
    let (a, b) = (decode_png(&plain), decode_png(&flagged));
    let c0 = a.px(a.w / 3, a.h / 2);
    let (x0, x1, y0, y1) = b.block(c0, 100, (0, b.w)).unwrap();
    let (cw, ch) = ((x1 + 1 - x0) as f64 / 4.0, (y1 + 1 - y0) as f64 / 4.0);
    let (cx, cy) = ((x0 as f64 + 1.5 * cw) as usize, (y1 as f64 + 1.0 - 1.5 * ch) as usize);
    assert!(b.dark_in(cx - 12, cx + 12, cy - 12, cy + 12) > 20, "no ring at ({cx}, {cy})");
    assert_eq!(b.px(cx, cy), c0, "the ring is open");
    // the cell above it and its mirror row are not ringed
    let up = (y1 as f64 + 1.0 - 2.5 * ch) as usize;
    assert_eq!(b.dark_in(cx - 12, cx + 12, up - 12, up + 12), 0);
    assert_eq!(a.dark_in(cx - 12, cx + 12, cy - 12, cy + 12), 0);
    // the legend names the flag (more dark text pixels below the colour bar than without it)
    assert!(b.dark_in(b.w * 3 / 4, b.w, y1, b.h) > a.dark_in(a.w * 3 / 4, a.w, y1, a.h) + 30);
    assert!(heatmap_flagged(&flagged, "c", &x, &y, 4, 4, &v, Some((&f[..3], "x")), "c", 0.0, 1.0).is_err());
    // curves: a ring around the flagged point only
    let pts = vec![(0.25, 0.5), (0.75, 0.5)];
    // (unlabelled: the only blue pixels are the two markers)
    let line = Series { label: String::new(), color: [31, 80, 200], points: pts.clone(), style: Style::Points };
    let ring = Series { label: "flagged".into(), color: [0, 0, 0], points: vec![pts[1]], style: Style::Rings };
    xy_plot(&plain, "c", &x, &y, std::slice::from_ref(&line)).unwrap();
    xy_plot(&flagged, "c", &x, &y, &[line, ring]).unwrap();
    let (a, b) = (decode_png(&plain), decode_png(&flagged));
    let blue = [31, 80, 200];
    let (_, _, by0, by1) = a.block(blue, 5, (0, a.w)).unwrap();
    let py = (by0 + by1) / 2;
    let dark = |img: &Image, x: usize| img.dark_in(x - 12, x + 12, py - 12, py + 12);
    let right = b.block(blue, 5, (a.w / 2, a.w)).map(|q| (q.0 + q.1) / 2).unwrap();
    let left = b.block(blue, 5, (0, a.w / 2)).map(|q| (q.0 + q.1) / 2).unwrap();
    assert!(left < right);
    assert!(dark(&b, right) > 20 && dark(&b, left) == 0 && dark(&a, right) == 0, "{left} {right}");
}

#[test]
fn top_view_of_the_fig5_box_is_wide_and_to_scale() {
    let dir = TempDir::new("top");
    let p = dir.file("snapshot.png");
    let (lx, ly) = (90.01, 4.65);
    // 410 grains: a dense cluster around x = 45 and a dilute gas (seeded LCG, no overlap check).
    let mut s = 12345u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut discs = Vec::new();
    for i in 0..410 {
        let (x, y) = if i < 300 { (30.0 + 30.0 * rnd(), ly * rnd()) } else { (lx * rnd(), ly * rnd()) };
        discs.push((x, y, rnd() < 0.5));
    }
    discs.push((f64::NAN, 1.0, true));
    discs.push((89.8, 0.1, false)); // crosses both seams
    top_view(&p, "β = 0.1, t = 2000 T", lx, ly, &discs).unwrap();
    let img = decode_png(&p);
    assert!(img.w >= 1800 && img.h < img.w / 5, "{} × {}", img.w, img.h);
    assert!(img.distinct_colours() > 3);
    let black = img.rgb.chunks(3).filter(|c| c == &[0, 0, 0]).count();
    assert!(black > 20_000, "black disc pixels: {black}");
    // Title band at the top left has text.
    assert!(img.dark_in(0, img.w / 3, 0, 45) > 200);

    let sq = dir.file("square.png");
    top_view(&sq, "Sawtooth scene", 40.0, 40.0, &[(20.0, 20.0, true), (0.2, 39.9, false)]).unwrap();
    let img = decode_png(&sq);
    assert!(img.w > 800 && img.h > 800 && img.w.abs_diff(img.h) < 150, "{} × {}", img.w, img.h);
    assert!(top_view(&sq, "t", 0.0, 4.0, &[]).is_err());
    // a title longer than the plot is wide widens the figure: its last column of the title
    // band holds no text (nothing clipped at the edge)
    let long = dir.file("long.png");
    let title = "A sweep's long title: N = 1732, N/N_monolayer = 1.027, t = 1000 σ/V0, c_x = 0.56 (drive.v0_wall = 1)";
    top_view(&long, title, 20.0, 20.0, &[(10.0, 10.0, true)]).unwrap();
    let img = decode_png(&long);
    let band = img.dark_in(0, img.w, 0, 45);
    assert!(band > 500 && img.dark_in(img.w - 12, img.w, 0, 45) == 0, "{} px wide, {band} dark", img.w);
    assert!(img.w > 1000, "{} px wide", img.w);
}

#[test]
fn unwritable_path_is_an_io_error_not_a_panic() {
    let p = Path::new("/nonexistent-shallowbox-dir/sub/fig.png");
    let a = a_axis();
    let e = categorical_map(p, "t", &a, &a, 1, 1, &[0], &paper_palette()).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    let panel = CatPanel { title: "p".into(), x: a.clone(), y: a.clone(), nx: 1, ny: 1, cells: vec![0] };
    assert!(matches!(categorical_panels(p, "t", &[panel], 1, &paper_palette()), Err(Error::Io { .. })));
    let s = Series { label: "s".into(), color: [0, 0, 0], points: vec![(0.1, 0.1)], style: Style::Points };
    assert!(matches!(xy_plot(p, "t", &a, &a, std::slice::from_ref(&s)), Err(Error::Io { .. })));
    let xp = XyPanel { title: "p".into(), x: a.clone(), y: a.clone(), series: vec![s] };
    assert!(matches!(xy_panels(p, "t", &[xp], 1), Err(Error::Io { .. })));
    assert!(matches!(heatmap(p, "t", &a, &a, 1, 1, &[0.5], "c", 0.0, 1.0), Err(Error::Io { .. })));
    assert!(matches!(top_view(p, "t", 10.0, 4.0, &[(1.0, 1.0, true)]), Err(Error::Io { .. })));
}

#[test]
fn init_fonts_is_idempotent() {
    // registering the fonts again (every renderer calls it) changes nothing: text still renders,
    // and a figure drawn after it has the same bytes as one drawn before
    let dir = TempDir::new("fonts-twice");
    let (first, second) = (dir.file("first.png"), dir.file("second.png"));
    init_fonts();
    top_view(&first, "Title text", 20.0, 20.0, &[(10.0, 10.0, true)]).unwrap();
    init_fonts();
    init_fonts();
    top_view(&second, "Title text", 20.0, 20.0, &[(10.0, 10.0, true)]).unwrap();
    let img = decode_png(&second);
    let title = img.dark_in(0, img.w, 0, 45);
    assert!(title > 100, "{title} dark pixels in the title band");
    assert_eq!(std::fs::read(&first).unwrap(), std::fs::read(&second).unwrap());
}

/// A dense cloud on a grid of x values a little coarser than the pixels (a bifurcation diagram's
/// parameter axis at ~1.4 px per value) leaves no pixel column white inside it; on a grid of
/// ~5 px per value the columns stay apart.
#[test]
fn dense_clouds_on_a_parameter_grid_have_no_white_columns() {
    let dir = TempDir::new("xy-columns");
    let c = [30, 60, 220];
    let columns = |nx: usize, name: &str| {
        // nx values of x in [0.1, 0.9], each with 800 values of y filling [0.3, 0.7]
        let pts: Vec<(f64, f64)> = (0..nx)
            .flat_map(|i| (0..800).map(move |k| (0.1 + 0.8 * i as f64 / (nx - 1) as f64, 0.3 + 0.4 * k as f64 / 799.0)))
            .collect();
        assert!(pts.len() > 100_000, "single pixels, not blocks");
        let series = [Series { label: "cloud".into(), color: c, points: pts, style: Style::Points }];
        let p = dir.file(name);
        xy_plot(&p, "cloud", &Axis::new("A (σ)", 0.0, 1.0), &Axis::new("v (√(gσ))", 0.0, 1.0), &series).unwrap();
        let img = check_png(&p, 1000, 700);
        // the cloud's columns, read along the middle of its band (y = 0.5)
        let (x0, x1, y0, y1) = img.block(c, 50, (0, img.w)).expect("the cloud");
        let y = (y0 + y1) / 2;
        let filled: Vec<bool> = (x0..=x1).map(|x| img.px(x, y) == c).collect();
        (filled.len() as f64 / nx as f64, filled.iter().filter(|&&f| !f).count(), filled.len())
    };
    let (step, white, _) = columns(560, "fine.png");
    assert!(step > 1.0 && step < 2.0, "{step} px per value");
    assert_eq!(white, 0, "white columns in a cloud at {step:.2} px per value");
    let (step, white, n) = columns(150, "coarse.png");
    assert!(step > 4.0, "{step} px per value");
    assert!(white > n / 2, "{white} of {n} columns white at {step:.2} px per value");
}
