//! Steady-state classification of one grain from its impact sequence (return-map analysis).
//!
//! A run iterates the map from one initial condition. Every `CHECK_EVERY` impacts it looks for
//! the shortest cycle of m ≤ `max_cycle` impacts whose post-impact states (wall, phase, velocity)
//! repeat to `tol`; a release from a wall at the phase of an earlier release is an exact cycle
//! too (the state after a release is fixed), and where that cycle is too long to report the
//! grain leaves with a tiny seeded speed instead (`jitter_release`). With no cycle by `probe`
//! impacts, the largest Lyapunov exponent of the impact map over the impacts since `warmup`
//! decides: above `lyap_threshold` per impact the orbit is chaotic; otherwise the run goes on to
//! `cap`. A chaotic run then goes on for `confirm` impacts looking for cycles (long
//! transients), and, if asked, until the standard error of λ₁ is at most `lyap_rel_se`·|λ₁|. At
//! a point classified from several initial conditions, a run that follows a stable cycle found
//! from an earlier one, and converges onto it, joins it (`Joiner`).
use super::bounce::{Bouncer, Event};
use super::cycle::run_cycle;
use super::jacobian::{
    cycle_det, cycle_product, impact_jacobian, multipliers_with_det, Estimate, ImpactPoint, LyapunovBlocks,
};
use crate::impact::{Solver, VState};
use crate::seed::mix;
use crate::time::PhaseTime;
use crate::wall::Side;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;

/// The steady states of MODEL.md (paper colours: red, blue, green, white for the rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// Bottom wall only, period T.
    #[serde(rename = "bottom_T")]
    BottomT,
    /// Top and bottom, period T.
    #[serde(rename = "both_T")]
    BothT,
    /// Top and bottom, period 2T.
    #[serde(rename = "both_2T")]
    Both2T,
    /// Any other period nT, n ≤ max_period.
    Periodic,
    /// Largest Lyapunov exponent above the threshold.
    Chaotic,
    /// Rides a wall for good.
    Stuck,
    /// No cycle up to max_period and no positive exponent within the cap (long period,
    /// quasi-periodic, or a transient longer than the cap).
    Unresolved,
    /// No impact for many periods (only possible without gravity).
    Idle,
}

impl Regime {
    pub const ALL: [Regime; 8] = [
        Regime::BottomT,
        Regime::BothT,
        Regime::Both2T,
        Regime::Periodic,
        Regime::Chaotic,
        Regime::Stuck,
        Regime::Unresolved,
        Regime::Idle,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Regime::BottomT => "bottom_T",
            Regime::BothT => "both_T",
            Regime::Both2T => "both_2T",
            Regime::Periodic => "periodic",
            Regime::Chaotic => "chaotic",
            Regime::Stuck => "stuck",
            Regime::Unresolved => "unresolved",
            Regime::Idle => "idle",
        }
    }
    pub fn index(self) -> u8 {
        Regime::ALL.iter().position(|r| *r == self).unwrap() as u8
    }
    /// A cycle: the regimes with a period and impacts per cycle.
    pub fn is_periodic(self) -> bool {
        matches!(self, Regime::BottomT | Regime::BothT | Regime::Both2T | Regime::Periodic)
    }
    /// The regime in words, as the paper's maps name it (figure titles and legends).
    pub fn words(self) -> &'static str {
        match self {
            Regime::BottomT => "bottom only, period T",
            Regime::BothT => "top + bottom, period T",
            Regime::Both2T => "top + bottom, period 2T",
            Regime::Periodic => "periodic",
            Regime::Chaotic => "chaotic",
            Regime::Stuck => "stuck on a wall",
            Regime::Unresolved => "unresolved",
            Regime::Idle => "idle",
        }
    }
}

/// Knobs of the classification; defaults chosen from the convergence study in README.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifyParams {
    /// Relative tolerance for "the orbit repeats": phase in periods, velocity in units of
    /// [`Speeds::both_quarters`] (1 + Aω for the sine).
    pub tol: f64,
    /// Longest cycle looked for, in impacts.
    pub max_cycle: usize,
    /// Longest period reported as periodic, in box periods.
    pub max_period: u32,
    /// Impacts discarded before the Lyapunov exponent is accumulated.
    pub warmup: u64,
    /// Impacts after which an exponent above 5× the threshold ends the run as chaotic.
    pub early_probe: u64,
    /// Impacts after which a positive exponent ends the run as chaotic.
    pub probe: u64,
    /// Impacts after which the run stops regardless.
    pub cap: u64,
    /// Largest Lyapunov exponent per impact above which an orbit is chaotic.
    pub lyap_threshold: f64,
    /// Chattering window (periods) passed to the bounce map.
    pub chatter_window: f64,
    /// Impacts a chaotic run goes on after its verdict, still looking for cycles and sticking.
    pub confirm: u64,
    /// Target standard error of λ₁ relative to |λ₁| for a chaotic run (0: none, the exponents of
    /// the classification run are reported).
    pub lyap_rel_se: f64,
    /// Impacts at which a chaotic run stops even if the standard error target is not met.
    pub lyap_impacts: u64,
}

impl Default for ClassifyParams {
    fn default() -> Self {
        ClassifyParams {
            tol: 1e-10,
            max_cycle: 96,
            max_period: 16,
            warmup: 200,
            early_probe: 450,
            probe: 1000,
            cap: 4000,
            lyap_threshold: 0.01,
            chatter_window: 1e-7,
            confirm: 0,
            lyap_rel_se: 0.0,
            lyap_impacts: 10_000_000,
        }
    }
}

/// How an attractor's exponents were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LyapunovStatus {
    /// From the multipliers of the periodic orbit: exact, standard errors 0.
    Cycle,
    /// A run went on until the standard error of λ₁ was at most `lyap_rel_se`·|λ₁|.
    Converged,
    /// A run reached the `lyap_impacts` budget before that target.
    BudgetReached,
    /// The classification run only, with the standard errors of that run.
    ShortRun,
    /// No finite exponents: the orbit rides a wall (the stuck motion maps a whole neighbourhood
    /// to one release point), rides it for good, or stops hitting walls.
    Undefined,
}

impl LyapunovStatus {
    pub fn name(self) -> &'static str {
        match self {
            LyapunovStatus::Cycle => "cycle",
            LyapunovStatus::Converged => "converged",
            LyapunovStatus::BudgetReached => "budget_reached",
            LyapunovStatus::ShortRun => "short_run",
            LyapunovStatus::Undefined => "undefined",
        }
    }
}

/// Both Lyapunov exponents of an orbit, per box period (sawtooth: per internal time unit), with
/// standard errors. A missing value is undefined (see `lyapunov_status`), never NaN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Exponents {
    /// Largest exponent λ₁.
    pub lyapunov: Option<f64>,
    pub lyapunov_se: Option<f64>,
    /// Second exponent λ₂.
    pub lyapunov2: Option<f64>,
    pub lyapunov2_se: Option<f64>,
    /// λ₁ + λ₂ − 2 ln r_n · (impacts per period): zero for a cycle up to round-off, the boundary
    /// term ln|u_in,first/u_in,last| / periods for a run. None for the sawtooth (no such rule).
    pub sum_rule_residual: Option<f64>,
    /// Map steps behind a run's estimate (None from a cycle).
    pub lyapunov_impacts: Option<u64>,
    /// Where the motion is reset by sticking: the stretches between releases behind the
    /// estimate, the blocks of its standard error (None elsewhere).
    pub lyapunov_stretches: Option<u64>,
    pub lyapunov_status: LyapunovStatus,
}

impl Exponents {
    pub const UNDEFINED: Exponents = Exponents {
        lyapunov: None,
        lyapunov_se: None,
        lyapunov2: None,
        lyapunov2_se: None,
        sum_rule_residual: None,
        lyapunov_impacts: None,
        lyapunov_stretches: None,
        lyapunov_status: LyapunovStatus::Undefined,
    };

    /// From a run's batch-means estimate (durations in periods); `rule` is the sum rule's value
    /// per impact (2 ln r_n), None if the walls obey none.
    pub fn from_run(e: &Estimate, rule: Option<f64>, status: LyapunovStatus) -> Exponents {
        let fin = |x: f64| x.is_finite().then_some(x);
        let (l1, l2) = (fin(e.l1), fin(e.l2));
        let sum = match (l1, l2, rule) {
            (Some(a), Some(b), Some(c)) => fin(a + b - c * e.steps as f64 / e.duration),
            _ => None,
        };
        let (s1, s2) = (e.l1_se.filter(|_| l1.is_some()), e.l2_se.filter(|_| l2.is_some()));
        // λ₁ is the larger: the QR steps' first direction converges onto the largest exponent,
        // but over a finite run two close exponents can come out in the other order
        let ((l1, s1), (l2, s2)) = match (l1, l2) {
            (Some(a), Some(b)) if b > a => ((l2, s2), (l1, s1)),
            _ => ((l1, s1), (l2, s2)),
        };
        Exponents {
            lyapunov: l1,
            lyapunov_se: s1,
            lyapunov2: l2,
            lyapunov2_se: s2,
            sum_rule_residual: sum,
            lyapunov_impacts: Some(e.steps),
            lyapunov_stretches: e.stretches,
            lyapunov_status: status,
        }
    }

