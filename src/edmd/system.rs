//! The event loop: grains with particle-local times, one queued event per grain, stale events
//! dropped by per-grain stamps. Generic over the wall solver (dispatched once by the caller).
use super::cells::{Cells, NONE};
use super::predict::{free_riding, linear, linear_or_inf, piece_accel_bounds, Search};
use super::queue::{EventQueue, Key};
use super::state::{Grain, Mode, Next, Pred, WallKind, NEVER};
use crate::impact::{Flight, PhaseCache, Solver, VState};
use crate::kernel::{collide_pair, collide_wall, wall_rebound_1d, Material, Tangential, V3};
use crate::map::plan_stick;
use crate::time::PhaseTime;
use crate::wall::Side;

/// Constants of a run, in internal units (σ, m, √(σ/g)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    pub lx: f64,
    pub ly: f64,
    /// gravity (units of g)
    pub g: f64,
    /// half-gap of a centre, (h − 1)/2
    pub d: f64,
    /// wall period T (∞ for the sawtooth)
    pub period: f64,
    /// search window of a wall flight: T, or 1 without period (as `map::Bouncer`)
    pub horizon: f64,
    /// TC-model duration (internal units)
    pub tc: f64,
    /// chattering window in periods (as `map::Bouncer::chatter_window`)
    pub chatter_window: f64,
    /// pressed-contact valve: a free grain meeting a riding one slower than this leaves it at
    /// this normal speed (√(gσ)); 0 disables
    pub press_speed: f64,
    /// wall settling: a grain with a pair contact since its last wall impact that meets a wall
    /// pushing it slower than this (√(gσ)) stops on it and rides; 0 disables
    pub settle_speed: f64,
    pub gg: Material,
    pub gw: Material,
}

/// Event and collision counters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    /// every event taken from the queue, including cell crossings, re-checks and stale ones
    pub events: u64,
    pub pair: u64,
    pub pair_stick: u64,
    pub pair_slide: u64,
    /// pair collisions made elastic by the TC model
    pub pair_tc: u64,
    /// collisions of two riding grains (in the plane; both keep riding)
    pub pair_riding: u64,
    /// predicted contacts found not approaching (no impulse)
    pub pair_graze: u64,
    /// slow free–riding contacts resolved by the pressed-contact valve
    pub pair_pressed: u64,
    pub wall_bottom: u64,
    pub wall_top: u64,
    pub wall_stick: u64,
    pub wall_slide: u64,
    /// chatter series replaced by riding
    pub ride: u64,
    /// wall impacts made plastic by the settling rule (the grain rides from there)
    pub wall_settle: u64,
    /// free grains on a wall pressed into it by a riding grain (they ride it, wedged)
    pub wedge: u64,
    pub release: u64,
    pub cross: u64,
    pub horizon: u64,
    pub stale: u64,
    pub recheck: u64,
    /// largest overlap 1 − |r_ij| met at a pair collision (σ)
    pub max_overlap: f64,
}

/// One wall impact, for comparison with the single-grain map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    pub grain: u32,
    pub side: Side,
    pub t: PhaseTime,
    pub u_in: f64,
    pub u_out: f64,
}

#[derive(Debug, Clone)]
pub struct System<S: Solver> {
    pub solver: S,
    pub cfg: Config,
    pub grains: Vec<Grain>,
    pub preds: Vec<Pred>,
    pub cells: Cells,
    pub queue: EventQueue,
    /// time of the last event taken
    pub now: PhaseTime,
    pub counts: Counts,
    /// bounds on |g + Aα″| per solver piece (free–riding searches)
    m_z: Vec<f64>,
    /// wall impacts are appended here when set
    pub wall_log: Option<Vec<WallHit>>,
    /// `Solver::accel_bound` (bounds of deferred flights)
    accel_bound: f64,
    /// the wall period, 0 without one (time differences in pair scans)
    period_or_0: f64,
    /// scratch space of `predict`
    batch: Batch,
    /// number of grains riding a wall (0: every pair is on the fast path)
    n_riding: usize,
    /// `grains[k].mode == Mode::Free`, densely (read for every candidate of a pair scan)
    free: Vec<bool>,
}

/// What the wall settling rule makes of a slow wall impact (`System::settles`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Settle {
    /// an ordinary rebound
    No,
    /// plastic; the grain rides its wall, which pushes it
    Ride,
    /// plastic; the grain rides its wall, held there by a riding grain on the other wall
    Wedge,
}

/// Which cells to scan when predicting a grain's pair events.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scan {
    All,
    /// only the column/row entered by a crossing along `axis` in direction `dir`
    Edge(u8, i8),
}

#[inline(always)]
fn earlier(a: PhaseTime, b: PhaseTime) -> bool {
    a.n < b.n || (a.n == b.n && a.tau < b.tau)
}

#[inline(always)]
fn after(t: PhaseTime, dt: f64, period: f64) -> PhaseTime {
    let mut r = t;
    r.advance(dt, period);
    r
}

/// Lanes of a [`Batch`].
const LANES: usize = 16;

/// Free candidates of a pair scan, gathered lane by lane so that their contact times are
/// evaluated in one loop the compiler vectorises; `slow` keeps the candidates riding a wall.
#[derive(Debug, Clone)]
struct Batch {
    m: usize,
    j: [u32; LANES],
    /// `now.n` − the candidate's own `t.n`
    dn: [f64; LANES],
    tau: [f64; LANES],
    r: [[f64; LANES]; 3],
    v: [[f64; LANES]; 3],
    shift: [[f64; LANES]; 2],
    slow: Vec<(u32, [f64; 2])>,
}

impl Default for Batch {
    fn default() -> Self {
        Batch {
            m: 0,
            j: [0; LANES],
            dn: [0.0; LANES],
            tau: [0.0; LANES],
            r: [[0.0; LANES]; 3],
            v: [[0.0; LANES]; 3],
            shift: [[0.0; LANES]; 2],
            slow: Vec::new(),
        }
    }
}

