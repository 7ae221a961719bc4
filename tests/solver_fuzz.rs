//! Seeded fuzz of the exact wall-impact solvers against the slow reference of tests/common,
//! over the A–ζ regime maps' parameters (h = 1.8, g = 1, A from 6·10⁻⁴ to 0.5, ζ ∈ [0.5, 5],
//! ω = ζ/A, so T from 7.5·10⁻⁴ to 2π and flights over up to thousands of periods; parabolic β from
//! 0.001 to 0.999) and over the command line's whole working range (A from 10⁻³ to 100σ, ω from
//! 10⁻² to 10⁴ with Γ ≤ 10⁶ and ζ ≤ 10³, h up to 100σ, with and without gravity: `Range`),
//! from random states inside the box and on a wall, from arc or window
//! boundaries (and an ulp either side), from grazing starts on a wall (|u| from 10⁻¹² to
//! 10⁻³), and from states of real bounce-map trajectories, whose next flight is also checked
//! against the map's own.
//!
//! The reference is the lab-frame gap of tests/common (`Problem`) for starts it resolves, and a
//! wall-frame gap summed from the start's increments (relative precision next to a wall) for
//! grazing starts, where the lab-frame gap cannot resolve the lift-off. Both go through the
//! same rigorous root search and `judge`'s tolerances. Every case is drawn from fixed seeds
//! (`FUZZ_SEED`, `FUZZ_N`, `FUZZ_G`, `FUZZ_T` change them to explore; failures print every
//! float with its bits, for scripts/fuzz_classify.py to recheck in high precision).
mod common;

use common::{
    check_free_flight, clock_tol, describe, first_impact, judge, random_start, wall_of, working_range_point, Drive,
    Gap, Problem, RefOutcome, Tally, Wall, EPS,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shallowbox::impact::{Column, Flight, ParabolicSolver, SineSolver, Solver, VState};
use shallowbox::map::classify::initial_state;
use shallowbox::map::{Bouncer, Event};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, Sine};
use std::f64::consts::PI;
use std::panic::{catch_unwind, AssertUnwindSafe};

const H: f64 = 1.8;
const G: f64 = 1.0;

/// Wall-frame gap of a grain starting at (y0, u0) at phase tau0: the start's distance to the
/// wall plus the increments since the start, so that a start on a wall keeps its relative
/// precision however slowly it leaves.
struct WallFrame {
    drive: Drive,
    d: f64,
    g: f64,
    tau0: f64,
    y0: f64,
    u0: f64,
    m: f64,
    /// sine: sin, cos of ωτ0
    s0: f64,
    c0: f64,
    /// parabolic: the time to the end of the start's arc, its relative acceleration, and the
    /// next arc's length and relative acceleration
    to_end: f64,
    a0: f64,
    len1: f64,
    a1: f64,
}

impl WallFrame {
    fn new(drive: Drive, d: f64, g: f64, tau0: f64, y0: f64, u0: f64) -> Self {
        let mut wf = WallFrame {
            drive,
            d,
            g,
            tau0,
            y0,
            u0,
            m: g + drive.accel_bound(),
            s0: 0.0,
            c0: 0.0,
            to_end: 0.0,
            a0: 0.0,
            len1: 0.0,
            a1: 0.0,
        };
        match drive {
            Drive::Sine { omega, .. } => (wf.s0, wf.c0) = (omega * tau0).sin_cos(),
            Drive::Parabolic { .. } => {
                let p = drive.arc_after(tau0, 0.0);
                let (b, c) = drive.half_periods();
                let k1 = (p.k + 1) % 4;
                let l1 = if k1 < 2 { b } else { c };
                (wf.to_end, wf.a0) = (p.to_end, -g - drive.arc_accel(p.k, p.l));
                (wf.len1, wf.a1) = (0.5 * l1, -g - drive.arc_accel(k1, l1));
            }
        }
        wf
    }

    /// Whether s lies beyond the start's arc and the next one, where the increments are taken
    /// as lab-frame differences instead.
    fn far(&self, s: f64) -> bool {
        matches!(self.drive, Drive::Parabolic { .. }) && s > self.to_end + self.len1
    }

    /// (y − y0, u) after s.
    fn dy_u(&self, s: f64) -> (f64, f64) {
        match self.drive {
            Drive::Sine { amp, omega } => {
                let x = omega * s;
                let h = (0.5 * x).sin();
                let cm1 = -2.0 * h * h; // cos x − 1
                let sx = x.sin();
                let smx = if x.abs() < 0.5 {
                    // sin x − x by its series
                    let x2 = x * x;
                    let mut term = -x * x2 / 6.0;
                    let mut sum = term;
                    for k in 2..12 {
                        term *= -x2 / ((2 * k) as f64 * (2 * k + 1) as f64);
                        sum += term;
                    }
                    sum
                } else {
                    sx - x
                };
                // the wall's move less its start velocity's share, by the angle sum:
                // A(cos ω(τ0+s) − cos ωτ0) + Aω sin ωτ0 · s = A(c0 (cos x − 1) − s0 (sin x − x))
                let dy = self.u0 * s - 0.5 * self.g * s * s - amp * (self.c0 * cm1 - self.s0 * smx);
                let u = self.u0 - self.g * s + amp * omega * (self.s0 * cm1 + self.c0 * sx);
                (dy, u)
            }
            Drive::Parabolic { .. } if !self.far(s) => {
                // exactly quadratic on each arc: y″ = −g − Aα″
                let r = self.to_end;
                if s <= r {
                    return (s * (self.u0 + 0.5 * self.a0 * s), self.u0 + self.a0 * s);
                }
                let (dy, u) = (r * (self.u0 + 0.5 * self.a0 * r), self.u0 + self.a0 * r);
                let s1 = s - r;
                (dy + s1 * (u + 0.5 * self.a1 * s1), u + self.a1 * s1)
            }
            Drive::Parabolic { .. } => {
                let (w0, wv0) = self.drive.wall(self.tau0);
                let (w, wv) = self.drive.wall_after(self.tau0, s);
                let v0 = self.u0 + wv0;
                (v0 * s - 0.5 * self.g * s * s - (w - w0), v0 - self.g * s - wv)
            }
        }
    }