    /// Exact, from a cycle of `m` impacts over `per` periods (time units without a period)
    /// with multipliers `mu`.
    fn from_cycle(mu: &[(f64, f64)], m: usize, per: f64, rule: Option<f64>) -> Exponents {
        let fin = |x: f64| x.is_finite().then_some(x);
        let ln_mod = |(re, im): (f64, f64)| re.hypot(im).ln() / per;
        let (l1, l2) = (fin(ln_mod(mu[0])), fin(ln_mod(mu[1])));
        let sum = match (l1, l2, rule) {
            (Some(a), Some(b), Some(c)) => fin(a + b - c * m as f64 / per),
            _ => None,
        };
        Exponents {
            lyapunov: l1,
            lyapunov_se: l1.map(|_| 0.0),
            lyapunov2: l2,
            lyapunov2_se: l2.map(|_| 0.0),
            sum_rule_residual: sum,
            lyapunov_impacts: None,
            lyapunov_stretches: None,
            lyapunov_status: if l1.is_some() { LyapunovStatus::Cycle } else { LyapunovStatus::Undefined },
        }
    }

    /// Mean of the estimates of independent runs, with the standard error of the mean
    /// √(Σ SEᵢ²)/K (None if a run has none).
    fn mean_of(list: &[Exponents]) -> Exponents {
        let k = list.len() as f64;
        let mean = |f: fn(&Exponents) -> Option<f64>| -> Option<f64> {
            list.iter().map(f).sum::<Option<f64>>().map(|s| s / k)
        };
        let se = |f: fn(&Exponents) -> Option<f64>| -> Option<f64> {
            list.iter().map(|e| f(e).map(|x| x * x)).sum::<Option<f64>>().map(|s| s.sqrt() / k)
        };
        let lyapunov = mean(|e| e.lyapunov);
        Exponents {
            lyapunov,
            lyapunov_se: se(|e| e.lyapunov_se),
            lyapunov2: mean(|e| e.lyapunov2),
            lyapunov2_se: se(|e| e.lyapunov2_se),
            sum_rule_residual: mean(|e| e.sum_rule_residual),
            lyapunov_impacts: list.iter().map(|e| e.lyapunov_impacts).sum(),
            lyapunov_stretches: list.iter().map(|e| e.lyapunov_stretches).sum(),
            lyapunov_status: if lyapunov.is_some() && list.iter().all(|e| e.lyapunov_status == LyapunovStatus::ShortRun)
            {
                LyapunovStatus::ShortRun
            } else {
                LyapunovStatus::Undefined
            },
        }
    }
}

/// The sum rule's λ₁ + λ₂ per impact: 2 ln r_n for moving walls (det J telescopes, MODEL.md);
/// None for the sawtooth's fixed kicked walls.
fn sum_rule<S: Solver>(s: &S, rn: f64) -> Option<f64> {
    (s.kick(Side::Bottom) == 0.0 && s.kick(Side::Top) == 0.0).then(|| 2.0 * rn.ln())
}

impl Orbit {
    /// An orbit with no cycle: chaotic, stuck, unresolved or idle.
    fn bare(regime: Regime, lyap: Exponents, sticks: bool, impacts: u64) -> Orbit {
        Orbit {
            regime,
            period: None,
            impacts_per_cycle: None,
            lyap,
            multipliers: vec![],
            top_v_out: vec![],
            bottom_v_out: vec![],
            sticks,
            impacts,
        }
    }
}

impl ClassifyParams {
    /// The same with transient cap and analysis window doubled (convergence checks).
    pub fn doubled(&self) -> Self {
        self.lengthened(2)
    }
    /// The same with transient cap and analysis window k times as long.
    pub fn lengthened(&self, k: u64) -> Self {
        ClassifyParams {
            warmup: k * self.warmup,
            early_probe: k * self.early_probe,
            probe: k * self.probe,
            cap: k * self.cap,
            confirm: k * self.confirm,
            ..*self
        }
    }
}

/// The steady state reached from one initial condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Orbit {
    pub regime: Regime,
    /// Period in box periods (None unless periodic, and for the sawtooth, which has none).
    pub period: Option<u32>,
    pub impacts_per_cycle: Option<u32>,
    /// Both Lyapunov exponents per box period (undefined for sticking cycles, stuck or idle).
    pub lyap: Exponents,
    /// Multipliers (re, im) of a periodic orbit, larger modulus first; [0, 0] when it sticks.
    pub multipliers: Vec<(f64, f64)>,
    /// Distinct post-impact lab velocities per wall over one cycle (chaotic: empty), ascending.
    pub top_v_out: Vec<f64>,
    pub bottom_v_out: Vec<f64>,
    /// The cycle includes riding a wall.
    pub sticks: bool,
    /// Impacts iterated.
    pub impacts: u64,
}

const CHECK_EVERY: u64 = 8;
/// The same while a chaotic verdict is being confirmed.
const CONFIRM_CHECK_EVERY: u64 = 64;
/// Repeat tolerance at which a cycle is handed to Newton's method.
const NEWTON_TOL: f64 = 1e-4;
/// Newton steps tried on a cycle.
const NEWTON_ITERS: usize = 6;
/// A run that follows a stable cycle already found from an earlier initial condition at the
/// same point, impact by impact over two whole passes of it, each impact within this distance
/// (phase in periods, velocity in [`Speeds::both_quarters`]) times 1 − |μ₁| (μ₁ the cycle's
/// leading multiplier), and converging onto it, has reached it (`Joiner::push`). The
/// neighbourhood shrinks as the cycle nears a bifurcation.
const JOIN_TOL: f64 = 1e-3;

/// Newton may land on a shorter cycle that the long one repeats (a period-1 orbit is a fixed
/// point of the two-period map too): reduce to the shortest sub-cycle that repeats to 1e-6, the
/// tolerance at which the cycle search takes a shorter cycle for one still converging. The
/// parts of a long cycle that Newton closed to `tol` agree only to about tol/|1 − μᵐ| (about
/// 1e-8 of a period for a multiplier near −0.8); the caller converges the sub-cycle on its own.
fn shortest_subcycle(recs: Vec<Rec>, n: i64, period: f64, vscale: f64) -> (Vec<Rec>, i64) {
    let m = recs.len();
    for k in 1..m {
        if !m.is_multiple_of(k) || (n * k as i64) % m as i64 != 0 {
            continue;
        }
        let same = (0..m - k).all(|j| {
            let (a, b) = (&recs[j], &recs[j + k]);
            a.side == b.side && phase_gap(a, b, period) <= 1e-6 * period && (a.u_out - b.u_out).abs() <= 1e-6 * vscale
        });
        if same {
            return (recs[..k].to_vec(), n * k as i64 / m as i64);
        }
    }
    (recs, n)
}

