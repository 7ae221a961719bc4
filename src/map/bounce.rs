//! Iterating a single grain from impact to impact, with chattering replaced by the exact stuck
//! motion (MODEL.md "Sticking").
use crate::impact::{Flight, PhaseCache, Solver, VState};
use crate::kernel::wall_rebound_1d;
use crate::time::PhaseTime;
use crate::wall::Side;

/// What happened next to the grain. Velocities are in the wall frame (u) where named `u_*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// An impact at `side`; `u_in`, `u_out` relative to the wall, `wall_v` the wall's lab velocity
    /// (the sawtooth's kick included), `wall_a` its acceleration Aα″ (one-sided from the right
    /// at a parabolic joint).
    Impact { side: Side, t: PhaseTime, u_in: f64, u_out: f64, wall_v: f64, wall_a: f64 },
    /// Chattering accumulated (infinitely many impacts) at `t`: the grain now rides `side`.
    Stick { side: Side, t: PhaseTime },
    /// The wall stopped pushing at `t`: the grain leaves `side` with zero relative velocity.
    Release { side: Side, t: PhaseTime },
    /// The grain rides `side` for good from `t` (e.g. bottom wall with Γ ≤ 1).
    StuckForever { side: Side, t: PhaseTime },
    /// No impact during `periods` periods from `t` (possible only without gravity).
    Idle { t: PhaseTime, periods: u64 },
}

/// Default chattering window: a rebound whose whole geometric series of impacts would end within
/// this fraction of a period (and inside one piece) is collapsed into sticking.
pub const CHATTER_WINDOW: f64 = 1e-9;

/// Periods without an impact before a flight is reported as `Idle`; under gravity also at least
/// 100 free-fall times across the gap (√(4d/g)), so a fast drive cannot end a long flight.
pub const MAX_IDLE_PERIODS: u64 = 1000;

/// Without gravity a grain that moves in the lab frame keeps its speed, so it meets a wall for
/// certain: it is idle only at rest (between walls that cannot reach it), or where crossing the
/// gap at its speed would take longer than this many periods (a speed of ~10⁻⁸ √(gσ) per ω).
pub const MAX_FREE_PERIODS: u64 = 10_000_000;

/// Iterator over the grain's events, from a starting state. Generic over the solver (no `dyn`).
#[derive(Debug, Clone)]
pub struct Bouncer<S: Solver> {
    pub solver: S,
    pub rn: f64,
    pub state: VState,
    /// Chattering window in units of the period (sawtooth: internal time units).
    pub chatter_window: f64,
    pending: [Option<Event>; 2],
    done: bool,
    /// sin/cos at the last impact's phase, reused by the next flight.
    cache: PhaseCache,
    /// Impacts whose root search ran out of steps (taken at its last estimate).
    pub unconverged: u64,
    /// Search window of one flight call, and the windows without an impact that make a grain idle.
    window: f64,
    idle_limit: u64,
    /// Time without an impact after which a grain moving without gravity is idle.
    free_span: f64,
    /// `Solver::windows_on_lab_parabola`: flights go on from their lab-frame parabola (`step`).
    on_lab_parabola: bool,
}

impl<S: Solver> Bouncer<S> {
    pub fn new(solver: S, rn: f64, state: VState) -> Self {
        let p = solver.period();
        // a flight is searched one window at a time, so that one without an impact is noticed:
        // a period, or under gravity one free fall across the gap when that is longer (a fast
        // drive, whose flights span many periods)
        let window = if p.is_finite() { p.max(fall_time(&solver)) } else { 1.0 };
        let idle_limit = idle_limit(&solver, window);
        let free_span = free_span(&solver, window);
        let on_lab_parabola = solver.windows_on_lab_parabola();
        Bouncer {
            solver,
            rn,
            state,
            chatter_window: CHATTER_WINDOW,
            pending: [None, None],
            done: false,
            window,
            idle_limit,
            free_span,
            cache: PhaseCache::default(),
            unconverged: 0,
            on_lab_parabola,
        }
    }

    /// The same with flights searched `window` at a time (the EDMD searches one period): the
    /// impacts are exact either way, and agree to round-off; with the same window, bit for bit.
    pub fn with_window(mut self, window: f64) -> Self {
        self.window = window;
        self.idle_limit = idle_limit(&self.solver, window);
        self.free_span = free_span(&self.solver, window);
        self
    }

    /// Advance to the next impact, passing over stick and release events; `None` once the grain
    /// is stuck for good or idle. Every `Some` holds an `Event::Impact`.
    #[inline]
    pub fn next_impact(&mut self) -> Option<Event> {
        loop {
            match self.next()? {
                e @ Event::Impact { .. } => return Some(e),
                Event::StuckForever { .. } | Event::Idle { .. } => return None,
                _ => {}
            }
        }
    }

