//! Impacts under the sine drive α = cos ωτ.
//!
//! Guarantee (why no root is skipped): y″(s) = −g + Aω² cos ω(τ₀+s) changes sign only at the
//! inflection phases cos ωτ = g/(Aω²), which are the piece boundaries. A flight is searched one
//! window at a time: a piece, except that the last piece of a period and the first of the next
//! form one window (the same sign of y″; cos ωτ has its single maximum at the joint). On a window
//! the bottom gap y + d and the top gap d − y are one convex and one concave, and G″ = ±y″ is
//! unimodal there.
//! - Concave gap, ≥ 0 at the window's start: a root in the window iff it is ≤ 0 at the end. Its
//!   superlevel set {G ≥ 0} is an interval from the start, so the sign of G at any point tells
//!   on which side of the root the point lies. The search keeps that sign bracket and steps to
//!   the nearer root of the local cubic Taylor model (G‴ is known in closed form), bisecting
//!   when a step leaves the bracket: the bracket, not the step, guarantees the first root.
//! - Convex gap: the minimum of G″ over any sub-interval sits at one of its ends, so the quadratic
//!   with that curvature is a rigorous lower bound of G; stepping to its root increases
//!   monotonically onto the first root and stops with "no root" once that root lies beyond the
//!   window or the slope turns non-negative.
//! - A last step is taken unevaluated when the error it leaves is below the tolerance (default
//!   half an ulp) in time (relative to the flight time) and in velocity: the cubic model's
//!   residual plus the fourth-order remainder (|y⁗| ≤ Aω⁴), over the slope. Without a tolerance,
//!   iterations run until the bracket collapses or the monotone sequence stops moving.
//! - The contact just left is never returned: a convex gap leaving its wall has slope > 0; a
//!   concave one is bracketed from the right, where only the later root lies.
use super::quadratic::{first_contact, first_wall_contact};
use super::{next_piece, step_within, Column, Flight, FlightStart, LabParabola, PhaseCache, Solver, VState};
use crate::math::round::{floor, round};
use crate::math::trig::{sin_cos, sin_cos_m1};
use crate::time::PhaseTime;
use crate::wall::{Side, Sine, WallMotion};

/// Cap on steps per root: the steps converge in 2–3 evaluations except near tangency, where the
/// bracket halves. A search that reaches it ends as `Flight::Unconverged`.
const MAX_NEWTON: usize = 200;

/// Default relative tolerance of the last, unevaluated step: half an ulp.
pub const DEFAULT_TOL: f64 = f64::EPSILON / 2.0;

/// Impacts in a row whose phase sin/cos are turned from the previous one's before a fresh one.
const MAX_CHAIN: u32 = 4;