/// Converge onto the cycle of m impacts and n periods that `cyc` (the last m impacts) nearly
/// repeats, by Newton's method on the cycle map (t, v) ↦ P^m(t, v) − (nT, 0) with the exact
/// Jacobian (the m impacts by `cycle::run_cycle`, shared with the continuation). Returns the m
/// impacts following a start that closes to `tol` with the same walls in the same order, or None
/// (no convergence, sticking, another wall sequence). The start that first closes to `tol` is
/// off the cycle by about its residual; one more step (quadratic convergence) takes it to the
/// round-off of the cycle map, and is kept where it closes better with the same walls.
#[allow(clippy::too_many_arguments)]
fn refine_cycle<S: Solver>(
    s: &S,
    rn: f64,
    g: f64,
    cyc: &[Rec],
    n: i64,
    p: &ClassifyParams,
    period: f64,
    vscale: f64,
) -> Option<Vec<Rec>> {
    let m = cyc.len();
    let start = cyc[m - 1];
    let side0 = start.side;
    let mut x_t = start.t;
    let mut x_v = start.u_out + s.wall_velocity(start.t.tau);
    // the start closed to `tol` (its residual, in periods and velocity units, and its impacts)
    let mut closed: Option<(f64, Vec<Rec>)> = None;
    for _ in 0..NEWTON_ITERS + 1 {
        let Some((u, raw)) = cycle_impacts(s, rn, p, cyc, x_t, x_v) else { return closed.map(|c| c.1) };
        let mut recs = Vec::with_capacity(m + 1);
        recs.push(Rec { side: side0, t: x_t, u_in: start.u_in, u_out: u, stick: false });
        recs.extend(raw);
        let last = recs[m];
        let ft = last.t.since(&x_t, period) - n as f64 * period;
        let fv = last.u_out + s.wall_velocity(last.t.tau) - x_v;
        let res = (ft.abs() / period).max(fv.abs() / vscale);
        if let Some((r0, c)) = closed {
            // the step after closing: kept if it closes better (not NaN, same walls)
            return Some(if res < r0 { recs[1..].to_vec() } else { c });
        }
        if ft.abs() <= p.tol * period && fv.abs() <= p.tol * vscale {
            if res == 0.0 {
                return Some(recs[1..].to_vec());
            }
            closed = Some((res, recs[1..].to_vec()));
        }
        let origin = x_t;
        let pts: Vec<ImpactPoint> =
            recs.iter().map(|r| ImpactPoint::from_impact(s, r.side, &r.t, r.u_in, r.u_out, &origin)).collect();
        let j = cycle_product(&pts, g, rn);
        // (J − I) δ = −F
        let (a, b2, c, e) = (j[0][0] - 1.0, j[0][1], j[1][0], j[1][1] - 1.0);
        let det = a * e - b2 * c;
        if !(det.abs() > 1e-300) || !det.is_finite() {
            return closed.map(|c| c.1);
        }
        let dt = (-ft * e + fv * b2) / det;
        let dv = (-fv * a + ft * c) / det;
        if !(dt.abs() < 0.1 * period && dv.abs() < 0.1 * vscale) {
            return closed.map(|c| c.1);
        }
        x_t.tau += dt;
        if x_t.tau < 0.0 {
            x_t.tau += period;
            x_t.n -= 1;
        } else if x_t.tau >= period {
            x_t.tau -= period;
            x_t.n += 1;
        }
        x_v += dv;
    }
    closed.map(|c| c.1)
}

/// The m impacts after a start on the wall of `cyc`'s last impact at time `t` with lab velocity
/// `v`, with `cyc`'s walls in its order (`cycle::run_cycle`), and the start's velocity u
/// relative to the wall; None where the grain would not leave the wall, sticks or meets another
/// wall sequence.
fn cycle_impacts<S: Solver>(
    s: &S,
    rn: f64,
    p: &ClassifyParams,
    cyc: &[Rec],
    t: PhaseTime,
    v: f64,
) -> Option<(f64, Vec<Rec>)> {
    let side0 = cyc[cyc.len() - 1].side;
    let d = s.column().d;
    let u = v - s.wall_velocity(t.tau);
    if !(u * side0.normal() > 0.0) {
        return None;
    }
    let y = if side0 == Side::Bottom { -d } else { d };
    let st = VState { t, piece: s.piece_of(t.tau), y, u };
    let (raw, _) = run_cycle(s, rn, p.chatter_window, st, cyc.len(), |k| cyc[k].side).ok()?;
    Some((u, raw.iter().map(|r| Rec { side: r.side, t: r.t, u_in: r.u_in, u_out: r.u_out, stick: false }).collect()))
}

/// A cycle of a drive without a phase (the sawtooth: its walls stand still between kicks, so a
/// cycle is one of velocities alone) converged past the repeat tolerance: the secant step on
/// v ↦ Pᵐ(v) − v from the cycle's start and its image (exact where, as for the sawtooth's
/// u ↦ r_n u + (1 + r_n)V₀, the cycle map is affine), then kept only if it closes better than
/// both with the same walls. Returns the m impacts after the start and their duration.
fn polish_phaseless<S: Solver>(
    s: &S,
    rn: f64,
    p: &ClassifyParams,
    cyc: &[Rec],
    vscale: f64,
) -> Option<(Vec<Rec>, f64)> {
    let m = cyc.len();
    let (start, period) = (cyc[m - 1], s.period());
    // the cycle from lab velocity v at the start's time: its impacts, residual and duration
    let run = |v: f64| -> Option<(Vec<Rec>, f64, f64)> {
        let (_, recs) = cycle_impacts(s, rn, p, cyc, start.t, v)?;
        let last = recs[m - 1];
        let f = last.u_out + s.wall_velocity(last.t.tau) - v;
        let span = last.t.since(&start.t, period);
        (f.is_finite() && span > 0.0).then_some((recs, f, span))
    };
    let v0 = start.u_out + s.wall_velocity(start.t.tau);
    let (r0, f0, span0) = run(v0)?;
    if f0 == 0.0 {
        return Some((r0, span0));
    }
    let v1 = v0 + f0;
    let (r1, f1, span1) = run(v1)?;
    let mut best = if f1.abs() < f0.abs() { (r1, f1, span1) } else { (r0, f0, span0) };
    if f1 != f0 {
        let v = v1 - f1 * (v1 - v0) / (f1 - f0);
        if let Some(c) = run(v).filter(|c| c.1.abs() < best.1.abs()) {
            best = c;
        }
    }
    (best.1.abs() <= p.tol * vscale).then_some((best.0, best.2))
}

/// Velocity scales of a drive (√(gσ)): 1 plus the wall speed at a quarter period. Both are
/// 1 + Aω for the sine and 1 for the sawtooth (its walls stand still between kicks); for the
/// parabolic profile they are 1 plus speeds on its arcs, below its peak speed 4A/(min(β, 1−β)T),
/// and differ in general (they agree at β = ½).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speeds {
    /// 1 + |Ż(T/4)|: the range of initial relative velocities, and the unit in which the
    /// velocities of two attractors are matched.
    pub first_quarter: f64,
    /// 1 + max(|Ż(T/4)|, |Ż(3T/4)|): the unit of the repeat tolerances of a run.
    pub both_quarters: f64,
}

impl Speeds {
    pub fn of<S: Solver>(s: &S) -> Speeds {
        let period = s.period();
        let (q1, q3) = (s.wall_velocity(period * 0.25).abs(), s.wall_velocity(period * 0.75).abs());
        Speeds { first_quarter: 1.0 + q1, both_quarters: 1.0 + q1.max(q3) }
    }
}

/// The last `cap` impacts of a run (a ring buffer), addressed from the newest.
struct Recent {
    recs: Vec<Rec>,
    /// `recs[k].u_out`, contiguous: the cycle search scans it in blocks
    u_out: Vec<f64>,
    /// Index of the next write.
    head: usize,
    cap: usize,
}

impl Recent {
    fn new(cap: usize) -> Recent {
        Recent { recs: Vec::with_capacity(cap), u_out: Vec::with_capacity(cap), head: 0, cap }
    }
    #[inline]
    fn push(&mut self, r: Rec) {
        if self.recs.len() < self.cap {
            self.recs.push(r);
            self.u_out.push(r.u_out);
        } else {
            self.recs[self.head] = r;
            self.u_out[self.head] = r.u_out;
        }
        self.head = if self.head + 1 == self.cap { 0 } else { self.head + 1 };
    }
    fn len(&self) -> usize {
        self.recs.len()
    }
    /// The impact `back` impacts before the newest (0: the newest); `back < len`.
    fn back(&self, back: usize) -> &Rec {
        let len = self.recs.len();
        &self.recs[(self.head + len - 1 - back) % len]
    }
    fn back_mut(&mut self, back: usize) -> &mut Rec {
        let len = self.recs.len();
        &mut self.recs[(self.head + len - 1 - back) % len]
    }
    /// The last `m` impacts, oldest first.
    fn last(&self, m: usize) -> Vec<Rec> {
        (0..m).map(|j| *self.back(m - 1 - j)).collect()
    }
}

#[derive(Debug, Clone, Copy)]
struct Rec {
    side: Side,
    t: PhaseTime,
    u_in: f64,
    u_out: f64,
    /// Rides a wall (chatter collapsed) after this impact.
    stick: bool,
}

/// Classify the orbit from `state`.
pub fn classify_from<S: Solver>(solver: &S, rn: f64, state: VState, p: &ClassifyParams) -> Orbit {
    Run::new(solver, rn, state, p).go(solver, rn, p, &[]).0
}

