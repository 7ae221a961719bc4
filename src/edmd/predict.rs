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

/// [`linear`] without data-dependent branches: the delay, or +∞ for no contact. (Whether a
/// pair approaches is a coin flip for the branch predictor; selects beat jumps here.)
#[inline(always)]
pub fn linear_or_inf(dr: [f64; 3], dv: [f64; 3]) -> f64 {
    let b = dr[0] * dv[0] + dr[1] * dv[1] + dr[2] * dv[2];
    let c = dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] - 1.0;
    let a = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
    let disc = b * b - a * c;
    let root = c / (disc.max(0.0).sqrt() - b);
    let s = if c <= 0.0 { 0.0 } else { root };
    let hit = (b < 0.0) & ((disc > 0.0) | (c <= 0.0));
    if hit {
        s
    } else {
        f64::INFINITY
    }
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

const MAX_STEPS: usize = 1000;

/// Contact time of a free grain F with a grain R riding a wall.
///
/// At s = 0 (phase `tau0` of the wall's period): horizontal separation `dh` (F − R), relative
/// horizontal velocity `dvh`; F's lab height `zf` and vertical velocity `vf` under gravity `g`;
/// R's centre sits at `yr` in the wall frame. `m_z[k]` bounds |g + Aα″| on the solver's piece
/// k, `d` is the half-gap. Searches s ∈ [0, window].
// f(s) = |dh + dvh s|² + Δz(s)² − 1, Δz = zf + vf s − gs²/2 − yr − Aα(τ0 + s).
// On piece k, f″ ≥ 2|dvh|² − 2|Δz| m_z[k] ≥ 2|dvh|² − 4 d m_z[k] =: −M, so
// f(s+δ) ≥ f + f′δ − Mδ²/2 and stepping to the first root of that bound (or to the piece's
// end, whichever is first) never passes the first root of f.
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
    m_z: &[f64],
    d: f64,
    window: f64,
) -> Search {
    let period = s.period();
    let np = s.n_pieces();
    let h2 = 2.0 * (dvh[0] * dvh[0] + dvh[1] * dvh[1]);
    let eval = |t: f64| -> (f64, f64) {
        let mut tau = tau0 + t;
        if period.is_finite() && tau >= period {
            tau -= period * crate::math::round::floor(tau / period);
        }
        let hx = dh[0] + dvh[0] * t;
        let hy = dh[1] + dvh[1] * t;
        let dz = zf + t * (vf - 0.5 * g * t) - yr - s.wall_offset(tau);
        let dzp = vf - g * t - s.wall_velocity(tau);
        (hx * hx + hy * hy + dz * dz - 1.0, 2.0 * (hx * dvh[0] + hy * dvh[1] + dz * dzp))
    };
    let undecided = |s: f64, f: f64| undecided_at(tau0, s, f);
    let mut t = 0.0;
    let (mut f, mut fp) = eval(0.0);
    // touching and not separating (at zero normal speed the bound below cannot move on): a
    // contact now, which the collision rules resolve (a graze, or a pressed contact)
    if f <= 0.0 && fp <= 0.0 {
        return Search::Contact(0.0);
    }
    let mut k = s.piece_of(tau0);
    let mut seg_end = s.piece_start(k + 1) - tau0;
    for _ in 0..MAX_STEPS {
        let big_m = (4.0 * d * m_z[k] - h2).max(0.0);
        let fc = f.max(0.0);
        let delta = if fp < 0.0 {
            2.0 * fc / ((fp * fp + 2.0 * big_m * fc).sqrt() - fp)
        } else if big_m > 0.0 {
            (fp + (fp * fp + 2.0 * big_m * fc).sqrt()) / big_m
        } else {
            f64::INFINITY // convex and not approaching on this piece
        };
        let tn = t + delta;
        if tn >= seg_end {
            // no contact on the rest of this piece
            if seg_end > window {
                return Search::None;
            }
            t = seg_end;
            k = (k + 1) % np;
            seg_end = t + (s.piece_start(k + 1) - s.piece_start(k));
            (f, fp) = eval(t);
            if f <= 0.0 && fp < 0.0 {
                return Search::Contact(t);
            }
            continue;
        }
        if tn > window {
            return Search::None;
        }
        if !(tn > t) {
            return if fp < 0.0 { Search::Contact(t) } else { undecided(t, f) };
        }
        t = tn;
        (f, fp) = eval(t);
        if (f <= 0.0 && fp <= 0.0) || (fp < 0.0 && f < 1e-13) {
            return Search::Contact(t);
        }
    }
    undecided(t, f)
}

