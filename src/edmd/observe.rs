//! Observables: energies, the strip area-density profile along x and its contrast (MODEL.md).
use std::f64::consts::PI;

/// Energies per grain (units mgσ): horizontal and vertical translational, rotational.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energies {
    pub horizontal: f64,
    pub vertical: f64,
    pub rotational: f64,
}

/// Per-grain kinetic energies from lab velocities and spins (m = 1, I = 1/10).
pub fn energies(v: &[[f64; 3]], w: &[[f64; 3]]) -> Energies {
    let n = v.len().max(1) as f64;
    let mut e = Energies::default();
    for (a, b) in v.iter().zip(w) {
        e.horizontal += 0.5 * (a[0] * a[0] + a[1] * a[1]);
        e.vertical += 0.5 * a[2] * a[2];
        e.rotational += 0.05 * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    }
    e.horizontal /= n;
    e.vertical /= n;
    e.rotational /= n;
    e
}

/// Area of the disc of radius ½ centred at 0 lying at x < u.
#[inline]
fn left_area(u: f64) -> f64 {
    let r = 0.5;
    let u = u.clamp(-r, r);
    r * r * (0.5 * PI + (u / r).asin()) + u * (r * r - u * u).max(0.0).sqrt()
}

/// Number of strips for width `w` in a box of length `lx`: round(lx / w), at least 1.
pub fn n_strips(lx: f64, w: f64) -> usize {
    ((lx / w).round() as usize).max(1)
}

/// Area density of each of `ns` equal strips along x (periodic, length `lx`, depth `ly`): the
/// projected discs' area inside each strip (split exactly among the strips a disc overlaps)
/// divided by the strip's area.
pub fn strip_profile(xs: &[f64], lx: f64, ly: f64, ns: usize) -> Vec<f64> {
    let w = lx / ns as f64;
    let mut a = vec![0.0; ns];
    for &x in xs {
        let k0 = ((x - 0.5) / w).floor() as i64;
        let k1 = ((x + 0.5) / w).floor() as i64;
        for k in k0..=k1 {
            let lo = k as f64 * w - x;
            let hi = lo + w;
            let part = left_area(hi) - left_area(lo);
            a[k.rem_euclid(ns as i64) as usize] += part;
        }
    }
    for v in &mut a {
        *v /= w * ly;
    }
    a
}