    #[inline]
    fn step(&mut self) -> Event {
        let s = &self.solver;
        let mut idle = 0u64;
        let since = self.state.t;
        // where the searched state would drift, a flight searched window after window goes on
        // from the lab-frame parabola of its start at every window's end
        // (`Solver::windows_on_lab_parabola`; the solver holds the lab parabola within one search only)
        let start = if self.on_lab_parabola { Some(self.state) } else { None };
        // the search span, and the time passed without an impact
        let (mut span, mut waited) = (self.window, 0.0);
        loop {
            let horizon = s.horizon_from(&self.state, span);
            let flight = s.flight_cached(&mut self.state, horizon, &mut self.cache);
            if let Flight::Unconverged { .. } = flight {
                self.unconverged += 1;
            }
            match flight {
                Flight::Impact { side, u_in } | Flight::Unconverged { side, u_in } => {
                    let st = &mut self.state;
                    let kick = s.kick(side);
                    let approaching = (u_in - kick) * side.normal() < 0.0;
                    let u_out = if approaching { wall_rebound_1d(u_in, kick, self.rn) } else { kick };
                    st.u = u_out;
                    let tau = st.t.tau;
                    let wall_v = s.wall_velocity_cached(tau, &mut self.cache) + kick;
                    // y″ = −g − Aα″
                    let wall_a = -s.column().g - s.rel_accel_cached(s.piece_of(tau), tau, &mut self.cache);
                    let ev = Event::Impact { side, t: st.t, u_in, u_out, wall_v, wall_a };
                    if kick == 0.0 {
                        self.check_chatter(side, u_out);
                    }
                    return ev;
                }
                Flight::Horizon => {
                    if let Some(st0) = start {
                        onto_lab_parabola(s, &mut self.state, &st0);
                    }
                    idle += 1;
                    waited += horizon;
                    if idle >= self.idle_limit {
                        // without gravity a moving grain is on its way to a wall: searched on
                        // in spans that double, so that a slow crossing takes few searches
                        if s.column().g == 0.0 && waited < self.free_span && s.lab(&self.state).1 != 0.0 {
                            span = (2.0 * span).min(self.free_span - waited).max(self.window);
                            continue;
                        }
                        self.done = true;
                        let p = s.period();
                        let periods = match (p.is_finite(), span > self.window) {
                            (true, true) => (waited / p).round() as u64,
                            (true, false) => (idle as f64 * self.window / p).round() as u64,
                            (false, _) => idle,
                        };
                        return Event::Idle { t: since, periods };
                    }
                }
            }
        }
    }

    fn check_chatter(&mut self, side: Side, u_out: f64) {
        if let Some(plan) = plan_stick(&self.solver, self.rn, self.chatter_window, &self.state, side, u_out) {
            self.pending[0] = Some(Event::Stick { side, t: plan.stick });
            match plan.release {
                Some(t_rel) => self.pending[1] = Some(Event::Release { side, t: t_rel }),
                None => self.pending[1] = Some(Event::StuckForever { side, t: plan.stick }),
            }
            self.state = plan.state;
        }
    }
}

/// `state` at a search window's end put back on the lab-frame parabola z₀ + v₀t − gt²/2 of the
/// flight's start `st0`, as the EDMD places a free grain at a re-check (`System::pos_at`,
/// `System::wall_frame`).
#[cold]
#[inline(never)]
fn onto_lab_parabola<S: Solver>(s: &S, state: &mut VState, st0: &VState) {
    let (z0, v0) = s.lab(st0);
    let dt = state.t.since(&st0.t, s.period());
    let g = s.column().g;
    *state = s.state_in_gap(state.t, z0 + dt * (v0 - 0.5 * g * dt), v0 - g * dt);
}

/// Windows without an impact after which a grain is idle: MAX_IDLE_PERIODS periods, and under
/// gravity at least 100 free falls across the gap from rest.
fn idle_limit<S: Solver>(s: &S, window: f64) -> u64 {
    let p = s.period();
    if !p.is_finite() {
        return MAX_IDLE_PERIODS;
    }
    ((MAX_IDLE_PERIODS as f64 * p).max(100.0 * fall_time(s)) / window).ceil() as u64
}

/// Time without an impact after which a grain moving without gravity is idle: MAX_FREE_PERIODS
/// periods (as many windows where the walls have no period).
fn free_span<S: Solver>(s: &S, window: f64) -> f64 {
    let p = s.period();
    MAX_FREE_PERIODS as f64 * if p.is_finite() { p } else { window }
}

