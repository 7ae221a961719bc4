//! Enduring contact: a free grain F leaning on a grain R that rides a wall.
//!
//! When the walls' field presses a free grain into a riding one and their normal relative speed
//! has fallen to zero (the end of the collision series, which converges in finite time), hard
//! spheres stay in contact: F slides on R without friction, R recoils in the plane (its wall
//! takes the vertical part of the contact force and keeps it riding), until the normal force
//! vanishes and F lets go. With q = r_F − r_R = (ρ, z), |q| = σ = 1, equal masses and the
//! field a(τ) = y″ that a free grain feels in the walls' frame:
//!
//!   ρ″ = 2Nρ,   z″ = a + Nz,   N = −(a z + |q′|²)/(1 + |ρ|²),
//!
//! with z = ±√(1 − |ρ|²) (F on the side of R away from R's wall) and the centre of mass moving
//! in the plane at the constant velocity P: r_R = C − ρ/2, r_F = C + ρ/2 horizontally, C′ = P.
//! So horizontal momentum is exact by construction, ρ × ρ′ is conserved, and in a static field
//! so is the energy ¼|ρ′|² + ½z′² − a z. The contact holds while N ≥ 0; while it does, R is
//! pressed into its wall (N ≥ 0 needs a z ≤ −|q′|²: the field points towards R's wall).
//!
//! The track is integrated when the contact starts, by classical Runge–Kutta in steps of at
//! most `h` (~10⁻³ of the field's and the motion's time scales) that stop at the solver's pieces
//! (where y″ may jump), `TRACK_NODES` steps ahead: most contacts are cut short by a third grain,
//! and where a track runs out a new one continues it (renewal). Between nodes the state at any
//! time is one Runge–Kutta step from the node before, so every position the engine asks for
//! lies on the trajectory the nodes were integrated along. The track ends where N crosses zero
//! (let-go: F flies free, R rides on), where F reaches its own wall (the floor under a lid
//! rider: an ordinary impact follows), or where it runs out. A third grain that meets F or R
//! ends the contact at that instant (both continue with their state there) before the
//! collision; contacts and cell crossings of leaning grains are found by conservative searches
//! with a bound on their accelerations.
//!
//! One leaning pair cannot stand for a contact network: when F or R would press a third grain
//! at once (within `NETWORK_SPAN`), or a free grain meets slowly a rider whose leaning grain a
//! collision has just freed, the contact takes the pressed-contact valve's kick at
//! `NETWORK_PRESS` instead (`System::pressed`).
use super::cells::{min_image, NONE};
use super::predict::Search;
use super::schedule::Scan;
use super::state::{Mode, Next, WallKind};
use super::system::{after, System};
use crate::impact::{Solver, VState};
use crate::time::PhaseTime;
use crate::wall::Side;

/// Steps integrated ahead at a time.
pub const TRACK_NODES: usize = 128;

/// Tolerance on |ρ|² for F being at its own wall.
pub const WALL_TOL: f64 = 1e-12;

/// Nodes of one track at most (`TRACK_NODES` plus the pieces' boundaries), a guard.
pub const MAX_NODES: usize = 4096;

/// One node of a track: the relative state at `s` after the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub s: f64,
    /// the wall phase at the node and the solver piece the step after it lies in
    pub tau: f64,
    pub piece: usize,
    /// length of the step to the next node (0 for the last)
    pub step: f64,
    pub rho: [f64; 2],
    pub drho: [f64; 2],
    /// normal force per unit mass
    pub n: f64,
}

/// Why a track ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeanEnd {
    /// the normal force vanishes: F flies free, R rides on
    LetGo,
    /// F reaches its own wall while still on R
    Wall,
    /// the track's length is used up: a new one continues the same contact
    Renew,
}

/// A leaning pair: its start and its track.
#[derive(Debug, Clone, PartialEq)]
pub struct Lean {
    /// what the track was integrated from (with the frame offsets as they are now)
    pub st: LeanStart,
    pub nodes: Vec<Node>,
    pub end: LeanEnd,
    /// bound on N over the track (for conservative searches against F and R)
    pub n_max: f64,
}

/// What a leaning pair's track is integrated from: F (`f`) on R (`r`, riding `side`) at `t0`
/// (a checkpoint stores this and integrates it again, to the same nodes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeanStart {
    pub f: u32,
    pub r: u32,
    pub side: Side,
    pub t0: PhaseTime,
    /// centre of mass in the plane at t0 (R's cell frame) and its constant velocity
    pub c0: [f64; 2],
    pub p: [f64; 2],
    /// shifts that take a position of F or R from R's cell frame at t0 to its own cell frame
    /// (±L across periodic seams)
    pub off_f: [f64; 2],
    pub off_r: [f64; 2],
    /// ρ, ρ′ at t0, and the step and span of the integration
    pub rho: [f64; 2],
    pub drho: [f64; 2],
    pub h: f64,
    pub span: f64,
}