    /// Time from the start to the end of its piece of one sign of y″ (sine: the next
    /// inflection cos ωτ = g/(Aω²), or the period's end; parabolic: the arc's end), where the
    /// solvers end their first step.
    fn first_piece(&self) -> f64 {
        match self.drive {
            Drive::Sine { amp, omega } => {
                let t = 2.0 * PI / omega;
                let m = amp * omega * omega;
                if m <= self.g {
                    return t - self.tau0;
                }
                let tc = (self.g / m).acos() / omega;
                [tc, t - tc, t + tc].into_iter().find(|&e| e > self.tau0).unwrap() - self.tau0
            }
            Drive::Parabolic { .. } => self.to_end,
        }
    }
}

impl Gap for WallFrame {
    fn gap(&self, wall: Wall, s: f64) -> (f64, f64) {
        let (dy, u) = self.dy_u(s);
        match wall {
            Wall::Bottom => ((self.y0 + self.d) + dy, u),
            Wall::Top => ((self.d - self.y0) - dy, -u),
        }
    }
    fn curvature_bound(&self) -> f64 {
        self.m
    }
    fn scale(&self, s: f64) -> f64 {
        let near = (self.y0.abs() - self.d).abs();
        // beyond its first piece the solver's state is an f64 next to ±d, summed from terms
        // of size d: its rounding, which this reference does not have, is counted here
        let state = if s > self.first_piece() { self.d } else { 0.0 };
        if self.far(s) {
            let (_, wv0) = self.drive.wall(self.tau0);
            near + self.drive.amp() + ((self.u0 + wv0) * s).abs() + 0.5 * self.g * s * s + state
        } else {
            near + self.u0.abs() * s + 0.5 * self.m * s * s + state
        }
    }
    fn period(&self) -> f64 {
        self.drive.period()
    }
    /// Besides f′(0)/M: where y″ pulls the grain off the wall at the start (a0 > 0 towards the
    /// box) and the start does not approach it, the gap stays positive while y″ does. Sine:
    /// y″ ≥ a0 − Aω³ s, so f ≥ a0 s²/2 − Aω³ s³/6 > 0 up to 3a0/(Aω³), of which half is taken;
    /// parabolic: f = f′(0) s + a0 s²/2 on the whole arc, of which half is taken.
    fn lift_off(&self, wall: Wall) -> Option<f64> {
        let (_, fp) = self.gap(wall, 0.0);
        let sgn = if wall == Wall::Bottom { 1.0 } else { -1.0 };
        let mut s1 = if fp > 0.0 { fp / self.m } else { 0.0 };
        match self.drive {
            Drive::Sine { amp, omega } => {
                let a0 = sgn * (-self.g + amp * omega * omega * self.c0);
                if a0 > 0.0 && fp >= 0.0 {
                    s1 = s1.max(1.5 * a0 / (amp * omega.powi(3)));
                }
            }
            Drive::Parabolic { .. } => {
                if sgn * self.a0 > 0.0 && fp >= 0.0 {
                    s1 = s1.max(0.5 * self.to_end);
                }
            }
        }
        (s1 > 0.0).then_some(s1)
    }
}

#[derive(Default, Debug)]
struct Stats {
    t: Tally,
    /// flights judged against the wall-frame gap
    wallframe: usize,
}

/// The reference for a start: the lab-frame gap when it resolves the start (strictly inside
/// the box by more than 10⁻⁹, or leaving a wall with f′(0)²/2M ≥ 10⁻¹⁰, far above its
/// rounding), else the wall-frame gap (then `true`).
fn reference(drive: Drive, col: Column, st: &VState, leaving: Option<Wall>) -> (Box<dyn Gap>, bool) {
    let (w, wv) = drive.wall(st.t.tau);
    let (d, g) = (col.d, col.g);
    let lab = Problem { drive, d, g, t0: st.t.tau, z0: st.y + w, v0: st.u + wv };
    let resolvable = match leaving {
        Some(_) => st.u * st.u / (2.0 * lab.curvature_bound()) >= 1e-10,
        None => (st.y + d).min(d - st.y) > 1e-9,
    };
    if resolvable {
        (Box::new(lab), false)
    } else {
        (Box::new(WallFrame::new(drive, d, g, st.t.tau, st.y, st.u)), true)
    }
}

