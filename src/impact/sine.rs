//! Impacts under the sine drive α = cos ωτ.
//!
//! Guarantee (why no root is skipped): y″(s) = −g + Aω² cos ω(τ₀+s) changes sign only at the
//! inflection phases cos ωτ = g/(Aω²), which are the piece boundaries. On a piece the bottom gap
//! y + d and the top gap d − y are one convex and one concave. A concave gap that is ≥ 0 at the
//! piece start has a root in the piece iff it is ≤ 0 at the piece end, and Newton's method started
//! at the right end decreases monotonically onto the first root (the tangent lies above the gap).
//! A convex gap's tangent at any point lies below the gap on the whole piece, so Newton from the
//! left increases monotonically onto the first root, and stops with "no root" as soon as the
//! tangent's zero lies beyond the window or the slope turns non-negative. Iterations stop when
//! the monotone sequence stops moving, i.e. at full double precision. The contact just left is
//! never returned: a convex gap leaving its wall has slope > 0; a concave one is entered from
//! the right, where only the later root is met.
use super::quadratic::first_contact;
use super::trig::{sin_cos, sin_cos_m1};
use super::{next_piece, step_within, Column, Flight, PhaseCache, Solver, VState};
use crate::wall::{Side, Sine, WallMotion};

/// Cap on Newton steps per root; the monotone iterations converge in ~5 except at tangency,
/// where they halve the distance each step.
const MAX_NEWTON: usize = 200;

#[derive(Debug, Clone)]
pub struct SineSolver {
    pub wall: Sine,
    col: Column,
    amp: f64,
    omega: f64,
    period: f64,
    np: usize,
    starts: [f64; 4],
    signs: [i8; 3],
    /// (cos, sin) of ω·starts[k].
    cs: [(f64, f64); 4],
    /// Step below which the monotone iteration is taken as converged (1e-9/ω).
    accept: f64,
}

impl SineSolver {
    pub fn new(wall: Sine, col: Column) -> Self {
        let (amp, omega) = (wall.amp, wall.omega);
        let period = wall.period();
        let m = amp * omega * omega;
        let (np, starts, signs) = if m > col.g {
            let tc = (col.g / m).acos() / omega;
            (3, [0.0, tc, period - tc, period], [1, -1, 1])
        } else {
            let sign = if col.g > 0.0 { -1 } else { 0 };
            (1, [0.0, period, period, period], [sign, sign, sign])
        };
        let cs = std::array::from_fn(|k| {
            let (s, c) = sin_cos(omega * starts[k]);
            (c, s)
        });
        SineSolver { wall, col, amp, omega, period, np, starts, signs, cs, accept: 1e-9 / omega }
    }

    /// The same solver with another convergence step (time units): iterations stop once a step
    /// is below it and take it unevaluated. Default 1e-9/ω; 0 iterates until the sequence stops
    /// moving (the tolerance-free reference of the speed–error table in README).
    pub fn with_accept(mut self, accept: f64) -> Self {
        self.accept = accept.max(0.0);
        self
    }

    /// (y − y0, u, y″) after s from (y0, u0) at a phase with cos = c0, sin = s0. The
    /// displacement is accurate to relative precision however small (tiny hops off a wall).
    #[inline(always)]
    fn eval(&self, c0: f64, s0: f64, u0: f64, s: f64) -> (f64, f64, f64) {
        let g = self.col.g;
        let phi = self.omega * s;
        // cos φ − 1 and sin φ − φ without cancellation for small φ
        let (sp, cp, smx, cm1) = sin_cos_m1(phi);
        let y = s * (u0 - 0.5 * g * s) - self.amp * (c0 * cm1 - s0 * smx);
        let u = u0 - g * s + self.amp * self.omega * (s0 * cm1 + c0 * sp);
        let a = -g + self.amp * self.omega * self.omega * (c0 * cp - s0 * sp);
        (y, u, a)
    }

