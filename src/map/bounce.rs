//! Iterating a single grain from impact to impact, with chattering replaced by the exact stuck
//! motion (MODEL.md "Sticking").
use crate::impact::{Flight, Solver, VState};
use crate::kernel::wall_rebound_1d;
use crate::time::PhaseTime;
use crate::wall::Side;

/// What happened next to the grain. Velocities are in the wall frame (u) where named `u_*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// An impact at `side`; `u_in`, `u_out` relative to the wall, `wall_v` the wall's lab velocity.
    Impact {
        side: Side,
        t: PhaseTime,
        u_in: f64,
        u_out: f64,
        wall_v: f64,
    },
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

/// Periods without an impact before a flight is reported as `Idle`.
pub const MAX_IDLE_PERIODS: u64 = 1000;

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
    window: f64,
}

impl<S: Solver> Bouncer<S> {
    pub fn new(solver: S, rn: f64, state: VState) -> Self {
        let p = solver.period();
        let window = if p.is_finite() { p } else { 1.0 };
        Bouncer {
            solver,
            rn,
            state,
            chatter_window: CHATTER_WINDOW,
            pending: [None, None],
            done: false,
            window,
        }
    }

    /// Advance to the next impact only, skipping stick/release bookkeeping; `None` once the grain
    /// is stuck for good or idle. Returns (side, u_in, u_out).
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
        loop {
            match s.flight(&mut self.state, self.window) {
                Flight::Impact { side, u_in } => {
                    let st = &mut self.state;
                    let kick = s.kick(side);
                    let approaching = (u_in - kick) * side.normal() < 0.0;
                    let u_out = if approaching {
                        wall_rebound_1d(u_in, kick, self.rn)
                    } else {
                        kick
                    };
                    st.u = u_out;
                    let wall_v = s.wall_velocity(st.t.tau) + kick;
                    let ev = Event::Impact {
                        side,
                        t: st.t,
                        u_in,
                        u_out,
                        wall_v,
                    };
                    if kick == 0.0 {
                        self.check_chatter(side, u_out);
                    }
                    return ev;
                }
                Flight::Horizon => {
                    idle += 1;
                    if idle >= MAX_IDLE_PERIODS {
                        self.done = true;
                        return Event::Idle {
                            t: self.state.t,
                            periods: idle,
                        };
                    }
                }
            }
        }
    }

    /// After a rebound with `u_out` from `side`: if the relative acceleration pushes the grain
    /// back and the geometric series of rebounds ends within the window and the current piece,
    /// queue the stick (and the release, or "for good").
    fn check_chatter(&mut self, side: Side, u_out: f64) {
        let s = &self.solver;
        let st = self.state;
        let a = s.rel_accel(st.piece, st.t.tau);
        let toward = a * side.normal() < 0.0;
        if !toward {
            return;
        }
        // flights 2u/|a|, speeds shrinking by r_n: total 2u/(|a|(1 − r_n)) (exact for constant a)
        let delta = if u_out == 0.0 {
            0.0
        } else if self.rn < 1.0 {
            2.0 * u_out.abs() / (a.abs() * (1.0 - self.rn))
        } else {
            return;
        };
        let p = s.period();
        let scale = if p.is_finite() { p } else { 1.0 };
        let span = s.piece_start(st.piece + 1) - st.t.tau;
        if !(delta <= self.chatter_window * scale && delta <= span) {
            return;
        }
        let mut t_stick = st.t;
        t_stick.tau += delta;
        let d = s.column().d;
        let y = if side == Side::Bottom { -d } else { d };
        self.pending[0] = Some(Event::Stick { side, t: t_stick });
        match s.release_after(side, t_stick, st.piece) {
            Some((t_rel, piece)) => {
                self.pending[1] = Some(Event::Release { side, t: t_rel });
                self.state = VState {
                    t: t_rel,
                    piece,
                    y,
                    u: 0.0,
                };
            }
            None => {
                self.pending[1] = Some(Event::StuckForever { side, t: t_stick });
                self.state = VState {
                    t: t_stick,
                    piece: st.piece,
                    y,
                    u: 0.0,
                };
            }
        }
    }
}

impl<S: Solver> Iterator for Bouncer<S> {
    type Item = Event;
    #[inline]
    fn next(&mut self) -> Option<Event> {
        if let Some(e) = self.pending[0].take() {
            return Some(e);
        }
        if let Some(e) = self.pending[1].take() {
            if matches!(e, Event::StuckForever { .. }) {
                self.done = true;
            }
            return Some(e);
        }
        if self.done {
            return None;
        }
        Some(self.step())
    }
}
