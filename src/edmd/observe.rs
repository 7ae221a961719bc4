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

/// Contrast c = (n_max − n_min)/(n_max + n_min) of a profile (0 for an empty one).
pub fn contrast(p: &[f64]) -> f64 {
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
}