/// A free–riding search that stopped at s without deciding, with the pair at f = |Δr|² − 1
/// there: a re-check from s, or, where the clock cannot tell s from the start (τ₀ + s = τ₀:
/// the re-check would come at this very instant, and the same search stop there again) and
/// the pair touches (f < 10⁻¹³, as a contact found approaching), a contact at s, which the
/// collision rules resolve at its zero normal speed (a graze, the valve, or an enduring
/// contact). Without that a grain touching a rider at a normal speed of 3.5·10⁻¹⁶, pressed
/// back onto it by a field of 100 g, was re-checked at one instant for ever.
fn undecided_at(tau0: f64, s: f64, f: f64) -> Search {
    if tau0 + s == tau0 && f < 1e-13 {
        Search::Contact(s)
    } else {
        Search::Recheck(s)
    }
}

/// Bounds on |y″| = |g + Aα″| on each piece of the solver: y″ is affine in cos ωτ (sine) or
/// constant (parabolic, sawtooth) on a piece, so its extremes sit at the piece's ends or at
/// τ = 0, T/2.
pub fn piece_accel_bounds<S: Solver>(s: &S) -> Vec<f64> {
    let p = s.period();
    (0..s.n_pieces())
        .map(|k| {
            let (a, b) = (s.piece_start(k), s.piece_start(k + 1));
            let mut m = s.rel_accel(k, a).abs();
            if b.is_finite() {
                // the end, approached from inside the piece
                let e = b - (b - a) * 1e-12;
                m = m.max(s.rel_accel(k, e).abs()).max(s.rel_accel(k, b).abs());
            }
            if p.is_finite() {
                for x in [0.0, 0.5 * p] {
                    if x >= a && x <= b {
                        m = m.max(s.rel_accel(k, x).abs());
                    }
                }
            }
            m * (1.0 + 1e-9) + 1e-12
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impact::{Column, SineSolver};
    use crate::wall::Sine;

    /// A free grain touching a floor rider (|Δr|² − 1 = −2·10⁻¹⁵) in a dense layer under the sine
    /// drive at Γ = 100 (amplitude 44σ, the floor near its lowest, pressing at up to 101 g):
    /// the bound's steps shrink below the clock's resolution at τ₀ = 2.125 and the search stops
    /// undecided at 1.7·10⁻¹⁶, which τ₀ does not resolve. Taken as a re-check, it came at the
    /// same instant and stopped there again (with the same states, for ever: a stall at
    /// 1.61 T); it is a contact there, for the collision rules.
    #[test]
    fn an_undecided_search_the_clock_cannot_resolve_is_a_contact() {
        let col = Column::new(1.95, 1.0);
        let s = SineSolver::new(Sine { amp: 100.0 / 2.25, omega: 1.5 }, col);
        let m_z = piece_accel_bounds(&s);
        let (d, tau0) = (col.d, 2.125053483939469);
        let (dh, dvh) = ([0.7603733579609735, 0.08306591151359743], [0.01119337838646925, -0.05100473821783294]);
        let (zf, vf) = (-4.422830343369317e1, 3.0581219510896234);
        let got = free_riding(&s, dh, dvh, zf, vf, 1.0, -d, tau0, &m_z, d, 0.11321417584906124);
        match got {
            Search::Contact(t) => assert!(t > 0.0 && tau0 + t == tau0, "{t:e}"),
            other => panic!("{other:?}"),
        }
        // the same pair 10⁻³σ further apart: still undecided at first, but at a delay the
        // clock resolves, a re-check (or a contact found) there
        let far = [dh[0] * (1.0 + 1e-3), dh[1] * (1.0 + 1e-3)];
        let got = free_riding(&s, far, dvh, zf, vf, 1.0, -d, tau0, &m_z, d, 0.11321417584906124);
        assert!(!matches!(got, Search::Contact(t) | Search::Recheck(t) if tau0 + t == tau0), "{got:?}");
    }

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