/// Least turn ωs (rad) of a window for its end at a joint to be taken by angle subtraction
/// (`SineSolver::eval_to_joint`); shorter windows evaluate the tails cos − 1, sin − φ directly.
const JOINT_TURN: f64 = 0.5;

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
    /// Relative tolerance of an unevaluated last step (impact time and velocity).
    tol: f64,
    /// Aω⁴, the bound of |y⁗|.
    aw4: f64,
    /// d − A: a centre with |z| below it (lab frame) can reach neither wall (0 if A ≥ d)
    band: f64,
    /// Aω, Aω² and −Aω³ (rounded as the products are written where they are used)
    aw: f64,
    aw2: f64,
    aw3n: f64,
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
        let aw4 = amp * omega.powi(4);
        let band = (col.d - amp).max(0.0);
        let aw = amp * omega;
        let (aw2, aw3n) = (aw * omega, -aw * omega * omega);
        SineSolver { wall, col, amp, omega, period, np, starts, signs, cs, tol: DEFAULT_TOL, aw4, band, aw, aw2, aw3n }
    }

    /// The same solver with another tolerance: iterations stop once the estimated error of the
    /// next, unevaluated step is below `tol` relative to the flight time and to the impact
    /// velocity. Default 2⁻⁵³ (round-off); 0 iterates until the sign bracket collapses (the
    /// tolerance-free reference of the speed–error table in README).
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol = tol.max(0.0);
        self
    }

    /// The state after s from (y0, u0) at a phase with cos = c0, sin = s0. The displacement is
    /// accurate to relative precision however small (tiny hops off a wall).
    #[inline(always)]
    fn eval(&self, c0: f64, s0: f64, u0: f64, s: f64) -> Pt {
        let g = self.col.g;
        let phi = self.omega * s;
        // cos φ − 1 and sin φ − φ without cancellation for small φ
        let (sp, cp, smx, cm1) = sin_cos_m1(phi);
        let dy = s * (u0 - 0.5 * g * s) - self.amp * (c0 * cm1 - s0 * smx);
        let u = u0 - g * s + self.aw * (s0 * cm1 + c0 * sp);
        // cos and sin of the phase reached
        let (c, sn) = (c0 * cp - s0 * sp, s0 * cp + c0 * sp);
        Pt { s, dy, u, a: -g + self.aw2 * c, j: self.aw3n * sn, c, sn }
    }

    /// [`Self::eval`] at the joint `jb` (s its time from the start): the turn φ = ωs from the
    /// start's (cos, sin) to the joint's known ones is cos φ = c_b c₀ + s_b s₀, sin φ =
    /// s_b c₀ − c_b s₀. Its tails cos φ − 1 and sin φ − φ carry an absolute error of a few ulps,
    /// a relative one of at most ~1e-15 for φ ≥ `JOINT_TURN` (|cos φ − 1| ≥ 0.12 there).
    #[inline(always)]
    fn eval_to_joint(&self, c0: f64, s0: f64, u0: f64, s: f64, jb: usize) -> Pt {
        let g = self.col.g;
        let (c, sn) = self.cs[jb];
        let cp = c * c0 + sn * s0;
        let sp = sn * c0 - c * s0;
        let (smx, cm1) = (sp - self.omega * s, cp - 1.0);
        let dy = s * (u0 - 0.5 * g * s) - self.amp * (c0 * cm1 - s0 * smx);
        let u = u0 - g * s + self.aw * (s0 * cm1 + c0 * sp);
        Pt { s, dy, u, a: -g + self.aw2 * c, j: self.aw3n * sn, c, sn }
    }

    /// Whether the root of `m`'s cubic model at e from its point, taken unevaluated, is within
    /// the tolerance in time (relative to the flight time) and in velocity: the model's residual
    /// plus the fourth-order remainder (|y⁗| ≤ Aω⁴), divided by the slope there, bounds the time
    /// error; u is then extrapolated to third order (remainder ≤ Aω⁵e⁴/24).
    #[inline(always)]
    fn converged(&self, m: &Model, e: f64) -> bool {
        // dt = (resid + rem)/|slope| ≤ tol·(s + e) and du = |y″|·dt + ω·rem ≤ tol·|slope|,
        // multiplied out by |slope| (no division); the remainder alone decides most refusals
        let e2 = e * e;
        let rem = self.aw4 * e2 * e2 * (1.0 / 24.0);
        let sl = (m.g1 + e * (m.g2 + 0.5 * e * m.g3)).abs();
        let t_tol = self.tol * (m.s + e) * sl;
        if !(rem <= t_tol) {
            return false;
        }
        let resid = (m.g + e * (m.g1 + e * (0.5 * m.g2 + e * m.g3 * (1.0 / 6.0)))).abs();
        let err = resid + rem;
        err <= t_tol && m.g2.abs() * err + self.omega * rem * sl <= self.tol * sl * sl
    }

    /// u at e after the evaluated point `p`, to third order (y⁗ = −ω²(y″ + g)): the velocity of
    /// a root taken unevaluated.
    #[inline(always)]
    fn u_after(&self, p: &Pt, e: f64) -> f64 {
        let q = -self.omega * self.omega * (p.a + self.col.g);
        p.u + e * (p.a + e * (0.5 * p.j + e * q * (1.0 / 6.0)))
    }

    /// The flight. `cache` may hold the start phase's sin/cos; on an impact it is left holding
    /// the impact phase's.
    fn flight_from(&self, st: &mut VState, horizon: f64, cache: &mut PhaseCache) -> Flight {
        let d = self.col.d;
        let mut left = horizon;
        loop {
            let k = st.piece;
            // the last piece runs on into the next period's first (the same convexity; y″ has
            // its single extremum at the joint), so a flight across τ = T is one window
            let wrap = k == 2;
            let span = (self.window_end(k) - st.t.tau).max(0.0);
            // a horizon that ends at this window's joint up to the round-off of its sum over
            // the windows (`horizon_from`) ends there exactly
            if (left - span).abs() <= 64.0 * f64::EPSILON * horizon {
                left = span;
            }
            let s_max = if span < left { span } else { left };
            let (c0, s0, chain) = if st.t.tau != self.starts[k] && cache.tau == st.t.tau {
                (cache.cos, cache.sin, cache.chain)
            } else {
                let (c, sn) = self.phase_cs(st);
                (c, sn, 0)
            };
            let z0 = st.y + self.amp * c0;
            if span < left && z0.abs() < self.band && self.pass_band(st, z0, s0, span, &mut left) {
                continue;
            }
            let (y0, u0) = (st.y, st.u);
            let g0s = (y0 + d, d - y0);
            // a window that runs to its joint ends at a phase whose sin/cos are known: the
            // turn from the start follows by angle subtraction, without a sin/cos of its own
            let pe = if s_max == span && self.omega * span >= JOINT_TURN {
                self.eval_to_joint(c0, s0, u0, s_max, if wrap { 1 } else { k + 1 })
            } else {
                self.eval(c0, s0, u0, s_max)
            };
            let (convex, concave) =
                if self.signs[k] >= 0 { (Side::Bottom, Side::Top) } else { (Side::Top, Side::Bottom) };
            // (time, side, u_in, the evaluated point the time was reached from, converged)
            let mut hit: Option<(f64, Side, f64, Pt, bool)> = None;
            let p0 = Pt { s: 0.0, dy: 0.0, u: u0, a: -self.col.g + self.aw2 * c0, j: self.aw3n * s0, c: c0, sn: s0 };

            // concave gap: a root iff the gap is closed at the window's end. Its superlevel set
            // {G ≥ 0} is an interval from the start, so the sign of G tells on which side of the
            // root any point lies: a sign bracket [lo, hi], steps to the nearer root of the
            // local cubic model (fourth-order convergence), bisection when a step leaves the
            // bracket. The first model is the end's, or the start's when it puts the root close
            // to the start (short hops).
            let me = Model::at(concave, g0s, &pe);
            if me.g <= 0.0 {
                let ms = Model::at(concave, g0s, &p0);
                // the start's model when the gap is small against its slope (ω·G < 0.1|G′|)
                // and its root is within 0.1 rad of phase
                let near = ms.g * self.omega <= 0.1 * ms.g1.abs() && {
                    let es = cubic_step(&ms);
                    es > 0.0 && self.omega * es < 0.1
                };
                let (mut pt, mut m) = if near { (p0, ms) } else { (pe, me) };
                // p_hi: the evaluated point at hi (G ≤ 0 there)
                let (mut lo, mut hi, mut p_hi) = (0.0, s_max, pe);
                let mut best = (me.g == 0.0).then_some((s_max, pe.u, pe));
                for _ in 0..MAX_NEWTON {
                    if best.is_some() {
                        break;
                    }
                    let e = cubic_step(&m);
                    let sn = pt.s + e;
                    if sn >= lo && sn <= hi && self.converged(&m, e) {
                        best = Some((sn, self.u_after(&pt, e), pt));
                        break;
                    }
                    let sn = if sn > lo && sn < hi { sn } else { 0.5 * (lo + hi) };
                    pt = self.eval(c0, s0, u0, sn);
                    m = Model::at(concave, g0s, &pt);
                    if m.g <= 0.0 {
                        hi = sn;
                        p_hi = pt;
                    } else {
                        lo = sn;
                    }
                    // collapsed; the floor ε²·s_max ends a bracket [0, hi] around a root at
                    // the window's start (a grain on its wall, approaching), where the relative
                    // test alone never would (~110 halvings, inside the cap)
                    if m.g == 0.0 || !(hi - lo > 4.0 * f64::EPSILON * hi + f64::EPSILON * f64::EPSILON * s_max) {
                        best = Some((hi, p_hi.u, p_hi));
                    }
                }
                // no best: the step cap ran out before the bracket collapsed
                let converged = best.is_some();
                let (s, us, from) = best.unwrap_or((hi, p_hi.u, p_hi));
                hit = Some((s, concave, us, from, converged));
            }

            // convex gap: step rightwards on the lower bound, never past the first root
            let lim = hit.as_ref().map_or(s_max, |h| h.0);
            let mut m = Model::at(convex, g0s, &p0);
            if m.g <= 0.0 {
                if m.g1 < 0.0 {
                    hit = Some((0.0, convex, u0, p0, true));
                }
            } else if m.g1 < 0.0 && !convex_gap_stays_open(&m, &Model::at(convex, g0s, &pe)) {
                // G″ = ±y″ is unimodal on a window, so its minimum over [s, s_max] is at an end:
                // G(s+e) ≥ G(s) + G′e + ½ c e², c = that minimum ≥ 0, is a rigorous lower bound,
                // and stepping to its root is monotone and never passes the first root
                let c_hi = Model::at(convex, g0s, &pe).g2;
                let mut pt = p0;
                for it in 0..MAX_NEWTON {
                    let c = if c_hi < m.g2 { c_hi } else { m.g2 };
                    let c = if c > 0.0 { c } else { 0.0 };
                    let Some(e) = first_contact(m.g, m.g1, c, lim - pt.s) else { break };
                    let sn = pt.s + e;
                    if e < lim - pt.s && self.converged(&m, e) {
                        hit = Some((sn, convex, self.u_after(&pt, e), pt, true));
                        break;
                    }
                    // the sequence stopped moving (converged), or the step cap ran out
                    if !(sn > pt.s) || it + 1 == MAX_NEWTON {
                        hit = Some((pt.s, convex, pt.u, pt, !(sn > pt.s)));
                        break;
                    }
                    pt = self.eval(c0, s0, u0, sn);
                    m = Model::at(convex, g0s, &pt);
                    if m.g <= 0.0 {
                        hit = Some((sn, convex, pt.u, pt, true));
                        break;
                    }
                    if m.g1 >= 0.0 {
                        break; // passed the minimum above the wall: a near miss
                    }
                }
            }
            let (ye, ue) = (y0 + pe.dy, pe.u);

            if let Some((s, side, u_in, from, converged)) = hit {
                st.y = if side == Side::Bottom { -d } else { d };
                st.u = u_in;
                self.step_by(st, s, span, wrap);
                *cache = self.impact_phase(st, &from, s, chain);
                return if converged { Flight::Impact { side, u_in } } else { Flight::Unconverged { side, u_in } };
            }
            st.y = ye.clamp(-d, d);
            st.u = ue;
            self.step_by(st, s_max, span, wrap);
            if s_max >= span {
                left -= span;
                if left <= 0.0 {
                    return Flight::Horizon;
                }
            } else {
                return Flight::Horizon;
            }
        }
    }

    /// Windows wholly inside the band |z| < d − A (lab frame), where neither wall can be
    /// reached since the walls move by at most A: passed on the lab parabola, each window's
    /// end state taken at its joint, whose phase's sin/cos are known, so no trigonometry and no
    /// search. From the window starting now (state `st` at lab height `z0`, |z0| < d − A,
    /// phase sin `s0`, `span` to its end) up to the first window that reaches the band's edge
    /// or the horizon (`left`, reduced by the time passed). False if no window was passed.
    #[inline(never)]
    fn pass_band(&self, st: &mut VState, z0: f64, s0: f64, span: f64, left: &mut f64) -> bool {
        let (g, b) = (self.col.g, self.band);
        let v0 = st.u - self.aw * s0;
        // a parabola outside the band at this window's end has left it within the window (it
        // starts inside): nothing to pass, and no root needed to tell
        let ze = z0 + span * (v0 - 0.5 * g * span);
        if !(ze.abs() < b) {
            return false;
        }
        // the time the parabola z0 + v0 s − gs²/2 (g ≥ 0) takes to reach −b or b: rising, b if
        // its apex gets there (before any fall to −b), else −b; not rising, −b
        let to_bottom = || first_contact(z0 + b, v0, -g, f64::INFINITY).unwrap_or(f64::INFINITY);
        let exit =
            if v0 > 0.0 { first_contact(b - z0, -v0, g, f64::INFINITY).unwrap_or_else(to_bottom) } else { to_bottom() };
        // the window ends from now: `span`, then the other joint `next` later, then a period
        // after the first, and so on; the last one before both the exit and the horizon
        let lim = exit.min(*left);
        if !(span < lim) {
            return false;
        }
        let next = self.next_window(st.piece);
        let n = floor((lim - span) / self.period);
        let (mut passed, mut other) = (span + n * self.period, false);
        if !(passed < lim) {
            // rounding put the n-th period's end on the limit: one window fewer
            passed -= self.period - next;
            other = true;
            if !(passed < lim) || n < 1.0 {
                passed = span + (n - 1.0).max(0.0) * self.period;
                other = false;
            }
        } else if passed + next < lim && self.np > 1 {
            passed += next;
            other = true;
        }
        if !(passed < lim) {
            return false;
        }
        // the clock: to the first joint, whole periods, then the other joint
        let wrap = st.piece == 2;
        self.step_by(st, span, span, wrap);
        let whole = round((passed - span - if other { next } else { 0.0 }) / self.period);
        st.t.n += whole as i64;
        if other {
            let sp = self.window_end(st.piece) - st.t.tau;
            self.step_by(st, sp, sp, st.piece == 2);
        }
        *left -= passed;
        // at a joint: its phase's cos and sin are the solver's constants
        let (cb, sb) = self.cs[st.piece];
        st.y = z0 + passed * (v0 - 0.5 * g * passed) - self.amp * cb;
        st.u = v0 - g * passed + self.aw * sb;
        true
    }

    /// The flight between walls that stand still (A = 0): y″ = −g at all times, so each gap is
    /// a quadratic in time and its first contact is closed form (as on a parabolic arc), over
    /// any horizon, infinite included: no phase enters, so no window is needed. With no impact
    /// within the horizon the state is advanced to its end; with none ever (no gravity, u = 0)
    /// the state stays and its time becomes `PhaseTime::NEVER`. Leaves any sin/cos cache alone.
    fn static_flight(&self, st: &mut VState, horizon: f64) -> Flight {
        let d = self.col.d;
        let a = -self.col.g;
        let (y, u) = (st.y, st.u);
        st.piece = 0;
        if let Some((s, side)) = first_wall_contact(y, u, a, d, horizon) {
            st.y = if side == Side::Bottom { -d } else { d };
            st.u = u + a * s;
            st.t.advance(s, self.period);
            return Flight::Impact { side, u_in: st.u };
        }
        if horizon.is_finite() {
            st.y = (y + horizon * (u + 0.5 * a * horizon)).clamp(-d, d);
            st.u = u + a * horizon;
            st.t.advance(horizon, self.period);
        } else {
            st.t = PhaseTime::NEVER;
        }
        Flight::Horizon
    }

    /// Advance the clock by s ≤ span within the flight's window (`wrap`: the window of the last
    /// piece, which ends at the next period's first joint). At s = span, or when τ + s rounds
    /// onto the window's end, the state moves to the start of the next piece.
    #[inline(always)]
    fn step_by(&self, st: &mut VState, s: f64, span: f64, wrap: bool) {
        if !wrap {
            if s >= span {
                next_piece(self, st);
            } else {
                step_within(self, st, s);
            }
            return;
        }
        let tau = st.t.tau + s;
        if s >= span || tau >= self.period + self.starts[1] {
            *st = VState { t: PhaseTime { n: st.t.n + 1, tau: self.starts[1] }, piece: 1, ..*st };
        } else if tau >= self.period {
            // τ − T is exact (Sterbenz); it lies before the first joint
            st.t = PhaseTime { n: st.t.n + 1, tau: tau - self.period };
            st.piece = 0;
            if st.t.tau >= self.starts[1] {
                *st = VState { t: PhaseTime { n: st.t.n, tau: self.starts[1] }, piece: 1, ..*st };
            }
        } else {
            st.t.tau = tau;
        }
    }

    /// sin/cos at an impact now in `st`, reached at s from the evaluated point `from`: `from`'s
    /// phase turned by δ = ω(s − s_from), |δ| ≤ 1e-4 (truncation < 1e-20), else computed afresh;
    /// also afresh after MAX_CHAIN turns in a row, so round-off cannot build up; none at a joint.
    #[inline(always)]
    fn impact_phase(&self, st: &VState, from: &Pt, s: f64, chain: u32) -> PhaseCache {
        let tau = st.t.tau;
        if tau == self.starts[st.piece] {
            return PhaseCache::default();
        }
        let dl = self.omega * (s - from.s);
        if dl.abs() <= 1e-4 && chain < MAX_CHAIN {
            let (sd, cd) = (dl - dl * dl * dl * (1.0 / 6.0), 1.0 - 0.5 * dl * dl);
            PhaseCache { tau, cos: from.c * cd - from.sn * sd, sin: from.sn * cd + from.c * sd, chain: chain + 1 }
        } else {
            let (sn, c) = sin_cos(self.omega * tau);
            PhaseCache { tau, cos: c, sin: sn, chain: 0 }
        }
    }

    /// The end phase of the search window in piece `k`: piece 0 ends at starts[1], piece 1 at
    /// starts[2], and the last piece runs on into the next period's first, to T + starts[1]
    /// (with one piece, each period is a window).
    #[inline(always)]
    fn window_end(&self, k: usize) -> f64 {
        if k == 2 {
            self.period + self.starts[1]
        } else {
            self.starts[k + 1]
        }
    }

    /// The length of the window that follows the one in piece `k`.
    #[inline(always)]
    fn next_window(&self, k: usize) -> f64 {
        match (self.np, k) {
            (1, _) => self.period,
            (_, 1) => self.period + self.starts[1] - self.starts[2],
            _ => self.starts[2] - self.starts[1],
        }
    }

    /// `cache` holding the sin/cos of phase `tau` (computed and left there if it did not).
    #[inline(always)]
    fn phase_cached<'c>(&self, tau: f64, cache: &'c mut PhaseCache) -> &'c PhaseCache {
        if cache.tau != tau {
            let (s, c) = sin_cos(self.omega * tau);
            *cache = PhaseCache { tau, cos: c, sin: s, chain: 0 };
        }
        cache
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