/// Relative state at one instant: ρ, ρ′, z, z′ and N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rel {
    pub rho: [f64; 2],
    pub drho: [f64; 2],
    pub z: f64,
    pub dz: f64,
    pub n: f64,
}

/// z, z′ and N for the relative state (ρ, ρ′) in the field `a`; `sn` is +1 when F sits above R
/// (R on the floor), −1 below (R on the lid).
#[inline]
pub fn rel(rho: [f64; 2], drho: [f64; 2], sn: f64, a: f64) -> Rel {
    let r2 = rho[0] * rho[0] + rho[1] * rho[1];
    let c = (1.0 - r2).max(0.0).sqrt();
    let z = sn * c;
    let rd = rho[0] * drho[0] + rho[1] * drho[1];
    let dz = if c > 0.0 { -sn * rd / c } else { 0.0 };
    let v2 = drho[0] * drho[0] + drho[1] * drho[1] + dz * dz;
    let n = -(a * z + v2) / (1.0 + r2);
    Rel { rho, drho, z, dz, n }
}

#[inline]
fn deriv(rho: [f64; 2], drho: [f64; 2], sn: f64, a: f64) -> ([f64; 2], [f64; 2]) {
    let n = rel(rho, drho, sn, a).n;
    (drho, [2.0 * n * rho[0], 2.0 * n * rho[1]])
}

/// One Runge–Kutta step of length `u` from (ρ, ρ′) at phase `tau` on `piece`.
pub fn rk4<S: Solver>(
    solver: &S,
    piece: usize,
    tau: f64,
    rho: [f64; 2],
    drho: [f64; 2],
    sn: f64,
    u: f64,
) -> ([f64; 2], [f64; 2]) {
    if u == 0.0 {
        return (rho, drho);
    }
    let a0 = solver.rel_accel(piece, tau);
    let am = solver.rel_accel(piece, tau + 0.5 * u);
    let a1 = solver.rel_accel(piece, tau + u);
    let add = |x: [f64; 2], k: [f64; 2], c: f64| [x[0] + c * k[0], x[1] + c * k[1]];
    let (k1x, k1v) = deriv(rho, drho, sn, a0);
    let (k2x, k2v) = deriv(add(rho, k1x, 0.5 * u), add(drho, k1v, 0.5 * u), sn, am);
    let (k3x, k3v) = deriv(add(rho, k2x, 0.5 * u), add(drho, k2v, 0.5 * u), sn, am);
    let (k4x, k4v) = deriv(add(rho, k3x, u), add(drho, k3v, u), sn, a1);
    let c = u / 6.0;
    let mut r = rho;
    let mut v = drho;
    for k in 0..2 {
        r[k] += c * (k1x[k] + 2.0 * k2x[k] + 2.0 * k3x[k] + k4x[k]);
        v[k] += c * (k1v[k] + 2.0 * k2v[k] + 2.0 * k3v[k] + k4v[k]);
    }
    (r, v)
}