/// One flight judged against the reference for the box and gravity `col` (the solver's own but
/// in a test of the judge, whose solver is given another gravity); a failure is recorded, never
/// panics.
#[allow(clippy::too_many_arguments)]
fn compare<S: Solver>(
    s: &S,
    drive: Drive,
    col: Column,
    st0: VState,
    horizon: f64,
    leaving: Option<Wall>,
    stats: &mut Stats,
    tag: &str,
) -> Option<(Flight, VState)> {
    let (r, wall_frame) = reference(drive, col, &st0, leaving);
    stats.wallframe += wall_frame as usize;
    match judge(s, &drive, &*r, st0, horizon, leaving, tag, &mut stats.t) {
        Ok(r) => r,
        Err(e) => {
            stats.t.fails.push(e);
            None
        }
    }
}

// ---------------------------------------------------------------- parameter sampling

#[derive(Clone, Copy)]
enum Profile {
    Sine,
    Parabolic,
}

const BETAS: [f64; 7] = [0.01, 0.05, 0.1, 0.5, 0.9, 0.95, 0.99];

/// Where parameter points are drawn from.
#[derive(Clone, Copy)]
enum Range {
    /// The A–ζ maps' box and drive: h = 1.8σ, g = 1; A log-uniform on [6·10⁻⁴, 0.05] a third
    /// of the time (the small-amplitude corner, flights over hundreds of periods), else uniform
    /// on (0, 0.5] (kept ≥ 6·10⁻⁴); ζ uniform on [0.5, 5].
    Maps,
    /// The working ranges the command line accepts (`common::working_range_point`).
    Working,
}

/// A parameter point of `range`, with β one of `BETAS` or uniform on [0.001, 0.999].
fn sample_params(rng: &mut Xoshiro256PlusPlus, prof: Profile, range: Range) -> (Drive, Column) {
    let (amp, omega, col) = match range {
        Range::Maps => {
            let amp = match rng.random_range(0..3) {
                0 => 10f64.powf(rng.random_range((6e-4f64).log10()..(0.05f64).log10())),
                _ => 0.5 * (1.0 - rng.random::<f64>()), // (0, 0.5]
            }
            .max(6e-4);
            let zeta = rng.random_range(0.5..=5.0);
            (amp, zeta / amp, Column::new(H, G))
        }
        Range::Working => {
            let (amp, omega, h, g) = working_range_point(rng);
            (amp, omega, Column::new(h, g))
        }
    };
    let drive = match prof {
        Profile::Sine => Drive::Sine { amp, omega },
        Profile::Parabolic => {
            let beta = if rng.random_range(0..2) == 0 {
                BETAS[rng.random_range(0..BETAS.len())]
            } else {
                rng.random_range(0.001..0.999)
            };
            Drive::Parabolic { amp, omega, beta }
        }
    };
    (drive, col)
}

macro_rules! run_with {
    ($drive:expr, $col:expr, $s:ident => $body:expr) => {{
        let col = $col;
        match $drive {
            Drive::Sine { amp, omega } => {
                let $s = &SineSolver::new(Sine { amp, omega }, col);
                $body
            }
            Drive::Parabolic { amp, omega, beta } => {
                let $s = &ParabolicSolver::new(Parabolic::new(amp, omega, beta), col);
                $body
            }
        }
    }};
}

/// A search horizon: short (within a period), two periods, the map's window (a period or one
/// free fall across the gap), or long (5 and 20 time units).
fn horizon(rng: &mut Xoshiro256PlusPlus, period: f64, col: Column) -> f64 {
    match rng.random_range(0..6) {
        0 => rng.random_range(0.01..0.5) * period,
        1 => 2.0 * period,
        2 => map_window(period, col),
        3 => 20.0,
        _ => 5.0,
    }
}

/// The bounce map's search window: a period or one free fall across the gap, √(4d/g), whichever
/// is longer (a period without gravity).
fn map_window(period: f64, col: Column) -> f64 {
    if col.g > 0.0 {
        period.max((4.0 * col.d / col.g).sqrt())
    } else {
        period
    }
}

/// Largest start speed relative to the walls' motion: 3√(gσ), or twice the speed of a fall
/// across the gap, 2√(4gd), in a taller box.
fn start_speed(col: Column) -> f64 {
    3.0f64.max(2.0 * (4.0 * col.g * col.d).sqrt())
}

/// A start phase: a piece boundary or an ulp either side of it with probability `p_joint`,
/// else uniform over the period.
fn start_phase<S: Solver>(s: &S, rng: &mut Xoshiro256PlusPlus, p_joint: f64) -> f64 {
    if rng.random::<f64>() < p_joint {
        let t = s.piece_start(rng.random_range(0..s.n_pieces()));
        match rng.random_range(0..3) {
            0 => t,
            1 if t > 0.0 => f64::from_bits(t.to_bits() - 1),
            _ => f64::from_bits(t.to_bits() + 1),
        }
    } else {
        rng.random_range(0.0..s.period())
    }
}

/// Random states inside the box or leaving a wall, a quarter of them at piece boundaries, each
/// followed by up to two rebounds (u → −r u, r ∈ [0.3, 1)) from the wall it hits.
fn random_states<S: Solver>(s: &S, drive: Drive, col: Column, rng: &mut Xoshiro256PlusPlus, stats: &mut Stats) {
    let d = col.d;
    let period = s.period();
    let umax = start_speed(col) + 2.0 * drive.amp() * 2.0 * PI / period;
    let kind = rng.random_range(0..4);
    let tau = start_phase(s, rng, if kind == 3 { 1.0 } else { 0.0 });
    let on_wall = kind >= 2 || rng.random_range(0..3) == 0;
    let (y, u, mut leaving) = random_start(rng, d, umax, on_wall);
    let mut st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u };
    let hz = horizon(rng, period, col);
    for _ in 0..3 {
        match compare(s, drive, col, st, hz, leaving, stats, "random") {
            Some((Flight::Impact { side, u_in }, end)) => {
                st = end;
                st.u = -rng.random_range(0.3..1.0) * u_in;
                leaving = Some(wall_of(side));
                if st.u == 0.0 {
                    break;
                }
            }
            _ => break,
        }
    }
}

