//! Exact wall-impact times of a grain's vertical motion, one solver per wall motion.
//!
//! The state is kept in the frame of the walls: y = z − Aα(t) ∈ [−d, d] with d = (h − σ)/2 and
//! u = v − Aα'(t). Both walls move together, so an impact is y = ±d and the rule
//! v′ = W − r(v − W) becomes u′ = −r u exactly.
pub mod parabolic;
pub mod quadratic;
pub mod sawtooth;
pub mod sine;

pub use parabolic::ParabolicSolver;
pub use sawtooth::SawtoothSolver;
pub use sine::SineSolver;

use crate::time::PhaseTime;
use crate::wall::Side;

/// The column a grain centre moves in: half-gap d = (h − σ)/2 and gravity g (both ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    pub d: f64,
    pub g: f64,
}

impl Column {
    /// From the box's inner height h (σ) and gravity g (units of g).
    pub fn new(h: f64, g: f64) -> Self {
        Column { d: 0.5 * (h - 1.0), g }
    }
}

/// A grain's vertical state in the wall frame at time `t`; `piece` is the solver's piece holding t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VState {
    pub t: PhaseTime,
    pub piece: usize,
    pub y: f64,
    pub u: f64,
}

/// sin/cos of ωτ at one phase τ, kept by a caller between an impact and the next flight: the
/// flight leaves the impact phase's values there (from its last evaluation, within a few ulp of
/// a fresh computation) and the next flight and the wall velocity reuse them. Keyed on the
/// exact τ; a solver without phases ignores it. Callers that must agree bit for bit (the EDMD
/// and `map::Bouncer`) keep one per grain and pass it the same way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseCache {
    pub tau: f64,
    pub cos: f64,
    pub sin: f64,
    /// how many impacts in a row produced these values by turning the previous ones
    pub chain: u32,
}

impl Default for PhaseCache {
    fn default() -> Self {
        PhaseCache { tau: f64::NAN, cos: 0.0, sin: 0.0, chain: 0 }
    }
}

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Flight {
    /// Reached `side` (the state now sits on it, y = ±d, u = incoming relative velocity).
    Impact { side: Side, u_in: f64 },
    /// No impact within the window; the state was advanced to its end.
    Horizon,
    /// The root search for an impact on `side` ran out of steps: the state sits on `side` at
    /// the search's last estimate of the impact time, not at a root to round-off.
    Unconverged { side: Side, u_in: f64 },
}