/// The state of a classification run between its calls: the grain, its recent impacts and
/// releases, the exponents accumulated, and where the run stands (impacts so far, verdict).
struct Run<S: Solver> {
    b: Bouncer<S>,
    ring: Recent,
    count: u64,
    lyap: LyapunovBlocks,
    // impact count at the chaotic verdict; the run goes on confirming and refining λ
    chaotic_at: Option<u64>,
    prev_pt: Option<(PhaseTime, ImpactPoint)>,
    releases: Vec<(Side, PhaseTime, u64)>,
    next_newton: u64,
    /// The cycle of a periodic verdict without riding (empty otherwise).
    cycle: Vec<Rec>,
    /// Seed of the run's release jitter, from its initial state.
    key: u64,
    /// The last stretch between two releases at one phase that was too long to report (its
    /// wall, periods, impacts and the sum of its last impacts' velocities), and how many
    /// stretches in a row since, each after a jittered release, repeated it.
    long: Option<(Side, i64, usize, f64)>,
    long_repeats: u32,
}

/// A stable cycle without riding found from one initial condition of a point (index `from`),
/// which a run from a later one may join.
struct Known {
    orbit: Orbit,
    cycle: Vec<Rec>,
    from: u64,
    /// `JOIN_TOL`·(1 − |μ₁|)
    tol: f64,
    /// (1 + |μ₁|)/2
    contraction: f64,
}

/// Where a run stands against one known cycle: impacts in a row that matched its points in
/// order from its first, the largest deviation over the pass under way and over the one before.
#[derive(Clone, Copy, Default)]
struct Follow {
    n: usize,
    dev: f64,
    prev: f64,
}

/// Whether a run is following a known cycle, and converging onto it.
struct Joiner<'k> {
    known: &'k [&'k Known],
    follow: Vec<Follow>,
    period: f64,
    vscale: f64,
}

impl<'k> Joiner<'k> {
    fn new(known: &'k [&'k Known], period: f64, vscale: f64) -> Joiner<'k> {
        Joiner { known, follow: vec![Follow::default(); known.len()], period, vscale }
    }

    /// Take the run's newest impact; the cycle it has now reached, if any: followed for two
    /// whole passes within the cycle's tolerance, the second's largest deviation at most
    /// (1 + |μ₁|)/2 times the first's (a run that only passes near the cycle does not contract).
    #[inline]
    fn push(&mut self, r: &Rec) -> Option<&'k Known> {
        for (k, c) in self.known.iter().enumerate() {
            let m = c.cycle.len();
            let mut f = self.follow[k];
            let dev = |p: &Rec| deviation(r, p, self.period, self.vscale);
            let mut d = if f.n > 0 { dev(&c.cycle[f.n % m]) } else { f64::INFINITY };
            if !(d <= c.tol) {
                // a match starts at the cycle's first point
                f = Follow::default();
                d = dev(&c.cycle[0]);
            }
            if d <= c.tol {
                f.n += 1;
                f.dev = f.dev.max(d);
                if f.n.is_multiple_of(m) {
                    if f.n >= 2 * m && f.dev <= c.contraction * f.prev {
                        return Some(c);
                    }
                    f.prev = f.dev;
                    f.dev = 0.0;
                }
            }
            self.follow[k] = f;
        }
        None
    }

    /// Riding a wall breaks any match.
    fn reset(&mut self) {
        self.follow.iter_mut().for_each(|f| *f = Follow::default());
    }
}

impl<S: Solver> Run<S> {
    fn new(solver: &S, rn: f64, state: VState, p: &ClassifyParams) -> Run<S> {
        let mut b = Bouncer::new(solver.clone(), rn, state);
        b.chatter_window = p.chatter_window;
        Run {
            b,
            ring: Recent::new(2 * p.max_cycle + 2),
            count: 0,
            lyap: LyapunovBlocks::new(),
            chaotic_at: None,
            prev_pt: None,
            releases: Vec::new(),
            next_newton: 0,
            cycle: Vec::new(),
            key: mix(mix(state.y.to_bits(), state.u.to_bits()), mix(state.t.tau.to_bits(), state.t.n as u64)),
            long: None,
            long_repeats: 0,
        }
    }

    /// Whether this run, ended as chaotic, can be taken on under the longer limits `long` to the
    /// same end as a fresh run with them: it stopped at its verdict, without a confirmation
    /// (which checks cycles on another schedule), before `long`'s warm-up, so that a fresh run
    /// would have accumulated no exponent yet. Cycle checks, Newton attempts and the grain's
    /// motion depend on the impact count alone, and the limits agree on everything else.
    fn resumable_under(&self, short: &ClassifyParams, long: &ClassifyParams) -> bool {
        let same = ClassifyParams {
            warmup: long.warmup,
            early_probe: long.early_probe,
            probe: long.probe,
            cap: long.cap,
            confirm: long.confirm,
            lyap_rel_se: long.lyap_rel_se,
            lyap_impacts: long.lyap_impacts,
            ..*short
        } == *long;
        same && short.confirm == 0 && self.chaotic_at == Some(self.count) && self.count < long.warmup
    }

    /// Forget the verdict and the exponents, as a fresh run before its warm-up has them.
    fn reopen(&mut self) {
        self.lyap = LyapunovBlocks::new();
        self.prev_pt = None;
        self.chaotic_at = None;
    }

