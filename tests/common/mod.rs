//! Independent slow reference for the first wall impact, written from MODEL.md's formulas only
//! (no call into the crate's wall motions or solvers), shared by the solver tests.
#![allow(dead_code)]
// `!(err <= tol)` on purpose: a NaN fails the checks (as in the crate)
#![allow(clippy::neg_cmp_op_on_partial_ord)]
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shallowbox::impact::{Column, Flight, ParabolicSolver, SineSolver, Solver, VState};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, Sine};
use std::f64::consts::PI;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Which wall, for the reference (kept apart from the crate's `Side` on purpose).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wall {
    Bottom,
    Top,
}

/// A drive written out from MODEL.md: Z±(t) = ±h/2 + A α(t).
#[derive(Debug, Clone, Copy)]
pub enum Drive {
    /// α = cos ωt.
    Sine { amp: f64, omega: f64 },
    /// The four arcs of MODEL.md's table (arc k from τ_k to τ_{k+1}: 0, βT/2, βT, (1+β)T/2, T).
    Parabolic { amp: f64, omega: f64, beta: f64 },
}

/// a + b = s + e exactly (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// a = hi + lo exactly with hi on 26 significant bits (Veltkamp's split).
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2²⁷ + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// a·b = p + e exactly (Dekker's product, from the halves' four exact products).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// Σ terms with the rounding errors of the running sum carried along (Ogita–Rump–Oishi Sum2):
/// within ε/2 of the exact sum relative, plus ~n²ε² Σ|terms| (~10⁻²⁹ for the phases here).
fn exact_sum(terms: &[f64]) -> f64 {
    let (mut s, mut c) = (0.0, 0.0);
    for &t in terms {
        let (s1, e) = two_sum(s, t);
        s = s1;
        c += e;
    }
    s + c
}

/// Where an instant falls among the parabolic arcs: arc `k`, its signed distance `x` from the
/// arc's extremum (τ = 0, βT, βT, T for arcs 0..3), the length `l` of the half-period the arc
/// belongs to (βT for arcs 0, 1, (1−β)T for arcs 2, 3) and the time `to_end` to the arc's end.
#[derive(Debug, Clone, Copy)]
pub struct ArcPoint {
    pub k: usize,
    pub x: f64,
    pub l: f64,
    pub to_end: f64,
}

impl Drive {
    pub fn period(&self) -> f64 {
        match *self {
            Drive::Sine { omega, .. } | Drive::Parabolic { omega, .. } => 2.0 * PI / omega,
        }
    }
    pub fn amp(&self) -> f64 {
        match *self {
            Drive::Sine { amp, .. } | Drive::Parabolic { amp, .. } => amp,
        }
    }

    /// (A α(t), A α′(t)) for any t ≥ 0.
    pub fn wall(&self, t: f64) -> (f64, f64) {
        self.wall_after(t, 0.0)
    }

    /// (A α, A α′) at t0 + s. For the parabolic arcs the sum, the reduction to a phase and the
    /// distance from the arc's extremum are taken without rounding (below), so that the value
    /// keeps its relative precision on the short arcs of β near 0 or 1, where |α′| ~ 4/(βT)
    /// or 4/((1−β)T) turns any rounding of the time into a large error of the position.
    pub fn wall_after(&self, t0: f64, s: f64) -> (f64, f64) {
        match *self {
            Drive::Sine { amp, omega } => {
                let (sn, c) = (omega * (t0 + s)).sin_cos();
                (amp * c, -amp * omega * sn)
            }
            Drive::Parabolic { amp, .. } => {
                let ArcPoint { k, x, l, .. } = self.arc_after(t0, s);
                // MODEL.md's table in the distance x from each arc's extremum, with b = βT and
                // c = (1−β)T: arc 0, τ = x: (b² − 4τ²)/b² = (b − 2x)(b + 2x)/b²; arc 1,
                // τ = b + x: (2τ − b)(2τ − 3b)/b² = −(b − 2x)(b + 2x)/b²; arc 2, τ = b + x:
                // (2τ + (1−3β)T)(2τ − (1+β)T)/c² = −(c − 2x)(c + 2x)/c²; arc 3, τ = T + x:
                // (2τ − (3−β)T)((1+β)T − 2τ)/c² = (c − 2x)(c + 2x)/c². Each factor is a
                // difference of at most 2l with x exact, so α is good to a few ε absolute.
                let sign = if k == 0 || k == 3 { 1.0 } else { -1.0 };
                let a = sign * (l - 2.0 * x) * (l + 2.0 * x) / (l * l);
                let da = -sign * 8.0 * x / (l * l);
                (amp * a, amp * da)
            }
        }
    }

    /// The arc holding t0 + s ≥ 0 (parabolic drive only). T = 2π/ω is taken as the period (the
    /// value the crate uses too); βT = bh + bl and n·T = ph + pl (n the period count) are split
    /// into pairs of f64, so the distances from the extrema and ends are exact sums of f64 terms.
    /// The arc is chosen by comparisons rounded to an ulp: next to a joint either neighbour is
    /// then taken. Both agree there to a few ε in α (α is C¹, and the arcs' half-period l is βT
    /// rounded to its leading part bh, which moves α by up to 2ε at βT/2), far below the gap's
    /// rounding.
    pub fn arc_after(&self, t0: f64, s: f64) -> ArcPoint {
        let (tp, bh, bl, c) = self.arcs_split();
        // n·T = n·th + n·tl, both products exact (th, tl on 26 bits) while n < 2²⁶
        let (th, tl) = split(tp);
        let phase = |n: f64| {
            let (ph, pl) = (n * th, n * tl);
            (exact_sum(&[t0, s, -ph, -pl]), ph, pl)
        };
        // t0 + s ≥ 0: truncation is the floor
        let mut n = ((t0 + s) / tp) as i64 as f64;
        assert!(n < 6.7e7, "arc_after: {n} periods on");
        let (mut tau, mut ph, mut pl) = phase(n);
        if tau < 0.0 {
            n -= 1.0;
            (tau, ph, pl) = phase(n);
        } else if tau >= tp {
            n += 1.0;
            (tau, ph, pl) = phase(n);
        }
        // t0 + s − n·T − (ch + cl), exactly summed
        let from = |ch: f64, cl: f64| exact_sum(&[t0, s, -ph, -pl, -ch, -cl]);
        if tau < 0.5 * bh {
            ArcPoint { k: 0, x: tau, l: bh, to_end: -from(0.5 * bh, 0.5 * bl) }
        } else if tau < bh {
            let x = from(bh, bl);
            ArcPoint { k: 1, x, l: bh, to_end: -x }
        } else if tau < 0.5 * (tp + bh) {
            // the end (T + βT)/2: T/2 and the two halves of βT, exact
            let to_end = -exact_sum(&[t0, s, -ph, -pl, -0.5 * tp, -0.5 * bh, -0.5 * bl]);
            ArcPoint { k: 2, x: from(bh, bl), l: c, to_end }
        } else {
            let x = from(tp, 0.0);
            ArcPoint { k: 3, x, l: c, to_end: -x }
        }
    }