/// The scanning grain of a pair scan: centre and velocity at `now`, gravity, the period (0
/// without one), and the partner it just left.
struct Probe {
    ri: [f64; 3],
    vi: [f64; 3],
    now_tau: f64,
    g: f64,
    pz: f64,
    exclude: u32,
}

impl Batch {
    /// Contact delays of the gathered free candidates (both on parabolas with the same gravity:
    /// the separation is linear), folded into the earliest (delay, partner); empties the batch.
    // lane k of several parallel arrays: an index loop is the form that vectorises
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn flush(&mut self, p: &Probe, best: &mut (f64, u32)) {
        let m = self.m.min(LANES);
        let mut s = [0.0f64; LANES];
        for k in 0..m {
            // `now.since(&t_j, period)`: with no period both n are 0 and the first term is 0
            let sj = self.dn[k] * p.pz + (p.now_tau - self.tau[k]);
            let xj = self.r[0][k] + self.v[0][k] * sj + self.shift[0][k];
            let yj = self.r[1][k] + self.v[1][k] * sj + self.shift[1][k];
            let zj = self.r[2][k] + sj * (self.v[2][k] - 0.5 * p.g * sj);
            let dr = [p.ri[0] - xj, p.ri[1] - yj, p.ri[2] - zj];
            let dv = [p.vi[0] - self.v[0][k], p.vi[1] - self.v[1][k], p.vi[2] - (self.v[2][k] - p.g * sj)];
            s[k] = linear_or_inf(dr, dv);
        }
        for k in 0..m {
            let j = self.j[k];
            // a zero-time re-collision with the partner just left is round-off
            let sk = if j == p.exclude && s[k] == 0.0 { f64::INFINITY } else { s[k] };
            if sk < best.0 || (sk == best.0 && j < best.1 && sk < f64::INFINITY) {
                *best = (sk, j);
            }
        }
        self.m = 0;
    }
}

impl<S: Solver> System<S> {
    /// A system of grains at time 0 from lab positions (x ∈ [0, lx), y ∈ [0, ly), z),
    /// velocities and spins; builds cells, predictions and the queue.
    pub fn new(solver: S, cfg: Config, r: &[[f64; 3]], v: &[[f64; 3]], w: &[[f64; 3]]) -> Self {
        let n = r.len();
        let cells = Cells::new(cfg.lx, cfg.ly, n);
        let t0 = PhaseTime::ZERO;
        let mut grains = Vec::with_capacity(n);
        let mut preds = Vec::with_capacity(n);
        for k in 0..n {
            let (cx, cy) = cells.coords_of(r[k][0], r[k][1]);
            grains.push(Grain {
                t: t0,
                r: r[k],
                v: v[k],
                w: w[k],
                cell: [cx, cy],
                mode: Mode::Free,
                contact: false,
                pressed: false,
                stamp: 0,
                last_pair: PhaseTime { n: i64::MIN / 2, tau: 0.0 },
            });
            let vs = solver.state_at(t0, r[k][2], v[k][2]);
            preds.push(Pred {
                vs,
                wall_t: NEVER,
                wall_kind: WallKind::Never,
                wall_state: vs,
                phase: PhaseCache::default(),
                pair_t: NEVER,
                partner: NONE,
                partner_stamp: 0,
                cross_t: NEVER,
                cross: (0, 1),
                next: Next::Wall,
            });
        }
        let m_z = piece_accel_bounds(&solver);
        let accel_bound = solver.accel_bound();
        let mut sys = System {
            solver,
            cfg,
            grains,
            preds,
            cells,
            queue: EventQueue::new(n, cfg.period),
            now: t0,
            counts: Counts::default(),
            m_z,
            wall_log: None,
            accel_bound,
            period_or_0: if cfg.period.is_finite() { cfg.period } else { 0.0 },
            batch: Batch::default(),
            n_riding: 0,
            free: vec![true; n],
        };
        sys.rebuild();
        sys.reorder();
        sys
    }

    /// Cell lists from scratch, from the grains' cells (in grain order).
    fn fill_cells(&mut self) {
        let n = self.grains.len();
        self.cells = Cells::new(self.cfg.lx, self.cfg.ly, n);
        for i in 0..n {
            let [cx, cy] = self.grains[i].cell;
            let c = self.cells.index(cx, cy);
            self.cells.insert(i as u32, c);
        }
    }

    /// Rebuild the cell lists from the grains' cells and every prediction from the grains'
    /// states (deterministic: the result does not depend on the history of the lists).
    pub fn rebuild(&mut self) {
        let n = self.grains.len();
        self.fill_cells();
        for i in 0..n {
            if self.grains[i].mode == Mode::Free {
                self.compute_wall(i);
            }
        }
        let now = self.now;
        for i in 0..n {
            self.predict(i, now, Scan::All, NONE);
        }
    }