/// Grazing starts: on a wall with |u| from 10⁻¹² to 10⁻³, a third of them at piece boundaries.
fn grazing<S: Solver>(s: &S, rng: &mut Xoshiro256PlusPlus, drive: Drive, stats: &mut Stats) {
    let d = s.column().d;
    let tau = start_phase(s, rng, 1.0 / 3.0);
    let speed = 10f64.powf(rng.random_range(-12.0..-3.0));
    let (y, u, w) = if rng.random_range(0..2) == 0 { (-d, speed, Wall::Bottom) } else { (d, -speed, Wall::Top) };
    let st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u };
    let hz = horizon(rng, s.period(), s.column());
    compare(s, drive, s.column(), st, hz, Some(w), stats, "grazing");
}

/// States from real runs: the bounce map with r_n = 0.8 `warm` impacts on from `initial_state`,
/// then its next `n` events; before each, the next flight through `flight` with the map's own
/// window against the reference, and the map's event against that flight.
fn trajectory<S: Solver>(s: &S, drive: Drive, seed: u64, warm: usize, n: usize, stats: &mut Stats) {
    let d = s.column().d;
    let period = s.period();
    let mut b = Bouncer::new(s.clone(), 0.8, initial_state(s, seed, 0));
    for _ in 0..warm {
        if b.next_impact().is_none() {
            return;
        }
    }
    for _ in 0..n {
        let st = b.state;
        let leaving = if st.y == -d && st.u >= 0.0 {
            Some(Wall::Bottom)
        } else if st.y == d && st.u <= 0.0 {
            Some(Wall::Top)
        } else {
            None
        };
        let hz = s.horizon_from(&st, map_window(period, s.column()));
        let r = compare(s, drive, s.column(), st, hz, leaving, stats, "trajectory");
        let unconverged = b.unconverged;
        let Ok(ev) = catch_unwind(AssertUnwindSafe(|| b.next())) else {
            stats.t.fails.push(format!("[trajectory-map] PANIC\n  {}", describe(&drive, s.column(), &st, hz)));
            return;
        };
        if b.unconverged > unconverged {
            stats.t.fails.push(format!("[trajectory-map] UNCONVERGED\n  {}", describe(&drive, s.column(), &st, hz)));
            return;
        }
        if let (Some(Event::Impact { side, t, u_in, .. }), Some((Flight::Impact { side: s2, u_in: u2 }, end))) = (ev, r)
        {
            // The map flies the same solver from the same state (the sine reusing the start
            // phase's sin/cos, within a few ulp of fresh ones): the same impact to the 1e-12
            // relative the reference comparison asks, an ulp of the phase either way, and u_in
            // moved by |y″| ≤ M over that time plus 1e-12 of its size.
            let el = end.t.since(&st.t, period);
            let dt = t.since(&end.t, period).abs();
            let t_tol = 1e-12 * el + 2.0 * EPS * period;
            let m = s.column().g + drive.accel_bound();
            if side != s2 || dt > t_tol || (u_in - u2).abs() > m * t_tol + 1e-12 * (1.0 + u2.abs()) {
                stats.t.fails.push(format!(
                    "[trajectory-map] map and flight differ: map {side:?} {t:?} u_in {u_in:e}, flight {s2:?} {:?} u_in {u2:e}\n  {}",
                    end.t,
                    describe(&drive, s.column(), &st, hz)
                ));
            }
        }
        // the flight found no impact within its horizon: the map's next impact is not before it
        if let (Some(Event::Impact { t, .. }), Some((Flight::Horizon, end))) = (ev, r) {
            if t.since(&end.t, period) < -(1e-12 * hz + 2.0 * EPS * period) {
                stats.t.fails.push(format!(
                    "[trajectory-map] the map hit at {t:?}, before the flight's horizon {:?}\n  {}",
                    end.t,
                    describe(&drive, s.column(), &st, hz)
                ));
            }
        }
        if ev.is_none() {
            return;
        }
    }
}

fn fuzz(prof: Profile, range: Range, seed: u64, n_random: usize, n_graze: usize, n_traj: usize) -> Stats {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut stats = Stats::default();
    for _ in 0..n_random {
        let (drive, col) = sample_params(&mut rng, prof, range);
        run_with!(drive, col, s => random_states(s, drive, col, &mut rng, &mut stats));
    }
    for _ in 0..n_graze {
        let (drive, col) = sample_params(&mut rng, prof, range);
        run_with!(drive, col, s => grazing(s, &mut rng, drive, &mut stats));
    }
    for _ in 0..n_traj {
        let (drive, col) = sample_params(&mut rng, prof, range);
        let seed = rng.random::<u64>();
        let warm = rng.random_range(100..400);
        run_with!(drive, col, s => trajectory(s, drive, seed, warm, 30, &mut stats));
    }
    stats
}