    /// The parabolic drive's half-periods (βT, (1−β)T), as `arc_after` takes them: the
    /// lengths l of arcs 0, 1 and of arcs 2, 3 (each arc is l/2 long).
    pub fn half_periods(&self) -> (f64, f64) {
        let (_, bh, _, c) = self.arcs_split();
        (bh, c)
    }

    /// T = 2π/ω, βT = bh + bl exactly, and (1−β)T = T − βT rounded once.
    fn arcs_split(&self) -> (f64, f64, f64, f64) {
        let Drive::Parabolic { omega, beta, .. } = *self else { panic!("not a parabolic drive") };
        let tp = 2.0 * PI / omega;
        let (bh, bl) = two_prod(beta, tp);
        (tp, bh, bl, exact_sum(&[tp, -bh, -bl]))
    }

    /// A α″ on arc k of the parabolic drive whose half-period length is l: ∓8A/l² (arcs 0, 3
    /// about the top, 1, 2 about the bottom).
    pub fn arc_accel(&self, k: usize, l: f64) -> f64 {
        let sign = if k == 0 || k == 3 { -1.0 } else { 1.0 };
        sign * 8.0 * self.amp() / (l * l)
    }

    /// max |A α″|: Aω² for the sine, 8A/(min(β, 1−β) T)² for the parabolic arcs.
    pub fn accel_bound(&self) -> f64 {
        match *self {
            Drive::Sine { amp, omega } => amp * omega * omega,
            Drive::Parabolic { amp, omega, beta } => {
                let l = beta.min(1.0 - beta) * 2.0 * PI / omega;
                8.0 * amp / (l * l)
            }
        }
    }

    /// max |A α′|: Aω for the sine, 4A/(min(β, 1−β) T) for the parabolic arcs (8A|x|/l² with
    /// |x| ≤ l/2).
    pub fn speed_bound(&self) -> f64 {
        match *self {
            Drive::Sine { amp, omega } => amp * omega,
            Drive::Parabolic { amp, omega, beta } => 4.0 * amp / (beta.min(1.0 - beta) * 2.0 * PI / omega),
        }
    }
}

/// What the reference concluded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefOutcome {
    /// First contact with `wall` after `s`; `rate` = gap slope there (< 0), `scale` bounds the
    /// magnitude of the terms the gap is summed from (for its rounding error).
    Hit { wall: Wall, s: f64, rate: f64, scale: f64 },
    /// No contact in (0, horizon].
    Miss,
    /// A near-tangency the bound could not decide at the finest cell: do not compare.
    Ambiguous,
}

/// A grain's gap to each wall over its flight, as the reference's root search sees it.
pub trait Gap {
    /// Gap to `wall` after s and its slope.
    fn gap(&self, wall: Wall, s: f64) -> (f64, f64);
    /// Bound M on |gap″| (the gap is C¹ with M-Lipschitz slope, also across the parabolic joints).
    fn curvature_bound(&self) -> f64;
    /// Magnitude of the terms the gap after s is summed from (its rounding is a few ε of it).
    fn scale(&self, s: f64) -> f64;
    /// The drive's period (the search samples the gap every fiftieth of it, or 0.01 if shorter).
    fn period(&self) -> f64;
    /// For a start on `wall` moving away from it: a time s₁ > 0 with the gap positive on
    /// (0, s₁], from which the search may start. By default f(0) = 0, f′(0) > 0:
    /// f(s) ≥ f′(0) s − M s²/2 ≥ f′(0) s / 2 > 0 on (0, f′(0)/M]. `None`: not moving away.
    fn lift_off(&self, wall: Wall) -> Option<f64> {
        let (_, fp) = self.gap(wall, 0.0);
        (fp > 0.0).then(|| fp / self.curvature_bound())
    }
}

/// Earliest contact with either wall in (0, horizon]. `leaving`: the grain starts on that wall
/// moving away from it (its contact at s = 0 is the one just left and never counts). A start
/// the gap cannot resolve (closed, or no provable lift-off) is `Ambiguous`. Where one wall's
/// search is undecided from some time on, the other wall's first contact before that time is
/// still the answer (that gap is proven open up to it); one at or after it is `Ambiguous`.
pub fn first_impact<G: Gap + ?Sized>(p: &G, horizon: f64, leaving: Option<Wall>) -> RefOutcome {
    let mut best: Option<(Wall, f64, f64)> = None;
    let mut end = horizon;
    let mut undecided = f64::INFINITY;
    for wall in [Wall::Bottom, Wall::Top] {
        match first_root(p, wall, end, leaving == Some(wall)) {
            Root::Found(s, rate) => {
                best = Some((wall, s, rate));
                end = s;
            }
            Root::None => {}
            Root::Ambiguous(from) => {
                undecided = from;
                end = from;
            }
        }
    }
    match best {
        Some((wall, s, rate)) if s < undecided => RefOutcome::Hit { wall, s, rate, scale: p.scale(s) },
        _ if undecided.is_finite() => RefOutcome::Ambiguous,
        _ => RefOutcome::Miss,
    }
}