/// A wall motion together with the column, ready to answer "when is the next impact".
///
/// Time is cut into pieces on which the relative acceleration y″ = −g − Aα″ keeps one sign
/// (parabolic arcs; the sine's stretches between the inflection points cos ωτ = 1/Γ), so on
/// each piece one wall's gap is convex and the other's concave, and each has at most one first
/// root that a monotone iteration finds without skipping.
pub trait Solver: Send + Sync + Clone {
    fn period(&self) -> f64;
    fn column(&self) -> Column;
    /// Wall displacement A α(τ).
    fn wall_offset(&self, tau: f64) -> f64;
    /// Wall velocity A α′(τ).
    fn wall_velocity(&self, tau: f64) -> f64;
    /// Extra wall velocity at a hit beyond `wall_velocity` (sawtooth: ±V₀; otherwise 0).
    fn kick(&self, side: Side) -> f64;
    /// Number of pieces per period.
    fn n_pieces(&self) -> usize;
    /// Start τ of piece k ∈ [0, n_pieces]; piece n_pieces starts at T.
    fn piece_start(&self, k: usize) -> f64;
    /// The piece holding τ ∈ [0, T).
    fn piece_of(&self, tau: f64) -> usize;
    /// Sign of y″ on piece k: +1 pushes the grain up in the wall frame, −1 down, 0 none.
    fn piece_sign(&self, k: usize) -> i8;
    /// Rigorous bound on |y″| = |g + Aα″| over all times.
    fn accel_bound(&self) -> f64;
    /// Relative acceleration y″ at τ in piece k.
    fn rel_accel(&self, piece: usize, tau: f64) -> f64;
    /// Fly from `st` until the first impact or until `horizon` has elapsed, whichever is first.
    fn flight(&self, st: &mut VState, horizon: f64) -> Flight;
    /// `flight` that reuses `cache` for the start phase when it holds it, and leaves the
    /// impact phase's values in it.
    fn flight_cached(&self, st: &mut VState, horizon: f64, _cache: &mut PhaseCache) -> Flight {
        self.flight(st, horizon)
    }
    /// `wall_velocity` from the phase's sin/cos in `cache` when it holds them (else computed
    /// and left there).
    fn wall_velocity_cached(&self, tau: f64, _cache: &mut PhaseCache) -> f64 {
        self.wall_velocity(tau)
    }
    /// `rel_accel` from the phase's sin/cos in `cache` when it holds them (else computed and
    /// left there).
    fn rel_accel_cached(&self, piece: usize, tau: f64, _cache: &mut PhaseCache) -> f64 {
        self.rel_accel(piece, tau)
    }
    /// Whether the walls stand still, so that `flight` is closed form over any horizon (an
    /// infinite one included) and needs no window.
    fn static_walls(&self) -> bool {
        false
    }
    /// Free flight by `dt` ≥ 0, ignoring the walls.
    fn advance(&self, st: &mut VState, dt: f64);
    /// A search horizon of at least `span` from `st` that ends where a flight stops at no cost
    /// (sine: the first window joint at or after `span`, whose phase's sin/cos are known, so
    /// that neither the end state nor the next flight's start needs a sin/cos). `span` itself by
    /// default. Callers that search one horizon at a time pass this to `flight`.
    fn horizon_from(&self, _st: &VState, span: f64) -> f64 {
        span
    }
    /// The longest [`Self::horizon_from`] can return for `span`, from any state: a flight
    /// searched one horizon at a time may run this long before its next event.
    fn horizon_bound(&self, span: f64) -> f64 {
        span
    }

    /// Wall-frame state of a grain at lab height z (above the box's mid-plane) and velocity v.
    fn state_at(&self, t: PhaseTime, z: f64, v: f64) -> VState {
        VState { t, piece: self.piece_of(t.tau), y: z - self.wall_offset(t.tau), u: v - self.wall_velocity(t.tau) }
    }
    /// [`Self::state_at`] with y kept in the gap [−d, d] (a lab height from a parabola may round
    /// a hair beyond a wall).
    fn state_in_gap(&self, t: PhaseTime, z: f64, v: f64) -> VState {
        let mut vs = self.state_at(t, z, v);
        let d = self.column().d;
        vs.y = vs.y.clamp(-d, d);
        vs
    }
    /// Whether a flight searched window after window must go on from its lab-frame parabola
    /// z₀ + v₀t − gt²/2 at every window's end, where the searched state would drift: without
    /// gravity under a periodic drive (the flight is a line, while the searched state's
    /// wall-frame velocity carries the rounded increments of the arcs of every window before),
    /// and under any gravity for a solver that steps arcs (`ParabolicSolver`). The single-grain
    /// map and the EDMD both do, alike.
    fn windows_on_lab_parabola(&self) -> bool {
        self.column().g == 0.0 && self.period().is_finite()
    }
    /// Lab-frame height and velocity of a state.
    fn lab(&self, st: &VState) -> (f64, f64) {
        (st.y + self.wall_offset(st.t.tau), st.u + self.wall_velocity(st.t.tau))
    }
    /// The next instant after piece `k` at which a grain resting on `side` is pulled off it:
    /// the start of the first following piece whose y″ points away from that wall. `None` if the
    /// wall never lets go (e.g. the bottom with Γ ≤ 1).
    fn release_after(&self, side: Side, t: PhaseTime, k: usize) -> Option<(PhaseTime, usize)> {
        let np = self.n_pieces();
        let leaving: i8 = if side == Side::Bottom { 1 } else { -1 };
        let period = self.period();
        for step in 1..=np {
            let j = (k + step) % np;
            if self.piece_sign(j) == leaving {
                let wraps = k + step >= np;
                let n = t.n + if wraps { 1 } else { 0 };
                if !period.is_finite() {
                    return None;
                }
                return Some((PhaseTime { n, tau: self.piece_start(j) }, j));
            }
        }
        None
    }
}

