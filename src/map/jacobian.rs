//! Exact Jacobian of the impact map (t_k, v_k) ↦ (t_{k+1}, v_{k+1}), Lyapunov exponents of a
//! stream of impacts (Benettin/QR) and stability multipliers of periodic orbits.
//!
//! Coordinates: impact time t and the grain's lab velocity v just after the impact (the position
//! is the wall's, so these two fix the state). Any consistent units; inside shallowbox σ = g = 1.
use super::bounce::{Bouncer, Event};
use crate::impact::Solver;
use crate::time::PhaseTime;
use crate::wall::Side;

/// One wall impact as seen by the map. Velocities are lab frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactPoint {
    /// Impact time, any origin shared by consecutive points.
    pub t: f64,
    pub side: Side,
    /// Grain velocity just after the impact.
    pub v_out: f64,
    /// Grain velocity just before the impact.
    pub v_in: f64,
    /// Rate of change of the wall's position Aα′ at the hit (sawtooth: 0; its kick V₀ is not a
    /// motion of the wall and enters only through `v_out`).
    pub wall_v: f64,
    /// Wall acceleration Aα″ at the hit (one-sided from the right at a parabolic joint).
    pub wall_a: f64,
}

impl ImpactPoint {
    /// From a solver's impact on `side` at `t` with wall-frame velocities `u_in`, `u_out` (as in
    /// [`Event::Impact`]); the point's time is `t − origin` in internal units.
    pub fn from_impact<S: Solver>(s: &S, side: Side, t: &PhaseTime, u_in: f64, u_out: f64, origin: &PhaseTime) -> Self {
        let tau = t.tau;
        // y″ = −g − Aα″
        let wall_a = -s.column().g - s.rel_accel(s.piece_of(tau), tau);
        Self::with_wall(s, side, t, u_in, u_out, s.wall_velocity(tau), wall_a, origin)
    }

    /// From a map's [`Event::Impact`] (its wall velocity and acceleration, taken from the
    /// impact phase's sin/cos that the solver left, so without a sin/cos of their own).
    #[allow(clippy::too_many_arguments)]
    pub fn from_event<S: Solver>(
        s: &S,
        side: Side,
        t: &PhaseTime,
        u_in: f64,
        u_out: f64,
        wall_v: f64,
        wall_a: f64,
        origin: &PhaseTime,
    ) -> Self {
        // the event's wall velocity carries the sawtooth's kick, which is not a wall motion
        Self::with_wall(s, side, t, u_in, u_out, wall_v - s.kick(side), wall_a, origin)
    }

    /// The point with the wall's velocity `w` (its motion alone) and acceleration `wall_a`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn with_wall<S: Solver>(
        s: &S,
        side: Side,
        t: &PhaseTime,
        u_in: f64,
        u_out: f64,
        w: f64,
        wall_a: f64,
        origin: &PhaseTime,
    ) -> Self {
        ImpactPoint { t: t.since(origin, s.period()), side, v_out: u_out + w, v_in: u_in + w, wall_v: w, wall_a }
    }
}

/// 2×2 matrix, row-major: `m[i][j]`, i the output (t, v), j the input (t, v).
pub type Mat2 = [[f64; 2]; 2];