// Dense sampling made rigorous by the curvature bound M ≥ |f″| (f the gap):
// on a cell [a, b] of width h with f(a), f(b) > 0 there is no root if
//   (i)  min(f(a), f(b)) > M h²/8  (f lies above its chord minus M h²/8), or
//   (ii) f′(a) ≥ M h (f′ ≥ 0 on the cell, so f ≥ f(a)), or
//   (iii) f′(b) ≤ −M h (f′ ≤ 0 on the cell, so f ≥ f(b));
// a cell with f(a) > 0 ≥ f(b) and f′(a) + M h < 0 has f strictly decreasing, so its root is
// unique and bisection finds it to the last bit. Any other cell is halved, left half first,
// so the first root is never passed; a cell narrower than `H_MIN` (or than 10⁻⁷ of its start
// time, so that lift-offs at tiny speeds stay resolvable) that none of these tests decides is
// a tangency within ~M h² of zero and is reported as ambiguous.
fn first_root<G: Gap + ?Sized>(p: &G, wall: Wall, horizon: f64, leaving: bool) -> Root {
    let m = p.curvature_bound();
    let mut a = 0.0;
    let (mut fa, mut fpa) = p.gap(wall, 0.0);
    if leaving {
        let Some(s1) = p.lift_off(wall) else { return Root::Ambiguous(0.0) };
        a = s1;
        if a >= horizon {
            return Root::None;
        }
        (fa, fpa) = p.gap(wall, a);
    }
    if !(fa > 0.0) {
        return Root::Ambiguous(0.0);
    }
    let cell = (0.02 * p.period()).min(0.01);
    while a < horizon {
        let b = (a + cell).min(horizon);
        let (fb, fpb) = p.gap(wall, b);
        match search_cell(p, wall, m, a, b, fa, fpa, fb, fpb) {
            Root::None => {}
            r => return r,
        }
        (a, fa, fpa) = (b, fb, fpb);
    }
    Root::None
}

#[allow(clippy::too_many_arguments)]
fn search_cell<G: Gap + ?Sized>(
    p: &G,
    wall: Wall,
    m: f64,
    a: f64,
    b: f64,
    fa: f64,
    fpa: f64,
    fb: f64,
    fpb: f64,
) -> Root {
    let h = b - a;
    if fb > 0.0 && (fa.min(fb) > 0.125 * m * h * h || fpa >= m * h || fpb <= -m * h) {
        return Root::None;
    }
    if fb <= 0.0 && fpa + m * h < 0.0 {
        return bisect(p, wall, a, b);
    }
    let c = a + 0.5 * h;
    if h < H_MIN.min(1e-7 * a) || !(c > a && c < b) {
        // the cells before `a` were cleared (left halves first): the gap is open up to it
        return Root::Ambiguous(a);
    }
    let (fc, fpc) = p.gap(wall, c);
    if fc <= 0.0 {
        return search_cell(p, wall, m, a, c, fa, fpa, fc, fpc);
    }
    match search_cell(p, wall, m, a, c, fa, fpa, fc, fpc) {
        Root::None => search_cell(p, wall, m, c, b, fc, fpc, fb, fpb),
        r => r,
    }
}