/// One free fall across the gap from rest, √(4d/g); 0 without gravity.
fn fall_time<S: Solver>(s: &S) -> f64 {
    let col = s.column();
    if col.g > 0.0 {
        (4.0 * col.d / col.g).sqrt()
    } else {
        0.0
    }
}

/// Where chattering ends: the grain sticks at `stick`, rides the wall and leaves at `release`
/// (`None`: never) in `state` (on the wall, zero relative velocity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickPlan {
    pub side: Side,
    pub stick: PhaseTime,
    pub release: Option<PhaseTime>,
    pub state: VState,
}

/// After a rebound with relative velocity `u_out` from `side` (state `st` on that wall): if the
/// relative acceleration pushes the grain back and the geometric series of rebounds ends within
/// `window` periods and inside the current piece, the plan of the stuck motion that replaces it.
/// Flights are 2u/|a| with speeds shrinking by r_n, so they end after 2u/(|a|(1 − r_n)): exact on
/// a parabolic arc (constant a), O(window²) on the sine.
#[inline(always)]
pub fn plan_stick<S: Solver>(s: &S, rn: f64, window: f64, st: &VState, side: Side, u_out: f64) -> Option<StickPlan> {
    let p = s.period();
    let scale = if p.is_finite() { p } else { 1.0 };
    // cheap exit, taken by almost every rebound: the series needs |u| ≤ window·T·|a|(1 − r)/2
    // with |a| ≤ g + max|Aα″|
    if u_out.abs() > 0.5 * window * scale * s.accel_bound() * (1.0 - rn) {
        return None;
    }
    plan_stick_slow(s, rn, window, st, side, u_out, scale)
}

/// [`plan_stick`] past its cheap exit.
#[inline(never)]
fn plan_stick_slow<S: Solver>(
    s: &S,
    rn: f64,
    window: f64,
    st: &VState,
    side: Side,
    u_out: f64,
    scale: f64,
) -> Option<StickPlan> {
    let a = s.rel_accel(st.piece, st.t.tau);
    if a * side.normal() >= 0.0 {
        return None;
    }
    let delta = if u_out == 0.0 {
        0.0
    } else if rn < 1.0 {
        2.0 * u_out.abs() / (a.abs() * (1.0 - rn))
    } else {
        return None;
    };
    let span = s.piece_start(st.piece + 1) - st.t.tau;
    if !(delta <= window * scale && delta <= span) {
        return None;
    }
    let mut stick = st.t;
    stick.tau += delta;
    let d = s.column().d;
    let y = if side == Side::Bottom { -d } else { d };
    Some(match s.release_after(side, stick, st.piece) {
        Some((t_rel, piece)) => {
            StickPlan { side, stick, release: Some(t_rel), state: VState { t: t_rel, piece, y, u: 0.0 } }
        }
        None => StickPlan { side, stick, release: None, state: VState { t: stick, piece: st.piece, y, u: 0.0 } },
    })
}