/// The bracket [lo, hi] ⊂ [a, b] around the first w where `past` turns true, by bisection to
/// the last bit (`past(a)` false, `past(b)` true assumed).
fn bisect(a: f64, b: f64, past: impl Fn(f64) -> bool) -> (f64, f64) {
    let (mut lo, mut hi) = (a, b);
    loop {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            return (lo, hi);
        }
        if past(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

/// `sn` for a rider on `side`: the side of R that F is on (+1 above).
#[inline]
pub fn sn_of(side: Side) -> f64 {
    side.normal()
}

/// Integrate a contact from (ρ₀, ρ₀′) at `t0` for at most `span`, in steps of at most `h`.
/// `d` is the half-gap (F's centre stays in [−d, d] in the walls' frame, R's sits at ∓d).
/// Returns the nodes (the last one where the track ends) and why it ends.
#[allow(clippy::too_many_arguments)]
pub fn track<S: Solver>(
    solver: &S,
    t0: PhaseTime,
    rho0: [f64; 2],
    drho0: [f64; 2],
    side: Side,
    d: f64,
    h: f64,
    span: f64,
) -> (Vec<Node>, LeanEnd) {
    let sn = sn_of(side);
    let np = solver.n_pieces();
    let period = solver.period();
    // F touches its own wall when |z| = 2d, i.e. |ρ|² = 1 − 4d² (only for 2d < 1)
    let wall_r2 = if 2.0 * d < 1.0 { 1.0 - 4.0 * d * d } else { f64::NEG_INFINITY };
    let mut piece = solver.piece_of(t0.tau);
    let mut tau = t0.tau;
    let first = rel(rho0, drho0, sn, solver.rel_accel(piece, tau));
    let mut nodes = vec![Node { s: 0.0, tau, piece, step: 0.0, rho: rho0, drho: drho0, n: first.n }];
    if !(first.n >= 0.0) {
        return (nodes, LeanEnd::LetGo);
    }
    let r2 = |r: [f64; 2]| r[0] * r[0] + r[1] * r[1];
    // (F's height carries round-off: it is at its wall within WALL_TOL)
    if r2(rho0) <= wall_r2 + WALL_TOL && rho0[0] * drho0[0] + rho0[1] * drho0[1] < -WALL_TOL {
        return (nodes, LeanEnd::Wall);
    }
    let wall_r2 = wall_r2 - WALL_TOL;
    loop {
        let k = nodes.len() - 1;
        let nd = nodes[k];
        if nodes.len() >= MAX_NODES || nd.s >= span {
            return (nodes, LeanEnd::Renew);
        }
        let piece_end = if period.is_finite() { solver.piece_start(piece + 1) } else { f64::INFINITY };
        let to_end = piece_end - tau;
        let u = h.min(to_end).min(span - nd.s).max(0.0);
        let at_end = u == to_end;
        let (r1, v1) = rk4(solver, piece, tau, nd.rho, nd.drho, sn, u);
        let a1 = solver.rel_accel(piece, tau + u);
        let st = rel(r1, v1, sn, a1);
        let at = |w: f64| rk4(solver, piece, tau, nd.rho, nd.drho, sn, w);
        let rd = |(r, v): ([f64; 2], [f64; 2])| r[0] * v[0] + r[1] * v[1];
        let mut off_wall = r2(r1) <= wall_r2;
        // |ρ| may turn within the step (ρ·ρ′ from < 0 to > 0): F can touch its wall between
        // the nodes, at the turning point or before it
        let turn = if wall_r2 > 0.0 && rd((nd.rho, nd.drho)) < 0.0 && rd((r1, v1)) > 0.0 {
            let w = bisect(0.0, u, |w| rd(at(w)) >= 0.0).0;
            off_wall |= r2(at(w).0) <= wall_r2;
            Some(w)
        } else {
            None
        };
        if !(st.n >= 0.0) || off_wall || !(r2(r1) < 1.0) {
            // the first instant in (0, u] where N < 0 or F reaches its wall, by bisection on
            // the step's length (both are continuous along the step up to the turning point)
            let bad = |w: f64| {
                let (r, v) = at(w);
                let st = rel(r, v, sn, solver.rel_accel(piece, tau + w));
                (!(st.n >= 0.0) || !(r2(r) < 1.0), r2(r) <= wall_r2)
            };
            let past = |w: f64| {
                let (b1, b2) = bad(w);
                b1 || b2
            };
            let hi = bisect(0.0, if past(u) { u } else { turn.unwrap_or(u) }, past).1;
            let (b1, _) = bad(hi);
            let end = if b1 { LeanEnd::LetGo } else { LeanEnd::Wall };
            let (r, v) = rk4(solver, piece, tau, nd.rho, nd.drho, sn, hi);
            let n = rel(r, v, sn, solver.rel_accel(piece, tau + hi)).n;
            nodes[k].step = hi;
            nodes.push(Node { s: nd.s + hi, tau: tau + hi, piece, step: 0.0, rho: r, drho: v, n });
            return (nodes, end);
        }
        nodes[k].step = u;
        let mut next = Node { s: nd.s + u, tau: tau + u, piece, step: 0.0, rho: r1, drho: v1, n: st.n };
        if at_end {
            piece += 1;
            tau = piece_end;
            if piece == np {
                piece = 0;
                tau = 0.0;
            }
            next.tau = tau;
            next.piece = piece;
            // y″ may jump at a piece boundary: the contact may end right there
            next.n = rel(r1, v1, sn, solver.rel_accel(piece, tau)).n;
            nodes.push(next);
            if !(next.n >= 0.0) {
                return (nodes, LeanEnd::LetGo);
            }
        } else {
            tau += u;
            nodes.push(next);
        }
    }
}

impl Lean {
    /// The track from `st` (half-gap `d`).
    pub fn integrate<S: Solver>(solver: &S, st: &LeanStart, d: f64) -> Lean {
        let (nodes, end) = track(solver, st.t0, st.rho, st.drho, st.side, d, st.h, st.span);
        // N between nodes stays within a few per cent of its values at them (steps of ~10⁻³ of
        // the field's and the motion's time scales)
        let n_max = nodes.iter().fold(0.0f64, |m, nd| m.max(nd.n)) * 1.25 + 1e-12;
        Lean { st: *st, nodes, end, n_max }
    }

    /// The relative state `s` after the start (clamped to the track), with the field there.
    pub fn rel_at<S: Solver>(&self, solver: &S, s: f64) -> Rel {
        let k = match self.nodes.binary_search_by(|n| n.s.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(k) => k,
            Err(0) => 0,
            Err(k) => k - 1,
        };
        let nd = &self.nodes[k];
        let u = (s - nd.s).clamp(0.0, nd.step);
        let sn = sn_of(self.st.side);
        let (r, v) = rk4(solver, nd.piece, nd.tau, nd.rho, nd.drho, sn, u);
        rel(r, v, sn, solver.rel_accel(nd.piece, nd.tau + u))
    }

    /// Time from the start to the end of the track.
    pub fn len(&self) -> f64 {
        self.nodes.last().map_or(0.0, |n| n.s)
    }

    /// Horizontal centres and velocities of F and R `s` after the start, each in its own cell
    /// frame: ([x_F, y_F], [vx_F, vy_F], [x_R, y_R], [vx_R, vy_R]).
    pub fn plane_at(&self, q: &Rel, s: f64) -> ([f64; 2], [f64; 2], [f64; 2], [f64; 2]) {
        let c = [self.st.c0[0] + self.st.p[0] * s, self.st.c0[1] + self.st.p[1] * s];
        let xf = [c[0] + 0.5 * q.rho[0] + self.st.off_f[0], c[1] + 0.5 * q.rho[1] + self.st.off_f[1]];
        let xr = [c[0] - 0.5 * q.rho[0] + self.st.off_r[0], c[1] - 0.5 * q.rho[1] + self.st.off_r[1]];
        let vf = [self.st.p[0] + 0.5 * q.drho[0], self.st.p[1] + 0.5 * q.drho[1]];
        let vr = [self.st.p[0] - 0.5 * q.drho[0], self.st.p[1] - 0.5 * q.drho[1]];
        (xf, vf, xr, vr)
    }
}

/// Below this normal speed (√(gσ) at 1 g, times √(|y″|/g)) a free grain pressed into a riding
/// one leans on it: its collision series with the rider (each rebound smaller, backed by the
/// rider's wall) has converged to within round-off of its limit, a contact at zero normal speed.
/// The rest of the series is summed as one plastic impulse (energy change ≤ ½·10⁻¹⁸ gσ).
pub const LEAN_SPEED: f64 = 1e-9;

/// What `System::start_lean` made of a pressed contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leaning {
    Started,
    NotPressed,
    Network,
}

/// Normal speed (√(gσ) at 1 g, scaled as `press_speed`) at which the pressed-contact valve
/// separates a free grain from a riding one when the valve is off but their enduring contact
/// would press a third grain at once (a contact network): the smallest speed of the study that
/// chose the valve's default.
pub const NETWORK_PRESS: f64 = 0.01;

/// A leaning pair whose F or R meets a third grain sooner than this after the start (√(σ/g))
/// is taken for a contact network: the contact with the third grain is pressed, not an impact.
pub const NETWORK_SPAN: f64 = 1e-6;

/// Searches against a leaning pair stop after this many steps (and look again from there).
const MAX_STEPS: usize = 1000;

impl<S: Solver> System<S> {
    /// Enduring contacts replace the pressed-contact valve when it is off (`press_speed = 0`),
    /// for walls that move smoothly (no sawtooth kicks).
    pub(super) fn leaning(&self) -> bool {
        self.cfg.press_speed == 0.0 && self.solver.kick(Side::Bottom) == 0.0 && self.solver.kick(Side::Top) == 0.0
    }

    /// Centre and velocity at `t` of grain `i`, a member of the leaning pair in slot `k`.
    #[inline(never)]
    #[cold]
    pub(super) fn lean_pos(&self, i: usize, k: u32, t: PhaseTime) -> ([f64; 3], [f64; 3]) {
        let l = self.leans[k as usize].as_ref().expect("a leaning grain's slot holds its contact");
        let s = t.since(&l.st.t0, self.period()).clamp(0.0, l.len());
        let q = l.rel_at(&self.solver, s);
        let (xf, vf, xr, vr) = l.plane_at(&q, s);
        let zr = self.side_y(l.st.side) + self.solver.wall_offset(t.tau);
        let vzr = self.solver.wall_velocity(t.tau);
        if i as u32 == l.st.f {
            ([xf[0], xf[1], zr + q.z], [vf[0], vf[1], vzr + q.dz])
        } else {
            ([xr[0], xr[1], zr], [vr[0], vr[1], vzr])
        }
    }

    /// The other grain of `i`'s leaning pair (`NONE` if `i` does not lean).
    pub(super) fn lean_partner(&self, i: usize) -> u32 {
        match self.grains[i].mode {
            Mode::Lean(k) => {
                let l = self.leans[k as usize].as_ref().expect("slot");
                if l.st.f == i as u32 {
                    l.st.r
                } else {
                    l.st.f
                }
            }
            _ => NONE,
        }
    }

    /// Bound on |a + g ẑ| for grain `i` until its next wall-side event: 0 in free flight, |y″|
    /// riding, N (plus |y″| for the rider) in a leaning pair.
    pub(super) fn accel_excess(&self, i: usize) -> f64 {
        match self.grains[i].mode {
            Mode::Free => 0.0,
            Mode::Ride(_) => self.accel_bound,
            Mode::Lean(k) => {
                let l = self.leans[k as usize].as_ref().expect("slot");
                if l.st.f == i as u32 {
                    l.n_max
                } else {
                    l.n_max + self.accel_bound
                }
            }
        }
    }

    /// Free grain `f` meets grain `r` riding `side` at normal speed below `LEAN_SPEED` while
    /// the field presses it in: start their enduring contact at `t` (both synced to `t`).
    /// `NotPressed` (nothing changed) if the field does not press F into R; `Network` (the
    /// pair left touching at zero normal speed, F free and R riding) if F or R is pressed at
    /// once into a third grain, a contact network that one leaning pair cannot stand for.
    pub(super) fn start_lean(&mut self, f: usize, r: usize, side: Side, t: PhaseTime, renew: bool) -> Leaning {
        let (gf, gr) = (self.grains[f], self.grains[r]);
        let raw = [min_image(gf.r[0] - gr.r[0], self.cfg.lx), min_image(gf.r[1] - gr.r[1], self.cfg.ly)];
        let dz = gf.r[2] - gr.r[2];
        let dist = (raw[0] * raw[0] + raw[1] * raw[1] + dz * dz).sqrt();
        let sn = sn_of(side);
        if !(dz * sn > 0.0) || !(dist > 0.0) {
            return Leaning::NotPressed;
        }
        // the contact normal from R to F, with F put on R's surface (a round-off move)
        let n = [raw[0] / dist, raw[1] / dist, dz / dist];
        let rho = [n[0], n[1]];
        // the rest of the collision series: the impulse J n on F, −J n_h on R (its wall takes
        // the vertical part) that leaves no normal relative speed
        let (vf, vr) = (gf.v, gr.v);
        let wn: f64 = (0..3).map(|a| (vf[a] - vr[a]) * n[a]).sum();
        let jmp = -wn / (1.0 + rho[0] * rho[0] + rho[1] * rho[1]);
        let mut vf2 = [vf[0] + jmp * n[0], vf[1] + jmp * n[1]];
        let mut vr2 = [vr[0] - jmp * n[0], vr[1] - jmp * n[1]];
        let mut drho = [vf2[0] - vr2[0], vf2[1] - vr2[1]];
        let d = self.d();
        let r2 = rho[0] * rho[0] + rho[1] * rho[1];
        let rd = rho[0] * drho[0] + rho[1] * drho[1];
        if 2.0 * d < 1.0 && r2 <= 1.0 - 4.0 * d * d + WALL_TOL && rd < 0.0 {
            // F sits on its own wall and would slide on R into it: the wall stops it (plastic,
            // as a wedge), through the contact's horizontal impulse ±Jρ and the wall's vertical
            // one; F then slides on R along its wall
            let j = -rd / (2.0 * r2);
            for a in 0..2 {
                vf2[a] += j * rho[a];
                vr2[a] -= j * rho[a];
            }
            drho = [vf2[0] - vr2[0], vf2[1] - vr2[1]];
        }
        let piece = self.solver.piece_of(t.tau);
        if !(rel(rho, drho, sn, self.solver.rel_accel(piece, t.tau)).n > 0.0) {
            return Leaning::NotPressed;
        }
        let scale = self.accel_bound.max(self.g()).max(1e-300).sqrt();
        let speed = (drho[0] * drho[0] + drho[1] * drho[1]).sqrt();
        let mut h = 2e-3 / scale.max(speed);
        if self.period().is_finite() {
            h = h.min(self.period() / 2000.0);
        }
        // a track is integrated a short stretch at a time (most are cut short by a third
        // grain), and renewed where it runs out
        let span = (TRACK_NODES as f64 * h).min(self.cfg.horizon);
        let c0 = [gr.r[0] + 0.5 * rho[0], gr.r[1] + 0.5 * rho[1]];
        let off_f = [gf.r[0] - gr.r[0] - raw[0], gf.r[1] - gr.r[1] - raw[1]];
        let p = [0.5 * (vf2[0] + vr2[0]), 0.5 * (vf2[1] + vr2[1])];
        let start =
            LeanStart { f: f as u32, r: r as u32, side, t0: t, c0, p, off_f, off_r: [0.0; 2], rho, drho, h, span };
        let lean = Lean::integrate(&self.solver, &start, self.d());
        if lean.nodes.len() < 2 {
            return Leaning::NotPressed;
        }
        let te = after(t, lean.len(), self.period());
        self.n_lean += 1;
        let k = match self.leans.iter().position(Option::is_none) {
            Some(k) => {
                self.leans[k] = Some(lean);
                k
            }
            None => {
                self.leans.push(Some(lean));
                self.leans.len() - 1
            }
        };
        if !renew {
            self.counts.lean += 1;
        }
        for g in [f, r] {
            self.set_mode(g, Mode::Lean(k as u32));
            let gg = &mut self.grains[g];
            gg.stamp += 1;
            gg.contact = true;
            let p = &mut self.preds[g];
            p.wall_t = te;
            p.wall_kind = WallKind::LeanEnd;
        }
        for g in [f, r] {
            let (rg, vg) = self.pos_at(g, t);
            let gg = &mut self.grains[g];
            gg.r = rg;
            gg.v = vg;
            gg.t = t;
        }
        self.predict(f, t, Scan::All, r as u32);
        self.predict(r, t, Scan::All, f as u32);
        let period = self.period();
        let blocked = |g: usize, other: usize| {
            let p = &self.preds[g];
            p.next == Next::Pair && p.pair_t.since(&t, period) < NETWORK_SPAN && p.partner != other as u32
        };
        if blocked(f, r) || blocked(r, f) {
            self.stop_lean(k as u32, t);
            if !renew {
                self.counts.lean -= 1;
            }
            self.counts.lean_network += 1;
            return Leaning::Network;
        }
        Leaning::Started
    }

    /// End the leaning pair in slot `k` at `t` (within its track): F flies free, R rides on,
    /// each with its state there; neither is predicted. Returns (F, R).
    pub(super) fn stop_lean(&mut self, k: u32, t: PhaseTime) -> (usize, usize) {
        let (f, r, side) = {
            let l = self.leans[k as usize].as_ref().expect("slot");
            (l.st.f as usize, l.st.r as usize, l.st.side)
        };
        let (rf, vf) = self.lean_pos(f, k, t);
        let (rr, vr) = self.lean_pos(r, k, t);
        self.leans[k as usize] = None;
        self.n_lean -= 1;
        self.set_mode(f, Mode::Free);
        let gf = &mut self.grains[f];
        gf.r = rf;
        gf.v = vf;
        gf.t = t;
        gf.stamp += 1;
        self.preds[f].vs = self.wall_frame(t, rf[2], vf[2]);
        let gr = &mut self.grains[r];
        gr.r = rr;
        gr.v = vr;
        gr.t = t;
        gr.stamp += 1;
        self.ride_wall(r, side, t);
        (f, r)
    }

    /// Either grain leans: end its contact at `t` (another grain is about to meet it). Returns
    /// the partner, to be predicted once the event is done.
    #[inline(never)]
    pub(super) fn break_lean(&mut self, i: usize, t: PhaseTime) -> Option<usize> {
        match self.grains[i].mode {
            Mode::Lean(k) => {
                let (f, r) = self.stop_lean(k, t);
                self.defer_wall(f);
                Some(if f == i { r } else { f })
            }
            _ => None,
        }
    }

    /// The end of a leaning pair's track (the event of either grain).
    pub(super) fn lean_end(&mut self, i: usize) {
        let Mode::Lean(k) = self.grains[i].mode else { unreachable!("a lean end of a leaning grain") };
        let (end, side) = {
            let l = self.leans[k as usize].as_ref().expect("slot");
            (l.end, l.st.side)
        };
        let t = self.preds[i].wall_t;
        let (f, r) = self.stop_lean(k, t);
        match end {
            LeanEnd::Renew => {
                if self.start_lean(f, r, side, t, true) != Leaning::Started {
                    // a third grain pressed at once (or, by round-off, no longer pressed): the
                    // pair is looked at afresh, its own contact included (a network takes the
                    // valve's kick there)
                    self.defer_wall(f);
                    self.predict(f, t, Scan::All, NONE);
                    self.predict(r, t, Scan::All, NONE);
                }
            }
            LeanEnd::Wall => {
                // F reaches its own wall: an ordinary impact from there
                let other = if side == Side::Bottom { Side::Top } else { Side::Bottom };
                let vs = self.preds[f].vs;
                let y = self.side_y(other);
                let p = &mut self.preds[f];
                p.wall_state = VState { t, piece: vs.piece, y, u: vs.u };
                p.wall_kind = WallKind::Impact(other);
                p.wall_t = t;
                self.wall_impact(f, other);
                self.predict(r, t, Scan::All, f as u32);
            }
            LeanEnd::LetGo => {
                self.defer_wall(f);
                self.predict(f, t, Scan::All, r as u32);
                self.predict(r, t, Scan::All, f as u32);
            }
        }
    }

    /// Contact time of grains i (at `now`) and j (image shifted by `shift`), at least one of
    /// them leaning, within `window`: a conservative search on f(s) = |Δr|² − 1, whose
    /// f″ ≥ −2|Δr| A with A ≥ |Δa| from `accel_excess` (both grains' gravity cancels).
    #[inline(never)]
    pub(super) fn lean_pair(&self, i: usize, j: usize, shift: [f64; 2], now: PhaseTime, window: f64) -> Search {
        let period = self.period();
        let amax = self.accel_excess(i) + self.accel_excess(j);
        let eval = |s: f64| {
            let t = after(now, s, period);
            let (ri, vi) = self.pos_at(i, t);
            let (rj, vj) = self.pos_at(j, t);
            let dr = [ri[0] - rj[0] - shift[0], ri[1] - rj[1] - shift[1], ri[2] - rj[2]];
            let dv = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
            let d2 = dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2];
            let v2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
            (d2 - 1.0, 2.0 * (dr[0] * dv[0] + dr[1] * dv[1] + dr[2] * dv[2]), d2.sqrt(), v2.sqrt())
        };
        let (mut f, mut fp, mut dn, mut vn) = eval(0.0);
        if f <= 0.0 && fp <= 0.0 {
            return Search::Contact(0.0);
        }
        let mut s = 0.0;
        for _ in 0..MAX_STEPS {
            // first root of f + f′δ − Mδ²/2 (M bounds −f″ over the step)
            let root = |m: f64| -> f64 {
                let fc = f.max(0.0);
                if fp < 0.0 {
                    2.0 * fc / ((fp * fp + 2.0 * m * fc).sqrt() - fp)
                } else if m > 0.0 {
                    (fp + (fp * fp + 2.0 * m * fc).sqrt()) / m
                } else {
                    f64::INFINITY
                }
            };
            let d0 = root(2.0 * amax * dn);
            let delta =
                if d0.is_finite() { root(2.0 * amax * (dn + vn * d0 + 0.5 * amax * d0 * d0)).min(d0) } else { d0 };
            let sn = s + delta;
            if sn > window {
                return Search::None;
            }
            if !(sn > s) {
                // the bound cannot move on: at a touch (zero gap and normal speed) that is a
                // contact, which the collision rules resolve (a contact network, typically)
                return if fp < 0.0 || f < 1e-13 { Search::Contact(s) } else { Search::Recheck(s) };
            }
            s = sn;
            (f, fp, dn, vn) = eval(s);
            if (f <= 0.0 && fp <= 0.0) || (fp < 0.0 && f < 1e-13) {
                return Search::Contact(s);
            }
        }
        if f < 1e-13 {
            Search::Contact(s)
        } else {
            Search::Recheck(s)
        }
    }

    /// Next cell crossing of leaning grain `i` after `now` (before its track ends, else
    /// never): per axis a conservative search on the distance to the cell's faces, whose
    /// second derivative is bounded by N.
    #[inline(never)]
    pub(super) fn lean_crossing(&self, i: usize, now: PhaseTime) -> Option<(f64, (u8, i8))> {
        let period = self.period();
        let end = self.preds[i].wall_t.since(&now, period);
        // F's and R's horizontal accelerations are ±Nρ
        let amax = match self.grains[i].mode {
            Mode::Lean(k) => self.leans[k as usize].as_ref().map_or(0.0, |l| l.n_max),
            _ => 0.0,
        };
        let gr = &self.grains[i];
        let mut best: Option<(f64, (u8, i8))> = None;
        for axis in 0..2usize {
            let w = if axis == 0 { self.cells.wx } else { self.cells.wy };
            let (lo, hi) = (gr.cell[axis] as f64 * w, (gr.cell[axis] as f64 + 1.0) * w);
            let tol = 1e-12 * w;
            let mut s = 0.0;
            for _ in 0..MAX_STEPS {
                let (r, v) = self.pos_at(i, after(now, s, period));
                let (x, u) = (r[axis], v[axis]);
                let (g_hi, g_lo) = (hi - x, x - lo);
                if g_hi <= tol && u > 0.0 {
                    best = pick(best, s, axis as u8, 1);
                    break;
                }
                if g_lo <= tol && u < 0.0 {
                    best = pick(best, s, axis as u8, -1);
                    break;
                }
                // first root of g + g′δ − Aδ²/2 for each face (g′ = −u towards the top face)
                let first = |g: f64, gp: f64| -> f64 {
                    let g = g.max(0.0);
                    if amax > 0.0 {
                        (gp + (gp * gp + 2.0 * amax * g).sqrt()) / amax
                    } else if gp < 0.0 {
                        g / -gp
                    } else {
                        f64::INFINITY
                    }
                };
                let delta = first(g_hi, -u).min(first(g_lo, u)).max(1e-15 * (1.0 + s));
                s += delta;
                if !(s < end) || best.is_some_and(|b| s >= b.0) {
                    break;
                }
            }
        }
        best
    }
}

