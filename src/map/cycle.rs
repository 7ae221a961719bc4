//! The cycle map of a periodic orbit with a fixed wall sequence, as a function of its start
//! (t₀, v₀) and of the drive parameters: residual, exact Jacobian, monodromy, and the monitors
//! of the non-smooth events (flight gaps, impact velocities) that end such an orbit.
use super::bounce::{Bouncer, Event, CHATTER_WINDOW};
use super::classify::{classify_from, ClassifyParams};
use super::jacobian::{cycle_det, cycle_product, ImpactPoint, Mat2};
use super::spec::{Fixed, Param};
use crate::error::{Error, Result};
use crate::impact::{Solver, VState};
use crate::time::PhaseTime;
use crate::units::{Profile, Setup};
use crate::wall::Side;
use crate::with_solver;

/// The orbit followed: the walls hit in order over one cycle (the first is the wall the start
/// state leaves, and the cycle closes on it) and the cycle's length in box periods.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cycle {
    pub sides: Vec<Side>,
    pub periods: u32,
}

impl Cycle {
    /// The same orbit run twice: the doubled cycle born at a period doubling.
    pub fn doubled(&self) -> Cycle {
        Cycle { sides: [self.sides.clone(), self.sides.clone()].concat(), periods: 2 * self.periods }
    }
}

/// A family of setups: `fixed` with `params[i]` set to λᵢ.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    pub fixed: Fixed,
    pub params: Vec<Param>,
}

impl Family {
    pub fn setup(&self, lam: &[f64]) -> Result<Setup> {
        let mut f = self.fixed.clone();
        for (p, v) in self.params.iter().zip(lam) {
            f = f.with(*p, *v);
        }
        f.setup()
    }
}

/// Why the cycle map could not be evaluated at a point: each ends the orbit followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fail {
    /// The parameters leave the model's domain.
    Domain,
    /// The start velocity does not leave the start wall.
    NotLeaving,
    /// Another wall (or an extra impact) came first: the wall sequence changed.
    Sequence,
    /// The grain started chattering and rides a wall.
    Sticks,
    /// The grain rides a wall for good or stopped hitting walls.
    NoImpact,
    /// A root search ran out of steps.
    Unconverged,
    /// Newton's method did not converge (or a linear system was singular).
    Newton,
}

/// One impact of the orbit: phase τ/T, wall, lab velocity after it, wall-frame velocity before
/// it (negative at the bottom, positive at the top), and the piece of the wall motion it is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub phase: f64,
    pub side: Side,
    pub v_out: f64,
    pub u_in: f64,
    pub piece: usize,
}

/// The cycle map at one start (θ₀ = t₀/T, v₀) and one parameter point.
#[derive(Debug, Clone, PartialEq)]
pub struct Eval {
    /// (t_m − t₀)/T − n and v_m − v₀ (lab velocity, √(gσ)).
    pub f: [f64; 2],
    /// ∂f/∂(θ₀, v₀), exact.
    pub fx: Mat2,
    /// Monodromy ∂(t_m, v_m)/∂(t₀, v₀) (the cycle product of the exact impact Jacobians).
    pub mono: Mat2,
    /// Its determinant, from the impacts' closed-form determinants ([`cycle_det`]): exact to a
    /// few ulps where the matrix's own loses its digits (small r_n).
    pub det: f64,
    /// The m impacts after the start; the last closes the cycle.
    pub hits: Vec<Hit>,
    /// Smallest interior gap (σ) of any flight to either wall at a turning point of the relative
    /// motion (zero: the flight grazes a wall); infinite when not monitored or no turning point.
    pub min_gap: f64,
    /// Smallest |relative velocity| (√(gσ)) of an incoming impact (zero: chattering onset).
    pub min_u_in: f64,
    /// Box period T (internal units).
    pub period: f64,
}

/// One impact as the solver reports it: wall, time, wall-frame velocities before and after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawHit {
    pub side: Side,
    pub t: PhaseTime,
    pub u_in: f64,
    pub u_out: f64,
}

/// The `m` impacts after `st0` (just after an impact), the k-th required on wall `want(k)`,
/// with the count of root searches that ran out of steps; the sticking window is `chatter_window`
/// periods. Fails on another wall, on sticking, or when the grain stops hitting walls. Shared
/// by the continuation and the classifier's Newton refinement of a cycle.
pub fn run_cycle<S: Solver>(
    s: &S,
    rn: f64,
    chatter_window: f64,
    st0: VState,
    m: usize,
    want: impl Fn(usize) -> Side,
) -> std::result::Result<(Vec<RawHit>, u64), Fail> {
    let mut b = Bouncer::new(s.clone(), rn, st0);
    b.chatter_window = chatter_window;
    let mut out = Vec::with_capacity(m);
    while out.len() < m {
        match b.next() {
            Some(Event::Impact { side, t, u_in, u_out, .. }) => {
                if side != want(out.len()) {
                    return Err(Fail::Sequence);
                }
                out.push(RawHit { side, t, u_in, u_out });
            }
            Some(Event::Stick { .. }) => return Err(Fail::Sticks),
            _ => return Err(Fail::NoImpact),
        }
    }
    Ok((out, b.unconverged))
}