impl<S: Solver> Iterator for Bouncer<S> {
    type Item = Event;
    #[inline]
    fn next(&mut self) -> Option<Event> {
        // the tags are tested before anything is moved: mostly nothing is pending
        if self.pending[0].is_some() {
            return self.pending[0].take();
        }
        if self.pending[1].is_some() {
            let e = self.pending[1].take();
            if matches!(e, Some(Event::StuckForever { .. })) {
                self.done = true;
            }
            return e;
        }
        if self.done {
            return None;
        }
        Some(self.step())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impact::{Column, ParabolicSolver};
    use crate::wall::Parabolic;

    /// Without gravity a grain moving in the lab frame keeps its speed and meets a wall for
    /// certain, however many periods its crossing takes (it was declared idle after 1000): the
    /// first impact is where the line z = vt meets the lid at d + A cos ωt, found here by a fine
    /// scan and bisection. A grain at rest between walls that cannot reach it is idle, with the
    /// time it has been so since.
    #[test]
    fn without_gravity_a_moving_grain_meets_a_wall_and_a_resting_one_is_idle() {
        use crate::impact::SineSolver;
        use crate::wall::Sine;
        let (amp, omega, v) = (0.01, 100.0, 0.01);
        let s = SineSolver::new(Sine { amp, omega }, Column::new(3.0, 0.0));
        let period = s.period();
        let gap = |t: f64| v * t - (1.0 + amp * (omega * t).cos());
        let mut t = 0.0;
        while gap(t + 1e-3) < 0.0 {
            t += 1e-3;
        }
        let (mut lo, mut hi) = (t, t + 1e-3);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if gap(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!(hi / period > 1500.0, "a crossing of {} periods", hi / period);
        let mut b = Bouncer::new(s.clone(), 0.8, s.state_at(PhaseTime::ZERO, 0.0, v));
        match b.next_impact() {
            Some(Event::Impact { side: Side::Top, t, u_in, .. }) => {
                let at = t.n as f64 * period + t.tau;
                assert!((at - hi).abs() < 1e-9 * hi, "impact at {at}, the line meets the lid at {hi}");
                // wall-frame speed in: the grain's v less the lid's velocity there
                assert!((u_in - (v + amp * omega * (omega * hi).sin())).abs() < 1e-9, "u_in {u_in}");
            }
            e => panic!("{e:?}"),
        }
        let start = PhaseTime { n: 3, tau: 0.25 * period };
        let mut b = Bouncer::new(s.clone(), 0.8, s.state_at(start, 0.2, 0.0));
        assert_eq!(b.next(), Some(Event::Idle { t: start, periods: MAX_IDLE_PERIODS }));
        assert_eq!(b.next(), None);
    }

    /// On a constant-acceleration arc that presses the grain onto the bottom wall, a rebound at
    /// relative speed u starts a series of flights 2u rⁿ/|a| that ends after exactly
    /// 2u/(|a|(1 − r_n)): the grain sticks then. A series that would end past the end of the arc
    /// (where the acceleration changes) is not collapsed: the rebounds go on as impacts.
    #[test]
    fn a_chattering_series_sticks_at_its_sum_only_inside_its_arc() {
        let s = ParabolicSolver::new(Parabolic::new(0.3, 8.0, 0.4), Column::new(1.8, 1.0));
        let (rn, window, period) = (0.8, 1e-7, s.period());
        let k = (0..s.n_pieces())
            .find(|&k| {
                let mid = 0.5 * (s.piece_start(k) + s.piece_start(k + 1));
                s.rel_accel(k, mid) < 0.0
            })
            .expect("an arc pressing onto the bottom wall");
        let end = s.piece_start(k + 1);
        let a = s.rel_accel(k, end - 1e-3 * period).abs();
        let d = s.column().d;
        // the time left in the arc, and a series lasting half of it or twice it
        let left = 1e-9 * period;
        for (factor, sticks) in [(0.5, true), (2.0, false)] {
            let tau = end - left;
            let st = VState { t: PhaseTime { n: 3, tau }, piece: k, y: -d, u: 0.0 };
            let u = factor * left * a * (1.0 - rn) / 2.0;
            let plan = plan_stick(&s, rn, window, &st, Side::Bottom, u);
            match plan {
                Some(p) => {
                    assert!(sticks, "a series ending past the arc was collapsed: sticks at {:?}", p.stick);
                    let want = tau + 2.0 * u / (a * (1.0 - rn));
                    assert!((p.stick.tau - want).abs() <= 4.0 * f64::EPSILON * end, "{} vs {want}", p.stick.tau);
                    assert!(p.stick.tau < end && p.stick.n == 3);
                }
                None => assert!(!sticks, "a series ending inside the arc at u = {u:e} did not stick"),
            }
        }
    }

    /// The series' sum exactly, where it is representable: walls at rest under g = 4 (y″ = −4),
    /// r_n = ½ and a rebound at u = 2⁻⁴⁰ give 2u/(|a|(1 − r_n)) = 2⁻⁴⁰, so the grain sticks at
    /// τ + 2⁻⁴⁰ bit for bit (τ = 2⁻³⁰, so that the sum keeps 42 bits of the series: a sum off by
    /// 10⁻⁷ relative would show); and, the bottom never letting go under gravity, for good.
    #[test]
    fn a_chattering_series_sticks_at_its_exact_sum() {
        use crate::impact::SineSolver;
        use crate::wall::Sine;
        let s = SineSolver::new(Sine { amp: 0.0, omega: 1.0 }, Column::new(1.8, 4.0));
        let d = s.column().d;
        let tau = 2f64.powi(-30);
        let st = VState { t: PhaseTime { n: 2, tau }, piece: s.piece_of(tau), y: -d, u: 0.0 };
        let u = 2f64.powi(-40);
        let p = plan_stick(&s, 0.5, CHATTER_WINDOW, &st, Side::Bottom, u).expect("the series collapses");
        assert_eq!(p.stick, PhaseTime { n: 2, tau: tau + 2f64.powi(-40) });
        assert_eq!(p.release, None);
    }
}