    /// Relabel the grains in spatial order (8 × 8 tiles of cells, row-major inside), so that
    /// neighbours sit close in memory; partners in pending events are relabelled too. The
    /// dynamics is unchanged except for the index order that breaks exact ties.
    pub fn reorder(&mut self) {
        let n = self.grains.len();
        let nx = self.cells.nx as u64;
        let tiles_x = nx.div_ceil(8);
        let key = |g: &Grain| {
            let (cx, cy) = (g.cell[0] as u64, g.cell[1] as u64);
            (((cy >> 3) * tiles_x + (cx >> 3)) << 6) | ((cy & 7) << 3) | (cx & 7)
        };
        let mut perm: Vec<u32> = (0..n as u32).collect();
        perm.sort_by_key(|&k| (key(&self.grains[k as usize]), k));
        let mut inv = vec![0u32; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old as usize] = new as u32;
        }
        self.grains = perm.iter().map(|&o| self.grains[o as usize]).collect();
        self.preds = perm
            .iter()
            .map(|&o| {
                let mut p = self.preds[o as usize];
                if p.partner != NONE {
                    p.partner = inv[p.partner as usize];
                }
                p
            })
            .collect();
        self.rebuild_queue_from_preds();
    }

    /// Rebuild the queue only, from the stored predictions (after loading a checkpoint).
    pub fn rebuild_queue_from_preds(&mut self) {
        self.recount();
        let n = self.grains.len();
        self.fill_cells();
        self.queue = EventQueue::new(n, self.cfg.period);
        for i in 0..n {
            let p = &self.preds[i];
            let t = match p.next {
                Next::Wall => p.wall_t,
                Next::Pair => p.pair_t,
                Next::Cross(..) => p.cross_t,
            };
            self.queue.update(i as u32, Key::of(t));
        }
    }

    pub fn n(&self) -> usize {
        self.grains.len()
    }

    /// Centre (x, y in the cell frame, z lab) and velocity of grain `i` at time `t` ≥ its own.
    #[inline(always)]
    pub fn pos_at(&self, i: usize, t: PhaseTime) -> ([f64; 3], [f64; 3]) {
        let gr = &self.grains[i];
        let s = t.since(&gr.t, self.cfg.period);
        let x = gr.r[0] + gr.v[0] * s;
        let y = gr.r[1] + gr.v[1] * s;
        let (z, vz) = match gr.mode {
            Mode::Free => {
                let g = self.cfg.g;
                (gr.r[2] + s * (gr.v[2] - 0.5 * g * s), gr.v[2] - g * s)
            }
            Mode::Ride(side) => (self.side_y(side) + self.solver.wall_offset(t.tau), self.solver.wall_velocity(t.tau)),
        };
        ([x, y, z], [gr.v[0], gr.v[1], vz])
    }

    #[inline(always)]
    fn side_y(&self, side: Side) -> f64 {
        -side.normal() * self.cfg.d
    }

    fn set_mode(&mut self, i: usize, m: Mode) {
        let was = self.grains[i].mode != Mode::Free;
        let now = m != Mode::Free;
        self.n_riding = self.n_riding + now as usize - was as usize;
        self.grains[i].mode = m;
        self.free[i] = !now;
    }

    /// Recount the riding grains (after loading a state).
    pub fn recount(&mut self) {
        self.free = self.grains.iter().map(|g| g.mode == Mode::Free).collect();
        self.n_riding = self.free.iter().filter(|&&f| !f).count();
    }

    /// Move grain `i`'s own time to `t`.
    fn sync(&mut self, i: usize, t: PhaseTime) {
        let (r, v) = self.pos_at(i, t);
        let gr = &mut self.grains[i];
        gr.r = r;
        gr.v = v;
        gr.t = t;
    }

    /// Predict the next wall event of a free grain from its vertical state.
    fn compute_wall(&mut self, i: usize) {
        let p = &mut self.preds[i];
        let mut st = p.vs;
        let kind = match self.solver.flight_cached(&mut st, self.cfg.horizon, &mut p.phase) {
            Flight::Impact { side, .. } => WallKind::Impact(side),
            Flight::Horizon => WallKind::Horizon,
        };
        p.wall_t = st.t;
        p.wall_kind = kind;
        p.wall_state = st;
    }

    /// [`Self::compute_wall`] later: store only a lower bound on the flight's end (`Pending`);
    /// `predict` runs the flight (the same call from the same state) once the bound is not
    /// later than the grain's other events. Most grains meet another before a wall, and their
    /// flight is never computed.
    fn defer_wall(&mut self, i: usize) {
        if !(self.accel_bound > 0.0) {
            self.compute_wall(i);
            return;
        }
        let (m2, inv_m) = (2.0 * self.accel_bound, 1.0 / self.accel_bound);
        let (d, horizon, period) = (self.cfg.d, self.cfg.horizon, self.cfg.period);
        let p = &mut self.preds[i];
        let vs = p.vs;
        // a gap g ≥ 0 to a wall with g′ = ±u and |g″| ≤ m stays above g + g′s − ms²/2
        let first = |g: f64, gp: f64| (gp + (gp * gp + m2 * g.max(0.0)).sqrt()) * inv_m;
        let s = first(vs.y + d, vs.u).min(first(d - vs.y, -vs.u)).min(horizon);
        // shrunk against round-off in the bound and in the solver's roots
        let s = s * (1.0 - 1e-9) - 1e-12;
        if !(s > 0.0) {
            self.compute_wall(i);
            return;
        }
        p.wall_t = after(vs.t, s, period);
        p.wall_kind = WallKind::Pending;
    }

    /// End of grain `i`'s flight (a pending one is computed, without storing it).
    fn wall_end(&self, i: usize) -> PhaseTime {
        let p = &self.preds[i];
        if p.wall_kind != WallKind::Pending {
            return p.wall_t;
        }
        let (mut st, mut phase) = (p.vs, p.phase);
        self.solver.flight_cached(&mut st, self.cfg.horizon, &mut phase);
        st.t
    }

    /// Recompute grain `i`'s pair and crossing predictions and its queue entry. `exclude`: a
    /// partner it just collided with (a zero-time re-collision with it is round-off).
    fn predict(&mut self, i: usize, now: PhaseTime, scan: Scan, exclude: u32) {
        let [cx, cy] = self.grains[i].cell;
        // the cells to scan with the shift of their periodic image, columns then rows
        let wrap = |c: u32, d: i8, n: usize, l: f64| -> (u32, f64) {
            let u = c as i64 + d as i64;
            if u < 0 {
                ((u + n as i64) as u32, -l)
            } else if u >= n as i64 {
                ((u - n as i64) as u32, l)
            } else {
                (u as u32, 0.0)
            }
        };
        let (nx, ny) = (self.cells.nx, self.cells.ny);
        let (dxs, dys): (&[i8], &[i8]) = match scan {
            Scan::All => (&[-1, 0, 1], &[-1, 0, 1]),
            Scan::Edge(0, dir) => (if dir > 0 { &[1] } else { &[-1] }, &[-1, 0, 1]),
            Scan::Edge(_, dir) => (&[-1, 0, 1], if dir > 0 { &[1] } else { &[-1] }),
        };
        // candidates are compared as delays s from `now` (one conversion at the end)
        let (best_s, best_j) = (f64::INFINITY, NONE);
        let (ri, vi) = self.pos_at(i, now);
        let i_free = self.grains[i].mode == Mode::Free;
        let all_free = i_free && self.n_riding == 0;
        let (grains, free, next) = (&self.grains[..], &self.free[..], self.cells.links());
        let probe = Probe { ri, vi, now_tau: now.tau, g: self.cfg.g, pz: self.period_or_0, exclude };
        let mut best = (best_s, best_j);
        let batch = &mut self.batch;
        let mut cols = [(0u32, 0.0f64); 3];
        for (col, &dx) in cols.iter_mut().zip(dxs) {
            *col = wrap(cx, dx, nx, self.cfg.lx);
        }
        for &dy in dys {
            let (uy, sy) = wrap(cy, dy, ny, self.cfg.ly);
            for &(ux, sx) in &cols[..dxs.len()] {
                let mut j = self.cells.head(self.cells.index(ux, uy));
                while j != NONE {
                    let ju = j as usize;
                    if ju != i {
                        if all_free || (i_free && free[ju]) {
                            let gj = &grains[ju];
                            let k = batch.m;
                            batch.j[k] = j;
                            batch.dn[k] = (now.n - gj.t.n) as f64;
                            batch.tau[k] = gj.t.tau;
                            for a in 0..3 {
                                batch.r[a][k] = gj.r[a];
                                batch.v[a][k] = gj.v[a];
                            }
                            batch.shift[0][k] = sx;
                            batch.shift[1][k] = sy;
                            batch.m = k + 1;
                            if batch.m == LANES {
                                batch.flush(&probe, &mut best);
                            }
                        } else {
                            batch.slow.push((j, [sx, sy]));
                        }
                    }
                    j = next[ju];
                }
            }
        }
        batch.flush(&probe, &mut best);
        for k in 0..self.batch.slow.len() {
            let (j, shift) = self.batch.slow[k];
            let (s, jj) = match self.pair_time(i, j as usize, ri, vi, shift, now, j == exclude) {
                // a re-check of an undecided search is a partner-less pair event
                Some((s, recheck)) => (s, if recheck { NONE } else { j }),
                None => (f64::INFINITY, j),
            };
            if s < best.0 || (s == best.0 && jj < best.1 && s < f64::INFINITY) {
                best = (s, jj);
            }
        }
        self.batch.slow.clear();
        let (best_s, mut best_j) = best;
        let mut best_t = if best_s.is_finite() { after(now, best_s, self.cfg.period) } else { NEVER };
        if let Scan::Edge(..) = scan {
            // the pair event predicted before the crossing stays if it is still first
            let (old_t, old_j) = (self.preds[i].pair_t, self.preds[i].partner);
            if earlier(old_t, best_t) || (old_t == best_t && old_j < best_j) {
                best_t = old_t;
                best_j = old_j;
            }
        }
        let (cross_t, cross) = self.crossing(i, now);
        if self.preds[i].wall_kind == WallKind::Pending {
            // the flight is needed once its lower bound is not after the other events
            let other = if earlier(cross_t, best_t) { cross_t } else { best_t };
            if !earlier(other, self.preds[i].wall_t) {
                self.compute_wall(i);
            }
        }
        let p = &mut self.preds[i];
        p.pair_t = best_t;
        p.partner = best_j;
        p.partner_stamp = if best_j == NONE { 0 } else { self.grains[best_j as usize].stamp };
        p.cross_t = cross_t;
        p.cross = cross;
        let (mut t, mut next) = (p.wall_t, Next::Wall);
        if earlier(best_t, t) {
            t = best_t;
            next = Next::Pair;
        }
        if earlier(cross_t, t) {
            t = cross_t;
            next = Next::Cross(cross.0, cross.1);
        }
        p.next = next;
        self.queue.update(i as u32, Key::of(t));
    }

    /// Contact time of grains i (at `ri`, `vi` at `now`) and j (image shifted by `shift`), at
    /// least one of them riding a wall.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn pair_time(
        &self,
        i: usize,
        j: usize,
        ri: [f64; 3],
        vi: [f64; 3],
        shift: [f64; 2],
        now: PhaseTime,
        just_collided: bool,
    ) -> Option<(f64, bool)> {
        let (rj, vj) = self.pos_at(j, now);
        let dr = [ri[0] - rj[0] - shift[0], ri[1] - rj[1] - shift[1], ri[2] - rj[2]];
        let dv = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let (mi, mj) = (self.grains[i].mode, self.grains[j].mode);
        let s = match (mi, mj) {
            (Mode::Free, Mode::Ride(side)) | (Mode::Ride(side), Mode::Free) => {
                // F − R with F the free one
                let (f, r, sg) = if mi == Mode::Free { (i, j, 1.0) } else { (j, i, -1.0) };
                let (zf, vf) = if f == i { (ri[2], vi[2]) } else { (rj[2], vj[2]) };
                let (end_f, end_r) = (self.wall_end(f), self.preds[r].wall_t);
                let end = if earlier(end_f, end_r) { end_f } else { end_r };
                let window = end.since(&now, self.cfg.period).min(self.cfg.horizon);
                match free_riding(
                    &self.solver,
                    [sg * dr[0], sg * dr[1]],
                    [sg * dv[0], sg * dv[1]],
                    zf,
                    vf,
                    self.cfg.g,
                    self.side_y(side),
                    now.tau,
                    &self.m_z,
                    self.cfg.d,
                    window.max(0.0),
                ) {
                    Search::Contact(s) => Some(s),
                    Search::None => None,
                    Search::Recheck(s) => return Some((s, true)),
                }
            }
            _ => linear(dr, dv),
        }?;
        if just_collided && s == 0.0 {
            return None;
        }
        Some((s, false))
    }

    /// Next cell crossing of grain i after `now`: (time, (axis, direction)).
    fn crossing(&self, i: usize, now: PhaseTime) -> (PhaseTime, (u8, i8)) {
        let gr = &self.grains[i];
        let p = self.cfg.period;
        let ds = now.since(&gr.t, p).max(0.0);
        let mut best = (f64::INFINITY, (0u8, 1i8));
        for axis in 0..2 {
            let w = if axis == 0 { self.cells.wx } else { self.cells.wy };
            let v = gr.v[axis];
            let x0 = gr.r[axis];
            let c = gr.cell[axis] as f64;
            let (s, dir) = if v > 0.0 {
                (((c + 1.0) * w - x0) / v, 1i8)
            } else if v < 0.0 {
                ((c * w - x0) / v, -1i8)
            } else {
                continue;
            };
            let s = s.max(ds);
            if s < best.0 {
                best = (s, (axis as u8, dir));
            }
        }
        if best.0.is_finite() {
            (after(gr.t, best.0, p), best.1)
        } else {
            (NEVER, best.1)
        }
    }

    /// Process the next event if it is not later than `until`; false if none is.
    #[inline]
    pub fn step(&mut self, until: PhaseTime) -> bool {
        let (i, key) = self.queue.peek();
        let t = key.time();
        if earlier(until, t) || key.n == i64::MAX {
            return false;
        }
        let i = i as usize;
        self.now = t;
        self.counts.events += 1;
        match self.preds[i].next {
            Next::Wall => match self.preds[i].wall_kind {
                WallKind::Impact(side) => self.wall_impact(i, side),
                WallKind::Horizon => {
                    self.counts.horizon += 1;
                    self.preds[i].vs = self.preds[i].wall_state;
                    self.defer_wall(i);
                    self.predict(i, t, Scan::All, NONE);
                }
                WallKind::Release => self.release(i),
                WallKind::Never | WallKind::Pending => unreachable!("never queued as a wall event"),
            },
            Next::Pair => {
                let j = self.preds[i].partner;
                if j == NONE {
                    self.counts.recheck += 1;
                    self.predict(i, t, Scan::All, NONE);
                } else if self.grains[j as usize].stamp != self.preds[i].partner_stamp {
                    self.counts.stale += 1;
                    self.predict(i, t, Scan::All, NONE);
                } else {
                    self.pair_collision(i, j as usize, t);
                }
            }
            Next::Cross(axis, dir) => self.cross(i, axis, dir, t),
        }
        true
    }

    /// Run until the next event would be later than `until` (or `max_events` were taken).
    pub fn run_until(&mut self, until: PhaseTime, max_events: u64) -> u64 {
        let mut k = 0;
        while k < max_events && self.step(until) {
            k += 1;
        }
        k
    }

    fn cross(&mut self, i: usize, axis: u8, dir: i8, t: PhaseTime) {
        self.counts.cross += 1;
        let a = axis as usize;
        let n = if a == 0 { self.cells.nx } else { self.cells.ny } as i64;
        let l = if a == 0 { self.cfg.lx } else { self.cfg.ly };
        let old = self.cells.index(self.grains[i].cell[0], self.grains[i].cell[1]);
        let gr = &mut self.grains[i];
        let mut c = gr.cell[a] as i64 + dir as i64;
        if c < 0 {
            c += n;
            gr.r[a] += l;
        } else if c >= n {
            c -= n;
            gr.r[a] -= l;
        }
        gr.cell[a] = c as u32;
        let new = self.cells.index(gr.cell[0], gr.cell[1]);
        self.cells.remove(i as u32, old);
        self.cells.insert(i as u32, new);
        self.predict(i, t, Scan::Edge(axis, dir), NONE);
    }

    fn wall_impact(&mut self, i: usize, side: Side) {
        let ws = self.preds[i].wall_state;
        let t = ws.t;
        self.sync(i, t);
        let u_in = ws.u;
        let kick = self.solver.kick(side);
        let how = if kick == 0.0 && self.grains[i].contact { self.settles(i, &ws, side) } else { Settle::No };
        let settle = how != Settle::No;
        // a settling impact is plastic: no normal rebound, friction with the impulse of r_n = 0
        let gw = if settle { Material { rn: 0.0, ..self.cfg.gw } } else { self.cfg.gw };
        let gr = &mut self.grains[i];
        let n = V3::new(0.0, 0.0, side.normal());
        let v = V3::new(gr.v[0], gr.v[1], u_in);
        let u_out = match collide_wall(v, V3::from(gr.w), kick, n, &gw) {
            Some((v2, w2, branch)) => {
                gr.v[0] = v2.x;
                gr.v[1] = v2.y;
                gr.w = [w2.x, w2.y, w2.z];
                match branch {
                    Tangential::Stick => self.counts.wall_stick += 1,
                    Tangential::Slide => self.counts.wall_slide += 1,
                }
                if settle {
                    0.0
                } else {
                    // the normal part is the 1D rule exactly (bit for bit with map::Bouncer)
                    wall_rebound_1d(u_in, kick, gw.rn)
                }
            }
            None => kick,
        };
        if settle {
            self.counts.wall_settle += 1;
        }

        match side {
            Side::Bottom => self.counts.wall_bottom += 1,
            Side::Top => self.counts.wall_top += 1,
        }
        let mut vs = ws;
        vs.u = u_out;
        let (z, vz) = self.solver.lab(&vs);
        gr.r[2] = z;
        gr.v[2] = vz;
        gr.stamp += 1;
        if let Some(log) = self.wall_log.as_mut() {
            log.push(WallHit { grain: i as u32, side, t, u_in, u_out });
        }
        if !(u_out.abs() < self.cfg.settle_speed) {
            // a real hop: the grain has left its contacts
            self.grains[i].contact = false;
            self.grains[i].pressed = false;
        }
        self.preds[i].vs = vs;
        if how == Settle::Wedge {
            self.counts.wedge += 1;
            self.ride_wall(i, side, t);
            self.predict(i, t, Scan::All, NONE);
            return;
        }
        // with u_out = 0 (settling) plan_stick rides from `t` on and leaves where the wall stops
        // pushing (`Solver::release_after`)
        let plan =
            if kick == 0.0 { plan_stick(&self.solver, gw.rn, self.cfg.chatter_window, &vs, side, u_out) } else { None };
        match plan {
            Some(plan) => {
                self.counts.ride += 1;
                self.set_mode(i, Mode::Ride(side));
                self.grains[i].v[2] = self.solver.wall_velocity(t.tau);
                let p = &mut self.preds[i];
                p.wall_state = plan.state;
                match plan.release {
                    Some(tr) => {
                        p.wall_t = tr;
                        p.wall_kind = WallKind::Release;
                    }
                    None => {
                        p.wall_t = NEVER;
                        p.wall_kind = WallKind::Never;
                    }
                }
            }
            None => self.defer_wall(i),
        }
        self.predict(i, t, Scan::All, NONE);
    }

    /// Wall settling rule, for grain `i` with `contact` set (a pair contact since it last left
    /// a wall faster than `settle_speed`; the caller checks that): `Settle::Ride` if it meets
    /// `side` (state `ws` on the wall, u = incoming relative velocity) slower than
    /// `settle_speed` while the relative acceleration pushes it onto that wall. The impact is
    /// then plastic and the grain rides until the wall stops pushing, as `plan_stick` does at
    /// the end of a chatter series.
    ///
    /// Why: in a dense cluster a grain alternates between wall impacts and contacts with
    /// neighbours, so its rebounds never form the geometric series `plan_stick` collapses; the
    /// resolved chatter (inelastic collapse against the wall) then costs ~10³ impacts per grain
    /// per period. Settling drops a rebound of at most r_n·`settle_speed`, i.e. a hop of height
    /// ≤ (r_n·u_s)²/(2|y″|) (5·10⁻⁵σ at u_s = 0.01, |y″| = g) — the speed scale the
    /// pressed-contact valve already treats as contact.
    ///
    /// Exactness for one grain: `contact` is set only by pair events (and cleared by a rebound
    /// of at least `settle_speed`), so a grain that never meets another (tests/edmd_single.rs)
    /// never settles and its impacts stay `map::Bouncer`'s bit for bit, whatever
    /// `settle_speed`.
    ///
    /// A grain kicked by the pressed-contact valve off a grain riding the other wall that
    /// reaches its own wall slower than `settle_speed` while that wall does not push it is
    /// wedged between the two (it would shuttle across a gap of at most u_s²/(2|y″|)):
    /// `Settle::Wedge`, it rides its wall as in [`Self::wedge`].
    fn settles(&self, i: usize, ws: &VState, side: Side) -> Settle {
        let us = self.cfg.settle_speed;
        // elastic walls (r_n = 1) are left alone: their rebounds never converge, nothing collapses
        if !(us > 0.0 && self.cfg.gw.rn < 1.0 && ws.u.abs() < us) {
            return Settle::No;
        }
        if self.solver.rel_accel(ws.piece, ws.t.tau) * side.normal() < 0.0 {
            return Settle::Ride;
        }
        let other = match side {
            Side::Bottom => Side::Top,
            Side::Top => Side::Bottom,
        };
        if self.grains[i].pressed && !self.riding_near(i, ws.t, |s| s == other).is_empty() {
            Settle::Wedge
        } else {
            Settle::No
        }
    }

    /// Grains within 1.001σ of grain `k` at `t` that ride a wall `side` accepts.
    fn riding_near(&self, k: usize, t: PhaseTime, accept: impl Fn(Side) -> bool) -> Vec<usize> {
        let (rk, _) = self.pos_at(k, t);
        let [cx, cy] = self.grains[k].cell;
        let (nx, ny) = (self.cells.nx as i64, self.cells.ny as i64);
        let mut found = Vec::new();
        for dy in -1..=1 {
            for dx in -1..=1 {
                let ux = (cx as i64 + dx).rem_euclid(nx) as u32;
                let uy = (cy as i64 + dy).rem_euclid(ny) as u32;
                let mut j = self.cells.head(self.cells.index(ux, uy));
                while j != NONE {
                    let ju = j as usize;
                    if let Mode::Ride(s) = self.grains[ju].mode {
                        if ju != k && accept(s) && !found.contains(&ju) {
                            let (rj, _) = self.pos_at(ju, t);
                            let mut dr = [rj[0] - rk[0], rj[1] - rk[1], rj[2] - rk[2]];
                            dr[0] -= self.cfg.lx * (dr[0] / self.cfg.lx).round();
                            dr[1] -= self.cfg.ly * (dr[1] / self.cfg.ly).round();
                            if dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] < 1.001 * 1.001 {
                                found.push(ju);
                            }
                        }
                    }
                    j = self.cells.next(j);
                }
            }
        }
        found
    }

    /// Grain `i`, on wall `side` at `t`, rides it from `t` (vertical velocity the wall's) until
    /// the wall lets go (`Solver::release_after`; never, if it never does).
    fn ride_wall(&mut self, i: usize, side: Side, t: PhaseTime) {
        self.set_mode(i, Mode::Ride(side));
        let piece = self.solver.piece_of(t.tau);
        let y = self.side_y(side);
        self.grains[i].v[2] = self.solver.wall_velocity(t.tau);
        let p = &mut self.preds[i];
        p.vs = VState { t, piece, y, u: 0.0 };
        match self.solver.release_after(side, t, piece) {
            Some((tr, k)) => {
                p.wall_t = tr;
                p.wall_kind = WallKind::Release;
                p.wall_state = VState { t: tr, piece: k, y, u: 0.0 };
            }
            None => {
                p.wall_t = NEVER;
                p.wall_kind = WallKind::Never;
                p.wall_state = p.vs;
            }
        }
    }

    fn release(&mut self, i: usize) {
        self.counts.release += 1;
        let st = self.preds[i].wall_state;
        self.sync(i, st.t);
        let (z, vz) = self.solver.lab(&st);
        self.set_mode(i, Mode::Free);
        let gr = &mut self.grains[i];
        gr.r[2] = z;
        gr.v[2] = vz;
        gr.stamp += 1;
        self.preds[i].vs = st;
        self.defer_wall(i);
        self.predict(i, st.t, Scan::All, NONE);
    }

    fn pair_collision(&mut self, i: usize, j: usize, t: PhaseTime) {
        self.sync(i, t);
        self.sync(j, t);
        let (gi, gj) = (self.grains[i], self.grains[j]);
        let mut dr = [gi.r[0] - gj.r[0], gi.r[1] - gj.r[1], gi.r[2] - gj.r[2]];
        for (a, l) in [(0, self.cfg.lx), (1, self.cfg.ly)] {
            if dr[a] > 0.5 * l {
                dr[a] -= l;
            } else if dr[a] < -0.5 * l {
                dr[a] += l;
            }
        }
        let dist = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
        let ov = 1.0 - dist;
        if ov > self.counts.max_overlap {
            self.counts.max_overlap = ov;
        }
        let n = V3::new(dr[0] / dist, dr[1] / dist, dr[2] / dist);
        self.grains[i].contact = true;
        self.grains[j].contact = true;
        if let Some(()) = self.pressed(i, j, n, t) {
            return;
        }
        let p = self.cfg.period;
        let tc =
            self.cfg.tc > 0.0 && (t.since(&gi.last_pair, p) < self.cfg.tc || t.since(&gj.last_pair, p) < self.cfg.tc);
        if gi.mode != Mode::Free && gj.mode != Mode::Free {
            self.riding_pair(i, j, n, t, tc);
            return;
        }
        self.grains[i].pressed = false;
        self.grains[j].pressed = false;
        let mat = if tc { Material::smooth(1.0) } else { self.cfg.gg };
        match collide_pair(V3::from(gi.v), V3::from(gi.w), V3::from(gj.v), V3::from(gj.w), n, &mat) {
            Some(o) => {
                self.counts.pair += 1;
                if tc {
                    self.counts.pair_tc += 1;
                } else {
                    match o.branch {
                        Tangential::Stick => self.counts.pair_stick += 1,
                        Tangential::Slide => self.counts.pair_slide += 1,
                    }
                }
                let a = &mut self.grains[i];
                a.v = [o.v1.x, o.v1.y, o.v1.z];
                a.w = [o.w1.x, o.w1.y, o.w1.z];
                a.last_pair = t;
                let b = &mut self.grains[j];
                b.v = [o.v2.x, o.v2.y, o.v2.z];
                b.w = [o.w2.x, o.w2.y, o.w2.z];
                b.last_pair = t;
            }
            None => self.counts.pair_graze += 1,
        }
        let was_riding = [gi.mode != Mode::Free, gj.mode != Mode::Free];
        for k in [i, j] {
            self.set_mode(k, Mode::Free);
            let gr = &mut self.grains[k];
            gr.stamp += 1;
            self.preds[k].vs = self.solver.state_at(t, gr.r[2], gr.v[2]);
        }
        self.defer_wall(i);
        self.defer_wall(j);
        self.predict(i, t, Scan::All, j as u32);
        self.predict(j, t, Scan::All, i as u32);
        for (k, was) in [i, j].into_iter().zip(was_riding) {
            if was {
                self.unwedge(k, t);
            }
        }
    }

    /// Pressed-contact valve. A grain riding a wall is held by it; a free grain that it meets
    /// at a normal speed below `press_speed` (e.g. pushed by a wall accelerating faster than g)
    /// would start an endless series of ever smaller collisions. Instead the free grain leaves
    /// the riding one at exactly `press_speed` along the normal, and the riding one (with the
    /// wall behind it) keeps riding. `n` points from j to i.
    fn pressed(&mut self, i: usize, j: usize, n: V3, t: PhaseTime) -> Option<()> {
        let (mi, mj) = (self.grains[i].mode, self.grains[j].mode);
        let (f, r, nf) = match (mi, mj) {
            (Mode::Free, Mode::Ride(_)) => (i, j, n),
            (Mode::Ride(_), Mode::Free) => (j, i, -n),
            _ => return None,
        };
        let vs = self.cfg.press_speed;
        let (vf, vr) = (V3::from(self.grains[f].v), V3::from(self.grains[r].v));
        let wn = (vf - vr).dot(&nf);
        if !(wn > -vs) || vs <= 0.0 {
            return None;
        }
        self.counts.pair_pressed += 1;
        if let Some(side) = self.wedged(f, nf, t) {
            self.wedge(f, r, nf, side, t);
            return Some(());
        }
        let v2 = vf + (vs - wn) * nf;
        let gf = &mut self.grains[f];
        gf.v = [v2.x, v2.y, v2.z];
        gf.stamp += 1;
        gf.pressed = true;
        self.preds[f].vs = self.solver.state_at(t, gf.r[2], gf.v[2]);
        self.grains[r].stamp += 1;
        self.defer_wall(f);
        self.predict(f, t, Scan::All, r as u32);
        self.predict(r, t, Scan::All, f as u32);
        Some(())
    }

    /// Two riding grains meet (`n` from j to i; their vertical velocities are equal, the
    /// walls' own). Each is pressed into its wall by the other (opposite walls: the vertical
    /// part of ±J n points into each one's wall; same wall: n is horizontal), so the walls take
    /// the vertical impulse and the collision acts in the plane: J = −(1 + e)(Δv·n)/(2|n_h|²)
    /// along n_h, with e = r_n (1 under the TC model), frictionless (spins frozen, as while
    /// riding). Both keep riding: freeing them would only start a zero-time series of wall
    /// impacts and re-settling.
    fn riding_pair(&mut self, i: usize, j: usize, n: V3, t: PhaseTime, tc: bool) {
        let (gi, gj) = (self.grains[i], self.grains[j]);
        let dv = V3::from(gi.v) - V3::from(gj.v);
        let wn = dv.x * n.x + dv.y * n.y;
        let nh2 = n.x * n.x + n.y * n.y;
        if wn < 0.0 && nh2 > 0.0 {
            let e = if tc { 1.0 } else { self.cfg.gg.rn };
            let k = -0.5 * (1.0 + e) * wn / nh2;
            self.counts.pair += 1;
            if tc {
                self.counts.pair_tc += 1;
            }
            self.counts.pair_riding += 1;
            let a = &mut self.grains[i];
            a.v[0] += k * n.x;
            a.v[1] += k * n.y;
            a.last_pair = t;
            let b = &mut self.grains[j];
            b.v[0] -= k * n.x;
            b.v[1] -= k * n.y;
            b.last_pair = t;
        } else {
            self.counts.pair_graze += 1;
        }
        self.grains[i].stamp += 1;
        self.grains[j].stamp += 1;
        self.predict(i, t, Scan::All, j as u32);
        self.predict(j, t, Scan::All, i as u32);
    }

    /// The wall a free grain `f` sits on at `t` (it was just put there by a wall impact or a
    /// release) if the pressed-contact kick along `nf` would drive it into that wall.
    fn wedged(&self, f: usize, nf: V3, t: PhaseTime) -> Option<Side> {
        let vs = self.preds[f].vs;
        let d = self.cfg.d;
        let side = if vs.t != t {
            return None;
        } else if vs.y == d {
            Side::Top
        } else if vs.y == -d {
            Side::Bottom
        } else {
            return None;
        };
        (nf.z * side.normal() < 0.0).then_some(side)
    }

    /// Wedge: free grain `f`, on wall `side`, pressed into it by the riding grain `r` (normal
    /// `nf` from r to f) cannot move away from r, so the kick of the pressed-contact valve
    /// would send it into its wall and back into r at the same instant, for ever. Instead the
    /// contact is plastic: f rides its wall (vertical velocity = the wall's, as r's), loses its
    /// horizontal approach to r, and stays until its wall lets go (`Solver::release_after`) or
    /// a collision frees r (`unwedge`). Both grains are then at rest in the wall frame.
    fn wedge(&mut self, f: usize, r: usize, nf: V3, side: Side, t: PhaseTime) {
        self.counts.wedge += 1;
        let vr = V3::from(self.grains[r].v);
        let mut v = V3::from(self.grains[f].v);
        v.z = self.solver.wall_velocity(t.tau);
        let wn = (v - vr).dot(&nf);
        if wn < 0.0 {
            // remove the horizontal approach (|nf_h| ≥ 0.6: the walls are < 1σ apart)
            let nh2 = nf.x * nf.x + nf.y * nf.y;
            v.x -= wn * nf.x / nh2;
            v.y -= wn * nf.y / nh2;
        }
        let gf = &mut self.grains[f];
        gf.v = [v.x, v.y, v.z];
        gf.stamp += 1;
        gf.pressed = true;
        self.ride_wall(f, side, t);
        self.grains[r].stamp += 1;
        self.predict(f, t, Scan::All, r as u32);
        self.predict(r, t, Scan::All, f as u32);
    }

    /// Free the wedged grains (riding a wall that does not push them) in contact with grain
    /// `k`, which a collision has just freed from riding: their support is gone, so they leave
    /// their wall with zero relative velocity at `t`.
    fn unwedge(&mut self, k: usize, t: PhaseTime) {
        let a = self.solver.rel_accel(self.solver.piece_of(t.tau), t.tau);
        let found = self.riding_near(k, t, |s| a * s.normal() >= 0.0);
        for j in found {
            self.sync(j, t);
            self.set_mode(j, Mode::Free);
            let gr = &mut self.grains[j];
            gr.stamp += 1;
            self.preds[j].vs = self.solver.state_at(t, gr.r[2], gr.v[2]);
            self.compute_wall(j);
            self.predict(j, t, Scan::All, NONE);
        }
    }

    /// Lab centres (x ∈ [0, lx), y ∈ [0, ly), z), velocities and spins at time `t` (≥ every
    /// grain's own time), without changing the state.
    pub fn snapshot(&self, t: PhaseTime) -> Vec<([f64; 3], [f64; 3], [f64; 3])> {
        (0..self.n())
            .map(|i| {
                let (mut r, v) = self.pos_at(i, t);
                r[0] = r[0].rem_euclid(self.cfg.lx);
                r[1] = r[1].rem_euclid(self.cfg.ly);
                if r[0] >= self.cfg.lx {
                    r[0] = 0.0;
                }
                if r[1] >= self.cfg.ly {
                    r[1] = 0.0;
                }
                (r, v, self.grains[i].w)
            })
            .collect()
    }

    /// Wall displacement Aα at `t`.
    pub fn wall_offset(&self, t: PhaseTime) -> f64 {
        self.solver.wall_offset(t.tau)
    }

    /// Largest overlap between any two grains at `t` (σ; ≤ 0 when none overlap), by cells.
    pub fn max_overlap_at(&self, t: PhaseTime) -> f64 {
        let snap = self.snapshot(t);
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.n() {
            for j in (i + 1)..self.n() {
                let (a, b) = (snap[i].0, snap[j].0);
                let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                d[0] -= self.cfg.lx * (d[0] / self.cfg.lx).round();
                d[1] -= self.cfg.ly * (d[1] / self.cfg.ly).round();
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if r2 < 1.0 {
                    worst = worst.max(1.0 - r2.sqrt());
                }
            }
        }
        worst
    }
}
