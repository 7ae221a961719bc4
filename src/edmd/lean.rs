//! Enduring contact: free grains F leaning on a grain R that rides a wall.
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
//! Up to `MAX_LEANERS` grains F_i lean on one R at once: with q_i = (ρ_i, z_i) and the centre of
//! mass C of all of them, r_R = C − Σρ_j/(k + 1), ρ_i″ = N_i ρ_i + Σ_j N_j ρ_j, z_i″ = a + N_i z_i,
//! and the normal forces solve (I + G)N = −(a z + |q′|²) with G_ij = ρ_i·ρ_j (k = 1 gives the
//! pair above). The track ends where the first N_i crosses zero (that grain lets go; the others
//! lean on in a new track).
//!
//! The track is integrated when the contact starts, by classical Runge–Kutta in steps of at
//! most `h` (~10⁻³ of the field's and the motion's time scales) that stop at the solver's pieces
//! (where y″ may jump), `TRACK_NODES` steps ahead: most contacts are cut short by a third grain,
//! and where a track runs out a new one continues it from its last node (renewal: no grain
//! moves, and the conservative searches' bound on N is that of the stretch ahead). Between
//! nodes the state at any
//! time is one Runge–Kutta step from the node before, so every position the engine asks for
//! lies on the trajectory the nodes were integrated along. The track ends where N crosses zero
//! (let-go: F flies free, R rides on), where F reaches its own wall (the floor under a lid
//! rider: an ordinary impact follows), or where it runs out. A third grain that meets F or R
//! ends the contact at that instant (both continue with their state there) before the
//! collision; contacts and cell crossings of leaning grains are found by conservative searches
//! with a bound on their accelerations.
//!
//! The contact starts from the end of the collision series (every normal relative speed zero)
//! and, for 2d < 1, the plastic stop of each leaning grain that sits on its own wall and would
//! slide on R into it, solved jointly with the other contacts (`wall_stops`): the stopped grain
//! slides on R along its wall, every impulse pushes (a grain that R's recoil would pull off is
//! left out of the contact), horizontal momentum is exact, R's vertical velocity (its wall's)
//! is untouched, and energy is lost, never gained.
//!
//! One rider's contact cannot stand for a network across riders: when a leaning grain or its
//! rider would press a grain outside the contact at once (within `NETWORK_SPAN`), the contact
//! takes the pressed-contact valve's kick at `NETWORK_PRESS` instead (`System::pressed`). A free
//! grain that meets a rider carrying leaning grains, or that rests on it at zero normal speed
//! when a contact starts, joins them.
use super::cells::{min_image, NONE};
use super::predict::Search;
use super::schedule::Scan;
use super::state::{Mode, Next, WallKind};
use super::system::{after, System};
use crate::impact::{Solver, VState};
use crate::time::PhaseTime;
use crate::wall::Side;

/// Steps integrated ahead at a time: most contacts end within them, so a longer track is mostly
/// integrated for nothing (at 128, 32% more instructions in the crystal at `press_speed = 0`);
/// at 16 a few collisions came up to 5·10⁻¹¹σ deep in 40 T of that crystal, against 5·10⁻¹³
/// at 32 and 128.
pub const TRACK_NODES: usize = 32;

/// Tolerance on |ρ|² for F being at its own wall.
pub const WALL_TOL: f64 = 1e-12;

/// Least z² for a grain whose height over R is a fraction z of σ to lean on R (`on_far_side`),
/// and below which a leaning grain leaves the contact (the track's let-go). A track keeps a
/// leaning grain's height as z = √(1 − |ρ|²), whose round-off is ε/(2z) (ε the round-off of
/// |ρ|² ≈ 1) and that of its rate −ρ·ρ′/z about ε|ρ′|/z²: at z² = 10⁻⁸ (z = 10⁻⁴) that is
/// 10⁻¹²σ, the engine's overlap standard. Nearer R's own height (beside R, on R's wall) both
/// are round-off: a grain hopping on an elastic floor beside a floor rider, 1.5·10⁻⁸σ above
/// it, was taken into a contact and came out of it 1.1·10⁻⁶σ inside a third grain.
pub const FAR_SIDE_Z2: f64 = 1e-8;

/// Whether a grain at height `dz` above R (along the normal of R's wall, `sn`), its centre at
/// `dist` from R's, sits on R's far side, where it can lean: z² > `FAR_SIDE_Z2` for its height
/// z·dist (so dist > 0; false for NaN). Such a grain beside R meets R as a free grain instead.
#[inline]
pub fn on_far_side(dz: f64, dist: f64, sn: f64) -> bool {
    let z = dz * sn;
    z > 0.0 && z * z > FAR_SIDE_Z2 * dist * dist
}

/// Nodes of one track at most (`TRACK_NODES` plus the pieces' boundaries), a guard.
pub const MAX_NODES: usize = 4096;

/// Grains that can lean on one rider at once.
pub const MAX_LEANERS: usize = 4;

/// One vector in the plane per leaning grain (the first `k` in use).
pub type Many = [[f64; 2]; MAX_LEANERS];

/// One node of a track: the relative state at `s` after the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub s: f64,
    /// the wall phase at the node and the solver piece the step after it lies in
    pub tau: f64,
    pub piece: usize,
    /// length of the step to the next node (0 for the last)
    pub step: f64,
    pub rho: Many,
    pub drho: Many,
    /// normal forces per unit mass
    pub n: [f64; MAX_LEANERS],
}

/// Why a track ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeanEnd {
    /// the normal force on leaning grain `i` vanishes: it flies free (the others lean on)
    LetGo(usize),
    /// leaning grain `i` reaches its own wall while still on R
    Wall(usize),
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
    /// the placing last asked for (`place_at`), kept for the next question at the same s
    pub memo: Memo,
}

/// The placing of a track's grains at one s (its bits), for `Lean::place_at`: its members' positions
/// at one instant are asked for in turn (the scans of the grains around them), and each costs a
/// Runge–Kutta step. A cache, not state: every `Memo` equals every other, and a copy of a track
/// starts with none.
#[derive(Debug, Default)]
pub struct Memo(std::cell::Cell<Option<(u64, Place)>>);

impl Clone for Memo {
    fn clone(&self) -> Self {
        Memo::default()
    }
}

impl PartialEq for Memo {
    fn eq(&self, _: &Memo) -> bool {
        true
    }
}

/// What a leaning contact's track is integrated from: grains `f[..k]` leaning on R (`r`, riding
/// `side`) at `t0` (a checkpoint stores this and integrates it again, to the same nodes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeanStart {
    pub r: u32,
    pub side: Side,
    pub k: usize,
    pub f: [u32; MAX_LEANERS],
    pub t0: PhaseTime,
    /// centre of mass in the plane at t0 (R's cell frame) and its constant velocity
    pub c0: [f64; 2],
    pub p: [f64; 2],
    /// shifts that take a position of R or of each F from R's cell frame at t0 to its own cell
    /// frame (±L across periodic seams)
    pub off_r: [f64; 2],
    pub off_f: Many,
    /// ρ_i, ρ_i′ at t0, and the step and span of the integration
    pub rho: Many,
    pub drho: Many,
    pub h: f64,
    pub span: f64,
}

/// Relative state at one instant: ρ_i, ρ_i′, z_i, z_i′ and N_i.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rel {
    pub rho: Many,
    pub drho: Many,
    pub z: [f64; MAX_LEANERS],
    pub dz: [f64; MAX_LEANERS],
    pub n: [f64; MAX_LEANERS],
}

/// Where the leaning grains are at one instant: ρ_i, ρ_i′, z_i and z_i′ (a [`Rel`] without the
/// normal forces, which placing the grains does not need).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    pub rho: Many,
    pub drho: Many,
    pub z: [f64; MAX_LEANERS],
    pub dz: [f64; MAX_LEANERS],
}

/// z_i and z_i′ of `k` leaning grains at (ρ, ρ′); `sn` is +1 when they sit above R (R on the
/// floor), −1 below (R on the lid).
#[inline]
pub fn place(k: usize, rho: Many, drho: Many, sn: f64) -> Place {
    let mut q = Place { rho, drho, z: [0.0; MAX_LEANERS], dz: [0.0; MAX_LEANERS] };
    for i in 0..k {
        let r2 = rho[i][0] * rho[i][0] + rho[i][1] * rho[i][1];
        let c = (1.0 - r2).max(0.0).sqrt();
        q.z[i] = sn * c;
        let rd = rho[i][0] * drho[i][0] + rho[i][1] * drho[i][1];
        q.dz[i] = if c > 0.0 { -sn * rd / c } else { 0.0 };
    }
    q
}

/// z_i, z_i′ and N_i of `k` leaning grains at (ρ, ρ′) in the field `a`; `sn` is +1 when they sit
/// above R (R on the floor), −1 below (R on the lid).
#[inline]
pub fn rel(k: usize, rho: Many, drho: Many, sn: f64, a: f64) -> Rel {
    let p = place(k, rho, drho, sn);
    // (I + G) N = b, G_ij = ρ_i·ρ_j
    let mut b = [0.0; MAX_LEANERS];
    for i in 0..k {
        let v2 = drho[i][0] * drho[i][0] + drho[i][1] * drho[i][1] + p.dz[i] * p.dz[i];
        b[i] = -(a * p.z[i] + v2);
    }
    Rel { rho, drho, z: p.z, dz: p.dz, n: solve(k, gram(k, &rho), b) }
}