    /// Iterate to a verdict under `p`, or until the run joins one of the `known` cycles; the
    /// run is returned with it, to be taken on.
    fn go(self, solver: &S, rn: f64, p: &ClassifyParams, known: &[&Known]) -> (Orbit, Run<S>) {
        let period = solver.period();
        let g = solver.column().g;
        let vscale = Speeds::of(solver).both_quarters;
        let rule = sum_rule(solver, rn);
        let lyap_per_impact = |l: &LyapunovBlocks| l.lyapunov().exponents_per_impact().0;
        let Run {
            mut b,
            mut ring,
            mut count,
            mut lyap,
            mut chaotic_at,
            mut prev_pt,
            mut releases,
            mut next_newton,
            mut cycle,
            key,
            mut long,
            mut long_repeats,
        } = self;
        let mut joiner = Joiner::new(known, period, vscale);
        // a cycle of `recs` over n periods, lasting `span` (n periods; measured without a period)
        let periodic_of = |n: i64, recs: &[Rec], sticks: bool, span: f64| -> Option<Orbit> {
            let counted = if period.is_finite() { n >= 1 } else { n == 0 && span > 0.0 };
            if !counted || n > p.max_period as i64 {
                return None;
            }
            Some(periodic_orbit(solver, rn, g, recs, n as u32, span, sticks, period, vscale, rule))
        };
        let chaotic = |l: &LyapunovBlocks, status: LyapunovStatus, count: u64| {
            Orbit::bare(Regime::Chaotic, run_exponents(l, rule, Some(status)), false, count)
        };
        let orbit = 'run: {
            while let Some(ev) = b.next() {
                match ev {
                    Event::Impact { side, t, u_in, u_out, wall_v, wall_a } => {
                        count += 1;
                        let rec = Rec { side, t, u_in, u_out, stick: false };
                        ring.push(rec);
                        if let Some(k) = joiner.push(&rec) {
                            cycle = k.cycle.clone();
                            break 'run Orbit { impacts: count, ..k.orbit.clone() };
                        }
                        // Lyapunov accumulation after the warm-up (reset across sticking); a chaotic run
                        // that is only confirming keeps the exponents of its verdict
                        let confirming = chaotic_at.is_some() && !(p.lyap_rel_se > 0.0);
                        if count >= p.warmup && !confirming {
                            let origin = prev_pt.map_or(t, |q| q.0);
                            let pt = ImpactPoint::from_event(solver, side, &t, u_in, u_out, wall_v, wall_a, &origin);
                            if let Some((_, q)) = prev_pt {
                                let j = impact_jacobian(&ImpactPoint { t: 0.0, ..q }, &pt, g, rn);
                                lyap.push_timed(j, if period.is_finite() { pt.t / period } else { pt.t });
                            }
                            prev_pt = Some((t, pt));
                        }
                        // confirming: cycles are looked for less often (one found later is the same cycle)
                        if count.is_multiple_of(if confirming { CONFIRM_CHECK_EVERY } else { CHECK_EVERY }) {
                            // a repeat to 1e-10 is also one to NEWTON_TOL: one search finds the candidate
                            if let Some((n, m)) = find_cycle(&ring, NEWTON_TOL.max(p.tol), p.max_cycle, period, vscale)
                            {
                                if repeats(&ring, m, p.tol, period, vscale) {
                                    let recs = ring.last(m);
                                    let (recs, span) = if period.is_finite() {
                                        (recs, n as f64 * period)
                                    } else {
                                        let span = ring.back(0).t.since(&ring.back(m).t, period);
                                        polish_phaseless(solver, rn, p, &recs, vscale).unwrap_or((recs, span))
                                    };
                                    if let Some(o) = periodic_of(n, &recs, false, span) {
                                        cycle = if o.sticks { Vec::new() } else { recs };
                                        break 'run Orbit { impacts: count, ..o };
                                    }
                                } else if count >= next_newton {
                                    // close to a cycle already: converge onto it by Newton's method
                                    let cyc = ring.last(m);
                                    if n >= 1 && n <= p.max_period as i64 && !cyc.iter().any(|r| r.stick) {
                                        if let Some(recs) = refine_cycle(solver, rn, g, &cyc, n, p, period, vscale) {
                                            let (recs, n) = shortest_subcycle(recs, n, period, vscale);
                                            // a shorter cycle: converged on its own, to the tolerance
                                            let recs = if recs.len() < m {
                                                refine_cycle(solver, rn, g, &recs, n, p, period, vscale).unwrap_or(recs)
                                            } else {
                                                recs
                                            };
                                            let span = n as f64 * period;
                                            let o = periodic_orbit(
                                                solver, rn, g, &recs, n as u32, span, false, period, vscale, rule,
                                            );
                                            let stable = o.multipliers.iter().all(|(re, im)| re.hypot(*im) < 1.0);
                                            if stable {
                                                cycle = recs;
                                                break 'run Orbit {
                                                    impacts: count + NEWTON_ITERS as u64 * m as u64,
                                                    ..o
                                                };
                                            }
                                        }
                                    }
                                    next_newton = count + 8 * CHECK_EVERY;
                                }
                            }
                        }
                        match chaotic_at {
                            None => {
                                if count == p.early_probe
                                    && lyap.steps() > 0
                                    && lyap_per_impact(&lyap) > 5.0 * p.lyap_threshold
                                {
                                    chaotic_at = Some(count);
                                } else if count == p.probe || count >= p.cap {
                                    if lyap.steps() > 0 && lyap_per_impact(&lyap) > p.lyap_threshold {
                                        chaotic_at = Some(count);
                                    } else if count >= p.cap {
                                        break 'run Orbit::bare(
                                            Regime::Unresolved,
                                            run_exponents(&lyap, rule, None),
                                            false,
                                            count,
                                        );
                                    }
                                }
                            }
                            Some(c0) => {
                                if count >= c0 + p.confirm && count.is_multiple_of(CONFIRM_CHECK_EVERY) {
                                    if let Some(status) = refined(&lyap, count, p) {
                                        break 'run chaotic(&lyap, status, count);
                                    }
                                }
                            }
                        }
                        if chaotic_at == Some(count) && p.confirm == 0 {
                            if let Some(status) = refined(&lyap, count, p) {
                                break 'run chaotic(&lyap, status, count);
                            }
                        }
                    }
                    Event::Stick { .. } => {
                        joiner.reset();
                        if ring.len() > 0 {
                            ring.back_mut(0).stick = true;
                        }
                        // the map is not smooth across riding a wall
                        prev_pt = None;
                        // before the verdict the exponent is that of the stretch since the last
                        // stick; after it, the smooth stretches between sticks are accumulated
                        // (the stuck motion itself maps a neighbourhood onto one release point)
                        if chaotic_at.is_none() {
                            lyap = LyapunovBlocks::new();
                        }
                    }
                    Event::Release { side, t } => {
                        // the state after a release is (side, phase) only: a repeat closes a cycle
                        let same_release = |&&(s, t0, _): &&(Side, PhaseTime, u64)| {
                            s == side && (t.tau - t0.tau).abs() <= p.tol * period && t.n > t0.n
                        };
                        if let Some(&(_, t0, c0)) = releases.iter().find(same_release) {
                            let n = t.n - t0.n;
                            let m = (count - c0) as usize;
                            if m >= 1 && m <= ring.len() {
                                if let Some(o) = periodic_of(n, &ring.last(m), true, n as f64 * period) {
                                    break 'run Orbit { impacts: count, ..o };
                                }
                            }
                            // a stretch that comes back the same after a jittered release, twice
                            // in a row, is no chaotic stretch: the jitter did not grow along it,
                            // and the motion is a cycle through riding the wall (superstable: the
                            // release forgets the state), however long. Its next stretch goes
                            // unjittered, the floating-point cycle itself, and is reported
                            // (the stretch from the latest release at this phase: the shortest)
                            let (n, m) = releases
                                .iter()
                                .rfind(same_release)
                                .map_or((n, m), |&(_, t1, c1)| (t.n - t1.n, (count - c1) as usize));
                            let k = m.min(ring.len());
                            let sum: f64 = (0..k).map(|j| ring.back(j).u_out).sum();
                            let same = long.is_some_and(|(s0, n0, m0, sum0)| {
                                s0 == side && n0 == n && m0 == m && (sum - sum0).abs() <= NEWTON_TOL * vscale * k as f64
                            });
                            long_repeats = if same { long_repeats + 1 } else { 0 };
                            long = Some((side, n, m, sum));
                            let cycle_through_riding = period.is_finite() && n >= 1 && m >= 1 && m <= ring.len();
                            if long_repeats > LONG_REPEATS && cycle_through_riding {
                                let o = periodic_orbit(
                                    solver,
                                    rn,
                                    g,
                                    &ring.last(m),
                                    n as u32,
                                    n as f64 * period,
                                    true,
                                    period,
                                    vscale,
                                    rule,
                                );
                                break 'run Orbit { impacts: count, ..o };
                            }
                            // too long a cycle to report: from here the floating-point orbit
                            // would repeat its last stretch bit for bit, a path that round-off
                            // chose where the stretch is chaotic; the release is jittered instead
                            // (but for the stretch that checks a cycle through riding, above)
                            if !(long_repeats == LONG_REPEATS && cycle_through_riding) {
                                jitter_release(&mut b, side, key, count, vscale);
                            }
                            // refining λ: the releases are regeneration points, and the
                            // stretches between them the blocks of its standard error
                            if p.lyap_rel_se > 0.0 && count >= p.warmup {
                                if lyap.is_regenerative() {
                                    lyap.cut();
                                } else {
                                    lyap = LyapunovBlocks::regenerative();
                                }
                            }
                        }
                        releases.push((side, t, count));
                        if releases.len() > 32 {
                            releases.remove(0);
                        }
                    }
                    Event::StuckForever { .. } => {
                        break 'run Orbit::bare(Regime::Stuck, Exponents::UNDEFINED, true, count)
                    }
                    Event::Idle { .. } => break,
                }
            }
            Orbit::bare(Regime::Idle, Exponents::UNDEFINED, false, count)
        };
        (
            orbit,
            Run { b, ring, count, lyap, chaotic_at, prev_pt, releases, next_newton, cycle, key, long, long_repeats },
        )
    }
}

/// Stretches in a row, after jittered releases, that must repeat the one before them (wall,
/// periods, impacts, and their velocities to `NEWTON_TOL` each) for a cycle through riding that
/// is too long to report as periodic to be reported all the same, from one more stretch that
/// follows an unjittered release.
const LONG_REPEATS: u32 = 2;

/// Largest relative speed of a repeated release, in units of the run's velocity scale
/// ([`Speeds::both_quarters`]; see [`jitter_release`]).
const RELEASE_JITTER: f64 = 1e-12;