/// Free flights (`advance`, the walls ignored) from `n` random starts over random horizons, each
/// at its own parameter point: the time reached and the lab state on MODEL.md's parabola
/// (`check_free_flight`). Returns the failures.
fn free_flights(prof: Profile, range: Range, seed: u64, n: usize) -> Vec<String> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut fails = Vec::new();
    for _ in 0..n {
        let (drive, col) = sample_params(&mut rng, prof, range);
        run_with!(drive, col, s => {
            let d = s.column().d;
            let period = s.period();
            let tau = start_phase(s, &mut rng, 0.25);
            let on_wall = rng.random_range(0..3) == 0;
            let (y, u, _) = random_start(&mut rng, d, start_speed(s.column()) + 2.0 * drive.speed_bound(), on_wall);
            let st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u };
            let hz = horizon(&mut rng, period, s.column());
            let mut free = st;
            s.advance(&mut free, hz);
            let dt = free.t.since(&st.t, period);
            let clock = (dt - hz).abs() <= clock_tol(s, hz) && free.piece == s.piece_of(free.t.tau);
            match check_free_flight(&drive, s.column(), &st, &free) {
                Ok(()) if clock => {}
                r => fails.push(format!(
                    "[advance] FREE FLIGHT {} (clock {})\n  {}\n  got {free:?}",
                    r.err().unwrap_or_default(),
                    common::bits(dt),
                    describe(&drive, s.column(), &st, hz)
                )),
            }
        });
    }
    fails
}