/// Contrast c = (n_max − n_min)/(n_max + n_min) of a profile (0 for an empty box); undefined
/// (NaN) for fewer than two strips, where there is nothing to contrast.
pub fn contrast(p: &[f64]) -> f64 {
    if p.len() < 2 {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in p {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi + lo > 0.0 {
        (hi - lo) / (hi + lo)
    } else {
        0.0
    }
}

/// Strip widths (σ) whose contrast every sample also records: the paper's 1σ, 2σ, the narrow
/// box's depth 4.65σ, and 9σ (ten strips in the 90σ box).
pub const STRIP_WIDTHS: [f64; 4] = [1.0, 2.0, 4.65, 9.0];

/// Column names of the [`STRIP_WIDTHS`] contrasts.
pub const STRIP_WIDTH_NAMES: [&str; 4] = ["c_w1", "c_w2", "c_w4.65", "c_w9"];

/// Contrast of the strip profile along x for each of [`STRIP_WIDTHS`] (round(lx/w) strips):
/// undefined (NaN) for a width that fits fewer than two strips in the box.
pub fn contrasts_by_width(xs: &[f64], lx: f64, ly: f64) -> [f64; 4] {
    STRIP_WIDTHS.map(|w| contrast(&strip_profile(xs, lx, ly, n_strips(lx, w))))
}

/// First Fourier mode of the density along x, squared and relative to the mean density: for
/// centres x_j, with k₁ = 2π/lx, the unbiased estimate (|Σ e^{ik₁x_j}|² − N)/(N(N − 1)) of
/// |⟨e^{ik₁x}⟩|². Its mean is 0 for N independent uniform positions at any N (the counting
/// noise that raises the strip contrast at small N is removed exactly), and
/// (sin πf/(πf))² for all grains spread evenly over a fraction f of the box. Undefined (NaN)
/// for fewer than two grains.
pub fn mode1_sq(xs: &[f64], lx: f64) -> f64 {
    let n = xs.len();
    if n < 2 {
        return f64::NAN;
    }
    let k = 2.0 * PI / lx;
    let (mut c, mut s) = (0.0, 0.0);
    for &x in xs {
        let (sn, cs) = (k * x).sin_cos();
        c += cs;
        s += sn;
    }
    let nf = n as f64;
    (c * c + s * s - nf) / (nf * (nf - 1.0))
}

/// The amplitude a₁ = √max(0, m) from a mean m of [`mode1_sq`] with standard error `se`, and
/// its standard error (se / 2a₁, or √se where a₁ = 0); both undefined (NaN) where m is.
pub fn mode1_amplitude(m: f64, se: f64) -> (f64, f64) {
    if !m.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    let a = m.max(0.0).sqrt();
    if a > 0.0 {
        (a, se / (2.0 * a))
    } else {
        (0.0, se.max(0.0).sqrt())
    }
}

/// Mean contrast (strips of width `w`) of `samples` uniformly random non-overlapping placements
/// of `n` grains in the box (the EDMD's own random start, seeds 0, 1, …; centres in [−d, d]),
/// with its standard error: the contrast a structureless state of the same N reads, from
/// counting noise alone.
pub fn random_contrast(n: usize, lx: f64, ly: f64, d: f64, w: f64, samples: u64) -> crate::error::Result<(f64, f64)> {
    let ns = n_strips(lx, w);
    let (mut sum, mut sq) = (0.0, 0.0);
    let mut xs = Vec::with_capacity(n);
    for seed in 0..samples {
        let r = super::init::place(n, lx, ly, d, 0.0, 0x5EED_0000 + seed)?;
        xs.clear();
        xs.extend(r.iter().map(|p| p[0]));
        let c = contrast(&strip_profile(&xs, lx, ly, ns));
        sum += c;
        sq += c * c;
    }
    let m = samples.max(1) as f64;
    let mean = sum / m;
    let se = if samples > 1 { ((sq / m - mean * mean).max(0.0) / (m - 1.0)).sqrt() } else { f64::NAN };
    Ok((mean, se))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn disc_area_is_split_exactly() {
        let xs = [0.1, 3.3, 7.95, 9.99];
        for ns in [1, 3, 10, 37] {
            let p = strip_profile(&xs, 10.0, 2.0, ns);
            let total: f64 = p.iter().sum::<f64>() * (10.0 / ns as f64) * 2.0;
            assert!((total - 4.0 * PI / 4.0).abs() < 1e-12, "ns {ns}: {total}");
        }
        // a disc centred in a strip of width 1 puts all its area there
        let p = strip_profile(&[2.5], 10.0, 1.0, 10);
        assert!((p[2] - PI / 4.0).abs() < 1e-15);
        assert_eq!(contrast(&[1.0, 1.0]), 0.0);
        assert!((contrast(&[3.0, 1.0]) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn the_first_mode_is_zero_for_noise_and_a_sinc_for_a_slab() {
        use rand::{RngExt, SeedableRng};
        // independent uniform positions: mean 0 at every N (the strip contrast is not)
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        for n in [20usize, 400] {
            let m = 4000;
            let mut sum = 0.0;
            let mut sq = 0.0;
            for _ in 0..m {
                let xs: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * 90.0).collect();
                let v = mode1_sq(&xs, 90.0);
                sum += v;
                sq += v * v;
            }
            let mean = sum / m as f64;
            let se = ((sq / m as f64 - mean * mean) / m as f64).sqrt();
            assert!(mean.abs() < 4.0 * se, "N = {n}: mean {mean} ± {se}");
        }
        // N evenly spaced over a fraction f of the box: |Σe^{ikx}|/N → sin(πf)/(πf) for large N
        for f in [0.25, 0.5, 1.0 / 3.0] {
            let n = 20000;
            let xs: Vec<f64> = (0..n).map(|j| 10.0 + f * 90.0 * (j as f64 + 0.5) / n as f64).collect();
            let want = ((PI * f).sin() / (PI * f)).powi(2);
            let got = mode1_sq(&xs, 90.0);
            // the estimator's −1/(N−1) bias correction and the discrete sum: O(1/N)
            assert!((got - want).abs() < 1e-4, "f = {f}: {got} against {want}");
        }
        let (a, se) = mode1_amplitude(0.25, 0.01);
        assert!((a - 0.5).abs() < 1e-15 && (se - 0.01).abs() < 1e-15);
        assert_eq!(mode1_amplitude(-0.01, 0.0004), (0.0, 0.02));
    }

    /// Where a measure has nothing to measure it is undefined, not 0: a contrast over one strip
    /// (a width that fits once in the box), the first mode of one grain and its amplitude.
    #[test]
    fn measures_without_a_meaning_are_undefined() {
        assert!(contrast(&[0.7]).is_nan());
        assert_eq!(contrast(&[0.0, 0.0]), 0.0);
        // a 10σ box: 1σ, 2σ and 4.65σ strips fit (10, 5 and 2 of them), 9σ only once
        let c = contrasts_by_width(&[1.0, 2.5, 6.0], 10.0, 4.65);
        assert!(c[..3].iter().all(|v| v.is_finite() && *v > 0.0), "{c:?}");
        assert!(c[3].is_nan(), "{c:?}");
        assert!(mode1_sq(&[3.0], 90.0).is_nan() && mode1_sq(&[], 90.0).is_nan());
        assert!(mode1_sq(&[3.0, 48.0], 90.0).is_finite());
        let (a, se) = mode1_amplitude(f64::NAN, f64::NAN);
        assert!(a.is_nan() && se.is_nan());
    }

    /// Kinetic energies per grain of unit mass and moment of inertia I = mσ²/10: ½(v_x² + v_y²)
    /// horizontal, ½v_z² vertical, ½Iω² = ω²/20 rotational, averaged over the grains.
    #[test]
    fn energies_are_half_m_v_squared_and_half_i_omega_squared() {
        let v = [[3.0, 4.0, -2.0], [0.0, -1.0, 6.0]];
        let w = [[0.0, 0.0, 10.0], [2.0, -2.0, 1.0]];
        let e = energies(&v, &w);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-14;
        assert!(close(e.horizontal, 0.5 * (0.5 * 25.0 + 0.5 * 1.0)), "{e:?}");
        assert!(close(e.vertical, 0.5 * (0.5 * 4.0 + 0.5 * 36.0)), "{e:?}");
        assert!(close(e.rotational, 0.5 * (0.5 * 0.1 * 100.0 + 0.5 * 0.1 * 9.0)), "{e:?}");
    }

    /// A disc cut by a strip boundary puts a circular segment on the far side: with the chord at
    /// distance r/2 from the centre (r = σ/2) the segment subtends 120° and has area
    /// r²(π/3 − √3/4), at distance r/√2 it subtends 90° and has area r²(π/4 − 1/2) (sector minus
    /// triangle); the rest of the disc stays in the centre's strip, across the periodic end too.
    #[test]
    fn a_disc_cut_by_a_strip_boundary_splits_into_circular_segments() {
        let r: f64 = 0.5;
        let (lx, ly) = (10.0, 2.0);
        let seg120 = r * r * (PI / 3.0 - 3f64.sqrt() / 4.0);
        let seg90 = r * r * (PI / 4.0 - 0.5);
        let disc = PI * r * r;
        for (x, left, right, seg) in [
            (3.0 + 0.5 * r, 2, 3, seg120),
            (3.0 + r / 2f64.sqrt(), 2, 3, seg90),
            (7.0 - 0.5 * r, 7, 6, seg120),
            (0.5 * r, 9, 0, seg120),
            (lx - r / 2f64.sqrt(), 0, 9, seg90),
        ] {
            let p = strip_profile(&[x], lx, ly, 10);
            let area = |k: usize| p[k] * 1.0 * ly;
            assert!((area(left) - seg).abs() < 1e-15, "x = {x}: {} vs {seg}", area(left));
            assert!((area(right) - (disc - seg)).abs() < 1e-15, "x = {x}: {}", area(right));
        }
    }

    /// The unbiased first-mode estimate is exact for two configurations: all grains at one
    /// point (density fully concentrated, |⟨e^{ik₁x}⟩|² = 1) at any N, and two grains half a
    /// box apart (the pair term cos(k₁ lx/2) = −1).
    #[test]
    fn the_first_mode_of_a_point_cluster_is_one() {
        for n in [2usize, 3, 10, 410] {
            let xs = vec![17.3; n];
            let m = mode1_sq(&xs, 90.0);
            assert!((m - 1.0).abs() < 1e-12, "N = {n}: {m}");
        }
        let m = mode1_sq(&[10.0, 55.0], 90.0);
        assert!((m + 1.0).abs() < 1e-12, "{m}");
    }

    /// The standard error of the mean random contrast is the sample standard deviation over
    /// √samples: for two samples c₁, c₂ it is |c₁ − c₂|/2, i.e. |mean of two − c₁| (the first
    /// sample alone is the one-sample mean).
    #[test]
    fn random_contrast_standard_error_of_two_samples() {
        let (c1, se1) = random_contrast(100, 30.0, 4.65, 0.4, 1.0, 1).unwrap();
        assert!(se1.is_nan());
        let (mean2, se2) = random_contrast(100, 30.0, 4.65, 0.4, 1.0, 2).unwrap();
        assert!(mean2 != c1);
        assert!((se2 - (mean2 - c1).abs()).abs() < 1e-12, "{se2} vs {}", (mean2 - c1).abs());
    }

    #[test]
    fn random_placements_read_a_contrast_that_falls_with_n() {
        // counting noise: for N independent discs a 1σ strip of the 90σ × 4.65σ box holds
        // ~N/90 of them, so c falls roughly as 1/√N; hard cores make counts more regular still
        let t = std::time::Instant::now();
        let (c200, se200) = random_contrast(200, 90.0, 4.65, 0.4, 1.0, 100).unwrap();
        let (c400, se400) = random_contrast(400, 90.0, 4.65, 0.4, 1.0, 100).unwrap();
        eprintln!("c_rand: N = 200 {c200:.3} ± {se200:.3}, N = 400 {c400:.3} ± {se400:.3} ({:?})", t.elapsed());
        assert!(c200 > c400 + 10.0 * (se200 + se400), "{c200} {c400}");
        // independent positions at N = 400 would give about 0.83: exclusion lowers it
        assert!(c400 > 0.1 && c400 < 0.6 && c200 < 1.0);
    }
}