fn bisect<G: Gap + ?Sized>(p: &G, wall: Wall, mut lo: f64, mut hi: f64) -> Root {
    loop {
        let mid = lo + 0.5 * (hi - lo);
        if mid <= lo || mid >= hi {
            break;
        }
        if p.gap(wall, mid).0 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s = 0.5 * (lo + hi);
    Root::Found(s, p.gap(wall, s).1)
}

/// Narrowest cell the reference halves to (internal time units; or 10⁻⁷ of the cell's start
/// time where that is narrower). A cell decides a root once f′(a) + M h < 0: at β near 0 or 1
/// the short arcs' M ~ 10¹⁰ ask for h below 10⁻¹⁰ (at 10⁻⁹ most flights there were undecided).
pub const H_MIN: f64 = 1e-12;

enum Root {
    Found(f64, f64),
    None,
    /// Undecided from this time on (no contact before it).
    Ambiguous(f64),
}

/// A grain in flight from lab height z0 and velocity v0 at time t0, half-gap d, gravity g.
#[derive(Debug, Clone, Copy)]
pub struct Problem {
    pub drive: Drive,
    pub d: f64,
    pub g: f64,
    pub t0: f64,
    pub z0: f64,
    pub v0: f64,
}

impl Problem {
    /// Earliest contact with either wall in (0, horizon], for a start the lab-frame gap
    /// resolves (`assert_resolvable`).
    pub fn first_impact(&self, horizon: f64, leaving: Option<Wall>) -> RefOutcome {
        self.assert_resolvable(horizon, leaving);
        first_impact(self, horizon, leaving)
    }

    /// The start is strictly inside the box, or leaves `leaving` fast enough that the gap is
    /// positive at the lift-off time f′(0)/M (if that is within the horizon).
    pub fn assert_resolvable(&self, horizon: f64, leaving: Option<Wall>) {
        for wall in [Wall::Bottom, Wall::Top] {
            let (f, fp) = self.gap(wall, 0.0);
            if leaving == Some(wall) {
                assert!(fp > 0.0, "a leaving start must move away from its wall");
                let s1 = fp / self.curvature_bound();
                let f1 = self.gap(wall, s1).0;
                assert!(s1 >= horizon || f1 > 0.0, "gap {f1} after leaving: too close to round-off");
            } else {
                assert!(f > 0.0, "the reference starts strictly inside the box");
            }
        }
    }
}

impl Gap for Problem {
    /// Bottom z − Aα + d, top d + Aα − z (MODEL.md: centre in [Z₋ + ½, Z₊ − ½],
    /// z(s) = z0 + v0 s − g s²/2).
    fn gap(&self, wall: Wall, s: f64) -> (f64, f64) {
        let z = self.z0 + self.v0 * s - 0.5 * self.g * s * s;
        let v = self.v0 - self.g * s;
        let (w, wv) = self.drive.wall_after(self.t0, s);
        match wall {
            Wall::Bottom => (z - w + self.d, v - wv),
            Wall::Top => (self.d + w - z, wv - v),
        }
    }

    /// g + max |Aα″|.
    fn curvature_bound(&self) -> f64 {
        self.g + self.drive.accel_bound()
    }

    fn scale(&self, s: f64) -> f64 {
        self.z0.abs() + (self.v0 * s).abs() + 0.5 * self.g * s * s + self.drive.amp() + self.d
    }

    fn period(&self) -> f64 {
        self.drive.period()
    }
}

/// Unit roundoff of f64.
pub const EPS: f64 = f64::EPSILON;

/// Time tolerance for comparing a solver's impact time with the reference's: 1e-12 relative,
/// plus the conditioning of the root itself. Each side sums the gap from terms of size ≤ `scale`
/// with error ≲ 4 ε scale, which moves a root with slope `rate` by that over |rate|; the two
/// computations are independent, hence twice that. Negligible (≲ 1e-15) unless the contact is
/// nearly tangent.
pub fn time_tol(s: f64, rate: f64, scale: f64) -> f64 {
    1e-12 * s + 8.0 * EPS * scale / rate.abs()
}

/// How far in time a root with gap slope `rate` can move when the gap is off by at most `delta`
/// and |gap″| ≤ `m`: the first zero of |rate| x − m x²/2 − delta, 2 delta/(|rate| +
/// √(rate² − 2 m delta)) (δ/|rate| for a steep root, at most √(2δ/m)). `None` where
/// rate² ≤ 2 m delta: a near-tangency that the gap's resolution cannot place in time (the
/// linear estimate δ/|rate| grows without bound there), to be judged by the gap instead.
pub fn root_shift(rate: f64, delta: f64, m: f64) -> Option<f64> {
    let r = rate.abs();
    let disc = r * r - 2.0 * m * delta;
    (disc > 0.0).then(|| 2.0 * delta / (r + disc.sqrt()))
}

/// Whether the gap to `wall` stays above −`floor` on [a, b] (floor > 0): sampled at spacing h
/// with m h²/8 ≤ floor/2, each sample ≥ −floor/2, so that between samples (the gap lies above
/// its chord less m h²/8) it cannot dip below −floor. False if that takes over 4096 samples.
pub fn stays_above<G: Gap + ?Sized>(p: &G, wall: Wall, a: f64, b: f64, floor: f64) -> bool {
    if !(b > a) {
        return true;
    }
    let h = (4.0 * floor / p.curvature_bound()).sqrt();
    let n = ((b - a) / h).ceil().max(1.0);
    if !(n <= 4096.0) {
        return false;
    }
    let n = n as usize;
    (0..=n).all(|i| p.gap(wall, a + (b - a) * (i as f64 / n as f64)).0 >= -0.5 * floor)
}

/// The parabolic solver's own error, beyond the rounding of the gap that `time_tol` counts:
/// bounds (δu, δy) on its wall-frame velocity and height after a flight of length s from lab
/// velocity v0 (the sine solver has no such term: its root search ends at round-off).
///
/// The solver's drive is MODEL.md's with the arcs' ends and accelerations rounded to f64 (T =
/// 2π/ω itself is the period both take, and the solver's clock holds period starts exactly).
/// With the half-periods l_d = βT, l_u = (1−β)T, the arcs' |Aα″| a_d = 8A/l_d², a_u = 8A/l_u²,
/// and ε = 2⁻⁵² (ulp(x) ≤ ε x):
/// - the inner joints βT/2, βT, (1+β)T/2 are within ½ ulp(βT/2), ½ ulp(βT) and ¾ ulp(T) of
///   their f64 values. Crossing one leaves the velocity off by the jump of the acceleration
///   there times that: the jumps 2a_d, |a_u − a_d|, 2a_u give at most
///   ε (3 a_d l_d + 3 a_u T) a period;
/// - the accelerations are rounded (≤ 4ε relative): over a whole half-period the two arcs'
///   changes of velocity, ∓a l/2, cancel, a partial one at either end of the flight does not,
///   ≤ 2 · 4ε max(a_d l_d, a_u l_u)/2; the relative accelerations −g − Aα″ are rounded once
///   more (½ ulp each), which does not cancel: ≤ ε ((a_d + g) l_d + (a_u + g) l_u) a period;
/// - from the flight's second period start on, the state is the lab-frame parabola from the
///   start, so at any instant at most the two periods before that have entered, or the one
///   since the last period start (three periods of the last term with the partial ones);
/// - that parabola starts from the lab velocity the solver's own arcs give the start phase τ₀:
///   the wall's velocity a·x there is off by a times the error of x, the distance from the
///   arc's extremum (βT within ½ ulp for arcs 1, 2, as is each difference), ≤ a ulp(l_d) +
///   ε a l (a, l those of the arc holding τ₀, or of either arc within a few ulps of a joint),
///   plus 4ε max |Aα′| (its acceleration). This offset δv₀ stays in the lab parabola: it moves
///   the height by δv₀ s over the whole flight. (At β near 1 the arcs about βT ≈ T have
///   |Aα″| ~ 10¹⁰ at small A, so a start there has its lab velocity off by up to ~10⁻⁹.) Its
///   height there is off by ≤ max |Aα′| ε T/2, which the next term covers for any flight that
///   reaches the reset (s > T);
/// - every update u += a s and the parabola's velocity round once: ≤ 16 of them, each
///   ≤ ε (|u| + |a s|) with |u| ≤ |v| + max |Aα′|, |a s| ≤ 2 max |Aα′| + g s (an arc swings
///   the wall's velocity by at most twice its bound) and |v| ≤ |v0| + g s.
///
/// δy ≤ δv₀ s + δu min(s, 2T) (the velocity's error over the time since the last reset), plus
/// the height's rounding at each arc end, which the gap's scale (≥ d) counts. Each term scales
/// with the arcs it comes from, so that at β near 0 or 1 the short arcs' large accelerations
/// enter with their short lengths.
pub fn parabolic_drift(drive: &Drive, g: f64, tau0: f64, v0: f64, s: f64) -> (f64, f64) {
    let Drive::Parabolic { amp, beta, .. } = *drive else { return (0.0, 0.0) };
    let period = drive.period();
    let (ld, lu) = (beta * period, (1.0 - beta) * period);
    let (ad, au) = (8.0 * amp / (ld * ld), 8.0 * amp / (lu * lu));
    let joints = 3.0 * ad * ld + 3.0 * au * period;
    let accel = 4.0 * (ad * ld).max(au * lu) + 3.0 * ((ad + g) * ld + (au + g) * lu);
    let updates = 16.0 * (v0.abs() + 2.0 * g * s + 3.0 * drive.speed_bound());
    let du = EPS * (2.0 * joints + accel + updates);
    // the start's arc, or either arc next to a joint within 4 ulp(T) of τ₀
    let near = 4.0 * ulp(period);
    let start = [tau0 - near, tau0, tau0 + near].map(|t| {
        let k = drive.arc_after(t.clamp(0.0, period * (1.0 - EPS)), 0.0).k;
        if k < 2 {
            (ad, ld)
        } else {
            (au, lu)
        }
    });
    let (a0, l0) = start.iter().fold((0.0f64, 0.0f64), |(a, l), &(ak, lk)| (a.max(ak), l.max(lk)));
    let dv0 = a0 * ulp(ld) + EPS * (a0 * l0 + 4.0 * drive.speed_bound());
    (du, dv0 * s + du * s.min(2.0 * period))
}

// ---- comparison harness: a solver against the reference on seeded random states ----

/// One parameter point: the drive, box height and gravity.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub drive: Drive,
    pub h: f64,
    pub g: f64,
}