/// ∂(t_{k+1}, v_{k+1})/∂(t_k, v_k) for the free flight from `prev` (after its rebound) to `next`
/// (including its rebound v′ = W − r_n(V − W)), gravity `g`, restitution `rn`.
///
/// Valid for any wall motion whose position rate is `wall_v` (moving walls, or fixed sawtooth
/// walls with wall_v = wall_a = 0). Singular at a grazing impact (v_in = wall_v at `next`).
/// det = −r_n (v_out,k − W_k)/(V_{k+1} − W_{k+1}), i.e. r_n² u_in,k/u_in,k+1 for a moving wall.
#[inline]
pub fn impact_jacobian(prev: &ImpactPoint, next: &ImpactPoint, g: f64, rn: f64) -> Mat2 {
    // F = Z_k(t_k) + v_k s − g s²/2 − Z_{k+1}(t_{k+1}) = 0, s = t_{k+1} − t_k, V = v_k − g s:
    // F_tk = W_k − V, F_vk = s, F_tk+1 = V − W_{k+1} ≡ D, so dt_{k+1} = ((V − W_k)dt_k − s dv_k)/D.
    // v_{k+1} = (1+r)W(t_{k+1}) − r V gives dv_{k+1} = c dt_{k+1} − r dv_k − r g dt_k with
    // c = (1+r)a_{k+1} + r g (a = wall acceleration at k+1).
    let s = next.t - prev.t;
    let v_arr = prev.v_out - g * s;
    let d = v_arr - next.wall_v;
    let tt = (v_arr - prev.wall_v) / d;
    let tv = -s / d;
    let c = (1.0 + rn) * next.wall_a + rn * g;
    [[tt, tv], [c * tt - rn * g, c * tv - rn]]
}

/// a·b.
#[inline]
pub fn mat_mul(a: &Mat2, b: &Mat2) -> Mat2 {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
    ]
}

/// J_n ⋯ J_1 along `points` (n + 1 consecutive impacts, n ≥ 1); for one cycle of a periodic orbit
/// (last point = first point one period later) its [`multipliers`] decide stability.
pub fn cycle_product(points: &[ImpactPoint], g: f64, rn: f64) -> Mat2 {
    let mut m = [[1.0, 0.0], [0.0, 1.0]];
    for w in points.windows(2) {
        m = mat_mul(&impact_jacobian(&w[0], &w[1], g, rn), &m);
    }
    m
}

/// det(J_n ⋯ J_1) along `points` as the product of each impact's closed-form determinant
/// −r_n (v_out,k − W_k)/(V_{k+1} − W_{k+1}): accurate to a few ulps per impact however small
/// (for a cycle it telescopes to r_n^{2m}), where the determinant of the product matrix loses
/// every digit below ε·|M|² (at r_n = 10⁻⁶ a period-1 cycle's 10⁻²⁴ came out 10⁻²¹). On a moving
/// wall v_out,k − W_k is the rebound −r_n (v_in,k − W_k), taken so: as a difference of the lab
/// velocities it would keep only ε|W_k| of a relative speed r_n|u_in| (sawtooth walls, W = 0,
/// kick through v_out).
pub fn cycle_det(points: &[ImpactPoint], g: f64, rn: f64) -> f64 {
    points.windows(2).fold(1.0, |det, w| {
        let (prev, next) = (&w[0], &w[1]);
        let u_out = if prev.wall_v == 0.0 { prev.v_out } else { -rn * (prev.v_in - prev.wall_v) };
        let v_arr = prev.v_out - g * (next.t - prev.t);
        det * (-rn * u_out / (v_arr - next.wall_v))
    })
}

/// Eigenvalues of `m` as (re, im) pairs, larger modulus first; a complex pair has im > 0 first.
/// Real ones are computed without cancellation (μ₁ = (tr + sgn(tr)√Δ)/2, μ₂ = det/μ₁), so a
/// period doubling reads as a real multiplier through −1, a saddle-node as one through +1.
pub fn multipliers(m: Mat2) -> [(f64, f64); 2] {
    multipliers_with_det(m, m[0][0] * m[1][1] - m[0][1] * m[1][0])
}