/// Samples per flight in the search for turning points of the relative motion.
const GAP_SAMPLES: usize = 48;

/// Evaluate the cycle map of `cycle` at start (θ₀, v₀) for parameters `lam`; `watch` also fills
/// the gap monitor (48 samples per flight plus a bracketed refinement of each turning point).
pub fn eval(family: &Family, cycle: &Cycle, x: [f64; 2], lam: &[f64], watch: bool) -> std::result::Result<Eval, Fail> {
    let setup = family.setup(lam).map_err(|_| Fail::Domain)?;
    with_solver!(&setup.solver(), s => eval_on(s, setup.rn, cycle, x, watch))
}

/// [`eval`] for a concrete solver.
pub fn eval_on<S: Solver>(s: &S, rn: f64, cycle: &Cycle, x: [f64; 2], watch: bool) -> std::result::Result<Eval, Fail> {
    let period = s.period();
    if !period.is_finite() {
        return Err(Fail::Domain);
    }
    let col = s.column();
    let (g, d) = (col.g, col.d);
    let side0 = cycle.sides[0];
    let m = cycle.sides.len();
    let t0 = PhaseTime::from_time(x[0] * period, period);
    let u0 = x[1] - s.wall_velocity(t0.tau);
    if !(u0 * side0.normal() > 0.0) {
        return Err(Fail::NotLeaving);
    }
    let y0 = if side0 == Side::Bottom { -d } else { d };
    let st0 = VState { t: t0, piece: s.piece_of(t0.tau), y: y0, u: u0 };
    let (raw, unconverged) = run_cycle(s, rn, CHATTER_WINDOW, st0, m, |k| cycle.sides[(k + 1) % m])?;
    if unconverged > 0 {
        return Err(Fail::Unconverged);
    }
    let mut pts = Vec::with_capacity(m + 1);
    pts.push(ImpactPoint::from_impact(s, side0, &t0, -u0 / rn.max(1e-300), u0, &t0));
    let mut hits = Vec::with_capacity(m);
    let mut states = Vec::with_capacity(m + 1);
    states.push(st0);
    for r in &raw {
        pts.push(ImpactPoint::from_impact(s, r.side, &r.t, r.u_in, r.u_out, &t0));
        let piece = s.piece_of(r.t.tau);
        let v_out = r.u_out + s.wall_velocity(r.t.tau);
        hits.push(Hit { phase: r.t.tau / period, side: r.side, v_out, u_in: r.u_in, piece });
        states.push(VState { t: r.t, piece, y: if r.side == Side::Bottom { -d } else { d }, u: r.u_out });
    }
    let t_last = raw[m - 1].t;
    let dt = t_last.since(&t0, period) / period - cycle.periods as f64;
    let f = [dt, hits[m - 1].v_out - x[1]];
    let j = cycle_product(&pts, g, rn);
    let fx = [[j[0][0] - 1.0, j[0][1] / period], [j[1][0] * period, j[1][1] - 1.0]];
    let min_u_in = hits.iter().map(|h| h.u_in.abs()).fold(f64::INFINITY, f64::min);
    let mut min_gap = f64::INFINITY;
    if watch {
        for k in 0..m {
            let dur = states[k + 1].t.since(&states[k].t, period);
            min_gap = min_gap.min(flight_min_gap(s, &states[k], dur, d));
        }
    }
    Ok(Eval { f, fx, mono: j, det: cycle_det(&pts, g, rn), hits, min_gap, min_u_in, period })
}