#[derive(Debug, Default)]
pub struct Tally {
    pub flights: usize,
    pub impacts: usize,
    pub horizons: usize,
    pub ambiguous: usize,
    /// flights the solver ended on a wall the exact gap came within the state's resolution of
    /// without a contact (see `judge`)
    pub shallow: usize,
    /// impacts at a near-tangent root (`root_shift` None), judged by the gap at the solver's time
    pub tangent: usize,
    /// flights whose outcome and the reference's fall on either side of the horizon, the
    /// contact within the tolerance of it
    pub near_horizon: usize,
    /// near-tangent contacts of the reference that the solver flew past, the gap never below
    /// its resolution
    pub grazes: usize,
    /// max |s − s_ref| / s_ref over all impacts
    pub max_rel: f64,
    /// the same over well-conditioned impacts (rounding term of `time_tol` < 1e-13 s)
    pub max_rel_well: f64,
    pub n_well: usize,
    /// the same where the solver's allowances (phase ulps, parabolic drift) are < 1e-13 s too
    pub max_rel_sharp: f64,
    pub n_sharp: usize,
    /// max |s − s_ref| / tolerance
    pub max_ratio: f64,
    /// impacts after two periods or more (the parabolic solver then holds the lab parabola),
    /// their max relative time error and max error over tolerance
    pub n_long: usize,
    pub max_rel_long: f64,
    pub max_ratio_long: f64,
    /// max |u_in − u_ref| / (1 + |u_ref|)
    pub max_du: f64,
    /// max |u_in − u_ref| / its tolerance
    pub max_du_ratio: f64,
    /// disagreements found, described (`judge`'s errors, when collected instead of panicking)
    pub fails: Vec<String>,
}

pub fn wall_of(side: Side) -> Wall {
    match side {
        Side::Bottom => Wall::Bottom,
        Side::Top => Wall::Top,
    }
}

/// An f64 with its bits, so that a reported case can be rebuilt exactly.
pub fn bits(x: f64) -> String {
    format!("{x:.17e} (0x{:016x})", x.to_bits())
}

/// A flight's parameters and start, every float with its bits (scripts/fuzz_classify.py reads
/// them back).
pub fn describe(drive: &Drive, col: Column, st: &VState, horizon: f64) -> String {
    let p = match *drive {
        Drive::Sine { amp, omega } => format!("sine A={} ω={}", bits(amp), bits(omega)),
        Drive::Parabolic { amp, omega, beta } => {
            format!("parabolic A={} ω={} β={}", bits(amp), bits(omega), bits(beta))
        }
    };
    format!(
        "{p} d={} g={} | start n={} τ={} piece={} y={} u={} | horizon={}",
        bits(col.d),
        bits(col.g),
        st.t.n,
        bits(st.t.tau),
        st.piece,
        bits(st.y),
        bits(st.u),
        bits(horizon)
    )
}

/// The distance from |x| to the next f64 (one ulp).
fn ulp(x: f64) -> f64 {
    f64::from_bits(x.abs().to_bits() + 1) - x.abs()
}