/// A release at the phase of an earlier one on the same wall closes a cycle: the state after a
/// release is that phase alone. Where the cycle is too long to report (beyond `max_period`), the
/// stretch between the two releases is chaotic, and its floating-point path is one that
/// round-off picked (a change of A by one ulp gives another period and other impacts); iterated
/// on, the run would repeat that one stretch bit for bit, so that its exponents would sample a
/// single chaotic stretch and their block errors would shrink as 1/N. The grain leaves with a
/// relative speed `RELEASE_JITTER`·u·`vscale` away from the wall instead (u in (0, 1], seeded by
/// the run's initial state and the impact count, so that runs stay reproducible): the limit of
/// infinitesimal noise, in which the stretches are independent samples of the chaotic motion
/// between stickings. The rule adds at most ½(`RELEASE_JITTER`·`vscale`)² of kinetic energy per
/// unit mass at such a release and changes nothing else. (A delay of the release would not do:
/// the grain leaves the wall tangentially, with zero relative velocity and acceleration, so a
/// delay δ moves it by O(δ²) only.)
fn jitter_release<S: Solver>(b: &mut Bouncer<S>, side: Side, key: u64, count: u64, vscale: f64) {
    let u = ((mix(key, count) >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
    b.state.u = side.normal() * RELEASE_JITTER * u * vscale;
}

/// Whether a chaotic run may stop at `count` (its confirmation done): with no target, at once;
/// else once the standard error of λ₁ is at most `lyap_rel_se`·|λ₁|, or at the budget.
fn refined(lyap: &LyapunovBlocks, count: u64, p: &ClassifyParams) -> Option<LyapunovStatus> {
    if !(p.lyap_rel_se > 0.0) {
        return Some(LyapunovStatus::ShortRun);
    }
    let met = lyap.estimate().is_some_and(|e| e.l1_se.is_some_and(|se| se <= p.lyap_rel_se * e.l1.abs()));
    if met {
        return Some(LyapunovStatus::Converged);
    }
    (count >= p.lyap_impacts).then_some(LyapunovStatus::BudgetReached)
}

/// The exponents of a run (status ShortRun unless given).
fn run_exponents(lyap: &LyapunovBlocks, rule: Option<f64>, status: Option<LyapunovStatus>) -> Exponents {
    match lyap.estimate() {
        Some(e) => Exponents::from_run(&e, rule, status.unwrap_or(LyapunovStatus::ShortRun)),
        None => Exponents::UNDEFINED,
    }
}

/// Whether the last m impacts repeat the m before them to `tol`.
fn repeats(ring: &Recent, m: usize, tol: f64, period: f64, vscale: f64) -> bool {
    repeats_by(ring, m, m, tol, period, vscale, true)
}

/// Whether each of the last m impacts repeats the one k impacts earlier (same wall, phase and
/// velocity to `tol`; and the same riding flag if `stick`).
fn repeats_by(ring: &Recent, m: usize, k: usize, tol: f64, period: f64, vscale: f64, stick: bool) -> bool {
    // no phase to repeat without a period (the sawtooth)
    let phase_tol = if period.is_finite() { tol * period } else { f64::INFINITY };
    (0..m).all(|j| {
        let (a, b) = (ring.back(j), ring.back(j + k));
        a.side == b.side
            && (!stick || a.stick == b.stick)
            && phase_gap(a, b, period) <= phase_tol
            && (a.u_out - b.u_out).abs() <= tol * vscale
    })
}

/// Shortest m ≤ max_cycle such that the last m impacts repeat the m before them; returns
/// (period in box periods, m), with period 0 without a box period (the sawtooth).
fn find_cycle(ring: &Recent, tol: f64, max_cycle: usize, period: f64, vscale: f64) -> Option<(i64, usize)> {
    let len = ring.len();
    if len < 2 {
        return None;
    }
    // The newest impact against the one m before it is the first test of `repeats`, and
    // almost every m fails it on the velocity: candidates are picked from the contiguous
    // velocities four at a time, in increasing m (ring indices newest − 1 down to 0, then
    // len − 1 down), and only they get the whole test.
    let newest = (ring.head + len - 1) % len;
    let a = ring.recs[newest];
    let tol_u = tol * vscale;
    let m_max = max_cycle.min(len / 2);
    let u = &ring.u_out;
    let try_m = |m: usize| -> Option<Option<(i64, usize)>> {
        if !repeats(ring, m, tol, period, vscale) {
            return None;
        }
        // a shorter cycle that already repeats to 1e-6 is a slowly converging orbit seen
        // early through its square (multiplier near −1): wait until it resolves
        if (1..m).any(|k| m.is_multiple_of(k) && repeats_by(ring, m, k, 1e-6, period, vscale, false)) {
            return Some(None);
        }
        if !period.is_finite() {
            // no box period to count (the sawtooth): a cycle of m impacts, marked n = 0
            return Some(Some((0, m)));
        }
        let n = (a.t.since(&ring.back(m).t, period) / period).round() as i64;
        Some(Some((n, m)))
    };
    // m = first_m + (hi − idx) for idx from hi down to lo
    let scan = |lo: usize, hi: usize, first_m: usize| -> Option<Option<(i64, usize)>> {
        let mut top = hi + 1;
        while top > lo {
            let bot = top.saturating_sub(4).max(lo);
            let close = |x: f64| (a.u_out - x).abs() <= tol_u;
            let near = if top - bot == 4 {
                let c = &u[bot..top];
                close(c[0]) | close(c[1]) | close(c[2]) | close(c[3])
            } else {
                u[bot..top].iter().any(|&x| close(x))
            };
            if near {
                for idx in (bot..top).rev() {
                    if let Some(r) = try_m(first_m + (hi - idx)) {
                        return Some(r);
                    }
                }
            }
            top = bot;
        }
        None
    };
    // most calls have no candidate at all (a chaotic run): counted first without early exits,
    // which the compiler turns into packed compares, before the ordered scan
    let near = |x: &[f64]| x.iter().fold(0u32, |c, &v| c + u32::from((a.u_out - v).abs() <= tol_u));
    let n1 = m_max.min(newest);
    let (lo2, any2) = (newest + len - m_max, m_max > newest);
    if near(&u[newest - n1..newest]) == 0 && !(any2 && near(&u[lo2..len]) > 0) {
        return None;
    }
    // m = 1..=min(m_max, newest): indices newest − 1 down to newest − that
    if n1 > 0 {
        if let Some(r) = scan(newest - n1, newest - 1, 1) {
            return r;
        }
    }
    // m = newest + 1..=m_max: indices len − 1 down to newest + len − m_max
    if m_max > newest {
        if let Some(r) = scan(newest + len - m_max, len - 1, newest + 1) {
            return r;
        }
    }
    None
}

#[allow(clippy::too_many_arguments)]
fn periodic_orbit<S: Solver>(
    s: &S,
    rn: f64,
    g: f64,
    recs: &[Rec],
    n: u32,
    span: f64,
    sticks: bool,
    period: f64,
    vscale: f64,
    rule: Option<f64>,
) -> Orbit {
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    for r in recs {
        let v = r.u_out + s.wall_velocity(r.t.tau);
        match r.side {
            Side::Top => top.push(v),
            Side::Bottom => bottom.push(v),
        }
    }
    let dedup = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * vscale);
    };
    dedup(&mut top);
    dedup(&mut bottom);
    let sticks = sticks || recs.iter().any(|r| r.stick);
    let (mults, lyap) = if sticks {
        (vec![(0.0, 0.0), (0.0, 0.0)], Exponents::UNDEFINED)
    } else {
        // cycle product over m + 1 consecutive impacts: the cycle closes on its first point
        let origin = recs[0].t;
        let mut pts: Vec<ImpactPoint> =
            recs.iter().map(|r| ImpactPoint::from_impact(s, r.side, &r.t, r.u_in, r.u_out, &origin)).collect();
        let last = recs[0];
        let mut closing = ImpactPoint::from_impact(s, last.side, &last.t, last.u_in, last.u_out, &origin);
        // the cycle closes `span` after its first impact; exponents per box period, or per time
        // unit without a period (the sawtooth)
        let per = if period.is_finite() { n as f64 } else { span };
        closing.t = span;
        pts.push(closing);
        let m = multipliers_with_det(cycle_product(&pts, g, rn), cycle_det(&pts, g, rn));
        (m.to_vec(), Exponents::from_cycle(&m, recs.len(), per, rule))
    };
    let regime = match (n, top.is_empty(), bottom.is_empty()) {
        (1, true, false) => Regime::BottomT,
        (1, false, false) => Regime::BothT,
        (2, false, false) => Regime::Both2T,
        _ => Regime::Periodic,
    };
    Orbit {
        regime,
        period: (n > 0).then_some(n),
        impacts_per_cycle: Some(recs.len() as u32),
        lyap,
        multipliers: mults,
        top_v_out: top,
        bottom_v_out: bottom,
        sticks,
        impacts: 0,
    }
}

/// A seeded initial condition: uniform phase in [0, T), wall-frame height in [−d, d], and
/// relative velocity in ±[`Speeds::first_quarter`] (±(1 + Aω) for the sine).
pub fn initial_state<S: Solver>(s: &S, seed: u64, k: u64) -> VState {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(mix(seed, k));
    let period = s.period();
    let d = s.column().d;
    let vs = Speeds::of(s).first_quarter;
    let tau = if period.is_finite() { rng.random::<f64>() * period } else { 0.0 };
    let y = (2.0 * rng.random::<f64>() - 1.0) * d;
    let u = (2.0 * rng.random::<f64>() - 1.0) * vs;
    let t = PhaseTime { n: 0, tau };
    VState { t, piece: s.piece_of(tau), y, u }
}