fn env(var: &str, default: usize) -> usize {
    std::env::var(var).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Run a profile with its fixed seed (or `FUZZ_SEED`'s), print what was covered and the worst
/// errors, and fail on any disagreement.
fn run_profile(name: &str, prof: Profile, range: Range, seed: u64) {
    let st = fuzz(
        prof,
        range,
        seed.wrapping_add(env("FUZZ_SEED", 1) as u64),
        env("FUZZ_N", 6000),
        env("FUZZ_G", 3000),
        env("FUZZ_T", 120),
    );
    let t = &st.t;
    println!(
        "{name}: {} flights ({} against the wall-frame gap), {} impacts ({} at near-tangent roots, judged by the gap), {} horizons, {} on either side of the horizon, {} grazes flown past, {} ambiguous, {} contacts below the state's resolution; max rel. time error {:.2e} ({:.2e} over the {} sharp ones), max err/tol {:.2e}, max Δu_in {:.2e} (/tol {:.2e}); {} impacts after two periods or more: max rel. time error {:.2e}, max err/tol {:.2e}; {} failures",
        t.flights, st.wallframe, t.impacts, t.tangent, t.horizons, t.near_horizon, t.grazes, t.ambiguous, t.shallow, t.max_rel, t.max_rel_sharp, t.n_sharp, t.max_ratio, t.max_du, t.max_du_ratio, t.n_long, t.max_rel_long, t.max_ratio_long, t.fails.len()
    );
    let mut kinds = std::collections::BTreeMap::new();
    for f in &t.fails {
        let k: String = f.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
        *kinds.entry(k).or_insert(0) += 1;
    }
    for f in t.fails.iter().take(env("FUZZ_SHOW", 20)) {
        println!("{f}");
    }
    assert!(t.fails.is_empty(), "{name}: {} failures {kinds:?}", t.fails.len());
    // what the fuzz claims to cover was reached (floors well below what the seeds give)
    assert!(t.impacts >= 15_000 && t.horizons >= 500 && st.wallframe >= 1000 && t.n_long >= 500, "{name}: coverage");
    assert!(t.ambiguous * 100 <= t.flights, "{name}: too many undecidable states");
}

#[test]
fn fuzz_sine() {
    run_profile("sine", Profile::Sine, Range::Maps, 0x51_0000);
}

#[test]
fn fuzz_parabolic() {
    run_profile("parabolic", Profile::Parabolic, Range::Maps, 0x9A_0000);
}

/// Beyond the maps: the whole working range of the command line, in amplitude (10⁻³ to 100σ),
/// frequency (10⁻² to 10⁴, Γ up to 10⁶, ζ up to 10³), box height (up to 100σ) and gravity
/// (none a quarter of the time), with the same starts, reference and tolerances.
#[test]
fn fuzz_sine_working_range() {
    run_profile("sine, working range", Profile::Sine, Range::Working, 0x51_5700);
}

#[test]
fn fuzz_parabolic_working_range() {
    run_profile("parabolic, working range", Profile::Parabolic, Range::Working, 0x9A_5700);
}

/// Free flights over the working range (see `fuzz_sine_working_range`), both solvers.
#[test]
fn fuzz_advance_working_range() {
    for (prof, seed) in [(Profile::Sine, 0xAD_5757), (Profile::Parabolic, 0xAD_9A57)] {
        let fails = free_flights(prof, Range::Working, seed + env("FUZZ_SEED", 1) as u64, env("FUZZ_N", 6000));
        assert!(fails.is_empty(), "{} failures:\n{}", fails.len(), fails[..fails.len().min(30)].join("\n"));
    }
}

#[test]
fn fuzz_advance_parabolic() {
    let fails =
        free_flights(Profile::Parabolic, Range::Maps, 0xAD_0000 + env("FUZZ_SEED", 1) as u64, env("FUZZ_N", 6000));
    assert!(fails.is_empty(), "{} failures:\n{}", fails.len(), fails[..fails.len().min(30)].join("\n"));
}

/// The sine solver's `advance` holds the lab parabola from the second period start on, as the
/// parabolic one does. When it summed the pieces' increments y += Δy from the start to the end,
/// its rounding grew with the pieces a free flight spans: at small A and large ω it left
/// MODEL.md's parabola by more than 1e-12 of the height's terms in 21 of these 6000 free flights
/// (all over thousands of periods), at most 3.7 times that: A = 7.42975923754128739e-4
/// (0x3f485888a5a9a2c1), ω = 5256.68115296499309 (0x40b488ae600a6c38), from τ =
/// 2.98809757125793678e-4 (0x3f3395322273e649), y = 0.288180404098649201, u = 1.91545224125107971
/// over 20 time units (16,732 periods): lab height off by 8.88e-10 (mpmath) where the tolerance
/// is 2.40e-10, velocity by 9.6e-11.
#[test]
fn fuzz_advance_sine() {
    let fails = free_flights(Profile::Sine, Range::Maps, 0xAD_5100 + env("FUZZ_SEED", 1) as u64, env("FUZZ_N", 6000));
    assert!(fails.is_empty(), "{} failures:\n{}", fails.len(), fails[..fails.len().min(30)].join("\n"));
}

/// The parabolic solver of the maps' box and its drive, from the bits of A, ω, β.
fn parabolic_from_bits(amp: u64, omega: u64, beta: u64) -> (ParabolicSolver, Drive) {
    let (amp, omega, beta) = (f64::from_bits(amp), f64::from_bits(omega), f64::from_bits(beta));
    (ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(H, G)), Drive::Parabolic { amp, omega, beta })
}

/// A flight over ~470 periods: β = 0.99, A = 6.38·10⁻⁴, ω = 7345 (ζ = 4.69), a grain thrown up
/// from the mid-plane at v = 1.2 reaches the top after ~0.4. Summing the arcs' increments over
/// the whole flight put its impact time off by ~10⁻⁹ relative.
#[test]
fn parabolic_long_flight_keeps_to_the_reference() {
    let (s, drive) = parabolic_from_bits(0x3f44e808113e45b3, 0x40bcb0df4b3a88b9, 0x3fefae147ae147ae);
    let tau = f64::from_bits(0x3f395141421eba92);
    let st = s.state_at(PhaseTime { n: 0, tau }, 0.0, 1.2);
    let mut stats = Stats::default();
    let r = compare(&s, drive, s.column(), st, 5.0, None, &mut stats, "long flight");
    assert!(stats.t.fails.is_empty(), "{}", stats.t.fails.join("\n"));
    let Some((Flight::Impact { side: Side::Top, .. }, end)) = r else { panic!("{r:?}") };
    assert!(end.t.n > 400, "{end:?}");
}

/// A grain on the bottom leaving at u = 7.1·10⁻¹² one ulp before the joint (1+β)T/2 (β = 0.99,
/// A = 0.479, ω = 8.67), where y″ turns from −7·10⁴ (pressing it down) to +7·10⁴. The exact
/// gap comes down to 3.4·10⁻²⁸ at the joint and 3.3·10⁻²⁸ just after it (mpmath), then opens;
/// the first impact is on the top after 4.84·10⁻³. The solver's y at the joint is an f64 next to
/// −d, whose ulp is 5.6·10⁻¹⁷: it rounds onto −d with the grain approaching at −9.5·10⁻¹³ and
/// reports a bottom contact there. The state cannot tell a tangency that shallow from a
/// contact, so `judge` accepts it as such (and would not at a gap above an ulp of d).
#[test]
fn parabolic_grazing_below_the_state_resolution() {
    let (s, drive) = parabolic_from_bits(0x3fdea10d087ade7b, 0x4021571eca4a3289, 0x3fefae147ae147ae);
    let tau = f64::from_bits(0x3fe712fc6a9e603e);
    let u = f64::from_bits(0x3d9f66362e7b54a8);
    let d = s.column().d;
    let st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y: -d, u };
    let hz = f64::from_bits(0x3ff43d136248490f);
    let wf = WallFrame::new(drive, d, G, tau, -d, u);
    let RefOutcome::Hit { wall: Wall::Top, s: sr, .. } = first_impact(&wf, hz, Some(Wall::Bottom)) else {
        panic!("the reference should find the top first")
    };
    assert!((sr - 4.84e-3).abs() < 1e-5, "{sr}");
    let mut stats = Stats::default();
    let r = compare(&s, drive, s.column(), st, hz, Some(Wall::Bottom), &mut stats, "grazing at a joint");
    assert!(stats.t.fails.is_empty(), "{}", stats.t.fails.join("\n"));
    assert!(matches!(r, Some((Flight::Impact { side: Side::Bottom, .. }, _))) && stats.t.shallow == 1, "{r:?}");
}

// ------------------------------------------------- the judge's checks have teeth

/// A solver whose flights are the real one's passed through `f`: errors the judge must catch.
#[derive(Clone)]
struct Doctored<S, F> {
    s: S,
    f: F,
}