/// Fly `st0` with the solver for `horizon` and judge it against the reference's first impact
/// from `reference` (a gap of the same start). `Ok(None)`: the reference could not decide (a
/// tangency at its finest cell); `Ok(Some(..))`: they agree, the solver's outcome and end state;
/// `Err`: what differs, with the case's parameters and start.
///
/// Tolerances, each side's error counted once:
/// - the gap: both sides' rounding (4ε of its terms each) and the parabolic solver's height
///   error `parabolic_drift`;
/// - impact time: 1e-12 relative, the phase arithmetic of the solver's clock (an ulp of the
///   phases at either end and of T), and how far that gap error moves the root (`root_shift`).
///   A near-tangent root, which the gap error can move arbitrarily far, is judged by the gap
///   instead: the solver's contact must lie where the reference's gap is within that error of
///   zero, the gap not below it between the two contacts (`Tally::tangent`);
/// - u_in: against the reference's slope at the solver's own time: the slope's change over the
///   clock's phase ulps (|gap″| ≤ M), the parabolic solver's velocity error and the rounding of
///   the slope's terms (the grain's and the wall's speeds);
/// - at the horizon, the lab state against MODEL.md's parabola (`check_free_flight`).
///
/// A solver contact on a wall whose exact gap is within the resolution of the state there
/// (1 ulp of d: y is an f64 next to ±d, rounded at every arc or window end) is a tangency the
/// state cannot tell from a contact and is accepted when its slope agrees (`Tally::shallow`).
/// A near-tangent contact of the reference that the solver flies past is accepted when the
/// reference's gap never goes below the gap error before the horizon (`Tally::grazes`; sampled,
/// `stays_above`, so a span too long to sample is reported); one the solver flies past to a
/// later impact is reported (the reference gives only its first root).
#[allow(clippy::too_many_arguments)]
pub fn judge<S: Solver, G: Gap + ?Sized>(
    s: &S,
    drive: &Drive,
    reference: &G,
    st0: VState,
    horizon: f64,
    leaving: Option<Wall>,
    tag: &str,
    tally: &mut Tally,
) -> Result<Option<(Flight, VState)>, String> {
    let col = s.column();
    let (d, g) = (col.d, col.g);
    let period = s.period();
    let want = first_impact(reference, horizon, leaving);
    let mut st = st0;
    let got = catch_unwind(AssertUnwindSafe(|| s.flight(&mut st, horizon)));
    tally.flights += 1;
    let ctx = |what: String, got: String| {
        format!(
            "[{tag}] {what}\n  {}\n  leaving {leaving:?}, ref {want:?}\n  got {got}",
            describe(drive, col, &st0, horizon)
        )
    };
    let got = match got {
        Ok(f) => f,
        Err(e) => {
            let msg = e.downcast_ref::<String>().cloned().or(e.downcast_ref::<&str>().map(|s| s.to_string()));
            return Err(ctx("PANIC".into(), format!("{msg:?}")));
        }
    };
    let elapsed = st.t.since(&st0.t, period);
    let gs = format!("{got:?} after {} → {st:?}", bits(elapsed));
    // the lab start from MODEL.md's wall formulas
    let (_, wv0) = drive.wall(st0.t.tau);
    let v0 = st0.u + wv0;
    let m = g + drive.accel_bound();
    let phase_ulps = ulp(st.t.tau.max(st0.t.tau)) + ulp(period);
    let u_round = |sr: f64, u: f64| 16.0 * EPS * (v0.abs() + g * sr + drive.speed_bound() + u.abs());
    // the gap's error after sr: both sides' rounding and the parabolic solver's height drift
    let gap_tol = |sr: f64, scale: f64| 8.0 * EPS * scale + parabolic_drift(drive, g, st0.t.tau, v0, sr).1;
    // the time tolerance of a root at sr with slope `rate`; None for a near-tangency
    let t_tol =
        |sr: f64, rate: f64, scale: f64| root_shift(rate, gap_tol(sr, scale), m).map(|x| 1e-12 * sr + phase_ulps + x);
    // how far the instant the reference is evaluated at, t0 + elapsed, may be from the solver's
    // own: the clock's rounding of its phases, `since`'s of the elapsed time (an ulp of it), and
    // the reference's rounding of the phase ω(t0 + s) for the sine (≲ 2ε(t0 + s) in time)
    let t_unc = phase_ulps + 4.0 * EPS * (st0.t.tau + elapsed);
    // u_in against the reference's slope at the solver's time: (error, tolerance, slope)
    let u_err = |side: Side, u_in: f64| {
        let fp = reference.gap(wall_of(side), elapsed).1;
        let u_ref = if side == Side::Bottom { fp } else { -fp };
        let du_drift = parabolic_drift(drive, g, st0.t.tau, v0, elapsed).0;
        ((u_in - u_ref).abs(), m * t_unc + du_drift + u_round(elapsed, u_ref), u_ref)
    };
    let u_agrees = |side: Side, u_in: f64| {
        let (du, tol, _) = u_err(side, u_in);
        du <= tol
    };
    // a contact where the reference's gap is within its error of zero, the slope agreeing
    let at_contact = |side: Side, u_in: f64| {
        let (f, fp) = reference.gap(wall_of(side), elapsed);
        f.abs() <= gap_tol(elapsed, reference.scale(elapsed)) + fp.abs() * t_unc && u_agrees(side, u_in)
    };
    // a contact the solver reports where the exact gap only comes within the state's resolution
    // of the wall (a tangency it cannot tell from a contact), its slope agreeing
    let shallow = |side: Side, u_in: f64| {
        let f = reference.gap(wall_of(side), elapsed).0;
        f.abs() <= ulp(d) + 4.0 * EPS * reference.scale(elapsed) && u_agrees(side, u_in)
    };
    let end_on_wall = |side: Side, st: &VState| {
        st.y == if side == Side::Bottom { -d } else { d }
            && st.t.tau >= 0.0
            && st.t.tau < period
            && st.piece == s.piece_of(st.t.tau)
    };
    let at_horizon = |st: &VState| {
        if !((elapsed - horizon).abs() <= clock_tol(s, horizon)) {
            return Err("HORIZON TIME".to_string());
        }
        // the state was carried to the horizon
        check_free_flight(drive, col, &st0, st).map_err(|e| format!("HORIZON STATE {e}"))
    };
    match (want, got) {
        (_, Flight::Unconverged { .. }) => Err(ctx("UNCONVERGED".into(), gs)),
        (RefOutcome::Ambiguous, _) => {
            tally.ambiguous += 1;
            Ok(None)
        }
        (RefOutcome::Hit { wall, s: sr, rate, scale }, Flight::Impact { side, u_in }) if wall_of(side) == wall => {
            let err = (elapsed - sr).abs();
            let Some(tol) = t_tol(sr, rate, scale) else {
                // near-tangent: the solver's contact where the gap is within its error of zero,
                // and not past a stretch where the reference's gap went below that
                let floor = gap_tol(sr.max(elapsed), scale.max(reference.scale(elapsed)));
                if !(at_contact(side, u_in) && (elapsed <= sr || stays_above(reference, wall, sr, elapsed, floor))) {
                    return Err(ctx(format!("TANGENT CONTACT off by {err:e} (gap error {floor:e})"), gs));
                }
                if !end_on_wall(side, &st) {
                    return Err(ctx("END STATE".into(), gs));
                }
                tally.tangent += 1;
                tally.impacts += 1;
                return Ok(Some((got, st)));
            };
            if !(err <= tol) {
                if elapsed < sr && shallow(side, u_in) && end_on_wall(side, &st) {
                    tally.shallow += 1;
                    return Ok(Some((got, st)));
                }
                return Err(ctx(format!("TIME off by {err:e} (tol {tol:e}, rel {:e})", err / sr), gs));
            }
            let (du, du_tol, u_ref) = u_err(side, u_in);
            if !(du <= du_tol) {
                return Err(ctx(format!("U_IN off by {du:e} (tol {du_tol:e})"), gs));
            }
            if !end_on_wall(side, &st) {
                return Err(ctx("END STATE".into(), gs));
            }
            tally.impacts += 1;
            tally.max_rel = tally.max_rel.max(err / sr);
            // well-conditioned: the reference's root is sharp (time_tol beyond its 1e-12 relative
            // part < 1e-13 s), whatever the solver's own allowances
            if time_tol(sr, rate, scale) - 1e-12 * sr < 1e-13 * sr {
                tally.n_well += 1;
                tally.max_rel_well = tally.max_rel_well.max(err / sr);
            }
            // sharp: every term of the tolerance beyond 1e-12 relative < 1e-13 s
            if tol - 1e-12 * sr < 1e-13 * sr {
                tally.n_sharp += 1;
                tally.max_rel_sharp = tally.max_rel_sharp.max(err / sr);
            }
            tally.max_ratio = tally.max_ratio.max(err / tol);
            if sr >= 2.0 * period {
                tally.n_long += 1;
                tally.max_rel_long = tally.max_rel_long.max(err / sr);
                tally.max_ratio_long = tally.max_ratio_long.max(err / tol);
            }
            tally.max_du = tally.max_du.max(du / (1.0 + u_ref.abs()));
            tally.max_du_ratio = tally.max_du_ratio.max(du / du_tol);
            Ok(Some((got, st)))
        }
        (RefOutcome::Miss, Flight::Horizon) => {
            at_horizon(&st).map_err(|e| ctx(e, gs.clone()))?;
            tally.horizons += 1;
            Ok(Some((got, st)))
        }
        // the reference's contact at or after the horizon within its time tolerance, or a
        // near-tangent one the gap never goes below its error for before the horizon
        (RefOutcome::Hit { wall, s: sr, rate, scale }, Flight::Horizon) => {
            let near = t_tol(sr, rate, scale).map(|tol| (sr - horizon).abs() <= tol + clock_tol(s, horizon));
            let passed = || {
                near.is_none()
                    && stays_above(reference, wall, sr, horizon, gap_tol(horizon, scale.max(reference.scale(horizon))))
            };
            if near != Some(true) && !passed() {
                return Err(ctx("OUTCOMES DIFFER".into(), gs));
            }
            at_horizon(&st).map_err(|e| ctx(e, gs.clone()))?;
            if near == Some(true) {
                tally.near_horizon += 1;
            } else {
                tally.grazes += 1;
            }
            Ok(Some((got, st)))
        }
        // a contact just beyond the horizon, within the clock's rounding of it
        (RefOutcome::Miss, Flight::Impact { side, u_in })
            if elapsed <= horizon + clock_tol(s, horizon) && at_contact(side, u_in) && end_on_wall(side, &st) =>
        {
            tally.near_horizon += 1;
            Ok(Some((got, st)))
        }
        (RefOutcome::Hit { s: sr, .. }, Flight::Impact { side, u_in })
            if elapsed < sr && shallow(side, u_in) && end_on_wall(side, &st) =>
        {
            tally.shallow += 1;
            Ok(Some((got, st)))
        }
        (RefOutcome::Miss, Flight::Impact { side, u_in }) if shallow(side, u_in) && end_on_wall(side, &st) => {
            tally.shallow += 1;
            Ok(Some((got, st)))
        }
        _ => Err(ctx("OUTCOMES DIFFER".into(), gs)),
    }
}