/// [`multipliers`] of `m` whose determinant `det` is known more accurately than its entries
/// give it (a cycle product: [`cycle_det`]); μ₂ = det/μ₁ then keeps its relative precision.
pub fn multipliers_with_det(m: Mat2, det: f64) -> [(f64, f64); 2] {
    let tr = m[0][0] + m[1][1];
    // discriminant of μ² − tr μ + det, as (a − d)² + 4bc to avoid cancelling tr² against 4 det
    let disc = (m[0][0] - m[1][1]).powi(2) + 4.0 * m[0][1] * m[1][0];
    if disc >= 0.0 {
        let q = 0.5 * (tr + tr.signum() * disc.sqrt());
        if q == 0.0 {
            return [(0.0, 0.0), (0.0, 0.0)];
        }
        let (a, b) = (q, det / q);
        if a.abs() >= b.abs() {
            [(a, 0.0), (b, 0.0)]
        } else {
            [(b, 0.0), (a, 0.0)]
        }
    } else {
        let im = 0.5 * (-disc).sqrt();
        [(0.5 * tr, im), (0.5 * tr, -im)]
    }
}

/// Benettin/QR accumulation of both Lyapunov exponents of a product of 2×2 Jacobians.
///
/// In 2D the orthonormal frame is a rotation: only the first tangent vector q is kept; each step
/// J q = R₁₁ q′ and R₂₂ = det(J [q q⊥])/R₁₁, so Σ ln|R₁₁| + Σ ln|R₂₂| = Σ ln|det J| exactly as
/// computed from the matrices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lyapunov {
    q: [f64; 2],
    sum1: f64,
    sum2: f64,
    steps: u64,
    periods: f64,
}

impl Default for Lyapunov {
    fn default() -> Self {
        Self::new()
    }
}

impl Lyapunov {
    /// Starts from the fixed tangent direction (0.6, 0.8) (generic for the maps here).
    pub fn new() -> Self {
        Lyapunov { q: [0.6, 0.8], sum1: 0.0, sum2: 0.0, steps: 0, periods: 0.0 }
    }
    /// One impact's Jacobian.
    #[inline]
    pub fn push(&mut self, j: Mat2) {
        self.push_logs(j);
    }
    /// One impact's Jacobian; returns this step's (ln R₁₁, ln |R₂₂|).
    #[inline]
    pub fn push_logs(&mut self, j: Mat2) -> (f64, f64) {
        let [q0, q1] = self.q;
        let v = [j[0][0] * q0 + j[0][1] * q1, j[1][0] * q0 + j[1][1] * q1];
        // J q⊥ with q⊥ = (−q1, q0)
        let w = [-j[0][0] * q1 + j[0][1] * q0, -j[1][0] * q1 + j[1][1] * q0];
        // |J q|: the square root of the sum of squares where neither can overflow or underflow
        // (libm's hypot costs ~40 instructions more, a noticeable share of a chaotic run)
        let m = v[0].abs().max(v[1].abs());
        let r11 = if m > 1e-150 && m < 1e150 { (v[0] * v[0] + v[1] * v[1]).sqrt() } else { v[0].hypot(v[1]) };
        let r22 = (v[0] * w[1] - v[1] * w[0]) / r11;
        self.q = [v[0] / r11, v[1] / r11];
        let (a, b) = (r11.ln(), r22.abs().ln());
        self.sum1 += a;
        self.sum2 += b;
        self.steps += 1;
        (a, b)
    }
    /// One impact's Jacobian and the flight's duration in box periods.
    #[inline]
    pub fn push_timed(&mut self, j: Mat2, periods: f64) {
        self.push(j);
        self.periods += periods;
    }
    /// (λ₁, λ₂) per impact, λ₁ ≥ λ₂ asymptotically; (NaN, NaN) before the first push.
    pub fn exponents_per_impact(&self) -> (f64, f64) {
        let n = self.steps as f64;
        (self.sum1 / n, self.sum2 / n)
    }
    /// (λ₁, λ₂) per box period, if durations were given with [`Lyapunov::push_timed`].
    pub fn exponents_per_period(&self) -> Option<(f64, f64)> {
        (self.periods > 0.0).then(|| (self.sum1 / self.periods, self.sum2 / self.periods))
    }
    /// Σ ln|det J| so far (= Σ ln R₁₁ + Σ ln R₂₂).
    pub fn log_det_sum(&self) -> f64 {
        self.sum1 + self.sum2
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Box periods accumulated by [`Lyapunov::push_timed`].
    pub fn periods(&self) -> f64 {
        self.periods
    }
}

/// Both exponents with standard errors from batch means, per unit of the durations pushed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub l1: f64,
    /// None with fewer than [`MIN_BLOCKS`] complete blocks.
    pub l1_se: Option<f64>,
    pub l2: f64,
    pub l2_se: Option<f64>,
    /// Map steps and total duration behind the estimate.
    pub steps: u64,
    pub duration: f64,
    /// Stretches between regeneration points behind a regenerative run's blocks (None otherwise).
    pub stretches: Option<u64>,
}