    /// The flight; `first` is the start phase's (cos, sin) when the caller already has it.
    fn flight_from(&self, st: &mut VState, horizon: f64, mut first: Option<(f64, f64)>) -> Flight {
        let d = self.col.d;
        let mut left = horizon;
        loop {
            let k = st.piece;
            let span = (self.starts[k + 1] - st.t.tau).max(0.0);
            let s_max = if span < left { span } else { left };
            let (c0, s0) = match first.take() {
                Some(cs) => cs,
                None => self.phase_cs(st),
            };
            let (y0, u0) = (st.y, st.u);
            let g0s = (y0 + d, d - y0);
            let (dye, ue, ae) = self.eval(c0, s0, u0, s_max);
            let ye = y0 + dye;
            let (convex, concave) =
                if self.signs[k] >= 0 { (Side::Bottom, Side::Top) } else { (Side::Top, Side::Bottom) };
            let mut hit: Option<(f64, Side, f64)> = None;

            // The gap's curvature G″ = ±y″ is unimodal on a piece, so its bounds over any
            // sub-interval sit at the sub-interval's ends: quadratic models with those bounds
            // are rigorous lower (convex) / upper (concave) bounds of the gap, and stepping to
            // their roots is monotone and never passes the first root (Newton is the m = 0 case).
            let a0 = -self.col.g + self.amp * self.omega * self.omega * c0;
            let (ge, _) = gap(concave, g0s, dye, ue);
            let curv = |side: Side, a: f64| if side == Side::Bottom { a } else { -a };

            // concave gap: a root iff the gap is closed at the window's end. Its superlevel set
            // {G ≥ 0} is an interval from the start, so the sign of G tells on which side of the
            // root any point lies: a sign bracket [lo, hi] with local-curvature (Halley-type)
            // steps, bisection when a step leaves the bracket.
            if ge <= 0.0 {
                let (g0, gp0) = gap(concave, g0s, 0.0, u0);
                let (mut lo, mut hi, mut u_hi) = (0.0, s_max, ue);
                // first candidate: the start's Taylor model; then from the last evaluated point
                let (mut p, mut gp_, mut gpp, mut gppp) = (0.0, g0, gp0, curv(concave, a0));
                let mut best = None;
                if ge == 0.0 {
                    best = Some((s_max, ue));
                }
                for _ in 0..MAX_NEWTON {
                    if best.is_some() {
                        break;
                    }
                    let step = local_step(gp_, gpp, gppp);
                    let mut sn = p + step;
                    if !(sn > lo && sn < hi) {
                        sn = 0.5 * (lo + hi);
                    }
                    let (yn, un, an) = self.eval(c0, s0, u0, sn);
                    let (gn, gpn) = gap(concave, g0s, yn, un);
                    if gn <= 0.0 {
                        hi = sn;
                        u_hi = un;
                    } else {
                        lo = sn;
                    }
                    let cn = curv(concave, an);
                    let e = local_step(gn, gpn, cn);
                    if gn == 0.0 || e.abs() <= self.accept || !(hi - lo > 4.0 * f64::EPSILON * hi) {
                        // converged: the step after e is O(e³) below an ulp, so take e
                        // unevaluated, u corrected to first order
                        let sr = (sn + e).clamp(lo, hi);
                        best = Some((sr, un + curv(concave, cn) * (sr - sn)));
                    }
                    (p, gp_, gpp, gppp) = (sn, gn, gpn, cn);
                }
                let (s, us) = best.unwrap_or((hi, u_hi));
                hit = Some((s, concave, us));
            }

            // convex gap: step rightwards on the lower bound, never past the first root
            let lim = hit.map_or(s_max, |h| h.0);
            let (mut gs, mut gps) = gap(convex, g0s, 0.0, u0);
            if gs <= 0.0 {
                if gps < 0.0 {
                    hit = Some((0.0, convex, u0));
                }
            } else if gps < 0.0 {
                let c_hi = curv(convex, ae);
                let mut cs = curv(convex, a0);
                let mut s = 0.0;
                for it in 0..MAX_NEWTON {
                    // G(s+e) ≥ G(s) + G′e + ½ m e², m = min curvature on [s, s_max] ≥ 0
                    let m = if c_hi < cs { c_hi } else { cs };
                    let m = if m > 0.0 { m } else { 0.0 };
                    let Some(e) = first_contact(gs, gps, m, lim - s) else { break };
                    let sn = s + e;
                    if e <= self.accept && e < lim - s {
                        // converged (next step O(e²/τ) < one ulp); u(s + e) = u(s) + y″e to O(e²)
                        let u_s = if convex == Side::Bottom { gps } else { -gps };
                        hit = Some((sn, convex, u_s + curv(convex, cs) * e));
                        break;
                    }
                    if !(sn > s) || it + 1 == MAX_NEWTON {
                        let (_, us, _) = self.eval(c0, s0, u0, s);
                        hit = Some((s, convex, us));
                        break;
                    }
                    let (yn, un, an) = self.eval(c0, s0, u0, sn);
                    let (gn, gpn) = gap(convex, g0s, yn, un);
                    s = sn;
                    if gn <= 0.0 {
                        hit = Some((s, convex, un));
                        break;
                    }
                    if gpn >= 0.0 {
                        break; // passed the minimum above the wall: a near miss
                    }
                    gs = gn;
                    gps = gpn;
                    cs = curv(convex, an);
                }
            }

            if let Some((s, side, u_in)) = hit {
                st.y = if side == Side::Bottom { -d } else { d };
                st.u = u_in;
                if s >= span {
                    next_piece(self, st);
                } else {
                    step_within(self, st, s); // also onto the joint when τ + s rounds onto it
                }
                return Flight::Impact { side, u_in };
            }
            st.y = ye.clamp(-d, d);
            st.u = ue;
            if s_max >= span {
                next_piece(self, st);
                left -= span;
                if left <= 0.0 {
                    return Flight::Horizon;
                }
            } else {
                step_within(self, st, s_max);
                return Flight::Horizon;
            }
        }
    }