/// How far a solver's clock may end from a horizon it was asked to fly or advance for: the
/// solvers count the horizon down by each piece's span, one rounding of ≤ ½ ulp(horizon) at
/// every piece end (n_pieces a period, one more for each partial period at either end), plus
/// 1e-12 relative (the precision asked of every time here).
pub fn clock_tol<S: Solver>(s: &S, horizon: f64) -> f64 {
    1e-12 * horizon + 0.5 * ulp(horizon) * s.n_pieces() as f64 * (horizon / s.period() + 2.0)
}

/// A state `st` reached from `st0` in free flight (the walls ignored), against MODEL.md: its
/// lab height and velocity on the parabola z0 + v0 t − g t²/2, to 1e-12 of the terms each is
/// summed from plus the parabolic solver's own error (`parabolic_drift`). The state is taken
/// to the lab with MODEL.md's wall at the solver's own phase, so that the clock's rounding (an
/// ulp of a phase, which the wall's velocity turns into |Aα″| times that) does not enter; the
/// clock itself is checked against the horizon apart (`clock_tol`).
pub fn check_free_flight(drive: &Drive, col: Column, st0: &VState, st: &VState) -> Result<(), String> {
    let (d, g) = (col.d, col.g);
    let elapsed = st.t.since(&st0.t, drive.period());
    let (w0, wv0) = drive.wall(st0.t.tau);
    let (z0, v0) = (st0.y + w0, st0.u + wv0);
    let (du_drift, dy_drift) = parabolic_drift(drive, g, st0.t.tau, v0, elapsed);
    let (w1, wv1) = drive.wall(st.t.tau);
    let z = z0 + v0 * elapsed - 0.5 * g * elapsed * elapsed;
    let v = v0 - g * elapsed;
    let z_scale = z0.abs() + (v0 * elapsed).abs() + 0.5 * g * elapsed * elapsed + drive.amp() + d;
    let (dz, dv) = ((st.y + w1 - z).abs(), (st.u + wv1 - v).abs());
    let (z_tol, v_tol) = (1e-12 * z_scale + dy_drift, 1e-12 * (1.0 + v0.abs() + g * elapsed) + du_drift);
    if !(dz <= z_tol) || !(dv <= v_tol) {
        return Err(format!("off by Δz {dz:e} (tol {z_tol:e}), Δv {dv:e} (tol {v_tol:e}) after {elapsed:e}"));
    }
    Ok(())
}