/// Complete blocks needed before a standard error is given.
pub const MIN_BLOCKS: usize = 16;
/// The same for a regenerative run, whose blocks do not grow until 2·BLOCKS are complete.
pub const REGENERATIVE_MIN_BLOCKS: usize = 32;
/// Blocks kept: when 2·BLOCKS are complete, neighbours merge and the block length doubles.
const BLOCKS: usize = 32;
/// Steps per block at the start (a short run of 64 steps has a standard error).
const FIRST_BLOCK: u64 = 4;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Block {
    l1: f64,
    l2: f64,
    duration: f64,
}

/// [`Lyapunov`] with batch means of the per-step growth ln R₁₁, ln |R₂₂| and of the durations,
/// for standard errors. Blocks start at 4 steps; 32–64 complete blocks are kept, so the block
/// length grows with the run (and outgrows the correlation time of the growth rates).
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovBlocks {
    acc: Lyapunov,
    len: u64,
    cur: Block,
    cur_steps: u64,
    blocks: Vec<Block>,
    /// Stretches closed by [`Self::cut`].
    cuts: u64,
}

impl Default for LyapunovBlocks {
    fn default() -> Self {
        Self::new()
    }
}

impl LyapunovBlocks {
    pub fn new() -> Self {
        LyapunovBlocks {
            acc: Lyapunov::new(),
            len: FIRST_BLOCK,
            cur: Block::default(),
            cur_steps: 0,
            blocks: Vec::with_capacity(2 * BLOCKS),
            cuts: 0,
        }
    }
    /// One impact's Jacobian and the flight's duration (box periods, or 1 for per-impact rates).
    #[inline]
    pub fn push_timed(&mut self, j: Mat2, duration: f64) {
        let (a, b) = self.acc.push_logs(j);
        self.acc.periods += duration;
        self.cur.l1 += a;
        self.cur.l2 += b;
        self.cur.duration += duration;
        self.cur_steps += 1;
        if self.cur_steps == self.len {
            self.close();
        }
    }
    /// The same for a regenerative run: blocks are the stretches between [`Self::cut`]s (points
    /// where the state is the same every time), not runs of a fixed number of steps, so that
    /// they are independent however long the correlations within a stretch.
    pub fn regenerative() -> Self {
        LyapunovBlocks { len: u64::MAX, ..Self::new() }
    }
    pub fn is_regenerative(&self) -> bool {
        self.len == u64::MAX
    }
    /// A regeneration point of a [`Self::regenerative`] run: the stretch under way is a block.
    pub fn cut(&mut self) {
        if self.cur_steps > 0 {
            self.close();
            self.cuts += 1;
        }
    }
    fn close(&mut self) {
        if self.blocks.capacity() == 0 {
            self.blocks.reserve_exact(2 * BLOCKS); // at most 2·BLOCKS are ever held
        }
        self.blocks.push(self.cur);
        self.cur = Block::default();
        self.cur_steps = 0;
        if self.blocks.len() == 2 * BLOCKS {
            for k in 0..BLOCKS {
                let (x, y) = (self.blocks[2 * k], self.blocks[2 * k + 1]);
                self.blocks[k] = Block { l1: x.l1 + y.l1, l2: x.l2 + y.l2, duration: x.duration + y.duration };
            }
            self.blocks.truncate(BLOCKS);
            self.len = self.len.saturating_mul(2);
        }
    }
    /// The running sums (all steps, including the incomplete block).
    pub fn lyapunov(&self) -> &Lyapunov {
        &self.acc
    }
    pub fn steps(&self) -> u64 {
        self.acc.steps
    }
    /// Complete blocks so far.
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }
    /// Exponents per unit duration over all steps, standard errors from the complete blocks;
    /// None before any duration was accumulated.
    pub fn estimate(&self) -> Option<Estimate> {
        let dur = self.acc.periods;
        if !(dur > 0.0) {
            return None;
        }
        Some(Estimate {
            l1: self.acc.sum1 / dur,
            l1_se: self.se(|b| b.l1),
            l2: self.acc.sum2 / dur,
            l2_se: self.se(|b| b.l2),
            steps: self.acc.steps,
            duration: dur,
            stretches: self.is_regenerative().then_some(self.cuts),
        })
    }
    /// Standard error of the ratio estimator λ = Σaᵢ/Στᵢ over K blocks (delta method):
    /// SE² = Σ(aᵢ − λτᵢ)² / (K(K − 1) τ̄²).
    fn se(&self, f: impl Fn(&Block) -> f64) -> Option<f64> {
        let k = self.blocks.len();
        if k < if self.is_regenerative() { REGENERATIVE_MIN_BLOCKS } else { MIN_BLOCKS } {
            return None;
        }
        let a: f64 = self.blocks.iter().map(&f).sum();
        let t: f64 = self.blocks.iter().map(|b| b.duration).sum();
        if !(t > 0.0) {
            return None;
        }
        let lam = a / t;
        let ss: f64 = self.blocks.iter().map(|b| (f(b) - lam * b.duration).powi(2)).sum();
        let tbar = t / k as f64;
        let se = (ss / (k * (k - 1)) as f64).sqrt() / tbar;
        se.is_finite().then_some(se)
    }
}