    #[inline(always)]
    fn phase_cs(&self, st: &VState) -> (f64, f64) {
        if st.t.tau == self.starts[st.piece] {
            self.cs[st.piece]
        } else {
            let (s, c) = sin_cos(self.omega * st.t.tau);
            (c, s)
        }
    }
}

/// Step δ to the nearer root of G + G′δ + ½G″δ² (Newton's step when that has no real root).
#[inline(always)]
fn local_step(g: f64, gp: f64, gpp: f64) -> f64 {
    let disc = gp * gp - 2.0 * gpp * g;
    if disc >= 0.0 {
        let q = gp + if gp >= 0.0 { disc.sqrt() } else { -disc.sqrt() };
        if q != 0.0 {
            return -2.0 * g / q;
        }
    }
    if gp != 0.0 {
        -g / gp
    } else {
        0.0
    }
}

/// Gap to `side` and its slope, from the gaps (bottom, top) at the start and the displacement dy:
/// a grain on a wall has a start gap of exactly 0, so its gaps keep full relative precision.
#[inline(always)]
fn gap(side: Side, g0: (f64, f64), dy: f64, u: f64) -> (f64, f64) {
    match side {
        Side::Bottom => (g0.0 + dy, u),
        Side::Top => (g0.1 - dy, -u),
    }
}

impl Solver for SineSolver {
    fn period(&self) -> f64 {
        self.period
    }
    fn column(&self) -> Column {
        self.col
    }
    fn wall_offset(&self, tau: f64) -> f64 {
        self.wall.offset(tau)
    }
    fn wall_velocity(&self, tau: f64) -> f64 {
        self.wall.velocity(tau)
    }
    fn kick(&self, _side: Side) -> f64 {
        0.0
    }
    fn n_pieces(&self) -> usize {
        self.np
    }
    fn piece_start(&self, k: usize) -> f64 {
        self.starts[k]
    }
    fn piece_of(&self, tau: f64) -> usize {
        if self.np == 1 || tau < self.starts[1] {
            0
        } else if tau < self.starts[2] {
            1
        } else {
            2
        }
    }
    fn piece_sign(&self, k: usize) -> i8 {
        self.signs[k]
    }
    fn accel_bound(&self) -> f64 {
        self.col.g + self.amp * self.omega * self.omega
    }
    fn rel_accel(&self, _piece: usize, tau: f64) -> f64 {
        -self.col.g - self.wall.accel(tau)
    }

    fn flight(&self, st: &mut VState, horizon: f64) -> Flight {
        self.flight_from(st, horizon, None)
    }

    fn flight_cached(&self, st: &mut VState, horizon: f64, cache: &PhaseCache) -> Flight {
        let hit = (cache.tau == st.t.tau).then_some((cache.cos, cache.sin));
        self.flight_from(st, horizon, hit)
    }

    fn wall_velocity_cached(&self, tau: f64, cache: &mut PhaseCache) -> f64 {
        // the same expression as Sine::velocity, so the value is identical
        let (s, c) = sin_cos(self.omega * tau);
        *cache = PhaseCache { tau, cos: c, sin: s };
        -self.amp * self.omega * s
    }
    fn advance(&self, st: &mut VState, dt: f64) {
        let mut left = dt;
        loop {
            let k = st.piece;
            let span = (self.starts[k + 1] - st.t.tau).max(0.0);
            let s = if span < left { span } else { left };
            let (c0, s0) = self.phase_cs(st);
            let (dy, u, _) = self.eval(c0, s0, st.u, s);
            st.y += dy;
            st.u = u;
            if s >= span {
                next_piece(self, st);
                left -= span;
                if left <= 0.0 {
                    return;
                }
            } else {
                step_within(self, st, s);
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_at_inflections() {
        let s = SineSolver::new(Sine { amp: 0.3, omega: 8.0 }, Column::new(1.82, 1.0));
        let gamma: f64 = 0.3 * 64.0;
        let tc = (1.0 / gamma).acos() / 8.0;
        assert!((s.piece_start(1) - tc).abs() < 1e-15);
        // y″ changes sign at the boundaries
        assert!(s.rel_accel(0, tc - 1e-9) > 0.0 && s.rel_accel(1, tc + 1e-9) < 0.0);
        let low = SineSolver::new(Sine { amp: 0.01, omega: 8.0 }, Column::new(1.82, 1.0));
        assert_eq!(low.n_pieces(), 1);
        assert_eq!(low.piece_sign(0), -1);
    }
}