/// One distinct attractor at a parameter point, with the share of initial conditions reaching it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attractor {
    pub regime: Regime,
    pub period: Option<u32>,
    pub impacts_per_cycle: Option<u32>,
    /// Exponents per box period (JSON: the fields of [`Exponents`] inline).
    #[serde(flatten)]
    pub lyap: Exponents,
    pub multipliers: Vec<(f64, f64)>,
    pub basin_fraction: f64,
    pub top_v_out: Vec<f64>,
    pub bottom_v_out: Vec<f64>,
}

/// Deviation of impact `a` from a cycle's point `b`: phase in periods, velocity in `vscale`;
/// infinite on another wall.
fn deviation(a: &Rec, b: &Rec, period: f64, vscale: f64) -> f64 {
    if a.side != b.side {
        return f64::INFINITY;
    }
    (phase_gap(a, b, period) / period).max((a.u_out - b.u_out).abs() / vscale)
}

/// Phase distance of two impacts, the shorter way round the period (the plain difference
/// without one, which the callers accept whatever its size: the sawtooth's impact map is
/// autonomous, an impact's time does not enter the next).
#[inline(always)]
fn phase_gap(a: &Rec, b: &Rec, period: f64) -> f64 {
    let d = (a.t.tau - b.t.tau).abs();
    d.min(period - d)
}

/// Keep the cycle of `o`, reached from initial condition `from`, for the runs from later ones if
/// it is a new stable cycle without riding, and no shorter cycle's repetition lies within its
/// join neighbourhood: a cycle whose parts k impacts apart agree to that tolerance (two passes of
/// a slowly converging shorter cycle, or a distinct cycle next to one) cannot be told apart from
/// it by a run that comes that close.
fn learn(known: &mut Vec<Known>, o: &Orbit, cycle: &[Rec], from: u64, period: f64, vscale: f64) {
    let lead = o.multipliers.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max);
    let tol = JOIN_TOL * (1.0 - lead);
    let m = cycle.len();
    let repeats_shorter = (1..m).any(|k| {
        m.is_multiple_of(k) && (0..m).all(|j| deviation(&cycle[j], &cycle[(j + k) % m], period, vscale) <= tol)
    });
    let new = !known.iter().any(|k| {
        k.orbit.period == o.period
            && k.orbit.impacts_per_cycle == o.impacts_per_cycle
            && k.orbit.top_v_out == o.top_v_out
            && k.orbit.bottom_v_out == o.bottom_v_out
    });
    if o.period.is_some() && !o.sticks && !cycle.is_empty() && lead < 1.0 && new && !repeats_shorter {
        known.push(Known { orbit: o.clone(), cycle: cycle.to_vec(), from, tol, contraction: 0.5 * (1.0 + lead) });
    }
}

/// The known cycles reached from initial conditions before `k`.
fn before(known: &[Known], k: u64) -> Vec<&Known> {
    known.iter().filter(|c| c.from < k).collect()
}