/// A point of the flight: time from the window's start, displacement, u, y″ and y‴.
#[derive(Clone, Copy)]
struct Pt {
    s: f64,
    dy: f64,
    u: f64,
    a: f64,
    j: f64,
    /// cos and sin of the phase ω(τ₀ + s)
    c: f64,
    sn: f64,
}

/// The gap to one wall at a point and its first three derivatives.
#[derive(Clone, Copy)]
struct Model {
    s: f64,
    g: f64,
    g1: f64,
    g2: f64,
    g3: f64,
}

impl Model {
    /// From the gaps (bottom, top) at the window's start and the point: a grain on a wall has a
    /// start gap of exactly 0, so its gaps keep full relative precision.
    #[inline(always)]
    fn at(side: Side, g0: (f64, f64), p: &Pt) -> Model {
        match side {
            Side::Bottom => Model { s: p.s, g: g0.0 + p.dy, g1: p.u, g2: p.a, g3: p.j },
            Side::Top => Model { s: p.s, g: g0.1 - p.dy, g1: -p.u, g2: -p.a, g3: -p.j },
        }
    }
}

/// Whether a convex gap, open and falling at its window's start (`start`), provably stays open
/// up to the window's end (`end`). Open and still falling at the end: it falls all the way and
/// has no root (G′ only grows). Rising there: it lies above both end tangents, whose larger one
/// is least where they cross; positive there, no root.
#[inline(always)]
fn convex_gap_stays_open(start: &Model, end: &Model) -> bool {
    end.g > 0.0
        && (end.g1 < 0.0 || {
            let x = (end.g - end.g1 * end.s - start.g) / (start.g1 - end.g1);
            let v = start.g + start.g1 * x;
            v > 4.0 * f64::EPSILON * (start.g + (start.g1 * x).abs())
        })
}