/// Smallest gap (σ) to a wall at the interior turning points of one flight from `st` (just after
/// an impact) lasting `dur`: where the relative velocity u changes sign from − to + the grain is
/// closest to the bottom (gap y + d), from + to − closest to the top (gap d − y).
fn flight_min_gap<S: Solver>(s: &S, st: &VState, dur: f64, d: f64) -> f64 {
    let at = |tt: f64| {
        let mut q = *st;
        s.advance(&mut q, tt);
        q
    };
    let mut best = f64::INFINITY;
    let mut prev = (0.0, st.u);
    for k in 1..=GAP_SAMPLES {
        let tt = dur * k as f64 / GAP_SAMPLES as f64;
        // the last sample sits on the next impact: use the state just before it
        let q = at(if k == GAP_SAMPLES { tt * (1.0 - 1e-12) } else { tt });
        if (prev.1 < 0.0) != (q.u < 0.0) {
            // bracketed zero of u: bisection (u is monotone between close samples)
            let hi_t = if k == GAP_SAMPLES { tt * (1.0 - 1e-12) } else { tt };
            let (mut lo, mut hi, ulo) = (prev.0, hi_t, prev.1);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if (at(mid).u < 0.0) == (ulo < 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let z = at(0.5 * (lo + hi));
            let gap = if ulo < 0.0 { z.y + d } else { d - z.y };
            best = best.min(gap);
        }
        prev = (tt, q.u);
    }
    best
}

/// The periodic orbit a run from `state` settles on, as (cycle, start (θ₀, v₀)) just after the
/// first impact of one cycle; None if the classifier finds no periodic orbit free of sticking.
pub fn cycle_from_state<S: Solver>(s: &S, rn: f64, state: VState, p: &ClassifyParams) -> Option<(Cycle, [f64; 2])> {
    let o = classify_from(s, rn, state, p);
    let (n, m) = (o.period?, o.impacts_per_cycle? as usize);
    if o.sticks {
        return None;
    }
    let mut b = Bouncer::new(s.clone(), rn, state);
    b.chatter_window = p.chatter_window;
    let mut last: Vec<(Side, PhaseTime, f64)> = Vec::with_capacity(o.impacts as usize);
    for _ in 0..o.impacts.max(m as u64) {
        match b.next_impact()? {
            Event::Impact { side, t, u_out, .. } => last.push((side, t, u_out + s.wall_velocity(t.tau))),
            _ => return None,
        }
    }
    let win = &last[last.len() - m..];
    let period = s.period();
    let sides = win.iter().map(|w| w.0).collect();
    Some((Cycle { sides, periods: n }, [win[0].1.tau / period, win[0].2]))
}

/// Whether the profile's pieces are joints of the wall motion (the parabolic arcs), so that an
/// impact moving from one piece to the next is a border crossing of the orbit.
pub fn has_joints(family: &Family, lam: &[f64]) -> bool {
    family.setup(lam).is_ok_and(|s| s.profile == Profile::Parabolic)
}

/// Which attractor a continuation starts from; unset fields are not checked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrbitFilter {
    /// Regime name (bottom_T, both_T, both_2T, periodic).
    pub regime: Option<String>,
    pub period: Option<u32>,
    pub impacts: Option<u32>,
    /// Top-wall impacts per cycle.
    pub top_hits: Option<u32>,
}

impl OrbitFilter {
    /// Refuse a period or impact count the classifier can never report (cycles of at most
    /// `max_period` periods and `max_cycle` impacts, as [`classified_cycle`] runs it), so that
    /// such a filter is an error naming it, not an orbit never found; `key` names a field.
    pub fn check_counts(
        period: Option<u32>,
        impacts: Option<u32>,
        top_hits: Option<u32>,
        key: impl Fn(&str) -> String,
    ) -> Result<()> {
        let p = ClassifyParams::default();
        if let Some(n) = period.filter(|&n| n == 0 || n > p.max_period) {
            return Err(Error::range(&key("period"), n, &format!("[1, {}]", p.max_period)));
        }
        if let Some(n) = impacts.filter(|&n| n == 0 || n as usize > p.max_cycle) {
            return Err(Error::range(&key("impacts"), n, &format!("[1, {}]", p.max_cycle)));
        }
        // no cycle has more hits at the lid than impacts
        if let Some(n) = top_hits.filter(|&n| n > impacts.unwrap_or(p.max_cycle as u32)) {
            return Err(Error::range(&key("top_hits"), n, &format!("[0, {}]", key("impacts"))));
        }
        Ok(())
    }
}

/// The orbit reached from the first of the seeded initial conditions 0..ics (those of
/// `classify_point`) whose periodic attractor passes `f`, as (cycle, start).
pub fn classified_cycle<S: Solver>(s: &S, rn: f64, ics: u64, seed: u64, f: &OrbitFilter) -> Option<(Cycle, [f64; 2])> {
    // a chaotic verdict is confirmed over 16000 more impacts, as `classify` does at one point:
    // long chaotic transients (strongly asymmetric profiles) end on the orbit sought
    let cp = ClassifyParams { confirm: 16_000, ..ClassifyParams::default() };
    (0..ics).find_map(|k| {
        let ic = super::classify::initial_state(s, seed, k);
        let o = classify_from(s, rn, ic, &cp);
        let ok = o.period.is_some()
            && !o.sticks
            && f.regime.as_deref().is_none_or(|r| o.regime.name() == r)
            && f.period.is_none_or(|n| o.period == Some(n))
            && f.impacts.is_none_or(|m| o.impacts_per_cycle == Some(m));
        if !ok {
            return None;
        }
        cycle_from_state(s, rn, ic, &cp)
            .filter(|(c, _)| f.top_hits.is_none_or(|m| c.sides.iter().filter(|x| **x == Side::Top).count() as u32 == m))
    })
}