/// Classify from `ics` seeded initial conditions and group the outcomes into attractors (a
/// chaotic run is re-run 4× longer when another initial condition found a periodic orbit):
/// periodic orbits are one attractor when their regime, period, cycle length and velocities
/// agree (to 1e-6 of [`Speeds::first_quarter`]); all chaotic runs form one attractor, as do stuck, unresolved and
/// idle runs. Sorted by basin fraction (largest first), then regime.
pub fn classify_point<S: Solver>(s: &S, rn: f64, ics: u64, seed: u64, p: &ClassifyParams) -> Vec<Attractor> {
    let vscale = Speeds::of(s).first_quarter;
    // every initial condition is classified with the classification run's exponents; only the
    // chaotic attractor's are refined afterwards, from one run
    let short = ClassifyParams { lyap_rel_se: 0.0, ..*p };
    let long = short.lengthened(4);
    let (period, run_scale) = (s.period(), Speeds::of(s).both_quarters);
    // the chaotic runs are kept while they can still be taken on under the longer limits. A run
    // that converges onto a stable cycle found from an earlier initial condition (`Joiner`)
    // joins that attractor, whose values are the earlier run's (an attractor's values are its
    // first run's)
    let mut known: Vec<Known> = Vec::new();
    let (mut orbits, mut runs): (Vec<Orbit>, Vec<Option<Run<S>>>) = (Vec::new(), Vec::new());
    for k in 0..ics {
        let (o, run) = Run::new(s, rn, initial_state(s, seed, k), &short).go(s, rn, &short, &before(&known, k));
        learn(&mut known, &o, &run.cycle, k, period, run_scale);
        let keep = o.regime == Regime::Chaotic && run.resumable_under(&short, &long);
        orbits.push(o);
        runs.push(keep.then_some(run));
    }
    // chaotic transients: where another initial condition reached a periodic orbit, a chaotic
    // verdict must survive a 4× longer run (warm-up, probes, cap and confirmation), which
    // takes on the short run where it stopped when it can (the same run as a fresh one)
    if orbits.iter().any(|o| o.period.is_some()) {
        for (k, o) in orbits.iter_mut().enumerate() {
            if o.regime == Regime::Chaotic {
                let earlier = before(&known, k as u64);
                let (long_o, run) = match runs[k].take() {
                    Some(mut run) => {
                        run.reopen();
                        run.go(s, rn, &long, &earlier)
                    }
                    None => Run::new(s, rn, initial_state(s, seed, k as u64), &long).go(s, rn, &long, &earlier),
                };
                learn(&mut known, &long_o, &run.cycle, k as u64, period, run_scale);
                *o = long_o;
            }
        }
    }
    // the chaotic attractor's exponents to the target standard error: the first chaotic run goes
    // on (a run that ends on a cycle meanwhile was a transient, and the next one is taken)
    let mut refined: Option<Exponents> = None;
    if p.lyap_rel_se > 0.0 {
        for (k, o) in orbits.iter_mut().enumerate() {
            if o.regime != Regime::Chaotic {
                continue;
            }
            *o = Run::new(s, rn, initial_state(s, seed, k as u64), p).go(s, rn, p, &before(&known, k as u64)).0;
            if o.regime == Regime::Chaotic {
                refined = Some(o.lyap);
                break;
            }
        }
    }
    let mut groups: Vec<(Orbit, Vec<Exponents>)> = Vec::new(); // first orbit, exponents of all
    for o in orbits {
        let close =
            |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6 * vscale);
        let found = groups.iter_mut().find(|(g, _)| {
            g.regime == o.regime
                && (o.period.is_none()
                    || (g.period == o.period
                        && g.impacts_per_cycle == o.impacts_per_cycle
                        && close(&g.top_v_out, &o.top_v_out)
                        && close(&g.bottom_v_out, &o.bottom_v_out)))
        });
        match found {
            Some(gr) => gr.1.push(o.lyap),
            None => {
                let l = o.lyap;
                groups.push((o, vec![l]));
            }
        }
    }
    let mut out: Vec<Attractor> = groups
        .into_iter()
        .map(|(o, all)| {
            // chaotic and unresolved runs: the refined run, else the mean over the runs
            let lyap = match o.regime {
                Regime::Chaotic if refined.is_some() => refined.unwrap(),
                Regime::Chaotic | Regime::Unresolved => Exponents::mean_of(&all),
                _ => o.lyap,
            };
            Attractor {
                regime: o.regime,
                period: o.period,
                impacts_per_cycle: o.impacts_per_cycle,
                lyap,
                multipliers: o.multipliers,
                basin_fraction: all.len() as f64 / ics as f64,
                top_v_out: o.top_v_out,
                bottom_v_out: o.bottom_v_out,
            }
        })
        .collect();
    out.sort_by(|a, b| b.basin_fraction.partial_cmp(&a.basin_fraction).unwrap().then(a.regime.cmp(&b.regime)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impact::{Column, ParabolicSolver, SineSolver};
    use crate::wall::{Parabolic, Sine};
    use approx::assert_relative_eq;

    /// A chaotic run taken on under the 4× limits ends exactly as a fresh run under them: same
    /// verdict, exponents, cycle and impact count, over sine points where chaos and periodic
    /// orbits meet (long transients that end on a cycle included).
    #[test]
    fn resumed_long_run_is_the_fresh_one() {
        let short = ClassifyParams::default();
        let long = short.lengthened(4);
        let (mut compared, mut ended_periodic) = (0, 0);
        for i in 0..20 {
            for j in 0..20 {
                let amp = 0.02 + 0.48 * i as f64 / 19.0;
                let zeta = 0.5 + 4.5 * j as f64 / 19.0;
                let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
                for k in 0..4 {
                    let st = initial_state(&s, (i * 20 + j) as u64, k);
                    let (o, mut run) = Run::new(&s, 0.8, st, &short).go(&s, 0.8, &short, &[]);
                    if o.regime != Regime::Chaotic || !run.resumable_under(&short, &long) {
                        continue;
                    }
                    run.reopen();
                    let resumed = run.go(&s, 0.8, &long, &[]).0;
                    let fresh = classify_from(&s, 0.8, st, &long);
                    assert_eq!(resumed, fresh, "A = {amp}, ζ = {zeta}, initial condition {k}");
                    compared += 1;
                    ended_periodic += usize::from(fresh.period.is_some());
                }
            }
        }
        assert!(compared >= 40 && ended_periodic >= 1, "{compared} runs compared, {ended_periodic} periodic");
    }

    /// A run that reaches a stable cycle found from an earlier initial condition joins that
    /// attractor. At this sine pixel of the 400 × 400 A–ζ map one run is still called chaotic at
    /// the verdict of the 4× limits: a transient converging onto the period-T cycle, where a long
    /// confirmation ends it, as it ends every run of the point. The point is then one both_T
    /// attractor, with the values of the first initial condition's run.
    #[test]
    fn a_run_that_reaches_a_known_cycle_joins_it() {
        let (amp, zeta) = (0.461875, 2.868125);
        let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
        let seed = mix(1, 210 * 400 + 369);
        let p = ClassifyParams::default();
        let long = p.lengthened(4);
        let confirmed = ClassifyParams { confirm: 200_000, ..long };
        let ic = |k| initial_state(&s, seed, k);
        assert!((0..4).any(|k| classify_from(&s, 0.8, ic(k), &long).regime == Regime::Chaotic));
        let first = classify_from(&s, 0.8, ic(0), &p);
        assert_eq!(first.regime, Regime::BothT);
        for k in 0..4 {
            let o = classify_from(&s, 0.8, ic(k), &confirmed);
            assert_eq!(o.regime, Regime::BothT, "initial condition {k}");
            assert_relative_eq!(o.top_v_out[0], first.top_v_out[0], max_relative = 1e-8);
        }
        let att = classify_point(&s, 0.8, 4, seed, &p);
        assert_eq!(att.len(), 1, "{att:?}");
        assert_eq!((att[0].regime, att[0].basin_fraction), (Regime::BothT, 1.0));
        assert_eq!((&att[0].top_v_out, &att[0].bottom_v_out), (&first.top_v_out, &first.bottom_v_out));
    }

    /// Two distinct stable cycles a few 10⁻³ apart in velocity (periods 12T and 4T at this sine
    /// pixel) stay two attractors: a run converging onto one passes close to the other, but not
    /// within the join's neighbourhood of it.
    #[test]
    fn nearby_distinct_cycles_are_not_joined() {
        let (amp, zeta) = (0.439375, 1.641875);
        let s = SineSolver::new(Sine { amp, omega: zeta / amp }, Column::new(1.8, 1.0));
        let seed = mix(1, 101 * 400 + 351);
        let p = ClassifyParams::default();
        let runs: Vec<Orbit> = (0..4).map(|k| classify_from(&s, 0.8, initial_state(&s, seed, k), &p)).collect();
        assert_eq!((runs[2].period, runs[3].period), (Some(12), Some(4)));
        let att = classify_point(&s, 0.8, 4, seed, &p);
        for n in [12, 4] {
            let a = att.iter().find(|a| a.period == Some(n)).unwrap_or_else(|| panic!("no period {n}: {att:?}"));
            assert_eq!(a.basin_fraction, 0.25);
        }
    }

    /// A cycle is reported at its own period. Under the 4× limits the first run at this point
    /// (parabolic β = 0.8) is handed to Newton's method as a 42-impact, 8T candidate: the
    /// alternating approach (multiplier −0.78 per 4T) repeats over 8T first. Newton converges
    /// onto the 4T orbit traversed twice, whose halves then agree only to ~1e-8; it is reduced to
    /// the 21-impact 4T cycle that the point's other runs reach, with the multiplier whose square
    /// the 8T view had.
    #[test]
    fn a_doubled_cycle_is_reported_at_its_own_period() {
        let (beta, amp, zeta) = (0.8, 0.4925, 2.5625);
        let s = ParabolicSolver::new(Parabolic::new(amp, zeta / amp, beta), Column::new(1.8, 1.0));
        let seed = mix(1, 7 * 90_000 + 137 * 300 + 295);
        let long = ClassifyParams::default().lengthened(4);
        let first = classify_from(&s, 0.8, initial_state(&s, seed, 0), &long);
        let other = classify_from(&s, 0.8, initial_state(&s, seed, 2), &long);
        assert_eq!((other.period, other.impacts_per_cycle), (Some(4), Some(21)));
        assert_eq!((first.period, first.impacts_per_cycle), (Some(4), Some(21)), "{first:?}");
        assert_relative_eq!(first.multipliers[0].0, other.multipliers[0].0, max_relative = 1e-8);
        for (a, b) in first.top_v_out.iter().zip(&other.top_v_out) {
            assert_relative_eq!(*a, *b, max_relative = 1e-9);
        }
    }

    /// A cycle whose parts k impacts apart agree within its join neighbourhood (two passes of a
    /// shorter cycle seen before they converged) is not offered for joining; the shorter cycle,
    /// and a cycle whose halves differ by more, are.
    #[test]
    fn a_cycle_that_repeats_a_shorter_one_is_not_joinable() {
        let (period, vscale) = (1.0, 2.0);
        let rec = |k: usize, du: f64| Rec {
            side: if k.is_multiple_of(2) { Side::Bottom } else { Side::Top },
            t: PhaseTime { n: k as i64 / 2, tau: 0.1 + 0.4 * (k % 2) as f64 },
            u_in: -1.0,
            u_out: 1.0 + 0.25 * (k % 2) as f64 + du,
            stick: false,
        };
        let orbit = |m: usize, mu: f64| Orbit {
            regime: Regime::Periodic,
            period: Some(m as u32 / 2),
            impacts_per_cycle: Some(m as u32),
            lyap: Exponents::UNDEFINED,
            multipliers: vec![(mu, 0.0), (0.0, 0.0)],
            top_v_out: vec![m as f64],
            bottom_v_out: vec![],
            sticks: false,
            impacts: 0,
        };
        // tolerance 1e-3 · (1 − 0.6) = 4e-4 (velocities in units of vscale)
        let doubled: Vec<Rec> = (0..4).map(|k| rec(k, if k >= 2 { 1e-4 } else { 0.0 })).collect();
        let distinct: Vec<Rec> = (0..4).map(|k| rec(k, if k >= 2 { 1e-2 } else { 0.0 })).collect();
        let short: Vec<Rec> = (0..2).map(|k| rec(k, 0.0)).collect();
        let mut known = Vec::new();
        learn(&mut known, &orbit(4, 0.6), &doubled, 0, period, vscale);
        assert!(known.is_empty());
        learn(&mut known, &orbit(4, 0.6), &distinct, 0, period, vscale);
        learn(&mut known, &orbit(2, 0.6), &short, 0, period, vscale);
        assert_eq!(known.len(), 2);
    }

    /// A run that confirmed its verdict, or reached it after the longer warm-up, is not taken on.
    #[test]
    fn confirmed_or_late_runs_are_not_resumed() {
        // a chaotic pixel of the sine map (small A, ζ near ½)
        let s = SineSolver::new(Sine { amp: 0.048125, omega: 0.505625 / 0.048125 }, Column::new(1.8, 1.0));
        let base = ClassifyParams::default();
        let st = (0..32)
            .map(|k| initial_state(&s, 7, k))
            .find(|&st| classify_from(&s, 0.8, st, &base).regime == Regime::Chaotic)
            .expect("a chaotic initial condition");
        let long = ClassifyParams { warmup: 800, early_probe: 1800, probe: 4000, cap: 16000, confirm: 0, ..base };
        let (o, run) = Run::new(&s, 0.8, st, &base).go(&s, 0.8, &base, &[]);
        assert_eq!(o.regime, Regime::Chaotic);
        assert!(run.resumable_under(&base, &long));
        // after the longer warm-up
        assert!(o.impacts >= 400 && !run.resumable_under(&base, &ClassifyParams { warmup: 400, ..long }));
        // limits that differ in more than the run's length
        assert!(!run.resumable_under(&base, &ClassifyParams { tol: 1e-9, ..long }));
        // a confirmed verdict
        let confirmed = ClassifyParams { confirm: 100, ..base };
        let (o, run) = Run::new(&s, 0.8, st, &confirmed).go(&s, 0.8, &confirmed, &[]);
        assert_eq!(o.regime, Regime::Chaotic);
        assert!(!run.resumable_under(&confirmed, &ClassifyParams { confirm: 400, ..long }));
    }
}