/// Fly `st` with the solver and with the lab-frame reference; assert they agree (`judge`).
/// Returns the solver's outcome, or `None` when the reference could not decide (a tangency to
/// ~1e-18).
pub fn compare<S: Solver>(
    s: &S,
    c: &Case,
    st: &mut VState,
    horizon: f64,
    leaving: Option<Wall>,
    tally: &mut Tally,
) -> Option<Flight> {
    let d = s.column().d;
    // lab values from MODEL.md's wall formulas (the crate's own are not used by the reference)
    let (w, wv) = c.drive.wall(st.t.tau);
    let p = Problem { drive: c.drive, d, g: c.g, t0: st.t.tau, z0: st.y + w, v0: st.u + wv };
    // the harness builds starts the lab-frame gap resolves: checked here, loudly
    p.assert_resolvable(horizon, leaving);
    match judge(s, &c.drive, &p, *st, horizon, leaving, "reference", tally) {
        Ok(Some((f, end))) => {
            *st = end;
            Some(f)
        }
        Ok(None) => None,
        Err(e) => panic!("{c:?}\n{e}"),
    }
}

/// A random start (y, u) and the wall it leaves: on a wall moving away from it at a speed in
/// [0.01, umax), or inside the box, |y| < 0.999 d and |u| < umax.
pub fn random_start(rng: &mut Xoshiro256PlusPlus, d: f64, umax: f64, on_wall: bool) -> (f64, f64, Option<Wall>) {
    if on_wall {
        let speed = rng.random_range(1e-2..umax);
        if rng.random_range(0..2) == 0 {
            (-d, speed, Some(Wall::Bottom))
        } else {
            (d, -speed, Some(Wall::Top))
        }
    } else {
        (rng.random_range(-0.999..0.999) * d, rng.random_range(-umax..umax), None)
    }
}

/// `n_random` independent random states, then `n_chains` chains of `chain_len` flights, each
/// starting on the wall just hit with the rebound u → −r u (the "contact just left" path).
pub fn run_case<S: Solver>(s: &S, c: &Case, seed: u64, n_random: usize, n_chains: usize, chain_len: usize) -> Tally {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let d = s.column().d;
    let period = c.drive.period();
    let amp_v = c.drive.amp() * 2.0 * std::f64::consts::PI / period; // A ω
    let umax = 3.0 + 2.0 * amp_v;
    let mut tally = Tally::default();
    let horizon = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..4) {
        0 => rng.random_range(0.01..0.5) * period,
        1 => 2.0 * period,
        _ => 20.0,
    };
    for i in 0..n_random + n_chains {
        let tau = rng.random_range(0.0..period);
        let on_wall = i >= n_random || rng.random_range(0..5) == 0;
        let (y, u, leaving) = random_start(&mut rng, d, umax, on_wall);
        let mut st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u };
        let steps = if i >= n_random { chain_len } else { 1 };
        let mut leaving = leaving;
        for _ in 0..steps {
            let hz = horizon(&mut rng);
            match compare(s, c, &mut st, hz, leaving, &mut tally) {
                Some(Flight::Impact { side, u_in }) => {
                    let r = rng.random_range(0.3..1.0);
                    st.u = -r * u_in;
                    // the reference needs a resolvable lift-off: f′(0)²/2M well above rounding
                    let m = c.g + c.drive.accel_bound();
                    if st.u * st.u / (2.0 * m) < 1e-10 {
                        break;
                    }
                    leaving = Some(wall_of(side));
                }
                _ => break,
            }
        }
    }
    tally
}

pub fn check(name: &str, t: &Tally, min_impacts: usize) {
    println!(
        "{name}: {} flights, {} impacts, {} horizons, {} ambiguous; max rel. time error {:.2e} ({:.2e} over the {} well-conditioned), max err/tol {:.2e}, max Δu_in {:.2e}",
        t.flights, t.impacts, t.horizons, t.ambiguous, t.max_rel, t.max_rel_well, t.n_well, t.max_ratio, t.max_du
    );
    assert!(t.impacts >= min_impacts, "{name}: only {} impacts compared", t.impacts);
    assert!(t.horizons > 0, "{name}: no horizon outcome exercised");
    assert!(t.ambiguous * 100 <= t.flights, "{name}: too many undecidable states");
}

pub fn sine_case(amp: f64, omega: f64, h: f64, g: f64) -> (SineSolver, Case) {
    (SineSolver::new(Sine { amp, omega }, Column::new(h, g)), Case { drive: Drive::Sine { amp, omega }, h, g })
}

pub fn parabolic_case(amp: f64, omega: f64, beta: f64, h: f64, g: f64) -> (ParabolicSolver, Case) {
    (
        ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(h, g)),
        Case { drive: Drive::Parabolic { amp, omega, beta }, h, g },
    )
}

/// A point of the command line's working ranges (`shallowbox::units`): A log-uniform on
/// [10⁻³, 100]σ and ω on [10⁻², 10⁴], redrawn until Γ ≤ 10⁶ and ζ ≤ 10³; h = 1.8σ half the time,
/// else 1 + h′ with h′ log-uniform on [10⁻³, 99]σ; g = 1, or 0 a quarter of the time. Returns
/// (A, ω, h, g).
pub fn working_range_point(rng: &mut Xoshiro256PlusPlus) -> (f64, f64, f64, f64) {
    use shallowbox::units::{MAX_AMP, MAX_GAMMA, MAX_HEIGHT, MAX_ZETA, OMEGA_RANGE};
    let (amp, omega) = loop {
        let amp = 10f64.powf(rng.random_range(-3.0..=MAX_AMP.log10()));
        let omega = 10f64.powf(rng.random_range(OMEGA_RANGE.0.log10()..=OMEGA_RANGE.1.log10()));
        if amp * omega * omega <= MAX_GAMMA && amp * omega <= MAX_ZETA {
            break (amp, omega);
        }
    };
    let h = if rng.random_range(0..2) == 0 {
        1.8
    } else {
        1.0 + 10f64.powf(rng.random_range(-3.0..=(MAX_HEIGHT - 1.0).log10()))
    };
    let g = if rng.random_range(0..4) == 0 { 0.0 } else { 1.0 };
    (amp, omega, h, g)
}