/// Outcome of driving a [`Bouncer`] through a Lyapunov window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LyapunovRun {
    /// All requested impacts were smooth map steps.
    Smooth(Lyapunov),
    /// The grain stuck to `side` at `t` after `steps` Jacobians: the stick-and-release map sends a
    /// whole neighbourhood to the release point (both exponents −∞, a superstable orbit or a
    /// stuck state), so no finite exponents are reported.
    Sticks { side: Side, t: PhaseTime, steps: u64 },
    /// The grain rides a wall for good or stopped hitting walls (no gravity) after `steps`.
    Ended { steps: u64 },
}

/// Drive `b` through `impacts` map steps (impacts + 1 impacts, starting wherever the caller's
/// transient left it) accumulating the exponents; stops at the first stick (see [`LyapunovRun`]).
/// Flight durations are recorded in box periods (sawtooth: internal time units). The sawtooth's
/// fixed walls make the time direction neutral: its exponents are (0, ln r_n), summing to ln r_n,
/// not MODEL.md's 2 ln r_n for moving walls.
pub fn lyapunov_run<S: Solver>(b: &mut Bouncer<S>, impacts: u64) -> LyapunovRun {
    let g = b.solver.column().g;
    let period = b.solver.period();
    let scale = if period.is_finite() { period } else { 1.0 };
    let mut lyap = Lyapunov::new();
    let mut prev: Option<(PhaseTime, ImpactPoint)> = None;
    while lyap.steps() < impacts {
        let Some(ev) = b.next() else {
            return LyapunovRun::Ended { steps: lyap.steps() };
        };
        match ev {
            Event::Impact { side, t, u_in, u_out, .. } => {
                let origin = prev.map_or(t, |p| p.0);
                let pt = ImpactPoint::from_impact(&b.solver, side, &t, u_in, u_out, &origin);
                if let Some((_, p)) = prev {
                    let j = impact_jacobian(&ImpactPoint { t: 0.0, ..p }, &pt, g, b.rn);
                    lyap.push_timed(j, pt.t / scale);
                }
                prev = Some((t, pt));
            }
            Event::Stick { side, t } => return LyapunovRun::Sticks { side, t, steps: lyap.steps() },
            Event::Release { .. } => {}
            Event::StuckForever { .. } | Event::Idle { .. } => return LyapunovRun::Ended { steps: lyap.steps() },
        }
    }
    LyapunovRun::Smooth(lyap)
}