/// A flight's start: what its lab-frame parabola is taken from. y and u are kept apart (and the
/// layout fixed): copied as one 16-byte pair, they would wait on the two 8-byte stores that
/// ended the last flight (a failed store forwarding, 10% of the parabolic bench point's time).
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub(crate) struct FlightStart {
    y: f64,
    tau: f64,
    u: f64,
}

impl FlightStart {
    #[inline(always)]
    pub(crate) fn of(st: &VState) -> Self {
        FlightStart { y: st.y, tau: st.t.tau, u: st.u }
    }
}

/// The lab-frame parabola of a free flight from its start, in heights relative to the wall's at
/// a period start: what a flight that spans period starts is held to from its second one on,
/// instead of the sum of its pieces' rounded increments, which do not add up to the parabola's
/// and drift with the periods spanned (by up to ~10⁻¹¹ per period in the parabolic arcs at β
/// near 0 or 1); so at most one period's worth enters before the first period start and one
/// after the last.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LabParabola {
    z0: f64,
    v0: f64,
    /// time from the start to its first period start
    t1: f64,
    /// the wall's velocity at a period start
    w0: f64,
}

impl LabParabola {
    #[cold]
    #[inline(never)]
    pub(crate) fn of<S: Solver>(s: &S, start: &FlightStart) -> Self {
        let FlightStart { y, tau, u } = *start;
        LabParabola {
            z0: y + (s.wall_offset(tau) - s.wall_offset(0.0)),
            v0: u + s.wall_velocity(tau),
            t1: s.period() - tau,
            w0: s.wall_velocity(0.0),
        }
    }

    /// The state at the flight's `crossed`-th period start (y kept in [−lim, lim]: d in a
    /// flight, which never leaves the gap; ∞ in a free flight).
    #[inline]
    pub(crate) fn place<S: Solver>(&self, s: &S, st: &mut VState, crossed: i64, lim: f64) {
        let g = s.column().g;
        let t = self.t1 + (crossed as f64 - 1.0) * s.period();
        st.u = self.v0 - g * t - self.w0;
        st.y = (self.z0 + t * (self.v0 - 0.5 * g * t)).clamp(-lim, lim);
    }
}

/// Move `st` to the start of the next piece (wrapping into the next period).
#[inline]
pub(crate) fn next_piece<S: Solver>(s: &S, st: &mut VState) {
    let k = st.piece + 1;
    if k >= s.n_pieces() {
        st.piece = 0;
        st.t.tau = 0.0;
        st.t.n += 1;
    } else {
        st.piece = k;
        st.t.tau = s.piece_start(k);
    }
}

/// Advance the clock by `dt` < the time left in the current piece. A sum that rounds onto the
/// piece's end belongs to the next piece: `piece` stays the piece holding `tau`, and `tau` < T.
#[inline]
pub(crate) fn step_within<S: Solver>(s: &S, st: &mut VState, dt: f64) {
    st.t.tau += dt;
    if st.t.tau >= s.piece_start(st.piece + 1) {
        next_piece(s, st);
    }
}

/// Runtime choice of drive, dispatched once into generic code (see [`with_solver!`]).
#[derive(Debug, Clone)]
pub enum AnySolver {
    Sine(SineSolver),
    Parabolic(ParabolicSolver),
    Sawtooth(SawtoothSolver),
}

/// `with_solver!(any, s => expr)` evaluates `expr` with `s` bound to the concrete solver.
#[macro_export]
macro_rules! with_solver {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::impact::AnySolver::Sine($s) => $body,
            $crate::impact::AnySolver::Parabolic($s) => $body,
            $crate::impact::AnySolver::Sawtooth($s) => $body,
        }
    };
}
