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
        let w = s.wall_velocity(tau);
        let g = s.column().g;
        ImpactPoint {
            t: t.since(origin, s.period()),
            side,
            v_out: u_out + w,
            v_in: u_in + w,
            wall_v: w,
            // y″ = −g − Aα″
            wall_a: -g - s.rel_accel(s.piece_of(tau), tau),
        }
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

/// Eigenvalues of `m` as (re, im) pairs, larger modulus first; a complex pair has im > 0 first.
/// Real ones are computed without cancellation (μ₁ = (tr + sgn(tr)√Δ)/2, μ₂ = det/μ₁), so a
/// period doubling reads as a real multiplier through −1, a saddle-node as one through +1.
pub fn multipliers(m: Mat2) -> [(f64, f64); 2] {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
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
        let [q0, q1] = self.q;
        let v = [j[0][0] * q0 + j[0][1] * q1, j[1][0] * q0 + j[1][1] * q1];
        // J q⊥ with q⊥ = (−q1, q0)
        let w = [-j[0][0] * q1 + j[0][1] * q0, -j[1][0] * q1 + j[1][1] * q0];
        let r11 = v[0].hypot(v[1]);
        let r22 = (v[0] * w[1] - v[1] * w[0]) / r11;
        self.q = [v[0] / r11, v[1] / r11];
        self.sum1 += r11.ln();
        self.sum2 += r22.abs().ln();
        self.steps += 1;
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