/// x with m x = b in the first `k` rows and columns, for m symmetric positive definite (I + G
/// with G_ij = ρ_i·ρ_j, or the wall stops' matrix), eliminated without pivots.
#[allow(clippy::needless_range_loop)]
fn solve<const M: usize>(k: usize, mut m: [[f64; M]; M], mut b: [f64; M]) -> [f64; M] {
    for c in 0..k {
        for i in c + 1..k {
            let f = m[i][c] / m[c][c];
            for j in c..k {
                m[i][j] -= f * m[c][j];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = [0.0; M];
    for i in (0..k).rev() {
        let mut y = b[i];
        for j in i + 1..k {
            y -= m[i][j] * x[j];
        }
        x[i] = y / m[i][i];
    }
    x
}

/// I + G for the horizontal parts ρ_i of unit normals.
fn gram(k: usize, rho: &Many) -> [[f64; MAX_LEANERS]; MAX_LEANERS] {
    let mut m = [[0.0; MAX_LEANERS]; MAX_LEANERS];
    for i in 0..k {
        for j in 0..k {
            m[i][j] = rho[i][0] * rho[j][0] + rho[i][1] * rho[j][1] + if i == j { 1.0 } else { 0.0 };
        }
    }
    m
}

#[inline]
fn deriv(k: usize, rho: Many, drho: Many, sn: f64, a: f64) -> (Many, Many) {
    let n = rel(k, rho, drho, sn, a).n;
    let mut sum = [0.0; 2];
    for j in 0..k {
        sum[0] += n[j] * rho[j][0];
        sum[1] += n[j] * rho[j][1];
    }
    let mut acc = [[0.0; 2]; MAX_LEANERS];
    for i in 0..k {
        acc[i] = [n[i] * rho[i][0] + sum[0], n[i] * rho[i][1] + sum[1]];
    }
    (drho, acc)
}

/// One Runge–Kutta step of length `u` from (ρ, ρ′) of `k` leaning grains at phase `tau` on
/// `piece`.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub fn rk4<S: Solver>(
    solver: &S,
    piece: usize,
    tau: f64,
    k: usize,
    rho: Many,
    drho: Many,
    sn: f64,
    u: f64,
) -> (Many, Many) {
    if u == 0.0 {
        return (rho, drho);
    }
    let a0 = solver.rel_accel(piece, tau);
    let am = solver.rel_accel(piece, tau + 0.5 * u);
    let a1 = solver.rel_accel(piece, tau + u);
    let add = |x: Many, d: Many, c: f64| {
        let mut y = x;
        for i in 0..k {
            y[i] = [x[i][0] + c * d[i][0], x[i][1] + c * d[i][1]];
        }
        y
    };
    let (k1x, k1v) = deriv(k, rho, drho, sn, a0);
    let (k2x, k2v) = deriv(k, add(rho, k1x, 0.5 * u), add(drho, k1v, 0.5 * u), sn, am);
    let (k3x, k3v) = deriv(k, add(rho, k2x, 0.5 * u), add(drho, k2v, 0.5 * u), sn, am);
    let (k4x, k4v) = deriv(k, add(rho, k3x, u), add(drho, k3v, u), sn, a1);
    let c = u / 6.0;
    let (mut r, mut v) = (rho, drho);
    for i in 0..k {
        for a in 0..2 {
            r[i][a] += c * (k1x[i][a] + 2.0 * k2x[i][a] + 2.0 * k3x[i][a] + k4x[i][a]);
            v[i][a] += c * (k1v[i][a] + 2.0 * k2v[i][a] + 2.0 * k3v[i][a] + k4v[i][a]);
        }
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

/// Integrate a contact of `k` leaning grains from (ρ₀, ρ₀′) at `t0` for at most `span`, in steps
/// of at most `h`. `d` is the half-gap (each F's centre stays in [−d, d] in the walls' frame,
/// R's sits at ∓d). Returns the nodes (the last one where the track ends) and why it ends.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub fn track<S: Solver>(
    solver: &S,
    t0: PhaseTime,
    k: usize,
    rho0: Many,
    drho0: Many,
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
    let first = rel(k, rho0, drho0, sn, solver.rel_accel(piece, tau));
    let mut nodes = vec![Node { s: 0.0, tau, piece, step: 0.0, rho: rho0, drho: drho0, n: first.n }];
    let r2 = |r: [f64; 2]| r[0] * r[0] + r[1] * r[1];
    let rd = |r: [f64; 2], v: [f64; 2]| r[0] * v[0] + r[1] * v[1];
    if let Some(i) = (0..k).find(|&i| !(first.n[i] >= 0.0)) {
        return (nodes, LeanEnd::LetGo(i));
    }
    // (F's height carries round-off: it is at its wall within WALL_TOL)
    if let Some(i) = (0..k).find(|&i| r2(rho0[i]) <= wall_r2 + WALL_TOL && rd(rho0[i], drho0[i]) < -WALL_TOL) {
        return (nodes, LeanEnd::Wall(i));
    }
    let wall_r2 = wall_r2 - WALL_TOL;
    // the first leaning grain whose contact has ended at (ρ, ρ′) in the field a
    let ended = |r: &Many, v: &Many, a: f64| -> Option<LeanEnd> {
        let st = rel(k, *r, *v, sn, a);
        for i in 0..k {
            if !(st.n[i] >= 0.0) || !(r2(r[i]) < 1.0 - FAR_SIDE_Z2) {
                return Some(LeanEnd::LetGo(i));
            }
            if r2(r[i]) <= wall_r2 {
                return Some(LeanEnd::Wall(i));
            }
        }
        None
    };
    loop {
        let last = nodes.len() - 1;
        let nd = nodes[last];
        if nodes.len() >= MAX_NODES || nd.s >= span {
            return (nodes, LeanEnd::Renew);
        }
        let piece_end = if period.is_finite() { solver.piece_start(piece + 1) } else { f64::INFINITY };
        let to_end = piece_end - tau;
        let u = h.min(to_end).min(span - nd.s).max(0.0);
        let at_end = u == to_end;
        let at = |w: f64| rk4(solver, piece, tau, k, nd.rho, nd.drho, sn, w);
        let (r1, v1) = at(u);
        let st = rel(k, r1, v1, sn, solver.rel_accel(piece, tau + u));
        let mut bad_end = ended(&r1, &v1, solver.rel_accel(piece, tau + u)).is_some();
        // |ρ_i| may turn within the step (ρ_i·ρ_i′ from < 0 to > 0): F_i can touch its wall
        // between the nodes, at the turning point or before it
        let mut turn = u;
        if !bad_end && wall_r2 > 0.0 {
            for i in 0..k {
                if rd(nd.rho[i], nd.drho[i]) < 0.0 && rd(r1[i], v1[i]) > 0.0 {
                    let w = bisect(0.0, u, |w| {
                        let (r, v) = at(w);
                        rd(r[i], v[i]) >= 0.0
                    })
                    .0;
                    if r2(at(w).0[i]) <= wall_r2 && w < turn {
                        turn = w;
                        bad_end = true;
                    }
                }
            }
        }
        if bad_end {
            // the first instant in (0, u] where a contact ends, by bisection on the step's
            // length (N_i and |ρ_i|² are continuous along it, up to the turning point)
            let past = |w: f64| {
                let (r, v) = at(w);
                ended(&r, &v, solver.rel_accel(piece, tau + w)).is_some()
            };
            let hi = bisect(0.0, if past(u) { u } else { turn }, past).1;
            let (r, v) = at(hi);
            let a = solver.rel_accel(piece, tau + hi);
            let end = ended(&r, &v, a).unwrap_or(LeanEnd::Renew);
            nodes[last].step = hi;
            nodes.push(Node {
                s: nd.s + hi,
                tau: tau + hi,
                piece,
                step: 0.0,
                rho: r,
                drho: v,
                n: rel(k, r, v, sn, a).n,
            });
            return (nodes, end);
        }
        nodes[last].step = u;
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
            // y″ may jump at a piece boundary: a contact may end right there
            let q = rel(k, r1, v1, sn, solver.rel_accel(piece, tau));
            next.n = q.n;
            nodes.push(next);
            if let Some(i) = (0..k).find(|&i| !(q.n[i] >= 0.0)) {
                return (nodes, LeanEnd::LetGo(i));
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
        let (nodes, end) = track(solver, st.t0, st.k, st.rho, st.drho, st.side, d, st.h, st.span);
        // N between nodes stays within a few per cent of its values at them (steps of ~10⁻³ of
        // the field's and the motion's time scales)
        let n_max = nodes.iter().flat_map(|nd| nd.n[..st.k].iter()).fold(0.0f64, |m, &n| m.max(n)) * 1.25 + 1e-12;
        Lean { st: *st, nodes, end, n_max, memo: Memo::default() }
    }

    /// Where the leaning grains are `s` after the start (clamped to the track).
    pub fn place_at<S: Solver>(&self, solver: &S, s: f64) -> Place {
        if let Some((bits, q)) = self.memo.0.get() {
            if bits == s.to_bits() {
                return q;
            }
        }
        let q = self.place_uncached(solver, s);
        self.memo.0.set(Some((s.to_bits(), q)));
        q
    }

    fn place_uncached<S: Solver>(&self, solver: &S, s: f64) -> Place {
        let k = match self.nodes.binary_search_by(|n| n.s.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(k) => k,
            Err(0) => 0,
            Err(k) => k - 1,
        };
        let nd = &self.nodes[k];
        let u = (s - nd.s).clamp(0.0, nd.step);
        let sn = sn_of(self.st.side);
        let (r, v) = rk4(solver, nd.piece, nd.tau, self.st.k, nd.rho, nd.drho, sn, u);
        place(self.st.k, r, v, sn)
    }

    /// Time from the start to the end of the track.
    pub fn len(&self) -> f64 {
        self.nodes.last().map_or(0.0, |n| n.s)
    }

    /// Which member grain `g` is: `None` for R, `Some(i)` for the leaning grain i.
    pub fn member(&self, g: u32) -> Option<usize> {
        self.st.f[..self.st.k].iter().position(|&f| f == g)
    }

    /// The leaning grains.
    pub fn leaners(&self) -> &[u32] {
        &self.st.f[..self.st.k]
    }

    /// Horizontal centre (in its own cell frame) and velocity of member `m` (`member`) `s`
    /// after the start, at the relative state `q`.
    pub fn plane_of(&self, q: &Place, s: f64, m: Option<usize>) -> ([f64; 2], [f64; 2]) {
        let st = &self.st;
        let kk = (st.k + 1) as f64;
        let (mut sr, mut sv) = ([0.0; 2], [0.0; 2]);
        for i in 0..st.k {
            for a in 0..2 {
                sr[a] += q.rho[i][a];
                sv[a] += q.drho[i][a];
            }
        }
        let xr = [st.c0[0] + st.p[0] * s - sr[0] / kk, st.c0[1] + st.p[1] * s - sr[1] / kk];
        let vr = [st.p[0] - sv[0] / kk, st.p[1] - sv[1] / kk];
        match m {
            None => ([xr[0] + st.off_r[0], xr[1] + st.off_r[1]], vr),
            Some(i) => (
                [xr[0] + q.rho[i][0] + st.off_f[i][0], xr[1] + q.rho[i][1] + st.off_f[i][1]],
                [vr[0] + q.drho[i][0], vr[1] + q.drho[i][1]],
            ),
        }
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
    /// the field does not press the new grain into R (its normal force would not be positive,
    /// or R's recoil from a wall stop takes R away from it): it is leaving R; nothing changed
    NotPressed,
    /// no enduring contact could be set up (more than `MAX_LEANERS` grains on R, a grain not
    /// on R's far side, or a track too short to integrate); nothing changed
    Declined,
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

    /// Centre and velocity at `t` of grain `i`, a member of the leaning contact in slot `k`.
    #[inline(never)]
    #[cold]
    pub(super) fn lean_pos(&self, i: usize, k: u32, t: PhaseTime) -> ([f64; 3], [f64; 3]) {
        let l = self.leans[k as usize].as_ref().expect("a leaning grain's slot holds its contact");
        let s = t.since(&l.st.t0, self.period()).clamp(0.0, l.len());
        let q = l.place_at(&self.solver, s);
        let m = l.member(i as u32);
        let (x, v) = l.plane_of(&q, s, m);
        let zr = self.side_y(l.st.side) + self.solver.wall_offset(t.tau);
        let vzr = self.solver.wall_velocity(t.tau);
        match m {
            Some(f) => ([x[0], x[1], zr + q.z[f]], [v[0], v[1], vzr + q.dz[f]]),
            None => ([x[0], x[1], zr], [v[0], v[1], vzr]),
        }
    }

    /// Bound on |a + g ẑ| for grain `i` until its next wall-side event: 0 in free flight, |y″|
    /// riding; N for a leaning grain, kN plus |y″| for the rider of k of them.
    pub(super) fn accel_excess(&self, i: usize) -> f64 {
        match self.grains[i].mode {
            Mode::Free => 0.0,
            Mode::Ride(_) => self.accel_bound,
            Mode::Lean(k) => {
                let l = self.leans[k as usize].as_ref().expect("slot");
                if l.st.r == i as u32 {
                    l.st.k as f64 * l.n_max + self.accel_bound
                } else {
                    l.n_max
                }
            }
        }
    }

    /// Free grains `fs` (the last one new, the others just freed from leaning on R) meet grain
    /// `r` riding `side` at normal speeds below `LEAN_SPEED` while the field presses them in:
    /// start their enduring contact at `t` (all synced to `t`). `NotPressed` (nothing changed)
    /// if the field does not press the new grain into R; `Declined` (nothing changed) if the
    /// contact cannot be set up for another reason; `Network` (all left touching R at zero
    /// normal speed, free, R riding, each with its events predicted afresh) if one of them or R
    /// is pressed at once into a grain outside the contact, a network that one rider's contact
    /// cannot stand for.
    /// `exclude`: a grain R has just touched (a grain that let go of it), neither met again at
    /// once nor joined to the contact.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn start_lean(
        &mut self,
        fs: &[usize],
        r: usize,
        side: Side,
        t: PhaseTime,
        renew: bool,
        exclude: u32,
    ) -> Leaning {
        let k = fs.len();
        if k == 0 || k > MAX_LEANERS {
            return Leaning::Declined;
        }
        let gr = self.grains[r];
        let sn = sn_of(side);
        let d = self.d();
        let piece = self.solver.piece_of(t.tau);
        // free grains that touch R at zero normal speed on the same side lean on it too, but for
        // the one that has just let go of R: its normal force has just crossed zero, and taken
        // back at once on the round-off of that crossing it would let go again at the same
        // instant, for ever (it meets R again, if at all, through its own pair search)
        let mut all: Vec<usize> = fs.to_vec();
        let slow = LEAN_SPEED * self.field_scale(piece, t.tau);
        let joins = |j: usize| self.grains[j].mode == Mode::Free && !fs.contains(&j) && j as u32 != exclude;
        for j in self.near(r, t, 1.0 + 1e-9, joins) {
            if all.len() == MAX_LEANERS {
                break;
            }
            let (rj, vj) = self.pos_at(j, t);
            let dr =
                [min_image(rj[0] - gr.r[0], self.cfg.lx), min_image(rj[1] - gr.r[1], self.cfg.ly), rj[2] - gr.r[2]];
            let dist = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
            let wn: f64 = (0..3).map(|a| (vj[a] - gr.v[a]) * dr[a] / dist).sum();
            if on_far_side(dr[2], dist, sn) && wn.abs() < slow {
                self.sync(j, t);
                all.insert(0, j);
            }
        }
        // the grains F the field does not press into R are left out (the last one, the grain
        // that has just met R, must lean)
        let (rho, drho, vfs, vr, raw, k) = loop {
            match self.lean_velocities(&all, r, side) {
                None => return Leaning::Declined,
                Some((rho, drho, vfs, vr, raw, off)) => {
                    let k = all.len();
                    let q = rel(k, rho, drho, sn, self.solver.rel_accel(piece, t.tau));
                    match (0..k).find(|&i| off[i] || !(q.n[i] > 0.0)) {
                        None => break (rho, drho, vfs, vr, raw, k),
                        Some(i) if i + 1 < k => {
                            all.remove(i);
                        }
                        Some(_) => return Leaning::NotPressed,
                    }
                }
            }
        };
        let fs = &all[..];
        let h = self.lean_step(k, &drho);
        // a track is integrated a short stretch at a time (most are cut short by a third
        // grain), and renewed where it runs out
        let span = (TRACK_NODES as f64 * h).min(self.cfg.horizon);
        let mut f = [0u32; MAX_LEANERS];
        let mut off_f = [[0.0; 2]; MAX_LEANERS];
        for (i, &g) in fs.iter().enumerate() {
            f[i] = g as u32;
            let gf = &self.grains[g];
            off_f[i] = [gf.r[0] - gr.r[0] - raw[i][0], gf.r[1] - gr.r[1] - raw[i][1]];
        }
        // centre of mass and its velocity: R and each F = R + ρ_i, over k + 1 grains
        let kk = (k + 1) as f64;
        let c0: [f64; 2] = std::array::from_fn(|a| gr.r[a] + (0..k).map(|i| rho[i][a]).sum::<f64>() / kk);
        let p: [f64; 2] = std::array::from_fn(|a| (0..k).fold(vr[a], |sum, i| sum + vfs[i][a]) / kk);
        let start = LeanStart { r: r as u32, side, k, f, t0: t, c0, p, off_r: [0.0; 2], off_f, rho, drho, h, span };
        let lean = Lean::integrate(&self.solver, &start, d);
        if lean.nodes.len() < 2 {
            return Leaning::Declined;
        }
        let te = after(t, lean.len(), self.period());
        self.n_lean += 1;
        let slot = match self.leans.iter().position(Option::is_none) {
            Some(slot) => {
                self.leans[slot] = Some(lean);
                slot
            }
            None => {
                self.leans.push(Some(lean));
                self.leans.len() - 1
            }
        };
        if !renew {
            self.counts.lean += 1;
            self.counts.lean_shared += (k > 1) as u64;
        }
        let members: Vec<usize> = fs.iter().copied().chain([r]).collect();
        self.put_on_track(&members, slot as u32, t, te);
        for &g in &members {
            self.predict(g, t, Scan::All, if g == r { exclude } else { NONE });
        }
        let period = self.period();
        let blocked = |g: usize| {
            let p = &self.preds[g];
            p.next == Next::Pair
                && p.pair_t.since(&t, period) < NETWORK_SPAN
                && !members.iter().any(|&m| m as u32 == p.partner)
        };
        if members.iter().any(|&g| blocked(g)) {
            let (fs, r) = self.stop_lean(slot as u32, t);
            if !renew {
                self.counts.lean -= 1;
                self.counts.lean_shared -= (k > 1) as u64;
            }
            // every member moves on its own again from its state now: its flight and its
            // events afresh (those predicted on the track, its end included, are void), the
            // free grains that joined the contact from around R as well as the caller's
            for &f in &fs {
                self.defer_wall(f);
            }
            for &g in fs.iter().chain([&r]) {
                self.predict(g, t, Scan::All, if g == r { exclude } else { NONE });
            }
            return Leaning::Network;
        }
        Leaning::Started
    }

    /// The relative states of grains `fs` on R (`r`, riding `side`) after the rest of their
    /// collision series (and a plastic stop at its own wall for a grain sliding into it): ρ_i,
    /// ρ_i′, each F's velocity, R's, the raw separations in the plane, and the grains that R's
    /// recoil from the stops takes R away from (they do not lean; the others do). `None` if a
    /// grain is not on the side of R away from R's wall.
    ///
    /// The series leaves every normal relative speed zero. A grain on its own wall that would
    /// then slide on R into it is stopped there plastically, jointly with the other contacts
    /// (`wall_stops`; in closed form for one grain): it slides on R along its wall
    /// (ρ_i·(v_F − v_R)_h = 0, z_i′ = 0), the other leaners keep zero normal relative speed,
    /// every impulse pushes, horizontal momentum is exact (impulses in ± pairs), R's vertical
    /// velocity is kept and energy falls. A grain whose contact would have to pull takes no
    /// impulse there and keeps the series' state (its wall's stop aside), separating from R.
    /// (For one grain the wall's vertical impulse is left out of F's returned velocity, which
    /// keeps the series' vertical part: the track takes only the horizontal parts, z′ following
    /// from ρ, ρ′.)
    #[allow(clippy::type_complexity)]
    fn lean_velocities(
        &self,
        fs: &[usize],
        r: usize,
        side: Side,
    ) -> Option<(Many, Many, [[f64; 3]; MAX_LEANERS], [f64; 3], Many, [bool; MAX_LEANERS])> {
        let k = fs.len();
        let gr = self.grains[r];
        let sn = sn_of(side);
        let d = self.d();
        let (mut rho, mut raw) = ([[0.0; 2]; MAX_LEANERS], [[0.0; 2]; MAX_LEANERS]);
        let mut vfs = [[0.0; 3]; MAX_LEANERS];
        let mut vr = gr.v;
        let mut nz = [0.0; MAX_LEANERS];
        for (i, &f) in fs.iter().enumerate() {
            let gf = self.grains[f];
            raw[i] = [min_image(gf.r[0] - gr.r[0], self.cfg.lx), min_image(gf.r[1] - gr.r[1], self.cfg.ly)];
            let dz = gf.r[2] - gr.r[2];
            let dist = (raw[i][0] * raw[i][0] + raw[i][1] * raw[i][1] + dz * dz).sqrt();
            // (on R's far side, dist ≥ z > 0)
            if !on_far_side(dz, dist, sn) {
                return None;
            }
            // the contact normal from R to F, with F put on R's surface (a round-off move)
            rho[i] = [raw[i][0] / dist, raw[i][1] / dist];
            nz[i] = dz / dist;
            vfs[i] = gf.v;
        }
        let m = gram(k, &rho);
        // the rest of the collision series: impulses J_i n_i on the F_i and −Σ J_i n_i,h on R
        // (its wall takes the vertical part) that leave no normal relative speed, (I + G) J = −w
        let normal = |vfs: &mut [[f64; 3]; MAX_LEANERS], vr: &mut [f64; 3]| {
            let mut w = [0.0; MAX_LEANERS];
            for i in 0..k {
                let n = [rho[i][0], rho[i][1], nz[i]];
                w[i] = -(0..3).map(|a| (vfs[i][a] - vr[a]) * n[a]).sum::<f64>();
            }
            let jm = solve(k, m, w);
            for i in 0..k {
                let n = [rho[i][0], rho[i][1], nz[i]];
                for a in 0..3 {
                    vfs[i][a] += jm[i] * n[a];
                }
                vr[0] -= jm[i] * n[0];
                vr[1] -= jm[i] * n[1];
            }
        };
        normal(&mut vfs, &mut vr);
        let mut off = [false; MAX_LEANERS];
        if k == 1 {
            // one grain: the joint solve of `wall_stops` in closed form
            let r2 = rho[0][0] * rho[0][0] + rho[0][1] * rho[0][1];
            let rd = rho[0][0] * (vfs[0][0] - vr[0]) + rho[0][1] * (vfs[0][1] - vr[1]);
            if 2.0 * d < 1.0 && r2 <= 1.0 - 4.0 * d * d + WALL_TOL && rd < 0.0 {
                // F sits on its own wall and would slide on R into it: the wall stops it
                // (plastic, as a wedge), through the contact's horizontal impulse ±Jρ and the
                // wall's vertical one; F then slides on R along its wall
                let j = -rd / (2.0 * r2);
                for a in 0..2 {
                    vfs[0][a] += j * rho[0][a];
                    vr[a] -= j * rho[0][a];
                }
            }
        } else {
            let mut wall = [false; MAX_LEANERS];
            let mut into = false;
            for i in 0..k {
                let r2 = rho[i][0] * rho[i][0] + rho[i][1] * rho[i][1];
                let rd = rho[i][0] * (vfs[i][0] - vr[0]) + rho[i][1] * (vfs[i][1] - vr[1]);
                wall[i] = 2.0 * d < 1.0 && r2 <= 1.0 - 4.0 * d * d + WALL_TOL;
                into |= wall[i] && rd < 0.0;
            }
            if into {
                // the stops, R's recoil from them and the other contacts, jointly
                off = wall_stops(k, &rho, &nz, sn, wall, &mut vfs, &mut vr);
            }
        }
        let mut drho = [[0.0; 2]; MAX_LEANERS];
        for i in 0..k {
            drho[i] = [vfs[i][0] - vr[0], vfs[i][1] - vr[1]];
        }
        Some((rho, drho, vfs, vr, raw, off))
    }

    /// Grains `members` of the contact in slot `k` follow its track from `t` to its end `te`:
    /// their mode, the end as their next wall-side event, their state synced to `t`, and their
    /// stamps moved on (events other grains predicted with them are void). None is predicted.
    fn put_on_track(&mut self, members: &[usize], k: u32, t: PhaseTime, te: PhaseTime) {
        for &g in members {
            self.set_mode(g, Mode::Lean(k));
            let gg = &mut self.grains[g];
            gg.stamp += 1;
            gg.contact = true;
            let p = &mut self.preds[g];
            p.wall_t = te;
            p.wall_kind = WallKind::LeanEnd;
        }
        for &g in members {
            let (rg, vg) = self.pos_at(g, t);
            let gg = &mut self.grains[g];
            gg.r = rg;
            gg.v = vg;
            gg.t = t;
        }
    }

    /// The step of a track of `k` leaning grains at relative velocities `drho`: ~10⁻³ of the
    /// field's time scale and of the time the motion takes to cross σ (and of the period).
    fn lean_step(&self, k: usize, drho: &Many) -> f64 {
        let scale = self.accel_bound.max(self.g()).max(1e-300).sqrt();
        let speed = (0..k).map(|i| (drho[i][0] * drho[i][0] + drho[i][1] * drho[i][1]).sqrt()).fold(0.0, f64::max);
        let h = 2e-3 / scale.max(speed);
        if self.period().is_finite() {
            h.min(self.period() / 2000.0)
        } else {
            h
        }
    }

    /// Continue the contact in slot `k`, whose track has run out at `t`, on a new track from
    /// the old one's end state: its ρ_i, ρ_i′ and its centre of mass's motion, so that no grain
    /// moves. (Started afresh from the grains' positions, each leaning grain would be put back
    /// on R's surface, a round-off move of its height of order ε/z, 10⁻¹²σ and more near R's
    /// equator, at every renewal.) The members are predicted afresh on the new track. False,
    /// with nothing changed, where the new track would end at once (a normal force vanishing,
    /// a grain at its wall, right at the renewal).
    fn renew_lean(&mut self, k: u32, t: PhaseTime) -> bool {
        let l = self.leans[k as usize].as_ref().expect("slot");
        let last = *l.nodes.last().expect("a track has nodes");
        let s = l.len();
        let mut st = l.st;
        st.t0 = t;
        st.c0 = [st.c0[0] + st.p[0] * s, st.c0[1] + st.p[1] * s];
        st.rho = last.rho;
        st.drho = last.drho;
        st.h = self.lean_step(st.k, &st.drho);
        st.span = (TRACK_NODES as f64 * st.h).min(self.cfg.horizon);
        let lean = Lean::integrate(&self.solver, &st, self.d());
        if lean.nodes.len() < 2 {
            return false;
        }
        let te = after(t, lean.len(), self.period());
        let members: Vec<usize> = lean.leaners().iter().map(|&f| f as usize).chain([st.r as usize]).collect();
        self.leans[k as usize] = Some(lean);
        self.put_on_track(&members, k, t, te);
        for &g in &members {
            self.predict(g, t, Scan::All, NONE);
        }
        true
    }

    /// End the leaning contact in slot `k` at `t` (within its track): the leaning grains fly
    /// free, R rides on, each with its state there; none is predicted. Returns the leaning
    /// grains and R.
    pub(super) fn stop_lean(&mut self, k: u32, t: PhaseTime) -> (Vec<usize>, usize) {
        let (fs, r, side): (Vec<usize>, usize, Side) = {
            let l = self.leans[k as usize].as_ref().expect("slot");
            (l.leaners().iter().map(|&f| f as usize).collect(), l.st.r as usize, l.st.side)
        };
        let states: Vec<_> = fs.iter().chain([&r]).map(|&g| self.lean_pos(g, k, t)).collect();
        self.leans[k as usize] = None;
        self.n_lean -= 1;
        for (&g, &(rg, vg)) in fs.iter().chain([&r]).zip(&states) {
            let gg = &mut self.grains[g];
            gg.r = rg;
            gg.v = vg;
            gg.t = t;
            gg.stamp += 1;
        }
        for &f in &fs {
            self.set_free(f, t);
        }
        self.ride_wall(r, side, t);
        (fs, r)
    }

    /// Grain `i` leans or carries leaning grains: end its contact at `t` (another grain is
    /// about to meet it). Returns R and the leaning grains, the members other than `i` to be
    /// predicted once the event is done.
    #[inline(never)]
    pub(super) fn break_lean(&mut self, i: usize, t: PhaseTime) -> Option<(usize, Vec<usize>)> {
        match self.grains[i].mode {
            Mode::Lean(k) => {
                let (fs, r) = self.stop_lean(k, t);
                for &f in &fs {
                    self.defer_wall(f);
                }
                Some((r, fs))
            }
            _ => None,
        }
    }

    /// The end of a leaning contact's track (the event of any of its grains).
    pub(super) fn lean_end(&mut self, i: usize) {
        let Mode::Lean(k) = self.grains[i].mode else { unreachable!("a lean end of a leaning grain") };
        let (end, side) = {
            let l = self.leans[k as usize].as_ref().expect("slot");
            (l.end, l.st.side)
        };
        let t = self.preds[i].wall_t;
        if end == LeanEnd::Renew && self.renew_lean(k, t) {
            return;
        }
        let (fs, r) = self.stop_lean(k, t);
        // the grain whose contact ended (none at a renewal), and the others, which lean on
        let gone = match end {
            LeanEnd::LetGo(j) | LeanEnd::Wall(j) => Some(fs[j]),
            LeanEnd::Renew => None,
        };
        let rest: Vec<usize> = fs.iter().copied().filter(|&f| Some(f) != gone).collect();
        match end {
            LeanEnd::Wall(_) => {
                // F reaches its own wall: an ordinary impact from there
                let f = gone.expect("the grain at its wall");
                let other = side.other();
                let vs = self.preds[f].vs;
                let y = self.side_y(other);
                let p = &mut self.preds[f];
                p.wall_state = VState { t, piece: vs.piece, y, u: vs.u };
                p.wall_kind = WallKind::Impact(other);
                p.wall_t = t;
                self.wall_impact(f, other);
            }
            LeanEnd::LetGo(_) => {
                let f = gone.expect("the grain letting go");
                self.defer_wall(f);
            }
            LeanEnd::Renew => {}
        }
        let let_go = match (gone, end) {
            (Some(f), LeanEnd::LetGo(_)) => f as u32,
            _ => NONE,
        };
        if !rest.is_empty() && self.start_lean(&rest, r, side, t, true, let_go) == Leaning::Started {
            if let_go != NONE {
                self.predict(let_go as usize, t, Scan::All, r as u32);
            }
            return;
        }
        // no contact left (or a third grain pressed at once, or by round-off no longer
        // pressed): each grain looked at afresh, the contacts that hold included (a network
        // takes the valve's kick there); the one that let go is not met by R again at once
        for &f in &rest {
            self.defer_wall(f);
            self.predict(f, t, Scan::All, NONE);
        }
        if let_go != NONE {
            self.predict(let_go as usize, t, Scan::All, r as u32);
        }
        self.predict(r, t, Scan::All, if rest.is_empty() { let_go } else { NONE });
    }

    /// Contact time of grains i (at `now`) and j (image shifted by `shift`), at least one of
    /// them leaning, within `window`: a conservative search on f(s) = |Δr|² − 1, whose
    /// f″ ≥ −2|Δr| A with A ≥ |Δa| from `accel_excess` (both grains' gravity cancels).
    /// `dr0`, `dv0`: their separation (i − j − shift) and relative velocity at `now`, as the
    /// caller has them (a leaning grain's state at any instant costs a Runge–Kutta step).
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn lean_pair(
        &self,
        i: usize,
        j: usize,
        shift: [f64; 2],
        now: PhaseTime,
        window: f64,
        dr0: [f64; 3],
        dv0: [f64; 3],
    ) -> Search {
        let period = self.period();
        let amax = self.accel_excess(i) + self.accel_excess(j);
        let of = |dr: [f64; 3], dv: [f64; 3]| {
            let d2 = dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2];
            let v2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
            (d2 - 1.0, 2.0 * (dr[0] * dv[0] + dr[1] * dv[1] + dr[2] * dv[2]), d2.sqrt(), v2.sqrt())
        };
        let eval = |s: f64| {
            let t = after(now, s, period);
            let (ri, vi) = self.pos_at(i, t);
            let (rj, vj) = self.pos_at(j, t);
            let dr = [ri[0] - rj[0] - shift[0], ri[1] - rj[1] - shift[1], ri[2] - rj[2]];
            let dv = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
            of(dr, dv)
        };
        let (mut f, mut fp, mut dn, mut vn) = of(dr0, dv0);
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
        // F_i's horizontal acceleration is N_i ρ_i, R's −Σ N_j ρ_j
        let amax = match self.grains[i].mode {
            Mode::Lean(k) => self.leans[k as usize].as_ref().map_or(0.0, |l| {
                if l.st.r == i as u32 {
                    l.st.k as f64 * l.n_max
                } else {
                    l.n_max
                }
            }),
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

/// Contact rows of the wall stops' joint solve at most: one per grain on R, one per grain on its
/// own wall.
const STOP_ROWS: usize = 2 * MAX_LEANERS;

/// The wall stops of `k` grains on R (unit normals (ρ_i, z_i) from R, z_i on the side `sn`),
/// from the end of their collision series (velocities `vfs`, `vr`, changed in place); `wall`
/// marks the grains on their own wall. Returns the grains whose contact with R is left
/// without impulse, separating from R (or grazing it).
///
/// Unit masses, R moving only in the plane (its wall takes the vertical part of its
/// impulses). Impulses: J_i ≥ 0 along n_i = (ρ_i, z_i) on F_i and −J_i ρ_i on R; for a grain on
/// its wall, W_i ≥ 0 from the wall along (0, −sn) on F_i. Rates: w_i = n_i·(v_i − v_R) (the
/// contact's normal speed) and g_i = −sn (v_iz − v_Rz) (F_i leaving its wall; R's vertical
/// velocity is the walls'). Then
///
///   Δw_i = (1 + |ρ_i|²) J_i + Σ_{l≠i} ρ_i·ρ_l J_l − |z_i| W_i,   Δg_i = −|z_i| J_i + W_i,
///
/// a symmetric matrix A = [[I + G, −Z], [−Z, I]] (G_il = ρ_i·ρ_l, Z = diag |z_i|), positive
/// definite: its Schur complement I + G − Z² = diag(|ρ_i|² on the wall, 1 off it) + G is (|ρ_i| ≥
/// √(1 − 4d²) > 0). Eliminating an active W_i (g_i = 0) leaves F_i's contact acting along (ρ_i,
/// 0) with diagonal 2|ρ_i|², couplings ρ_i·ρ_l and rate ρ_i·(v_i − v_R)_h; for one grain that is
/// the closed-form stop J = −ρ·(v_F − v_R)_h/(2|ρ|²). The plastic contact law is the linear
/// complementarity problem x = (J, W) ≥ 0, r = c + A x ≥ 0, xᵀr = 0 (c the rates now), and
/// A positive definite gives it exactly one solution, found here by trying every active set
/// (at most 2^8, each a small solve; the one that violates the signs least, none but
/// round-off). It conserves horizontal momentum exactly (±J_i ρ_i in pairs), leaves R's
/// vertical velocity, and loses energy: ΔE = xᵀc + ½xᵀAx = xᵀr − ½xᵀAx = −½xᵀAx ≤ 0.
/// A grain with J_i and W_i active slides on R along its wall (v_iz = v_Rz, ρ_i·(v_i − v_R)_h =
/// 0); with J_i active alone it leans on R off its wall; with J_i inactive R's recoil takes R
/// away from it: it keeps the series' state except its wall's stop, if any, and does not lean.
#[allow(clippy::needless_range_loop)]
fn wall_stops(
    k: usize,
    rho: &Many,
    nz: &[f64; MAX_LEANERS],
    sn: f64,
    wall: [bool; MAX_LEANERS],
    vfs: &mut [[f64; 3]; MAX_LEANERS],
    vr: &mut [f64; 3],
) -> [bool; MAX_LEANERS] {
    // rows 0..k the contacts with R, then one per grain on its wall (`of` its grain)
    let mut of = [0usize; STOP_ROWS];
    let mut n = k;
    for i in 0..k {
        of[i] = i;
        if wall[i] {
            of[n] = i;
            n += 1;
        }
    }
    let mut a = [[0.0; STOP_ROWS]; STOP_ROWS];
    let mut c = [0.0; STOP_ROWS];
    for p in 0..n {
        let i = of[p];
        c[p] = if p < k {
            (0..3).map(|x| (vfs[i][x] - vr[x]) * [rho[i][0], rho[i][1], nz[i]][x]).sum::<f64>()
        } else {
            -sn * (vfs[i][2] - vr[2])
        };
        for q in 0..n {
            let l = of[q];
            a[p][q] = match (p < k, q < k) {
                (true, true) => rho[i][0] * rho[l][0] + rho[i][1] * rho[l][1] + if i == l { 1.0 } else { 0.0 },
                (false, false) => {
                    if i == l {
                        1.0
                    } else {
                        0.0
                    }
                }
                _ => {
                    if i == l {
                        -nz[i].abs()
                    } else {
                        0.0
                    }
                }
            };
        }
    }
    // the active set: rows in `set`, solved for x ≥ 0 with r = 0 there and r ≥ 0 elsewhere
    let (mut best, mut worst) = ([0.0; STOP_ROWS], f64::INFINITY);
    let mut best_set = 0u32;
    for set in (0..1u32 << n).rev() {
        let idx: Vec<usize> = (0..n).filter(|&p| set >> p & 1 == 1).collect();
        let mut m = [[0.0; STOP_ROWS]; STOP_ROWS];
        let mut b = [0.0; STOP_ROWS];
        for (u, &p) in idx.iter().enumerate() {
            b[u] = -c[p];
            for (v, &q) in idx.iter().enumerate() {
                m[u][v] = a[p][q];
            }
        }
        let y = solve(idx.len(), m, b);
        let mut x = [0.0; STOP_ROWS];
        for (u, &p) in idx.iter().enumerate() {
            x[p] = y[u];
        }
        let mut bad = 0.0f64;
        for p in 0..n {
            let r = c[p] + (0..n).map(|q| a[p][q] * x[q]).sum::<f64>();
            bad = bad.max(if set >> p & 1 == 1 { -x[p] } else { -r });
        }
        if bad < worst {
            (best, worst, best_set) = (x, bad, set);
            if bad <= 0.0 {
                break;
            }
        }
    }
    for p in 0..n {
        let i = of[p];
        if p < k {
            let nrm = [rho[i][0], rho[i][1], nz[i]];
            for x in 0..3 {
                vfs[i][x] += best[p] * nrm[x];
            }
            vr[0] -= best[p] * rho[i][0];
            vr[1] -= best[p] * rho[i][1];
        } else {
            vfs[i][2] -= sn * best[p];
        }
    }
    let mut off = [false; MAX_LEANERS];
    for p in 0..n {
        let i = of[p];
        if p < k {
            off[i] = best_set >> p & 1 == 0;
        } else if best_set >> p & 1 == 1 {
            // at its wall: its vertical velocity the walls' (a round-off move)
            vfs[i][2] = vr[2];
        }
    }
    off
}

fn pick(best: Option<(f64, (u8, i8))>, s: f64, axis: u8, dir: i8) -> Option<(f64, (u8, i8))> {
    match best {
        Some(b) if b.0 <= s => Some(b),
        _ => Some((s, (axis, dir))),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::system::Config;
    use super::*;
    use crate::impact::{Column, SineSolver};
    use crate::kernel::Material;
    use crate::wall::Sine;

    fn one(v: [f64; 2]) -> Many {
        let mut m = [[0.0; 2]; MAX_LEANERS];
        m[0] = v;
        m
    }

    fn static_box() -> SineSolver {
        SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(3.0, 1.0))
    }

    /// Static walls and gravity: F released at rest at 40° on a floor rider lets go at the
    /// closed-form angle, with energy conserved along the way.
    #[test]
    fn a_grain_leaning_on_a_floor_rider_at_the_closed_form_angle() {
        let s = static_box();
        let th0 = 40f64.to_radians();
        let (nodes, end) =
            track(&s, PhaseTime::ZERO, 1, one([th0.sin(), 0.0]), one([0.0; 2]), Side::Bottom, 1.0, 1e-3, 100.0);
        assert_eq!(end, LeanEnd::LetGo(0));
        let last = nodes.last().unwrap();
        let q = rel(1, last.rho, last.drho, 1.0, -1.0);
        let th = (q.z[0]).acos();
        // let-go where cos θ f′/2 = sin θ f for θ′² = f = 4(cos θ₀ − cos θ)/(1 + sin²θ): 57.5596°
        let c0 = th0.cos();
        let h = |t: f64| {
            let (sn, c) = t.sin_cos();
            let den = 1.0 + sn * sn;
            let f = 4.0 * (c0 - c) / den;
            let fp = 4.0 * (sn * den - (c0 - c) * 2.0 * sn * c) / (den * den);
            c * 0.5 * fp - sn * f
        };
        let want = bisect(th0 + 1e-9, std::f64::consts::FRAC_PI_2, |t| h(t) <= 0.0).0;
        assert!((th - want).abs() < 1e-9, "{} against {}", th.to_degrees(), want.to_degrees());
        for nd in &nodes {
            let q = rel(1, nd.rho, nd.drho, 1.0, -1.0);
            let e = 0.25 * (nd.drho[0][0].powi(2) + nd.drho[0][1].powi(2)) + 0.5 * q.dz[0] * q.dz[0] + q.z[0];
            assert!((e - c0).abs() < 1e-12, "energy {e}");
        }
    }

    /// Under a sine drive the field a(τ) = −g + Aω² cos ωτ changes along a step, and the track's
    /// Runge–Kutta steps take it at the step's start, middle and end: over half a time unit
    /// (1.5 rad of drive phase) a leaner's state is fourth order in the step, its error falling
    /// about sixteenfold at each halving, against 2048 steps. (A field taken at the wrong
    /// instants passes every test with static walls, and the parabolic arcs' constant fields.)
    #[test]
    fn in_a_driven_field_the_track_is_fourth_order_in_its_step() {
        // Aω² = 0.45 < g: one piece, the leaner always pressed onto the floor rider
        let s = SineSolver::new(Sine { amp: 0.05, omega: 3.0 }, Column::new(1.8, 1.0));
        let (rho0, drho0) = (one([0.3, 0.1]), one([-0.2, 0.4]));
        let span = 0.5;
        let run = |n: usize| {
            let u = span / n as f64;
            let (mut rho, mut drho) = (rho0, drho0);
            for k in 0..n {
                (rho, drho) = rk4(&s, 0, k as f64 * u, 1, rho, drho, 1.0, u);
            }
            [rho[0][0], rho[0][1], drho[0][0], drho[0][1]]
        };
        let exact = run(2048);
        let err = |n: usize| run(n).iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let (e8, e16, e32) = (err(8), err(16), err(32));
        for (coarse, fine) in [(e8, e16), (e16, e32)] {
            let ratio = coarse / fine;
            assert!((12.0..=20.0).contains(&ratio), "errors {e8:e}, {e16:e}, {e32:e}: ratio {ratio}");
        }
    }

    /// With angular momentum ρ × ρ′ the track keeps it to round-off, and the field's direction
    /// decides the side: gravity pulls F off a lid rider at once.
    #[test]
    fn angular_momentum_is_conserved_and_the_lid_case_mirrors_the_floor() {
        let s = static_box();
        let th0 = 30f64.to_radians();
        let (rho0, drho0) = (one([th0.sin(), 0.0]), one([0.0, 0.3]));
        let (nodes, end) = track(&s, PhaseTime::ZERO, 1, rho0, drho0, Side::Bottom, 1.0, 1e-3, 100.0);
        assert_eq!(end, LeanEnd::LetGo(0));
        let l0 = rho0[0][0] * drho0[0][1] - rho0[0][1] * drho0[0][0];
        for nd in &nodes {
            let l = nd.rho[0][0] * nd.drho[0][1] - nd.rho[0][1] * nd.drho[0][0];
            assert!((l - l0).abs() < 1e-12, "{l} against {l0}");
            assert!(nd.n[0] >= -1e-9);
        }
        let (nodes, end) = track(&s, PhaseTime::ZERO, 1, rho0, drho0, Side::Top, 1.0, 1e-3, 100.0);
        assert_eq!((nodes.len(), end), (1, LeanEnd::LetGo(0)));
    }

    /// Two grains released at rest at 40° on opposite sides of a floor rider: R takes equal and
    /// opposite pushes and stays put, so each slides on a fixed sphere and lets go where its
    /// normal force g(3 cos θ − 2 cos θ₀) vanishes, cos θ = (2/3) cos θ₀ (48.9°), both at once;
    /// a third grain at a right angle to them breaks the symmetry but not the momentum.
    #[test]
    fn two_grains_on_one_rider_slide_as_on_a_fixed_sphere() {
        let s = static_box();
        let th0 = 40f64.to_radians();
        let mut rho0 = [[0.0; 2]; MAX_LEANERS];
        rho0[0] = [th0.sin(), 0.0];
        rho0[1] = [-th0.sin(), 0.0];
        let (nodes, end) = track(&s, PhaseTime::ZERO, 2, rho0, [[0.0; 2]; MAX_LEANERS], Side::Bottom, 1.0, 1e-3, 100.0);
        assert!(matches!(end, LeanEnd::LetGo(_)), "{end:?}");
        let last = nodes.last().unwrap();
        let want = ((2.0 / 3.0) * th0.cos()).acos();
        for i in 0..2 {
            let th = (1.0 - last.rho[i][0].powi(2) - last.rho[i][1].powi(2)).sqrt().acos();
            assert!((th - want).abs() < 1e-9, "grain {i}: {} against {}", th.to_degrees(), want.to_degrees());
        }
        for nd in &nodes {
            // R at rest: ρ₁ + ρ₂ stays 0
            assert!((nd.rho[0][0] + nd.rho[1][0]).abs() < 1e-13 && (nd.n[0] - nd.n[1]).abs() < 1e-12);
        }
        // three grains, the third at a right angle: (I + G)N couples them; the track ends when
        // the first lets go and every N stays non-negative until then
        rho0[2] = [0.0, th0.sin()];
        let (nodes, end) = track(&s, PhaseTime::ZERO, 3, rho0, [[0.0; 2]; MAX_LEANERS], Side::Bottom, 1.0, 1e-3, 100.0);
        assert!(matches!(end, LeanEnd::LetGo(_)), "{end:?}");
        for nd in &nodes[..nodes.len() - 1] {
            assert!(nd.n[..3].iter().all(|&n| n >= 0.0), "{:?}", nd.n);
        }
    }

    /// Round-off bound for the wall stop's checks: every quantity is O(1) and comes from the
    /// inputs through a few dozen floating-point operations, each good to an ulp of 1 (~10⁻¹⁶);
    /// 10⁻¹⁴ leaves room for that and lies 10¹³ below the O(0.1) changes the stop makes.
    const TIGHT: f64 = 1e-14;

    /// Static walls and gravity in a box of inner height h = 1.8σ: d = 0.4, so 2d = 0.8 < 1 and a
    /// grain on the lid that touches a floor rider sits at z = 0.8 above it, |ρ| = 0.6. Grains at
    /// lab positions `r` with velocities `v` (the first is the rider), and the index of each in
    /// the system (which labels grains in spatial order).
    pub(in crate::edmd) fn shallow(r: &[[f64; 3]], v: &[[f64; 3]]) -> (System<SineSolver>, Vec<usize>) {
        let s = SineSolver::new(Sine { amp: 0.0, omega: 10.0 }, Column::new(1.8, 1.0));
        let cfg = Config {
            lx: 10.0,
            ly: 10.0,
            horizon: 1.0,
            tc: 0.0,
            tc_walls: false,
            v0: 0.0,
            chatter_window: 1e-9,
            press_speed: 0.0,
            settle_speed: 0.0,
            gg: Material::smooth(0.5),
            gw: Material::smooth(0.5),
        };
        let sys = System::new(s, cfg, r, v, &vec![[0.0; 3]; r.len()]);
        let id = r.iter().map(|p| sys.grains.iter().position(|g| g.r == *p).expect("each grain")).collect();
        (sys, id)
    }

    fn unit(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        let q = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        [q[0] / l, q[1] / l, q[2] / l]
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    /// The end of the collision series of one free grain on a floor rider along the unit normal
    /// n = (ρ, n_z), in closed form: J = −(v_F − v_R)·n/(1 + |ρ|²), J n on F and −J ρ on R (its
    /// wall takes the vertical part), which leaves no normal relative speed.
    fn series_end(n: [f64; 3], vf: [f64; 3], vr: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let rel = [vf[0] - vr[0], vf[1] - vr[1], vf[2] - vr[2]];
        let j = -dot(rel, n) / (1.0 + n[0] * n[0] + n[1] * n[1]);
        ([vf[0] + j * n[0], vf[1] + j * n[1], vf[2] + j * n[2]], [vr[0] - j * n[0], vr[1] - j * n[1], vr[2]])
    }

    /// Kinetic energy in the walls' frame of a rider at rest vertically (its wall holds it) and
    /// free grains with velocities `vfs` (before a contact).
    fn energy_before(vfs: &[[f64; 3]], vr: [f64; 3]) -> f64 {
        0.5 * (vr[0] * vr[0] + vr[1] * vr[1]) + vfs.iter().map(|v| 0.5 * dot(*v, *v)).sum::<f64>()
    }

    /// Kinetic energy in the walls' frame of the contact that starts from `lean_velocities`' state:
    /// each F's horizontal velocity and the z′ its contact on R implies, R's horizontal one.
    fn energy_of_contact(k: usize, rho: &Many, drho: &Many, vfs: &[[f64; 3]; MAX_LEANERS], vr: [f64; 3]) -> f64 {
        let q = rel(k, *rho, *drho, 1.0, -1.0);
        let plane = |v: [f64; 3]| 0.5 * (v[0] * v[0] + v[1] * v[1]);
        plane(vr) + (0..k).map(|i| plane(vfs[i]) + 0.5 * q.dz[i] * q.dz[i]).sum::<f64>()
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|c| (a[c] - b[c]).abs() < TIGHT)
    }

    /// A floor rider R and a grain F on the lid touching it (h = 1.8σ, |ρ|² = 1 − 4d² = 0.36):
    /// F would slide on R into the lid after the collision series, and the lid stops it
    /// plastically through equal and opposite horizontal impulses ±jρ on F and R, j =
    /// −ρ·(v_F − v_R)/(2|ρ|²). Horizontal momentum is kept, F's relative velocity along ρ
    /// vanishes (it slides on R along the lid, z′ = 0), the tangential motion is untouched and
    /// energy is lost, not gained. A grain below its wall, or on it but moving away from it,
    /// keeps the series' state.
    #[test]
    fn a_grain_sliding_into_its_own_wall_is_stopped_there() {
        let (rr, rf) = ([5.0, 5.0, -0.4], [5.6, 5.0, 0.4]);
        let vr = [0.2, -0.1, 0.0];
        let vf = [-1.0, 0.3, -0.1];
        let (sys, id) = shallow(&[rr, rf], &[vr, vf]);
        let n = unit(rr, rf);
        let (rho, drho, vfs, vr1, _, _) = sys.lean_velocities(&[id[1]], id[0], Side::Bottom).expect("F above R");
        let r2 = rho[0][0] * rho[0][0] + rho[0][1] * rho[0][1];
        assert!((r2 - 0.36).abs() < TIGHT, "|ρ|² = {r2}");
        // the premise: after the series alone F would slide on R into the lid
        let (vf0, vr0) = series_end(n, vf, vr);
        let rd0 = n[0] * (vf0[0] - vr0[0]) + n[1] * (vf0[1] - vr0[1]);
        assert!(rd0 < -0.1, "ρ·(v_F − v_R) = {rd0} after the series");
        // the stop: ±jρ on top of the series' state
        let j = -rd0 / (2.0 * r2);
        let want_f = [vf0[0] + j * n[0], vf0[1] + j * n[1], vf0[2]];
        let want_r = [vr0[0] - j * n[0], vr0[1] - j * n[1], vr0[2]];
        assert!(close(vfs[0], want_f), "F {:?} against {want_f:?}", vfs[0]);
        assert!(close(vr1, want_r), "R {vr1:?} against {want_r:?}");
        // horizontal momentum of F and R as before the contact
        for c in 0..2 {
            assert!((vfs[0][c] + vr1[c] - vf[c] - vr[c]).abs() < TIGHT, "momentum along {c}");
        }
        // F slides on R along its wall: no relative velocity along ρ, z′ = 0, and the relative
        // velocity across ρ kept
        let rd = rho[0][0] * drho[0][0] + rho[0][1] * drho[0][1];
        let q = rel(1, rho, drho, 1.0, -1.0);
        assert!(rd.abs() < TIGHT && q.dz[0].abs() < TIGHT, "ρ·ρ′ = {rd}, z′ = {}", q.dz[0]);
        let across = |d: [f64; 2]| rho[0][0] * d[1] - rho[0][1] * d[0];
        assert!((across(drho[0]) - across([vf0[0] - vr0[0], vf0[1] - vr0[1]])).abs() < TIGHT);
        // energy: the stop is plastic; on top of the series' loss the relative motion along ρ̂
        // (reduced mass ½) loses (ρ·ρ′)²/(4|ρ|²) and the lid takes F's vertical motion, ½z′²
        let (e0, e1) = (energy_before(&[vf], vr), energy_before(&[vf0], vr0));
        let e2 = energy_of_contact(1, &rho, &drho, &vfs, vr1);
        let lost = rd0 * rd0 / (4.0 * r2) + 0.5 * (vf0[2] - vr0[2]).powi(2);
        assert!(e1 <= e0 + TIGHT && e2 <= e1 + TIGHT, "energy {e0} → {e1} → {e2}");
        assert!((e1 - e2 - lost).abs() < TIGHT, "the stop takes {} against {lost}", e1 - e2);

        // F below the lid (z = 0.79 above R, |ρ|² = 0.3759): it slides on R, the series alone
        let rf = [5.0 + (1.0f64 - 0.79 * 0.79).sqrt(), 5.0, 0.39];
        let (sys, id) = shallow(&[rr, rf], &[vr, vf]);
        let (vf0, vr0) = series_end(unit(rr, rf), vf, vr);
        let (rho, drho, vfs, vr1, _, _) = sys.lean_velocities(&[id[1]], id[0], Side::Bottom).unwrap();
        assert!(close(vfs[0], vf0) && close(vr1, vr0), "F {:?} against {vf0:?}, R {vr1:?} against {vr0:?}", vfs[0]);
        assert!(rho[0][0] * drho[0][0] + rho[0][1] * drho[0][1] < -0.1);

        // F on the lid moving away from it (down) after the series: left to the series too
        let rf = [5.6, 5.0, 0.4];
        let vf = [0.2, 0.3, -0.5];
        let (sys, id) = shallow(&[rr, rf], &[vr, vf]);
        let (vf0, vr0) = series_end(unit(rr, rf), vf, vr);
        let (rho, drho, vfs, vr1, _, _) = sys.lean_velocities(&[id[1]], id[0], Side::Bottom).unwrap();
        assert!(close(vfs[0], vf0) && close(vr1, vr0), "F {:?} against {vf0:?}, R {vr1:?} against {vr0:?}", vfs[0]);
        assert!(rho[0][0] * drho[0][0] + rho[0][1] * drho[0][1] > 0.1);
    }

    /// The end of the collision series of two free grains on a floor rider along the unit
    /// normals `n` ((I + G)J = −w by Cramer's rule), and the series' impulses.
    fn series_end2(n: [[f64; 3]; 2], vf: [[f64; 3]; 2], vr: [f64; 3]) -> ([[f64; 3]; 2], [f64; 3], [f64; 2]) {
        let g12 = n[0][0] * n[1][0] + n[0][1] * n[1][1];
        let m = [1.0 + n[0][0].powi(2) + n[0][1].powi(2), 1.0 + n[1][0].powi(2) + n[1][1].powi(2)];
        let rel = |v: [f64; 3]| [v[0] - vr[0], v[1] - vr[1], v[2] - vr[2]];
        let w = [-dot(rel(vf[0]), n[0]), -dot(rel(vf[1]), n[1])];
        let det = m[0] * m[1] - g12 * g12;
        let jj = [(w[0] * m[1] - g12 * w[1]) / det, (m[0] * w[1] - g12 * w[0]) / det];
        let vf0 = [0, 1].map(|i| std::array::from_fn(|c| vf[i][c] + jj[i] * n[i][c]));
        let vr0 = [vr[0] - jj[0] * n[0][0] - jj[1] * n[1][0], vr[1] - jj[0] * n[0][1] - jj[1] * n[1][1], vr[2]];
        (vf0, vr0, jj)
    }

    /// Two grains on a floor rider, F₁ on the lid sliding into it, F₂ below the lid with ρ₁·ρ₂ =
    /// −0.288: F₁'s stop pushes R towards F₂, whose contact takes an impulse too, and the
    /// lid's stop of F₁ and the two contacts are solved jointly. F₁ then slides on R along the
    /// lid (its vertical velocity the walls', ρ₁·(v₁ − v_R)_h = 0), F₂ leans on at zero normal
    /// speed, every impulse (recovered from the velocity changes) pushes, horizontal momentum
    /// is kept, R's vertical velocity too, no energy is gained, and the contact starts: its
    /// track does not end at once at the lid.
    #[test]
    fn a_stop_at_the_wall_reaches_the_other_grains_on_the_rider() {
        let (rr, r1, r2) = ([5.0, 5.0, -0.4], [5.6, 5.0, 0.4], [4.52, 5.64, 0.2]);
        let (vr, v1, v2) = ([0.0; 3], [-1.0, 0.0, 0.0], [0.2, -0.3, -0.1]);
        let (mut sys, id) = shallow(&[rr, r1, r2], &[vr, v1, v2]);
        let n = [unit(rr, r1), unit(rr, r2)];
        // the premise: after the series alone F₁ would slide into the lid
        let g12 = n[0][0] * n[1][0] + n[0][1] * n[1][1];
        let (vfs0, vr0, _) = series_end2(n, [v1, v2], vr);
        let rd0 = n[0][0] * (vfs0[0][0] - vr0[0]) + n[0][1] * (vfs0[0][1] - vr0[1]);
        assert!(rd0 < -0.1 && g12 < -0.1, "ρ₁·(v₁ − v_R) = {rd0}, ρ₁·ρ₂ = {g12}");
        let (rho, drho, vfs, vr1, _, off) = sys.lean_velocities(&[id[1], id[2]], id[0], Side::Bottom).unwrap();
        assert_eq!(off[..2], [false, false], "both lean");
        // F₁ on its wall, F₂ not
        let r2s = [0, 1].map(|i| rho[i][0] * rho[i][0] + rho[i][1] * rho[i][1]);
        assert!((r2s[0] - 0.36).abs() < TIGHT && r2s[1] > 0.36 + 0.1, "|ρ|² = {r2s:?}");
        // F₁ slides on R along the lid: no relative velocity along ρ₁, vertical velocity the
        // walls' (R's), z₁′ = 0
        let q = rel(2, rho, drho, 1.0, -1.0);
        let rd1 = rho[0][0] * drho[0][0] + rho[0][1] * drho[0][1];
        assert!(rd1.abs() < TIGHT && q.dz[0].abs() < TIGHT, "ρ₁·ρ₁′ = {rd1}, z₁′ = {}", q.dz[0]);
        assert_eq!(vfs[0][2], vr1[2], "F₁ moves along its wall");
        // F₂ at zero normal relative speed
        let wn = dot([vfs[1][0] - vr1[0], vfs[1][1] - vr1[1], vfs[1][2] - vr1[2]], n[1]);
        assert!(wn.abs() < TIGHT, "F₂: normal relative speed {wn}");
        // the impulses, from the velocity changes (from the start, and from the series' end):
        // F₂ takes J₂ n₂, F₁ J₁ n₁ from R and W₁ ≥ 0 down from the lid, R −J₁ρ₁ − J₂ρ₂ in the plane
        let dv = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        for (f0, r0, what) in [([v1, v2], vr, "in all"), (vfs0, vr0, "after the series")] {
            let d2 = dv(vfs[1], f0[1]);
            let j2 = dot(d2, n[1]);
            let d1 = dv(vfs[0], f0[0]);
            let j1 = (d1[0] * n[0][0] + d1[1] * n[0][1]) / r2s[0];
            let w1 = j1 * n[0][2] - d1[2];
            assert!(j1 > 0.1 && j2 > 0.01 && w1 > 0.1, "{what}: J₁ = {j1}, J₂ = {j2}, W₁ = {w1}");
            assert!(close(d2, [j2 * n[1][0], j2 * n[1][1], j2 * n[1][2]]), "{what}: F₂ takes {d2:?}");
            assert!(close(d1, [j1 * n[0][0], j1 * n[0][1], d1[2]]), "{what}: F₁ takes {d1:?}");
            let want_r = [r0[0] - j1 * n[0][0] - j2 * n[1][0], r0[1] - j1 * n[0][1] - j2 * n[1][1], r0[2]];
            assert!(close(vr1, want_r), "{what}: R {vr1:?} against {want_r:?}");
        }
        for c in 0..2 {
            assert!((vfs[0][c] + vfs[1][c] + vr1[c] - v1[c] - v2[c] - vr[c]).abs() < TIGHT, "momentum along {c}");
        }
        assert_eq!(vr1[2], vr[2], "R's wall takes the vertical parts");
        // energy: the velocities are the contact's own (F₁'s z′ = 0, F₂'s normal speed 0)
        let (e0, e1) = (energy_before(&[v1, v2], vr), energy_before(&[vfs0[0], vfs0[1]], vr0));
        let e2 = energy_of_contact(2, &rho, &drho, &vfs, vr1);
        assert!((e2 - energy_before(&vfs[..2], vr1)).abs() < TIGHT, "{e2} against the velocities'");
        assert!(e1 <= e0 + TIGHT && e2 < e1, "energy {e0} → {e1} → {e2}");
        // the contact starts: its track leaves F₁ on R off the lid rather than ending there
        let (nodes, end) = track(&sys.solver, PhaseTime::ZERO, 2, rho, drho, Side::Bottom, sys.d(), 1e-3, 0.05);
        assert!(nodes.len() > 1 && end == LeanEnd::Renew, "{} nodes, {end:?}", nodes.len());
        assert!(nodes[0].n[..2].iter().all(|&n| n > 0.0), "N = {:?}", nodes[0].n);
        let started = sys.start_lean(&[id[2], id[1]], id[0], Side::Bottom, PhaseTime::ZERO, false, NONE);
        assert_eq!(started, Leaning::Started);
        let l = sys.leans.iter().flatten().next().expect("the contact");
        assert_eq!((l.leaners(), l.nodes.len() > 1), (&[id[2] as u32, id[1] as u32][..], true));
    }

    /// F₁ on the lid sliding into it as above, F₂ on the same side of R with ρ₁·ρ₂ = 0.12 > 0:
    /// F₁'s stop pushes R away from F₂, whose contact would have to pull. It takes no impulse
    /// (the active set drops it): F₂ keeps the series' state, separates from R and does not lean;
    /// F₁ is stopped as if alone on R after the series. `start_lean` leaves F₂ out (with its
    /// state from before) and F₁ leans alone.
    #[test]
    fn a_grain_that_the_stops_recoil_pulls_off_the_rider_does_not_lean() {
        let zr2 = (1.0f64 - 0.85).sqrt();
        let (rr, r1, r2) = ([5.0, 5.0, -0.4], [5.6, 5.0, 0.4], [5.2, 4.1, -0.4 + zr2]);
        let (vr, v1, v2) = ([0.0; 3], [-1.0, 0.0, 0.0], [0.1, 0.2, -0.1]);
        let (mut sys, id) = shallow(&[rr, r1, r2], &[vr, v1, v2]);
        let n = [unit(rr, r1), unit(rr, r2)];
        let g12 = n[0][0] * n[1][0] + n[0][1] * n[1][1];
        let (vfs0, vr0, jj) = series_end2(n, [v1, v2], vr);
        let rd0 = n[0][0] * (vfs0[0][0] - vr0[0]) + n[0][1] * (vfs0[0][1] - vr0[1]);
        assert!(rd0 < -0.1 && (g12 - 0.12).abs() < TIGHT && jj[1] > 0.0, "{rd0}, ρ₁·ρ₂ = {g12}, J = {jj:?}");
        let (rho, drho, vfs, vr1, _, off) = sys.lean_velocities(&[id[1], id[2]], id[0], Side::Bottom).unwrap();
        assert_eq!(off[..2], [false, true], "F₂ does not lean");
        // F₂: the series' state, now separating from R
        assert!(close(vfs[1], vfs0[1]), "F₂ {:?} against {:?}", vfs[1], vfs0[1]);
        let wn = dot([vfs[1][0] - vr1[0], vfs[1][1] - vr1[1], vfs[1][2] - vr1[2]], n[1]);
        assert!(wn > 0.01, "F₂'s normal relative speed {wn}");
        // F₁: the one-grain stop on top of the series, along its wall
        let j = -rd0 / (2.0 * 0.36);
        let want_f = [vfs0[0][0] + j * n[0][0], vfs0[0][1] + j * n[0][1], vr0[2]];
        let want_r = [vr0[0] - j * n[0][0], vr0[1] - j * n[0][1], vr0[2]];
        assert!(j > 0.1 && close(vfs[0], want_f) && close(vr1, want_r), "F₁ {:?}, R {vr1:?}", vfs[0]);
        let rd1 = rho[0][0] * drho[0][0] + rho[0][1] * drho[0][1];
        assert!(rd1.abs() < TIGHT, "ρ₁·ρ₁′ = {rd1}");
        for c in 0..2 {
            assert!((vfs[0][c] + vfs[1][c] + vr1[c] - v1[c] - v2[c] - vr[c]).abs() < TIGHT, "momentum along {c}");
        }
        let e2 = energy_before(&vfs[..2], vr1);
        assert!(e2 < energy_before(&[vfs0[0], vfs0[1]], vr0), "energy {e2}");
        // the contact: F₁ alone (F₂, not the grain that has just met R, is left out)
        let started = sys.start_lean(&[id[2], id[1]], id[0], Side::Bottom, PhaseTime::ZERO, false, NONE);
        assert_eq!(started, Leaning::Started);
        let l = sys.leans.iter().flatten().next().expect("the contact");
        assert_eq!(l.leaners(), &[id[1] as u32][..]);
        assert_eq!((sys.grains[id[2]].v, sys.grains[id[2]].mode), (v2, Mode::Free), "F₂ as it was");
    }

    /// A contact network: R on the floor with F₁ and F₂ resting on it from the lid, on either
    /// side (ρ = ±0.6 along x), and a third grain X on the floor beside F₂, which F₂, sliding
    /// off R, presses at once. `start_lean` for F₁ takes in F₂ (it touches R at zero normal
    /// speed), finds F₂ pressed into X outside the contact and gives it up (`Network`). Every
    /// member then moves on its own: none keeps the end of the track as its wall event, and
    /// each has its events predicted as a free grain (F₁, F₂) or a rider (R). F₂, which the
    /// caller does not see, kept the track's end and was later taken for a leaning grain at
    /// that end (a panic in a dense driven layer at `press_speed = 0`).
    #[test]
    fn a_contact_given_up_for_a_network_leaves_no_grain_on_its_track() {
        let (rr, r1, r2, rx) = ([5.0, 5.0, -0.4], [5.6, 5.0, 0.4], [4.4, 5.0, 0.4], [3.8, 5.0, -0.4]);
        let (mut sys, id) = shallow(&[rr, r1, r2, rx], &[[0.0; 3]; 4]);
        let (r, f1, f2, x) = (id[0], id[1], id[2], id[3]);
        // R and X ride the floor
        for g in [r, x] {
            sys.ride_wall(g, Side::Bottom, PhaseTime::ZERO);
        }
        for g in [r, x] {
            sys.predict(g, PhaseTime::ZERO, Scan::All, NONE);
        }
        let started = sys.start_lean(&[f1], r, Side::Bottom, PhaseTime::ZERO, false, NONE);
        assert_eq!(started, Leaning::Network);
        assert_eq!(sys.n_lean, 0);
        assert_eq!(sys.grains[r].mode, Mode::Ride(Side::Bottom));
        for g in [f1, f2] {
            assert_eq!(sys.grains[g].mode, Mode::Free, "grain {g}");
        }
        for g in [r, f1, f2, x] {
            assert_ne!(sys.preds[g].wall_kind, WallKind::LeanEnd, "grain {g} keeps the track's end");
        }
        // the free members are timed as free grains (their flights computed or bounded)
        for g in [f1, f2] {
            let k = sys.preds[g].wall_kind;
            assert!(matches!(k, WallKind::Impact(_) | WallKind::Horizon | WallKind::Pending), "grain {g}: {k:?}");
        }
        // and the scene runs on, no grain ever holding a track's end without its contact
        let on_track = |sys: &System<SineSolver>, g: usize| matches!(sys.grains[g].mode, Mode::Lean(_));
        let mut taken = 0;
        let end = PhaseTime::from_time(2.0, sys.period());
        while taken < 10_000 && sys.run_until(end, 1) == 1 {
            taken += 1;
            for g in 0..sys.n() {
                assert!(sys.preds[g].wall_kind != WallKind::LeanEnd || on_track(&sys, g), "grain {g} at event {taken}");
            }
        }
        assert!(taken > 10, "{taken} events");
    }

    /// A grain beside a floor rider at the rider's own height (1.5·10⁻⁸σ above it, on the
    /// floor), touching it at zero normal speed, does not lean on it: its height on a track,
    /// √(1 − |ρ|²), would be all round-off. It stays free when another grain starts leaning on
    /// the rider (it used to join them, and a third grain later found it 10⁻⁶σ inside): R,
    /// pushed into it, presses it, a contact network. On its own it starts no contact, nor
    /// 5·10⁻⁵σ above the rider's level. A grain 10⁻³σ above it still leans with the other.
    #[test]
    fn a_grain_beside_its_rider_at_the_riders_height_does_not_lean() {
        let side = |z: f64| [5.0, 5.0 + (1.0 - z * z).sqrt(), -0.4 + z];
        let setup = |z: f64| {
            // F₁ leans on R from the side away from the other grain, so R's recoil presses R
            // into it
            let (rr, f1) = ([5.0, 5.0, -0.4], [5.0, 4.4, 0.4]);
            // the grain beside R falls onto the floor (its normal speed on R, nearly horizontal,
            // below `LEAN_SPEED`)
            let vz = if z < 1e-6 { -0.05 } else { 0.0 };
            let (mut sys, id) = shallow(&[rr, f1, side(z)], &[[0.0; 3], [0.0; 3], [0.0, 0.0, vz]]);
            assert_eq!(sys.grains[id[2]].mode, Mode::Free);
            sys.ride_wall(id[0], Side::Bottom, PhaseTime::ZERO);
            sys.predict(id[0], PhaseTime::ZERO, Scan::All, NONE);
            (sys, id)
        };
        let (mut sys, id) = setup(1.5e-8);
        let (r, f1, f2) = (id[0], id[1], id[2]);
        // R, pushed by F₁, presses the grain beside it at once: a contact network, which takes
        // the valve's kick, with every grain free
        assert_eq!(sys.start_lean(&[f1], r, Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Network);
        assert_eq!(sys.n_lean, 0);
        assert_eq!(sys.grains[f2].mode, Mode::Free);
        let (mut sys, _) = setup(1.5e-8);
        assert_eq!(sys.start_lean(&[f2], r, Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Declined);
        // nor at 5·10⁻⁵σ, where its height on a track would carry 2·10⁻¹²σ of round-off
        let (mut sys, _) = setup(5e-5);
        assert_eq!(sys.start_lean(&[f2], r, Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Declined);
        // well above the rider's level it joins
        let (mut sys, _) = setup(1e-3);
        assert_eq!(sys.start_lean(&[f1], r, Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Started);
        let Mode::Lean(k) = sys.grains[r].mode else { panic!("R leans") };
        assert_eq!(sys.leans[k as usize].as_ref().unwrap().leaners().len(), 2);
    }

    /// Where a track runs out, the contact goes on from the track's own end: the new track
    /// starts at the old one's last node, bit for bit, so no grain moves (started afresh from
    /// the grains' positions, a leaning grain was put back on R's surface, a round-off move of
    /// its height of order ε/z at every renewal); and through the renewals of a long slide the
    /// grain lets go at the closed-form angle (57.5596° from 40°, static field).
    #[test]
    fn a_renewed_track_goes_on_from_the_old_ones_end() {
        let th0 = 40f64.to_radians();
        let (r0, f0) = ([5.0, 5.0, -0.4], [5.0 + th0.sin(), 5.0, -0.4 + th0.cos()]);
        let (mut sys, id) = shallow(&[r0, f0], &[[0.0; 3], [0.0; 3]]);
        let (r, f) = (id[0], id[1]);
        sys.ride_wall(r, Side::Bottom, PhaseTime::ZERO);
        sys.predict(r, PhaseTime::ZERO, Scan::All, NONE);
        assert_eq!(sys.start_lean(&[f], r, Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Started);
        let Mode::Lean(k) = sys.grains[f].mode else { panic!("F leans") };
        let mut renewals = 0;
        let th = loop {
            let l = sys.leans[k as usize].as_ref().expect("the contact holds");
            let (end, last, te) = (l.end, *l.nodes.last().unwrap(), sys.preds[f].wall_t);
            let before: Vec<_> = [f, r].iter().map(|&g| sys.pos_at(g, te)).collect();
            while sys.now != te
                || sys.grains[f].mode == Mode::Lean(k) && sys.leans[k as usize].as_ref().unwrap().st.t0 != te
            {
                assert!(sys.step(PhaseTime { n: 10, tau: 0.0 }), "the track's end is an event");
                if !matches!(sys.grains[f].mode, Mode::Lean(_)) {
                    break;
                }
            }
            if end != LeanEnd::Renew {
                assert_eq!(end, LeanEnd::LetGo(0));
                break rel(1, last.rho, last.drho, 1.0, -1.0).z[0].acos();
            }
            renewals += 1;
            let l = sys.leans[k as usize].as_ref().expect("renewed in its slot");
            assert_eq!((l.st.t0, l.nodes[0].rho, l.nodes[0].drho), (te, last.rho, last.drho));
            let after: Vec<_> = [f, r].iter().map(|&g| sys.pos_at(g, te)).collect();
            for (a, b) in before.iter().zip(&after) {
                for x in 0..3 {
                    assert!((a.0[x] - b.0[x]).abs() <= 1e-15 && (a.1[x] - b.1[x]).abs() <= 1e-15, "{a:?} {b:?}");
                }
            }
        };
        assert!(renewals >= 10, "{renewals} renewals");
        assert!((th.to_degrees() - 57.5595949).abs() < 1e-6, "let go at {}°", th.to_degrees());
    }

    /// A track's cached relative state is the one it would compute afresh, whatever was asked
    /// before, and the cache is no part of a track's value.
    #[test]
    fn a_tracks_cached_state_is_its_computed_state() {
        let (mut sys, id) = shallow(&[[5.0, 5.0, -0.4], [5.0, 4.4, 0.4]], &[[0.0; 3], [0.0, 0.1, 0.0]]);
        sys.ride_wall(id[0], Side::Bottom, PhaseTime::ZERO);
        sys.predict(id[0], PhaseTime::ZERO, Scan::All, NONE);
        assert_eq!(sys.start_lean(&[id[1]], id[0], Side::Bottom, PhaseTime::ZERO, false, NONE), Leaning::Started);
        let l = sys.leans.iter().flatten().next().unwrap();
        let (a, b) = (0.3 * l.len(), 0.7 * l.len());
        for s in [a, a, b, a, b, b] {
            assert_eq!(l.place_at(&sys.solver, s), l.place_uncached(&sys.solver, s), "s = {s}");
        }
        let copy = l.clone();
        assert!(copy.memo.0.get().is_none() && l.memo.0.get().is_some());
        assert_eq!(&copy, l);
    }

    /// A floor rider between two others, touching both (a row along x sliding at 0.3 √(gσ)) and
    /// moving towards one faster by an ulp of its velocity: at rest against them. Under the TC model
    /// riding pairs are elastic, and a rider so placed (there a floor rider between two lid
    /// riders) met its two neighbours in turn at one instant for ever (a stall in a dense
    /// driven layer at `tc = 1e-5`). They are not met now, and the run goes on; a real
    /// approach is met.
    #[test]
    fn riders_at_rest_against_each_other_are_not_met_for_ever() {
        let (ra, rb, rc) = ([5.0, 5.0, -0.4], [4.0, 5.0, -0.4], [6.0, 5.0, -0.4]);
        // the row slides along x at 0.3 √(gσ); the middle grain faster by u
        let run = |u: f64| {
            let v = [0.3, 0.2, 0.0];
            let (mut sys, id) = shallow(&[ra, rb, rc], &[[v[0] + u, v[1], 0.0], v, v]);
            for &g in &id {
                sys.ride_wall(g, Side::Bottom, PhaseTime::ZERO);
            }
            for &g in &id {
                sys.predict(g, PhaseTime::ZERO, Scan::All, NONE);
            }
            let end = PhaseTime::from_time(1.0, sys.period());
            let res = sys.run_checked(end, 2_000_000);
            (res.is_ok(), sys.counts)
        };
        // faster by one ulp of 0.3, 5.6·10⁻¹⁷: round-off
        let ulp = f64::from_bits(0.3f64.to_bits() + 1) - 0.3;
        let (ok, c) = run(ulp);
        assert!(ok && c.pair_riding == 0, "{c:?}");
        // an approach well above round-off is a riding pair collision
        let (ok, c) = run(1e-3);
        assert!(ok && c.pair_riding > 0, "{c:?}");
    }

    /// The grain that has just let go of R (`exclude`) is not joined back into the contact that
    /// goes on without it: at a let-go its normal force has just crossed zero, and taken back on
    /// the round-off of that crossing it let go again at the same instant, for ever (a run at
    /// `press_speed = 0`, parabolic β = 0.93, stalled so at t = 350.9 T with two grains on one
    /// floor rider). Both F₁ and F₂ rest touching a floor rider, pressed in by gravity: without
    /// `exclude` both lean on it, with F₁ excluded only F₂ does and F₁ stays free.
    #[test]
    fn the_grain_that_let_go_is_not_joined_back_at_once() {
        let (th1, th2) = (50f64.to_radians(), 20f64.to_radians());
        let r0 = [5.0, 5.0, -0.4];
        let f1 = [5.0 + th1.sin(), 5.0, -0.4 + th1.cos()];
        let f2 = [5.0 - th2.sin(), 5.0, -0.4 + th2.cos()];
        for exclude in [false, true] {
            let (mut sys, id) = shallow(&[r0, f1, f2], &[[0.0; 3]; 3]);
            let (r, f1, f2) = (id[0], id[1], id[2]);
            sys.ride_wall(r, Side::Bottom, PhaseTime::ZERO);
            sys.predict(r, PhaseTime::ZERO, Scan::All, NONE);
            let ex = if exclude { f1 as u32 } else { NONE };
            assert_eq!(sys.start_lean(&[f2], r, Side::Bottom, PhaseTime::ZERO, true, ex), Leaning::Started);
            let Mode::Lean(k) = sys.grains[f2].mode else { panic!("F₂ leans") };
            let leaners = sys.leans[k as usize].as_ref().unwrap().leaners().to_vec();
            if exclude {
                assert_eq!((leaners, sys.grains[f1].mode), (vec![f2 as u32], Mode::Free));
            } else {
                assert_eq!(leaners, vec![f1 as u32, f2 as u32]);
            }
        }
    }
}