impl<S: Solver, F: Fn(&S, &mut VState, f64) -> Flight + Clone + Send + Sync> Solver for Doctored<S, F> {
    fn period(&self) -> f64 {
        self.s.period()
    }
    fn column(&self) -> Column {
        self.s.column()
    }
    fn wall_offset(&self, tau: f64) -> f64 {
        self.s.wall_offset(tau)
    }
    fn wall_velocity(&self, tau: f64) -> f64 {
        self.s.wall_velocity(tau)
    }
    fn kick(&self, side: Side) -> f64 {
        self.s.kick(side)
    }
    fn n_pieces(&self) -> usize {
        self.s.n_pieces()
    }
    fn piece_start(&self, k: usize) -> f64 {
        self.s.piece_start(k)
    }
    fn piece_of(&self, tau: f64) -> usize {
        self.s.piece_of(tau)
    }
    fn piece_sign(&self, k: usize) -> i8 {
        self.s.piece_sign(k)
    }
    fn accel_bound(&self) -> f64 {
        self.s.accel_bound()
    }
    fn rel_accel(&self, piece: usize, tau: f64) -> f64 {
        self.s.rel_accel(piece, tau)
    }
    fn flight(&self, st: &mut VState, horizon: f64) -> Flight {
        (self.f)(&self.s, st, horizon)
    }
    fn advance(&self, st: &mut VState, dt: f64) {
        self.s.advance(st, dt)
    }
    fn horizon_from(&self, st: &VState, span: f64) -> f64 {
        self.s.horizon_from(st, span)
    }
}

/// `n` parameter points of random starts (`random_states`) flown by the real solver doctored
/// with `f`: the judge's verdicts.
fn doctored_run<F>(prof: Profile, range: Range, seed: u64, n: usize, f: F) -> Stats
where
    F: Fn(&dyn Fn(&mut VState, f64) -> Flight, &mut VState, f64) -> Flight + Clone + Send + Sync,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut stats = Stats::default();
    for _ in 0..n {
        let (drive, col) = sample_params(&mut rng, prof, range);
        run_with!(drive, col, s => {
            let f = f.clone();
            let doc = Doctored { s: s.clone(), f: move |s: &_, st: &mut VState, hz: f64| f(&|st, hz| Solver::flight(s, st, hz), st, hz) };
            random_states(&doc, drive, col, &mut rng, &mut stats);
        });
    }
    stats
}

/// u_in off by 10⁻⁹ relative, or the impact's phase τ by 10⁻¹⁰ relative, in every flight that
/// ends on a wall: the judge reports nearly all of those impacts, for both solvers, over the
/// maps' range and over the working range, and none of the undoctored ones.
#[test]
fn judge_catches_doctored_impacts() {
    for (prof, range) in
        [Profile::Sine, Profile::Parabolic].into_iter().flat_map(|p| [(p, Range::Maps), (p, Range::Working)])
    {
        let clean = doctored_run(prof, range, 0xD0C, 300, |fly, st, hz| fly(st, hz));
        assert!(clean.t.fails.is_empty(), "{}", clean.t.fails[..clean.t.fails.len().min(3)].join("\n"));
        let skew_u = doctored_run(prof, range, 0xD0C, 300, |fly, st, hz| match fly(st, hz) {
            Flight::Impact { side, u_in } => Flight::Impact { side, u_in: u_in * (1.0 + 1e-9) },
            other => other,
        });
        let late = doctored_run(prof, range, 0xD0C, 300, |fly, st, hz| {
            let f = fly(st, hz);
            if let Flight::Impact { .. } = f {
                st.t.tau *= 1.0 + 1e-10;
            }
            f
        });
        for (what, run) in [("u_in off by 1e-9", &skew_u), ("impact phase off by 1e-10", &late)] {
            let caught = run.t.fails.len();
            let passed = run.t.impacts;
            println!("{what}: {caught} impacts reported, {passed} passed ({} tangent)", run.t.tangent);
            assert!(caught >= 200 && passed * 20 <= caught, "{what}: {caught} reported, {passed} passed");
        }
    }
}

/// The small-amplitude corner of β near 0 and 1 (A = 6·10⁻⁴, ζ = 5, ω ≈ 8300): the short arcs'
/// |Aα″| ~ 10¹⁰ there. The reference decides nearly every flight (it halves its cells far
/// enough), the solver agrees with it, and a solver with g off by 10⁻⁹ relative is reported
/// in many of them (63–119 here): the drift allowances scale with the arcs they come from.
#[test]
fn extreme_beta_corner_is_judged_sharply() {
    for beta in [0.001, 0.999] {
        let (amp, omega) = (6e-4, 5.0 / 6e-4);
        let drive = Drive::Parabolic { amp, omega, beta };
        let run = |g: f64| {
            let s = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(H, g));
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xC0 + (beta * 1e3) as u64);
            let mut stats = Stats::default();
            for _ in 0..300 {
                random_states(&s, drive, Column::new(H, G), &mut rng, &mut stats);
            }
            stats
        };
        let exact = run(G);
        let t = &exact.t;
        println!(
            "β = {beta}: {} flights, {} ambiguous, {} impacts, {} failures",
            t.flights,
            t.ambiguous,
            t.impacts,
            t.fails.len()
        );
        assert!(t.fails.is_empty(), "{}", t.fails[..t.fails.len().min(3)].join("\n"));
        assert!(
            t.ambiguous * 100 <= t.flights && t.impacts >= 200,
            "β = {beta}: {} of {} undecided",
            t.ambiguous,
            t.flights
        );
        // with allowances that scaled with the whole period's |Aα″| (loose by 1/β, resp. by
        // the short arcs' share of the period at the start) this g was reported in 1 and 0
        // of these flights; their velocity error itself is ~10⁻⁹ per joint crossing at β = 0.999
        let off = run(G * (1.0 + 1e-9));
        println!("  g off by 1e-9: {} reported, {} impacts passed", off.t.fails.len(), off.t.impacts);
        assert!(off.t.fails.len() >= 40, "β = {beta}: g off by 1e-9 reported in only {} flights", off.t.fails.len());
    }
}