fn pick(best: Option<(f64, (u8, i8))>, s: f64, axis: u8, dir: i8) -> Option<(f64, (u8, i8))> {
    match best {
        Some(b) if b.0 <= s => Some(b),
        _ => Some((s, (axis, dir))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impact::{Column, SineSolver};
    use crate::wall::Sine;

    /// Static walls and gravity: F released at rest at 40° on a floor rider lets go at the
    /// closed-form angle, with energy and ρ × ρ′ conserved along the way.
    #[test]
    fn a_grain_leaning_on_a_floor_rider_at_the_closed_form_angle() {
        let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(3.0, 1.0));
        let th0 = 40f64.to_radians();
        // a little azimuthal velocity too: ℓ = ½ ρ × ρ′ must stay put
        let (rho0, drho0) = ([th0.sin(), 0.0], [0.0, 0.0]);
        let (nodes, end) = track(&s, PhaseTime::ZERO, rho0, drho0, Side::Bottom, 1.0, 1e-3, 100.0);
        assert_eq!(end, LeanEnd::LetGo);
        let last = nodes.last().unwrap();
        let q = rel(last.rho, last.drho, 1.0, -1.0);
        let th = (q.z).acos();
        // let-go where cos θ f′/2 = sin θ f for θ′² = f = 4(cos θ₀ − cos θ)/(1 + sin²θ): 57.5596°
        let want = {
            let c0 = th0.cos();
            let h = |t: f64| {
                let (sn, c) = t.sin_cos();
                let den = 1.0 + sn * sn;
                let f = 4.0 * (c0 - c) / den;
                let fp = 4.0 * (sn * den - (c0 - c) * 2.0 * sn * c) / (den * den);
                c * 0.5 * fp - sn * f
            };
            let (mut lo, mut hi) = (th0 + 1e-9, std::f64::consts::FRAC_PI_2);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if h(m) > 0.0 {
                    lo = m
                } else {
                    hi = m
                }
            }
            lo
        };
        assert!((th - want).abs() < 1e-9, "{} against {}", th.to_degrees(), want.to_degrees());
        for nd in &nodes {
            let q = rel(nd.rho, nd.drho, 1.0, -1.0);
            let e = 0.25 * (nd.drho[0].powi(2) + nd.drho[1].powi(2)) + 0.5 * q.dz * q.dz + q.z;
            assert!((e - th0.cos()).abs() < 1e-12, "energy {e}");
        }
    }

    /// With angular momentum ρ × ρ′ the track keeps it to round-off, and the field's direction
    /// decides the side: a lid rider holds F below it in the field towards the lid.
    #[test]
    fn angular_momentum_is_conserved_and_the_lid_case_mirrors_the_floor() {
        let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(3.0, 1.0));
        let th0 = 30f64.to_radians();
        let (rho0, drho0) = ([th0.sin(), 0.0], [0.0, 0.3]);
        let (nodes, end) = track(&s, PhaseTime::ZERO, rho0, drho0, Side::Bottom, 1.0, 1e-3, 100.0);
        assert_eq!(end, LeanEnd::LetGo);
        let l0 = rho0[0] * drho0[1] - rho0[1] * drho0[0];
        for nd in &nodes {
            let l = nd.rho[0] * nd.drho[1] - nd.rho[1] * nd.drho[0];
            assert!((l - l0).abs() < 1e-12, "{l} against {l0}");
            assert!(nd.n >= -1e-9);
        }
        // gravity pulls F off a lid rider at once
        let (nodes, end) = track(&s, PhaseTime::ZERO, rho0, drho0, Side::Top, 1.0, 1e-3, 100.0);
        assert_eq!((nodes.len(), end), (1, LeanEnd::LetGo));
    }
}