/// Step to the nearer root of the cubic model. Where |G·G″| ≤ 10⁻²·G′² its series in t = G/G′,
/// δ = −t − at² + (b − 2a²)t³ with a = G″/(2G′), b = G‴/(6G′): one division and no square root
/// on the search's chain of dependent operations, which the steps' latency bounds. The series is
/// off the cubic's root by (5ab − 5a³)t⁴ + (14a⁴ − 21a²b + 3b²)t⁵ + …: small near the root, and
/// also where G″ nearly vanishes (a window's end at a joint, an inflection) as long as bt² is
/// small; where it is not, the step lands badly and the bracket's bisection takes over.
/// Elsewhere, the quadratic model's root (Newton's step when it has none), corrected by one
/// Newton step on the cubic. Either way the step only proposes the next point: the sign bracket
/// keeps the first root, and `SineSolver::converged` measures the cubic model's residual at the
/// step, however the step was found.
#[inline(always)]
fn cubic_step(m: &Model) -> f64 {
    let (g, gp, gpp) = (m.g, m.g1, m.g2);
    let gp2 = gp * gp;
    if (g * gpp).abs() <= 1e-2 * gp2 && gp2 > 0.0 {
        let r = 1.0 / gp;
        let t = g * r;
        let a = 0.5 * gpp * r;
        let b = m.g3 * r * (1.0 / 6.0);
        return -t * (1.0 + t * (a - t * (b - 2.0 * a * a)));
    }
    let d = local_step(g, gp, gpp);
    let slope = m.g1 + d * (m.g2 + 0.5 * m.g3 * d);
    if slope != 0.0 {
        d - m.g3 * d * d * d * (1.0 / 6.0) / slope
    } else {
        d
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

impl Solver for SineSolver {
    fn period(&self) -> f64 {
        self.period
    }
    fn column(&self) -> Column {
        self.col
    }
    fn wall_offset(&self, tau: f64) -> f64 {
        // static walls: no sin/cos for a zero
        if self.static_walls() {
            return 0.0;
        }
        self.wall.offset(tau)
    }
    fn wall_velocity(&self, tau: f64) -> f64 {
        if self.static_walls() {
            return 0.0;
        }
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
    fn static_walls(&self) -> bool {
        self.amp == 0.0
    }
    fn rel_accel(&self, _piece: usize, tau: f64) -> f64 {
        // static walls: no sin/cos for a zero (as `rel_accel_cached`)
        if self.static_walls() {
            return -self.col.g;
        }
        -self.col.g - self.wall.accel(tau)
    }

    fn flight(&self, st: &mut VState, horizon: f64) -> Flight {
        self.flight_cached(st, horizon, &mut PhaseCache::default())
    }

    fn flight_cached(&self, st: &mut VState, horizon: f64, cache: &mut PhaseCache) -> Flight {
        if self.static_walls() {
            return self.static_flight(st, horizon);
        }
        self.flight_from(st, horizon, cache)
    }

    #[inline(always)]
    fn wall_velocity_cached(&self, tau: f64, cache: &mut PhaseCache) -> f64 {
        if self.static_walls() {
            return 0.0;
        }
        -self.aw * self.phase_cached(tau, cache).sin
    }
    #[inline(always)]
    fn rel_accel_cached(&self, _piece: usize, tau: f64, cache: &mut PhaseCache) -> f64 {
        if self.static_walls() {
            return -self.col.g;
        }
        // −g − Aα″ with α″ = −ω² cos ωτ
        -self.col.g + self.aw2 * self.phase_cached(tau, cache).cos
    }
    /// At most one period past `span`: the first window ends within T + (its start's offset
    /// into the period), then whole periods and at most one more window follow.
    fn horizon_bound(&self, span: f64) -> f64 {
        if !span.is_finite() || self.static_walls() {
            span
        } else {
            span + self.period
        }
    }

    #[inline(always)]
    fn horizon_from(&self, st: &VState, span: f64) -> f64 {
        if !span.is_finite() || self.static_walls() {
            return span;
        }
        // the windows of `flight_from`, ending at joints
        let k = st.piece;
        let first = (self.window_end(k) - st.t.tau).max(0.0);
        if span <= first {
            return first;
        }
        // the window after the first end, then whole periods back to that same joint
        let next = self.next_window(k);
        let n = floor((span - first) / self.period);
        let s = first + n * self.period;
        if s >= span {
            s
        } else if s + next >= span {
            s + next
        } else {
            s + self.period
        }
    }

    fn advance(&self, st: &mut VState, dt: f64) {
        let mut left = dt;
        // from the second period start on, the lab-frame parabola from the start
        let (start, n0, mut lab) = (FlightStart::of(st), st.t.n, None);
        loop {
            let k = st.piece;
            let span = (self.starts[k + 1] - st.t.tau).max(0.0);
            let s = if span < left { span } else { left };
            let (c0, s0) = self.phase_cs(st);
            let p = self.eval(c0, s0, st.u, s);
            st.y += p.dy;
            st.u = p.u;
            if s >= span {
                next_piece(self, st);
                if k + 1 == self.np && st.t.n - n0 >= 2 {
                    let lab = lab.get_or_insert_with(|| LabParabola::of(self, &start));
                    lab.place(self, st, st.t.n - n0, f64::INFINITY);
                }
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

    /// A flight window that starts with the grain on its wall and approaching it (as one can
    /// after a window ended a round-off short of the impact) has its root at the start: found,
    /// not reported as unconverged after the step cap (Γ < 1: one concave piece).
    #[test]
    fn root_at_the_window_start_converges() {
        // the state met by a period-1 bouncing-ball orbit whose flight lasts one window, T
        let gamma = 0.7099511593233865 * (1.0 - 1e-6);
        let s = SineSolver::new(Sine { amp: gamma / 64.0, omega: 8.0 }, Column::new(4.0, 1.0));
        let d = s.column().d;
        let tau = 7.211465047076512e-1;
        let mut st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y: -d, u: -4.3633226936535097e-1 };
        match s.flight(&mut st, s.period()) {
            Flight::Impact { side, u_in } => {
                assert_eq!(side, Side::Bottom);
                assert!((u_in + 4.3633226936535097e-1).abs() < 1e-12 && (st.t.tau - tau).abs() < 1e-15);
            }
            f => panic!("{f:?}"),
        }
    }

    /// Along trajectories (periodic, chaotic, chattering), the impact phase's sin/cos left in
    /// the cache stay within a few ulp of a fresh computation, and a flight started from them
    /// lands where a flight from fresh values does.
    #[test]
    fn phase_cache_tracks_fresh_values() {
        let col = Column::new(1.82, 1.0);
        let mut worst: f64 = 0.0;
        let mut turned = 0;
        for (amp, omega) in [(0.3, 8.0), (0.45, 8.0), (0.05, 8.0), (0.02, 25.0)] {
            let s = SineSolver::new(Sine { amp, omega }, col);
            let mut st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
            let mut cache = PhaseCache::default();
            for _ in 0..20_000 {
                let mut fresh = st;
                let f0 = s.flight(&mut fresh, 10.0);
                let f1 = s.flight_cached(&mut st, 10.0, &mut cache);
                match (f0, f1) {
                    (Flight::Impact { u_in: a, .. }, Flight::Impact { u_in: b, .. }) => {
                        let dt = fresh.t.since(&st.t, s.period()).abs();
                        assert!(dt <= 1e-13, "A={amp}: impact times differ by {dt:e}");
                        assert!((a - b).abs() <= 1e-13 * (1.0 + a.abs()), "A={amp}: u_in {a} vs {b}");
                    }
                    (Flight::Horizon, Flight::Horizon) => {}
                    other => panic!("A={amp}: outcomes differ: {other:?}"),
                }
                if cache.tau == st.t.tau {
                    let (sn, c) = sin_cos(omega * st.t.tau);
                    worst = worst.max((cache.sin - sn).abs()).max((cache.cos - c).abs());
                    turned += (cache.chain > 0) as usize;
                    assert!(cache.chain <= MAX_CHAIN);
                }
                st.u *= -0.8;
            }
        }
        assert!(turned > 10_000, "the turned values were exercised: {turned}");
        // a fresh value is taken at the rounded τ: ω·ulp(τ) ≤ 2π ε, plus the rounding of ωτ
        // (≤ 2π ε/2) and of a few turns: about 12 ε
        assert!(worst <= 16.0 * f64::EPSILON, "cached sin/cos off by {worst:e}");
    }

    /// Walls at rest (A = 0) take the closed-form path: free fall from rest at the mid-plane
    /// lands after √(2d/g) at −√(2gd); without gravity a flight lasts gap/|u|. From random states
    /// (with and without gravity) it agrees with the general root search, which converges on
    /// the same quadratic, to a few ulp in time and velocity.
    #[test]
    fn static_walls_closed_form() {
        let d: f64 = 0.41;
        let s = SineSolver::new(Sine { amp: 0.0, omega: 8.0 }, Column::new(1.82, 1.0));
        let mut st = s.state_at(PhaseTime::ZERO, 0.0, 0.0);
        match s.flight(&mut st, 10.0) {
            Flight::Impact { side: Side::Bottom, u_in } => {
                let t = st.t.since(&PhaseTime::ZERO, s.period());
                assert!((t - (2.0 * d).sqrt()).abs() <= 4e-16, "{t}");
                assert!((u_in + (2.0 * d).sqrt()).abs() <= 4e-16, "{u_in}");
            }
            other => panic!("{other:?}"),
        }
        let free = SineSolver::new(Sine { amp: 0.0, omega: 8.0 }, Column::new(1.82, 0.0));
        let mut st = free.state_at(PhaseTime::ZERO, 0.1, 0.7);
        assert!(matches!(free.flight(&mut st, 10.0), Flight::Impact { side: Side::Top, .. }));
        assert!((st.t.tau - 0.31 / 0.7).abs() <= 1e-16, "{}", st.t.tau);
        let mut rng = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for g in [1.0, 0.0] {
            let s = SineSolver::new(Sine { amp: 0.0, omega: 8.0 }, Column::new(1.82, g));
            for _ in 0..20_000 {
                let tau = next() * s.period();
                let st0 = s.state_at(PhaseTime { n: 0, tau }, (2.0 * next() - 1.0) * d, 4.0 * next() - 2.0);
                let (mut a, mut b) = (st0, st0);
                let fa = s.flight(&mut a, 10.0);
                let fb = s.flight_from(&mut b, 10.0, &mut PhaseCache::default());
                match (fa, fb) {
                    (Flight::Impact { side: sa, u_in: ua }, Flight::Impact { side: sb, u_in: ub }) => {
                        assert_eq!(sa, sb);
                        let dt = a.t.since(&b.t, s.period()).abs();
                        let flight = b.t.since(&st0.t, s.period());
                        // both times are phases in [0, T): a few ulp of T and of the flight,
                        // plus the root's conditioning: the gap's rounding (≤ ε·2d) over the
                        // approach speed (near-grazing impacts are ill-conditioned)
                        let cond = 2.0 * d / ub.abs();
                        let ulps = 4.0 * f64::EPSILON * (flight + s.period() + cond);
                        assert!(dt <= ulps, "times differ by {dt:e} in {flight}: {st0:?} -> {a:?} / {b:?}");
                        // u_in = u − g s inherits g times the time's error
                        let du = 8.0 * f64::EPSILON * (1.0 + ub.abs()) + g * ulps;
                        assert!((ua - ub).abs() <= du, "u_in {ua} vs {ub}");
                        checked += 1;
                    }
                    (Flight::Horizon, Flight::Horizon) => assert!((a.y - b.y).abs() <= 1e-14),
                    other => panic!("outcomes differ: {other:?}"),
                }
            }
        }
        assert!(checked > 30_000, "{checked}");
        // any horizon, an infinite one included: the same impact; none ever without gravity
        // and vertical motion (its time is then NEVER, the state unchanged)
        let st0 = s.state_at(PhaseTime { n: 3, tau: 0.1 }, 0.2, 1e-9);
        let (mut a, mut b) = (st0, st0);
        s.flight(&mut a, 10.0);
        s.flight(&mut b, f64::INFINITY);
        assert_eq!(a, b);
        let mut c = free.state_at(PhaseTime { n: 3, tau: 0.1 }, 0.2, 1e-9);
        assert!(matches!(free.flight(&mut c, f64::INFINITY), Flight::Impact { side: Side::Top, .. }));
        approx::assert_relative_eq!(
            c.t.since(&PhaseTime { n: 3, tau: 0.1 }, free.period()),
            0.21e9,
            max_relative = 1e-12
        );
        let mut rest = free.state_at(PhaseTime { n: 3, tau: 0.1 }, 0.2, 0.0);
        assert_eq!(free.flight(&mut rest, f64::INFINITY), Flight::Horizon);
        assert_eq!((rest.t, rest.y, rest.u), (PhaseTime::NEVER, 0.2, 0.0));
    }

    /// Near a root the step is the series of the cubic model's nearer root in t = G/G′ through
    /// t³: against that root (Newton's method on the cubic, to round-off) it is off by the next
    /// term of the series, (5ab − 5a³)t⁴, and by no more; with G″ = 0 (a = 0) by 3b²t⁵. A wrong
    /// coefficient of t² or t³ would leave an error of order t² or t³.
    #[test]
    fn near_step_is_the_cubic_roots_series() {
        let mut checked = 0;
        for t0 in [1e-2, -1e-2, 1e-3, 3e-4, -1e-4] {
            for a in [0.4, -0.4, 0.1, -0.1, 0.0] {
                for b in [1.0, -1.0, 0.2, -0.3] {
                    // G′ = −1, so t = −G: the cubic t0 − δ − aδ² − bδ³ (G = t0, G″ = −2a, G‴ = −6b)
                    let m = Model { s: 0.0, g: t0, g1: -1.0, g2: -2.0 * a, g3: -6.0 * b };
                    let cubic = |x: f64| t0 - x - a * x * x - b * x * x * x;
                    let mut root = t0;
                    for _ in 0..50 {
                        root -= cubic(root) / (-1.0 - 2.0 * a * root - 3.0 * b * root * root);
                    }
                    let step = cubic_step(&m);
                    let c4 = 5.0 * a * b - 5.0 * a * a * a;
                    let c5 = 14.0 * a.powi(4) - 21.0 * a * a * b + 3.0 * b * b;
                    let t = t0.abs();
                    let bound = 1.01 * c4.abs() * t.powi(4) + 2.0 * c5.abs() * t.powi(5) + 8.0 * f64::EPSILON * t;
                    let err = (step - root).abs();
                    assert!(err <= bound, "t = {t0}, a = {a}, b = {b}: off by {err:e} > {bound:e}");
                    // and the t⁴ term is there: the error is not much below it where it dominates
                    if c4.abs() * t.powi(4) > 100.0 * (c5.abs() * t.powi(5) + 8.0 * f64::EPSILON * t) {
                        assert!(err >= 0.9 * c4.abs() * t.powi(4), "t = {t0}, a = {a}, b = {b}: {err:e}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked >= 10, "{checked}");
    }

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
