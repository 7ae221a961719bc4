//! Earliest contact of a gap that is quadratic in time, without cancellation.
use crate::wall::Side;

/// Smallest s ∈ (0, s_max] at which the gap g(s) = g0 + v s + a s²/2 closes while approaching or
/// grazing, starting from a gap g0 ≥ 0 (a negative g0 from round-off counts as 0).
///
/// A closed gap that is already approaching (g0 ≤ 0, v < 0) returns `Some(0.0)`; a gap that is
/// closed and leaving (g0 = 0, v > 0) skips the root at s = 0: the contact just left never counts.
// Roots of a s²/2 + v s + g0 with q = −(v + sgn(v)√D)/2 (Numerical Recipes §5.6):
// for v < 0 the first positive root is 2g0/(√D − v); for v ≥ 0 and a < 0 it is −(v + √D)/a.
#[inline]
pub fn first_contact(g0: f64, v: f64, a: f64, s_max: f64) -> Option<f64> {
    let g0 = if g0 > 0.0 { g0 } else { 0.0 };
    if v < 0.0 {
        if g0 == 0.0 {
            return Some(0.0);
        }
        let disc = v * v - 2.0 * a * g0;
        if disc < 0.0 {
            return None;
        }
        let s = 2.0 * g0 / (disc.sqrt() - v);
        return if s <= s_max { Some(s) } else { None };
    }
    if a < 0.0 {
        let disc = v * v - 2.0 * a * g0;
        let s = -(v + disc.sqrt()) / a;
        return if s <= s_max { Some(s) } else { None };
    }
    None
}

/// First contact within s_max of a centre at wall-frame height `y` ∈ [−d, d] with velocity `u` and
/// constant acceleration `a` with either wall (gaps y + d and d − y), and that wall. A wall the
/// grain moves away from while accelerated away from it is out of reach: pruned without a root.
#[inline]
pub fn first_wall_contact(y: f64, u: f64, a: f64, d: f64, s_max: f64) -> Option<(f64, Side)> {
    // the displacement at s_max, shared by both gaps
    let dy = s_max * (u + 0.5 * a * s_max);
    let bottom = if (u < 0.0 || a < 0.0) && !open_to_end(y + d + dy, u, a, s_max) {
        first_contact(y + d, u, a, s_max)
    } else {
        None
    };
    let top = if (u > 0.0 || a > 0.0) && !open_to_end(d - y - dy, -u, -a, s_max) {
        first_contact(d - y, -u, -a, s_max)
    } else {
        None
    };
    earliest(bottom, top)
}

/// Whether a gap ≥ 0 at the window's start, with slope `v`, curvature `a` and value `g_end` at
/// the window's end `s_max`, has no root before that end: open there and either concave or still
/// closing (monotone on the window). Then no square root is taken.
#[inline(always)]
fn open_to_end(g_end: f64, v: f64, a: f64, s_max: f64) -> bool {
    g_end > 0.0 && (a <= 0.0 || v + a * s_max <= 0.0)
}

/// The earlier of a bottom and a top contact time (bottom on a tie), with its wall.
#[inline]
pub fn earliest(bottom: Option<f64>, top: Option<f64>) -> Option<(f64, Side)> {
    match (bottom, top) {
        (Some(b), Some(t)) => Some(if t < b { (t, Side::Top) } else { (b, Side::Bottom) }),
        (Some(b), None) => Some((b, Side::Bottom)),
        (None, Some(t)) => Some((t, Side::Top)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_roots() {
        // falling from 1 with v = 0, a = -2: s = 1
        assert!((first_contact(1.0, 0.0, -2.0, 10.0).unwrap() - 1.0).abs() < 1e-15);
        // constant approach
        assert!((first_contact(1.0, -0.5, 0.0, 10.0).unwrap() - 2.0).abs() < 1e-15);
        // accelerating away, moving away: never
        assert_eq!(first_contact(1.0, 1.0, 1.0, 1e9), None);
        // just left (g0 = 0, v > 0), pulled back: the later root only
        assert!((first_contact(0.0, 1.0, -2.0, 10.0).unwrap() - 1.0).abs() < 1e-15);
        // window too short
        assert_eq!(first_contact(1.0, 0.0, -2.0, 0.999), None);
    }

    #[test]
    fn leading_coefficient_tiny_and_cancellation() {
        // a = 1e-20: the root is −g0/v to full precision, not lost to cancellation
        let s = first_contact(1.0, -1e-3, 1e-20, 1e9).unwrap();
        assert!((s - 1e3).abs() < 1e-9, "{s}");
        // tiny gap, fast approach: relative precision kept
        let s = first_contact(1e-14, -10.0, -1.0, 1.0).unwrap();
        assert!((s / 1e-15 - 1.0).abs() < 1e-12, "{s}");
    }

    /// The wall contact with its square-root-free exits agrees with the earliest root of both
    /// gaps taken unpruned, over random states, windows (an infinite one included) and grains
    /// on a wall; only a root within round-off of the window's end may fall on either side.
    #[test]
    fn wall_contact_exits_agree_with_both_roots() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut r = || rng.random::<f64>();
        let d = 0.4;
        let (mut hits, mut edge) = (0, 0);
        for k in 0..200_000 {
            let y = match k % 10 {
                0 => -d,
                1 => d,
                _ => (2.0 * r() - 1.0) * d,
            };
            let (u, a) = (6.0 * r() - 3.0, 40.0 * r() - 20.0);
            let s_max = if k % 50 == 0 { f64::INFINITY } else { 2.0 * r() };
            let reference = earliest(first_contact(y + d, u, a, s_max), first_contact(d - y, -u, -a, s_max));
            let got = first_wall_contact(y, u, a, d, s_max);
            if got != reference {
                // the only admissible difference: a root at the window's end up to round-off
                let s = reference.or(got).unwrap().0;
                assert!(
                    (s - s_max).abs() <= 1e-12 * s_max,
                    "y {y} u {u} a {a} s_max {s_max}: {got:?} vs {reference:?}"
                );
                edge += 1;
            }
            hits += got.is_some() as usize;
        }
        assert!(hits > 50_000 && edge <= 2, "{hits} hits, {edge} at the window's end");
    }

    /// A closed gap at rest is a contact only if it is pushed shut: a grain touching a wall with
    /// zero relative velocity while its acceleration points away (a grain at the top of its
    /// flight against the lid, pulled off by gravity; one released from a wall) is leaving, and
    /// the contact it leaves never counts; pressed into the wall it is in contact at once.
    #[test]
    fn a_closed_gap_at_rest_counts_only_when_pressed() {
        assert_eq!(first_contact(0.0, 0.0, 1.0, 10.0), None);
        assert_eq!(first_contact(0.0, 0.0, 1.0, f64::INFINITY), None);
        assert_eq!(first_contact(0.0, 0.0, -1.0, 10.0), Some(0.0));
        // from rest a finite gap closes only when accelerated shut, after √(2g₀/|a|)
        assert_eq!(first_contact(0.5, 0.0, 1.0, 10.0), None);
        let s = first_contact(0.5, 0.0, -4.0, 10.0).unwrap();
        assert!((s - 0.5).abs() < 1e-15, "{s}");
    }

    #[test]
    fn grazing_hit_and_miss() {
        // convex gap, minimum value g0 - v²/(2a) = ±1e-9
        let v: f64 = -1.0;
        let a = 1.0;
        let tang = v * v / (2.0 * a);
        assert!(first_contact(tang - 1e-9, v, a, 10.0).is_some());
        assert!(first_contact(tang + 1e-9, v, a, 10.0).is_none());
    }
}
