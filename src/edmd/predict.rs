//! Pair collision times. Between events two free grains move on parabolas with the same
//! gravity, so their separation is linear in time and the contact time is a quadratic root.
//! A grain riding a wall follows the wall instead; a free–riding pair is found by a
//! conservative search that cannot step past the first contact.
use crate::impact::Solver;

/// First s ≥ 0 with |dr + dv s| = 1 while approaching (dr·dv < 0); `Some(0)` if already
/// touching or overlapping (by round-off) and approaching.
// a s² + 2b s + c = 0 with the root c/(−b + √(b² − ac)) (no cancellation for b < 0).
#[inline(always)]
pub fn linear(dr: [f64; 3], dv: [f64; 3]) -> Option<f64> {
    let b = dr[0] * dv[0] + dr[1] * dv[1] + dr[2] * dv[2];
    if b >= 0.0 {
        return None;
    }
    let c = dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] - 1.0;
    if c <= 0.0 {
        return Some(0.0);
    }
    let a = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return None;
    }
    Some(c / (disc.sqrt() - b))
}

/// Outcome of the free–riding search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Search {
    Contact(f64),
    /// No contact before the window's end.
    None,
    /// The search stopped at s without deciding (near-grazing): look again from there.
    Recheck(f64),
}

const MAX_STEPS: usize = 100;

/// Contact time of a free grain F with a grain R riding a wall.
///
/// At s = 0 (instant `tau0` of the wall's period `period`): horizontal separation `dh`
/// (F − R), relative horizontal velocity `dvh`; F's lab height `zf` and vertical velocity `vf`
/// under gravity `g`; R's centre sits at `yr` in the wall frame. `m_z` bounds |g + Aα″|, `d`
/// the half-gap. Searches s ∈ [0, window].
// f(s) = |dh + dvh s|² + Δz(s)² − 1, Δz = zf + vf s − gs²/2 − yr − Aα(τ0 + s).
// f″ ≥ 2|dvh|² − 2|Δz| m_z ≥ 2|dvh|² − 4 d m_z =: −M, so f(s+δ) ≥ f + f′δ − Mδ²/2 and
// stepping to the first root of that bound never passes the first root of f.
#[allow(clippy::too_many_arguments)]
pub fn free_riding<S: Solver>(
    s: &S,
    dh: [f64; 2],
    dvh: [f64; 2],
    zf: f64,
    vf: f64,
    g: f64,
    yr: f64,
    tau0: f64,
    period: f64,
    m_z: f64,
    d: f64,
    window: f64,
) -> Search {
    let big_m = (4.0 * d * m_z - 2.0 * (dvh[0] * dvh[0] + dvh[1] * dvh[1])).max(0.0);
    let eval = |t: f64| -> (f64, f64) {
        let mut tau = tau0 + t;
        if period.is_finite() && tau >= period {
            tau -= period * (tau / period).floor();
        }
        let hx = dh[0] + dvh[0] * t;
        let hy = dh[1] + dvh[1] * t;
        let dz = zf + t * (vf - 0.5 * g * t) - yr - s.wall_offset(tau);
        let dzp = vf - g * t - s.wall_velocity(tau);
        (
            hx * hx + hy * hy + dz * dz - 1.0,
            2.0 * (hx * dvh[0] + hy * dvh[1] + dz * dzp),
        )
    };
    let mut t = 0.0;
    let (mut f, mut fp) = eval(0.0);
    if f <= 0.0 && fp < 0.0 {
        return Search::Contact(0.0);
    }
    for _ in 0..MAX_STEPS {
        let fc = f.max(0.0);
        let delta = if fp < 0.0 {
            2.0 * fc / ((fp * fp + 2.0 * big_m * fc).sqrt() - fp)
        } else if big_m > 0.0 {
            (fp + (fp * fp + 2.0 * big_m * fc).sqrt()) / big_m
        } else {
            return Search::None; // convex and not approaching
        };
        let tn = t + delta;
        if tn > window {
            return Search::None;
        }
        if !(tn > t) {
            return if fp < 0.0 {
                Search::Contact(t)
            } else {
                Search::Recheck(t)
            };
        }
        t = tn;
        (f, fp) = eval(t);
        if f <= 0.0 {
            return Search::Contact(t);
        }
        if fp < 0.0 && f < 1e-13 {
            return Search::Contact(t);
        }
    }
    Search::Recheck(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn head_on_and_miss() {
        let s = linear([2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]).unwrap();
        assert!((s - 1.0).abs() < 1e-15);
        assert_eq!(linear([2.0, 0.0, 0.0], [1.0, 0.0, 0.0]), None);
        assert_eq!(linear([2.0, 1.5, 0.0], [-1.0, 0.0, 0.0]), None);
        // overlapping by round-off and approaching: now
        assert_eq!(linear([1.0 - 1e-16, 0.0, 0.0], [-1.0, 0.0, 0.0]), Some(0.0));
    }
}