/// A free flight's velocity 10⁻⁹ off MODEL.md's parabola is reported at β = 0.001 and A =
/// 6·10⁻⁴ (|Aα″| ~ 10¹⁰, where a tolerance that counted the wall's change over the clock's
/// rounding as |Aα″| times the time let an error of 0.1 through), and the undoctored one is not.
#[test]
fn free_flight_check_catches_a_velocity_error() {
    let (amp, omega, beta) = (6e-4, 5.0 / 6e-4, 0.001);
    let s = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(H, G));
    let drive = Drive::Parabolic { amp, omega, beta };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xF1);
    for _ in 0..50 {
        let tau = rng.random_range(0.0..s.period());
        let st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y: 0.1, u: rng.random_range(-3.0..3.0) };
        let mut free = st;
        s.advance(&mut free, rng.random_range(0.01..20.0));
        check_free_flight(&drive, s.column(), &st, &free).unwrap();
        let off = VState { u: free.u + 1e-9, ..free };
        assert!(check_free_flight(&drive, s.column(), &st, &off).is_err(), "{st:?} → {free:?}");
    }
}

/// A contact reported where the gap is nowhere near zero is refused however flat the gap is
/// there: a grain thrown up from the mid-plane (A = 0.05, ω = 10, β = ½, τ = 0.1, u = 0.5) at
/// the top of its relative motion, 0.32σ below the lid, the slope of that gap zero to rounding,
/// claimed by a doctored solver as a contact with the lid. A time tolerance δ/|slope| once
/// accepted it as one just beyond the horizon.
#[test]
fn judge_refuses_a_contact_at_a_flat_open_gap() {
    let (amp, omega, beta) = (0.05, 10.0, 0.5);
    let s = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(H, G));
    let drive = Drive::Parabolic { amp, omega, beta };
    let st0 = VState { t: PhaseTime { n: 0, tau: 0.1 }, piece: s.piece_of(0.1), y: 0.0, u: 0.5 };
    // the first turn of u from positive to negative, bisected
    let u_after = |t: f64| {
        let mut q = st0;
        s.advance(&mut q, t);
        q.u
    };
    let (mut lo, mut hi) = (0.0, 1e-3);
    while u_after(hi) > 0.0 {
        (lo, hi) = (hi, hi + 1e-3);
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if u_after(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t_star = lo;
    let mut apex = st0;
    s.advance(&mut apex, t_star);
    let d = s.column().d;
    assert!(d - apex.y > 0.3 && apex.u.abs() < 1e-12, "{apex:?}");
    let fake = Doctored {
        s: s.clone(),
        f: move |s: &ParabolicSolver, st: &mut VState, _hz: f64| {
            s.advance(st, t_star);
            let u_in = st.u;
            st.y = d;
            Flight::Impact { side: Side::Top, u_in }
        },
    };
    for hz in [0.5 * t_star, 0.9 * t_star, 0.99 * t_star, t_star + 0.01] {
        let mut stats = Stats::default();
        let r = compare(&fake, drive, s.column(), st0, hz, None, &mut stats, "flat open gap");
        assert!(r.is_none() && stats.t.fails.len() == 1, "horizon {hz}: {r:?} {:?}", stats.t.fails);
    }
}

/// Gaps given in closed form: the floor's touches zero at s = 1.003 without crossing (a
/// tangency no cell width decides), the lid's closes at `lid`.
struct TangentFloor {
    lid: f64,
}

impl Gap for TangentFloor {
    fn gap(&self, wall: Wall, s: f64) -> (f64, f64) {
        match wall {
            Wall::Bottom => ((s - 1.003) * (s - 1.003), 2.0 * (s - 1.003)),
            Wall::Top => (self.lid - s, -1.0),
        }
    }
    fn curvature_bound(&self) -> f64 {
        2.0
    }
    fn scale(&self, _s: f64) -> f64 {
        1.0
    }
    fn period(&self) -> f64 {
        1.0
    }
}

/// The reference's answer past one wall's undecided tangency: the other wall's contact before
/// it is the first contact (the floor's gap is proven open up to the tangency), one after it is
/// undecided, and with no other contact the flight is undecided, not a miss.
#[test]
fn reference_answers_the_contact_before_the_other_walls_tangency() {
    match first_impact(&TangentFloor { lid: 0.5 }, 2.0, None) {
        RefOutcome::Hit { wall, s, rate, .. } => {
            assert_eq!(wall, Wall::Top);
            assert!((s - 0.5).abs() <= 1e-15 && rate == -1.0, "{s} {rate}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(first_impact(&TangentFloor { lid: 1.5 }, 2.0, None), RefOutcome::Ambiguous);
    assert_eq!(first_impact(&TangentFloor { lid: 5.0 }, 2.0, None), RefOutcome::Ambiguous);
    // a horizon before the tangency decides the floor: the lid's contact, or none
    assert_eq!(first_impact(&TangentFloor { lid: 5.0 }, 0.9, None), RefOutcome::Miss);
}