/// (λ₁, λ₂) per impact over `impacts` map steps of `b`; `None` if the grain sticks, rides a wall
/// for good or goes idle within the window (see [`LyapunovRun`] for which).
pub fn lyapunov_of<S: Solver>(b: &mut Bouncer<S>, impacts: u64) -> Option<(f64, f64)> {
    match lyapunov_run(b, impacts) {
        LyapunovRun::Smooth(l) if l.steps() > 0 => Some(l.exponents_per_impact()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{assert_abs_diff_eq, assert_relative_eq};

    fn pt(t: f64, side: Side, v_out: f64, v_in: f64, wall_v: f64, wall_a: f64) -> ImpactPoint {
        ImpactPoint { t, side, v_out, v_in, wall_v, wall_a }
    }

    #[test]
    fn determinant_is_rn_squared_times_relative_velocity_ratio() {
        let (g, r) = (1.0, 0.8);
        // a bottom impact: v_in = −1.3, W = 0.4 → v_out = W − r(v_in − W) = 1.76
        let a = pt(0.0, Side::Bottom, 0.4 - r * (-1.3 - 0.4), -1.3, 0.4, -3.0);
        let s = 0.37;
        let v_arr = a.v_out - g * s;
        let b = pt(s, Side::Top, 0.0, v_arr, -0.2, 5.0);
        let j = impact_jacobian(&a, &b, g, r);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let want = r * r * (a.v_in - a.wall_v) / (b.v_in - b.wall_v);
        assert!((det - want).abs() < 1e-14 * want.abs(), "{det} vs {want}");
    }

    /// ln R₁₁ of a step against its closed form at every scale, the extremes included (where
    /// the sum of squares would overflow or underflow and the step falls back on hypot): a
    /// scaled rotation k·R(θ) stretches every direction by k, so R₁₁ = k, and R₂₂ = det/R₁₁ = k.
    #[test]
    fn lyapunov_step_logs_at_every_scale() {
        let (c, sn) = (0.6, 0.8);
        for e in [-300, -200, -151, -149, -20, 0, 20, 149, 151, 200, 300] {
            let k = 10f64.powi(e);
            let mut l = Lyapunov::new();
            for _ in 0..3 {
                let (a, b) = l.push_logs([[k * c, -k * sn], [k * sn, k * c]]);
                assert_relative_eq!(a, k.ln(), max_relative = 1e-15);
                if e.abs() < 150 {
                    assert_relative_eq!(b, k.ln(), max_relative = 1e-14, epsilon = 1e-15);
                }
            }
        }
    }

    #[test]
    fn multipliers_real_complex_and_ordered() {
        let m = multipliers([[-1.2, 0.0], [0.0, 0.5]]);
        assert_eq!(m, [(-1.2, 0.0), (0.5, 0.0)]);
        // rotation by 90° scaled by 0.5: ±0.5i
        let c = multipliers([[0.0, -0.5], [0.5, 0.0]]);
        assert!((c[0].0).abs() < 1e-16 && (c[0].1 - 0.5).abs() < 1e-16 && c[1].1 < 0.0);
        // tiny second eigenvalue survives (no cancellation): diag(1e8, 1e-8) rotated
        let (cs, sn) = (0.6f64, 0.8f64);
        let d = [[1e8, 0.0], [0.0, 1e-8]];
        let rot = [[cs, -sn], [sn, cs]];
        let rinv = [[cs, sn], [-sn, cs]];
        let m = multipliers(mat_mul(&mat_mul(&rot, &d), &rinv));
        assert!((m[0].0 / 1e8 - 1.0).abs() < 1e-14);
        assert!((m[1].0 / 1e-8 - 1.0).abs() < 1e-6);
    }

    /// Diagonal Jacobians diag(e^{x}, e^{y}) with x, y uniform: the exponents are the means and
    /// the standard errors σ/√n of independent steps; unit durations.
    #[test]
    fn block_standard_error_of_independent_steps() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 1 << 16;
        let mut l = LyapunovBlocks::new();
        for _ in 0..n {
            // x ~ U(0, 2): mean 1, σ = 2/√12; y ~ U(−3, −1): mean −2, same σ (x > y, so the frame
            // stays on the first axis and R₁₁ = e^x exactly)
            let x = 2.0 * rng.random::<f64>();
            let y = -3.0 + 2.0 * rng.random::<f64>();
            l.push_timed([[x.exp(), 0.0], [0.0, y.exp()]], 1.0);
        }
        let e = l.estimate().unwrap();
        let want = (2.0 / 12f64.sqrt()) / (n as f64).sqrt();
        assert_eq!(e.steps, n);
        assert!(l.blocks() >= BLOCKS && l.blocks() < 2 * BLOCKS);
        // the batch-means SE of K ≈ 32–64 blocks scatters by about 1/√(2K) ≈ 12%
        let (s1, s2) = (e.l1_se.unwrap(), e.l2_se.unwrap());
        assert_relative_eq!(s1, want, max_relative = 0.3);
        assert_relative_eq!(s2, want, max_relative = 0.3);
        // and the estimates lie within 4 SE of the true means
        assert_abs_diff_eq!(e.l1, 1.0, epsilon = 4.0 * want);
        assert_abs_diff_eq!(e.l2, -2.0, epsilon = 4.0 * want);
    }

    /// Durations enter as a ratio: the same steps with every duration doubled halve λ and its SE.
    #[test]
    fn block_estimate_is_per_unit_duration() {
        let (mut a, mut b) = (LyapunovBlocks::new(), LyapunovBlocks::new());
        for k in 0..5000 {
            let x = 0.5 + 0.3 * ((k * 7919) % 13) as f64 / 13.0;
            let j = [[x.exp(), 0.1], [0.0, (-x).exp()]];
            let d = 0.4 + 0.1 * ((k * 104_729) % 7) as f64 / 7.0;
            a.push_timed(j, d);
            b.push_timed(j, 2.0 * d);
        }
        let (ea, eb) = (a.estimate().unwrap(), b.estimate().unwrap());
        assert_relative_eq!(ea.l1, 2.0 * eb.l1, max_relative = 1e-12);
        assert_relative_eq!(ea.l1_se.unwrap(), 2.0 * eb.l1_se.unwrap(), max_relative = 1e-12);
        // too few blocks: no standard error
        let mut c = LyapunovBlocks::new();
        for _ in 0..(FIRST_BLOCK * MIN_BLOCKS as u64 - 1) {
            c.push_timed([[2.0, 0.0], [0.0, 0.5]], 1.0);
        }
        assert!(c.estimate().unwrap().l1_se.is_none());
        assert!(LyapunovBlocks::new().estimate().is_none());
    }

    /// The batch-means standard error against its textbook value: 16 complete blocks of 4 steps
    /// of unit duration, each step a rotation scaled by e^x (which stretches every tangent
    /// direction by e^x, so ln R₁₁ = ln |R₂₂| = x whatever the frame), x alternating block by
    /// block between 1 + δ and 1 − δ: block rates 1 ± δ, mean 1, sample standard deviation
    /// δ√(16/15), so the standard error of the mean is δ√(16/15)/√16 = δ/√15 (the K − 1 of an
    /// unbiased variance, not K).
    #[test]
    fn block_standard_error_is_the_sample_deviation_over_root_k() {
        let (delta, c, sn) = (0.3, 0.6, 0.8);
        let mut l = LyapunovBlocks::new();
        for b in 0..MIN_BLOCKS {
            let k = f64::exp(if b % 2 == 0 { 1.0 + delta } else { 1.0 - delta });
            for _ in 0..FIRST_BLOCK {
                l.push_timed([[k * c, -k * sn], [k * sn, k * c]], 1.0);
            }
        }
        assert_eq!(l.blocks(), MIN_BLOCKS);
        let e = l.estimate().unwrap();
        for (lam, se) in [(e.l1, e.l1_se), (e.l2, e.l2_se)] {
            assert_relative_eq!(lam, 1.0, max_relative = 1e-14);
            assert_relative_eq!(se.unwrap(), delta / 15f64.sqrt(), max_relative = 1e-12);
        }
    }

    /// A regenerative run's blocks are the stretches between cuts, whatever their lengths: 32
    /// stretches alternating between 3 steps of growth e^(1+δ) and 7 of e^(1−δ) (a unit duration
    /// each) give λ = (3(1+δ) + 7(1−δ))/10 over all steps, and the ratio estimator's error over
    /// the 32 stretches, SE² = Σ(aᵢ − λτᵢ)²/(K(K−1)τ̄²) with τ̄ = 5; fixed blocks of 4 steps would
    /// cut across them. Below 32 stretches there is no standard error.
    #[test]
    fn regenerative_blocks_are_the_stretches_between_cuts() {
        let delta = 0.3;
        let mut l = LyapunovBlocks::regenerative();
        let (mut a, mut t) = (vec![], vec![]);
        for b in 0..REGENERATIVE_MIN_BLOCKS {
            let (n, g): (u32, f64) = if b % 2 == 0 { (3, 1.0 + delta) } else { (7, 1.0 - delta) };
            for _ in 0..n {
                // a rotation scaled by e^g: both growth rates are g whatever the frame
                l.push_timed([[g.exp() * 0.6, -g.exp() * 0.8], [g.exp() * 0.8, g.exp() * 0.6]], 1.0);
            }
            a.push(n as f64 * g);
            t.push(n as f64);
            assert_eq!(l.estimate().unwrap().l1_se, None, "an error from {} stretches", b);
            l.cut();
        }
        assert_eq!(l.blocks(), REGENERATIVE_MIN_BLOCKS);
        let e = l.estimate().unwrap();
        assert_eq!(e.stretches, Some(REGENERATIVE_MIN_BLOCKS as u64));
        let lam = a.iter().sum::<f64>() / t.iter().sum::<f64>();
        assert_relative_eq!(lam, (3.0 * (1.0 + delta) + 7.0 * (1.0 - delta)) / 10.0, max_relative = 1e-15);
        assert_relative_eq!(e.l1, lam, max_relative = 1e-13);
        assert_relative_eq!(e.l2, lam, max_relative = 1e-13);
        let k = a.len() as f64;
        let ss: f64 = a.iter().zip(&t).map(|(ai, ti)| (ai - lam * ti).powi(2)).sum();
        let want = (ss / (k * (k - 1.0))).sqrt() / 5.0;
        assert_relative_eq!(e.l1_se.unwrap(), want, max_relative = 1e-12);
        // an empty stretch is no block
        l.cut();
        assert_eq!(l.blocks(), REGENERATIVE_MIN_BLOCKS);
    }

    #[test]
    fn lyapunov_of_diagonal_product() {
        let mut l = Lyapunov::new();
        for _ in 0..1000 {
            l.push_timed([[2.0, 0.3], [0.0, 0.25]], 0.5);
        }
        let (a, b) = l.exponents_per_impact();
        assert!((a - 2f64.ln()).abs() < 1e-3 && (b - 0.25f64.ln()).abs() < 1e-3);
        assert!((l.log_det_sum() - 1000.0 * 0.5f64.ln()).abs() < 1e-10);
        let (pa, _) = l.exponents_per_period().unwrap();
        assert!((pa - 2.0 * a).abs() < 1e-12);
    }
}
