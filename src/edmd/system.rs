//! The event loop: grains with particle-local times, one queued event per grain, stale events
//! dropped by per-grain stamps. Generic over the wall solver (dispatched once by the caller).
//! What each grain does next is predicted in `schedule`; what an event does to the grains is
//! in `rules`.
use super::cells::{min_image, Cells, NONE};
use super::lanes::Lanes;
use super::lean::Lean;
use super::predict::piece_accel_bounds;
use super::queue::{EventQueue, Key};
use super::schedule::Scan;
use super::state::{Grain, Mode, Next, Pred, WallKind, NEVER};
use crate::impact::{PhaseCache, Solver, VState};
use crate::kernel::{Material, Tangential};
use crate::time::PhaseTime;
use crate::wall::Side;
use std::collections::HashMap;

/// Constants of a run, in internal units (σ, m, √(σ/g)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    pub lx: f64,
    pub ly: f64,
    /// search window of a wall flight: one period T, or 1 time unit without a period; infinite
    /// for static walls, whose flights are closed form over any time. Each flight rounds it up
    /// to where the solver stops at no cost (`Solver::horizon_from`: the next joint of the sine).
    /// `map::Bouncer` searches max(T, √(4d/g)), one free fall across the gap when that is
    /// longer (`Bouncer::with_window` gives it this one)
    pub horizon: f64,
    /// TC-model duration (internal units)
    pub tc: f64,
    /// wall impacts count as collisions in the TC model (Luding & McNamara)
    pub tc_walls: bool,
    /// velocity-dependent restitution below this normal speed (√(gσ)); 0: constant r_n
    pub v0: f64,
    /// chattering window in periods (as `map::Bouncer::chatter_window`)
    pub chatter_window: f64,
    /// pressed-contact valve: a free grain meeting a riding one slower than this leaves it at
    /// this normal speed (√(gσ) at 1 g, times √(|y″|/g) in stronger fields); 0 disables it, and
    /// such a grain then leans on the riding one (`lean`)
    pub press_speed: f64,
    /// wall settling: a grain with a pair contact since its last wall impact that meets a wall
    /// pushing it slower than this (√(gσ) at 1 g, times √(|y″|/g) in stronger fields) stops on
    /// it and rides; 0 disables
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
    /// enduring contacts started (a free grain leaning on a riding one, `press_speed = 0`)
    pub lean: u64,
    /// of those, started with two or more grains on one rider
    pub lean_shared: u64,
    /// pressed contacts with the valve off that would have leaned into a contact network, sent
    /// off at `lean::NETWORK_PRESS` instead
    pub lean_network: u64,
    /// largest overlap 1 − |r_ij| met at a pair collision (σ)
    pub max_overlap: f64,
    /// wall flights whose root search ran out of steps (an impact at its last estimate); not
    /// checkpointed, so a resumed run counts from its resume
    pub unconverged: u64,
}

impl Counts {
    /// The integer counters, in a fixed order (checkpoints, differences).
    pub fn fields_mut(&mut self) -> [&mut u64; 23] {
        [
            &mut self.events,
            &mut self.pair,
            &mut self.pair_stick,
            &mut self.pair_slide,
            &mut self.pair_tc,
            &mut self.pair_riding,
            &mut self.pair_graze,
            &mut self.pair_pressed,
            &mut self.wall_bottom,
            &mut self.wall_top,
            &mut self.wall_stick,
            &mut self.wall_slide,
            &mut self.ride,
            &mut self.wall_settle,
            &mut self.wedge,
            &mut self.release,
            &mut self.cross,
            &mut self.horizon,
            &mut self.stale,
            &mut self.recheck,
            &mut self.lean,
            &mut self.lean_shared,
            &mut self.lean_network,
        ]
    }

    /// The counters gained since `earlier` (`max_overlap` kept from `self`).
    pub fn since(&self, earlier: &Counts) -> Counts {
        let (mut d, mut e) = (*self, *earlier);
        for (x, y) in d.fields_mut().into_iter().zip(e.fields_mut()) {
            *x -= *y;
        }
        d.unconverged = d.unconverged.saturating_sub(e.unconverged);
        d
    }
}

/// One wall impact, for comparison with the single-grain map and checks of the wall rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    pub grain: u32,
    pub side: Side,
    pub t: PhaseTime,
    pub u_in: f64,
    pub u_out: f64,
    /// horizontal velocity before and after
    pub vh_in: [f64; 2],
    pub vh_out: [f64; 2],
    /// spin before and after
    pub w_in: [f64; 3],
    pub w_out: [f64; 3],
    /// the settling rule made it plastic
    pub settled: bool,
    /// friction's branch (None: no tangential impulse taken, the grain was leaving)
    pub branch: Option<Tangential>,
}

/// Events in a stall check, and the least simulated time they must advance (periods; time
/// units without a period): a run below that rate has stopped.
pub const STALL_EVENTS: u64 = 1_000_000;
pub const STALL_SPAN: f64 = 1e-9;
/// Events per grain and period (time unit) above which a run counts as stalled even though
/// its time still creeps on: a series that no rule sums (say a lone grain hopping on an
/// elastic floor at 10⁻¹⁰ √(gσ), 5·10⁹ impacts per unit time) takes far more; the densest
/// clusters run take
/// 10³–10⁴ on average, so at this rate a period would take 10⁴–10⁵ times theirs.
pub const STALL_RATE: f64 = 1e8;
/// Events of the probe, taken where `STALL_EVENTS` events advance time by less than one grain
/// at `STALL_RATE` would: does one grain take most of them, faster than `STALL_RATE`?
pub const SPIN_PROBE: u64 = 10_000;
/// Probes in a row that must find a grain spinning, each after a window of `STALL_EVENTS`
/// events, before the run stops (about 10⁷ events, seconds of a run): a grain can chatter that
/// fast for a while and stop, as grains pressed onto an elastic floor while it accelerates at
/// 10²g do through the short piece of a strongly asymmetric drive (10⁶–2·10⁶ events of a
/// layer of 48 within a hundredth of a period). A probe in which time did not advance by `STALL_SPAN`
/// stops the run at once: that is one instant, not a rate.
pub const SPIN_STRIKES: u32 = 10;

/// Simulated time stopped advancing: what the next events were.
#[derive(Debug, Clone, PartialEq)]
pub struct Stall {
    /// time reached
    pub t: PhaseTime,
    /// periods (time units) the `STALL_EVENTS` events before it advanced, and the least they
    /// had to ([`stall_span`])
    pub advanced: f64,
    pub least: f64,
    /// grains in the diagnostic events (as the event's grain or its partner), with their number
    /// of events, most first (at most 8)
    pub grains: Vec<(u32, u64)>,
    /// counters over the diagnostic events
    pub counts: Counts,
    /// of the diagnostic events, the ends (and renewals) of enduring contacts' tracks, which
    /// `Counts` has no counter for
    pub lean_ends: u64,
    /// touching pairs among those grains at `t` (centres within 1 + 1e-9 σ): the grains, their
    /// modes and the normal relative speed (positive: separating)
    pub contacts: Vec<StallContact>,
    /// one grain spinning alone, where the whole run's rate is within bounds: that grain and
    /// its share of `SPIN_PROBE` events, which advanced time by `advanced` (`least`: the least
    /// its events had to take at `STALL_RATE`), in the last of this many probes in a row that
    /// found a grain spinning (1: a probe at one instant)
    pub spinning: Option<(u32, u64, u32)>,
    /// the TC model is off (`tc = 0`), time stands still and grains touch at normal speeds of
    /// round-off: the inelastic collapse of hard spheres, which the TC model exists for
    pub collapse: bool,
    /// wall impacts are most of the diagnostic events: rebounds whose series did not end in
    /// riding within the chattering window, whose value (periods) this is
    pub chatter: Option<f64>,
}

/// Two grains in contact where a run stalled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StallContact {
    pub grains: [u32; 2],
    pub modes: [Mode; 2],
    pub normal_speed: f64,
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Free => "free",
        Mode::Ride(Side::Bottom) => "riding the floor",
        Mode::Ride(Side::Top) => "riding the lid",
        Mode::Lean(_) => "in an enduring contact",
    }
}

impl Stall {
    /// One line naming the time, the grains and the event kinds.
    pub fn describe(&self, period: f64) -> String {
        let c = &self.counts;
        let kinds: Vec<String> = [
            ("pair collisions", c.pair),
            ("TC-elastic", c.pair_tc),
            ("riding pairs", c.pair_riding),
            ("grazes", c.pair_graze),
            ("pressed contacts", c.pair_pressed),
            ("enduring contacts", c.lean),
            ("contact networks", c.lean_network),
            ("enduring-contact track ends", self.lean_ends),
            ("wall impacts", c.wall_bottom + c.wall_top),
            ("settled", c.wall_settle),
            ("chatter rides", c.ride),
            ("wedges", c.wedge),
            ("releases", c.release),
            ("cell crossings", c.cross),
            ("horizon re-checks", c.horizon),
            ("stale", c.stale),
            ("search re-checks", c.recheck),
            ("unconverged wall searches", c.unconverged),
        ]
        .iter()
        .filter(|k| k.1 > 0)
        .map(|(name, k)| format!("{k} {name}"))
        .collect();
        let grains: Vec<String> = self.grains.iter().map(|(g, k)| format!("{g} ({k})")).collect();
        let contacts: Vec<String> = self
            .contacts
            .iter()
            .map(|c| {
                format!(
                    "{} ({}) and {} ({}) at normal speed {:.1e}",
                    c.grains[0],
                    mode_name(c.modes[0]),
                    c.grains[1],
                    mode_name(c.modes[1]),
                    c.normal_speed
                )
            })
            .collect();
        let touching = if contacts.is_empty() { String::new() } else { format!("; touching: {}", contacts.join(", ")) };
        let (t, adv, least) = (self.t.periods(period), self.advanced, self.least);
        let what = match self.spinning {
            Some((g, k, probes)) => {
                let row = if probes > 1 {
                    format!(", in each of {probes} probes in a row {STALL_EVENTS} events apart")
                } else {
                    String::new()
                };
                format!(
                    "grain {g} spins at t = {t:.9} T: it took {k} of {SPIN_PROBE} events, which advanced time by \
                     {adv:.3e} T, less than {least:.3e} T: over {STALL_RATE:e} events per period for one grain{row}"
                )
            }
            None => format!(
                "simulated time stopped advancing at t = {t:.9} T ({STALL_EVENTS} events advanced it by {adv:.3e} T, \
                 less than {least:.3e} T: over {STALL_RATE:e} events per grain and period)"
            ),
        };
        let remedy = if self.collapse {
            "; at tc = 0 this is the inelastic collapse of hard spheres, ever more collisions at vanishing normal \
             speeds, which the TC model resolves: set run.tc > 0 (default 1e-5)"
                .to_string()
        } else if let Some(w) = self.chatter {
            format!(
                "; rebounds on a wall that never end: a grain rides the wall once its series of rebounds ends within \
                 run.chatter_window = {} periods, so raise it (default 1e-9)",
                crate::error::short(w)
            )
        } else {
            String::new()
        };
        format!(
            "{what}; the next {} events: {}; grains: {}{touching}{remedy}",
            c.events,
            kinds.join(", "),
            grains.join(", ")
        )
    }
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
    pub(super) m_z: Vec<f64>,
    /// wall impacts are appended here when set
    pub wall_log: Option<Vec<WallHit>>,
    /// `Solver::accel_bound` (bounds of deferred flights)
    pub(super) accel_bound: f64,
    /// the wall period, 0 without one (time differences in pair scans)
    pub(super) period_or_0: f64,
    /// scratch lanes of `predict`
    pub(super) lanes: Lanes,
    /// number of grains riding a wall or leaning (0: every pair is on the fast path)
    pub(super) n_riding: usize,
    /// enduring contacts in progress, by slot (`Mode::Lean` names the slot)
    pub leans: Vec<Option<Lean>>,
    /// the slots of `leans` in use (0: no pair scan needs to look for leaning grains)
    pub(super) n_lean: usize,
    /// while a collision is taken: a rider it has freed from its enduring contact, and the
    /// grains that were leaning on it (they lean on with the grain that meets it)
    pub(super) lean_join: (u32, Vec<usize>),
    /// `grains[k].mode == Mode::Free`, densely (read for every candidate of a pair scan)
    pub(super) free: Vec<bool>,
    /// the stall checks' window (`run_checked`)
    pub(super) watch: Watch,
    /// each grain's label: its index in the starting state (the placement, or the start frame's
    /// line), kept through the relabellings in spatial order (`reorder`); frames list the
    /// grains by label, so that a grain keeps its line and its id from frame to frame
    pub ids: Vec<u32>,
}

/// The window of `System::run_checked`'s stall checks, kept from call to call: the time it
/// began at (the run's time when a call first ran events in it) and the events taken since;
/// while the spin probe runs, its events by grain; and the spin probes in a row so far that
/// found a grain spinning (kept when a window restarts, and in checkpoints).
#[derive(Debug, Clone, Default)]
pub(super) struct Watch {
    from: Option<PhaseTime>,
    events: u64,
    probe: Option<HashMap<u32, u64>>,
    pub(super) strikes: u32,
}

/// The least time (periods) `STALL_EVENTS` events of `n` grains must advance.
pub fn stall_span(n: usize) -> f64 {
    STALL_SPAN.max(STALL_EVENTS as f64 / (n.max(1) as f64 * STALL_RATE))
}

#[inline(always)]
pub(super) fn earlier(a: PhaseTime, b: PhaseTime) -> bool {
    a.n < b.n || (a.n == b.n && a.tau < b.tau)
}

/// The spin probe's finding on its `SPIN_PROBE` events, which advanced time by `advanced`
/// periods, counted by grain in `per`: the grain that took most of them, and how many, if it
/// took over half at more than `STALL_RATE` events per period.
#[cold]
#[inline(never)]
fn spinner(advanced: f64, per: &HashMap<u32, u64>) -> Option<(u32, u64)> {
    let (&g, &most) = per.iter().max_by_key(|&(&g, &c)| (c, std::cmp::Reverse(g)))?;
    (2 * most >= SPIN_PROBE && advanced < most as f64 / STALL_RATE).then_some((g, most))
}

#[inline(always)]
pub(super) fn after(t: PhaseTime, dt: f64, period: f64) -> PhaseTime {
    let mut r = t;
    r.advance(dt, period);
    r
}

impl<S: Solver> System<S> {
    /// Gravity (units of g): the solver's column, not a copy.
    #[inline]
    pub fn g(&self) -> f64 {
        self.solver.column().g
    }
    /// Half-gap of a centre, (h − 1)/2.
    #[inline]
    pub fn d(&self) -> f64 {
        self.solver.column().d
    }
    /// Wall period T (∞ for the sawtooth).
    #[inline]
    pub fn period(&self) -> f64 {
        self.solver.period()
    }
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
                last_hit: PhaseTime { n: i64::MIN / 2, tau: 0.0 },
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
        let period = solver.period();
        let mut sys = System {
            solver,
            cfg,
            grains,
            preds,
            cells,
            queue: EventQueue::new(n, period),
            now: t0,
            counts: Counts::default(),
            m_z,
            wall_log: None,
            accel_bound,
            period_or_0: if period.is_finite() { period } else { 0.0 },
            lanes: Lanes::default(),
            n_riding: 0,
            leans: Vec::new(),
            n_lean: 0,
            lean_join: (NONE, Vec::new()),
            free: vec![true; n],
            watch: Watch::default(),
            ids: (0..n as u32).collect(),
        };
        sys.rebuild();
        sys.reorder();
        sys
    }

    /// Cell lists from scratch, from the grains' cells (in grain order).
    pub(super) fn fill_cells(&mut self) {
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
        // the spin probe counts events by grain index
        self.restart_checks();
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
        self.ids = perm.iter().map(|&o| self.ids[o as usize]).collect();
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
        for l in self.leans.iter_mut().flatten() {
            for m in 0..l.st.k {
                l.st.f[m] = inv[l.st.f[m] as usize];
            }
            l.st.r = inv[l.st.r as usize];
        }
        self.rebuild_queue_from_preds();
    }

    /// Rebuild the queue only, from the stored predictions (after loading a checkpoint).
    pub fn rebuild_queue_from_preds(&mut self) {
        self.recount();
        let n = self.grains.len();
        self.fill_cells();
        self.queue = EventQueue::new(n, self.period());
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

    /// The next event if it is a live pair collision (not a stale one, a wall event or a cell
    /// crossing): its grain, its partner and its time. For checks event by event.
    pub fn next_pair(&mut self) -> Option<(usize, usize, PhaseTime)> {
        let (i, key) = self.queue.peek();
        let p = self.preds[i as usize];
        let live =
            p.next == Next::Pair && p.partner != NONE && self.grains[p.partner as usize].stamp == p.partner_stamp;
        live.then(|| (i as usize, p.partner as usize, key.time()))
    }

    /// Centre (x, y in the cell frame, z lab) and velocity of grain `i` at time `t` ≥ its own.
    #[inline(always)]
    pub fn pos_at(&self, i: usize, t: PhaseTime) -> ([f64; 3], [f64; 3]) {
        let gr = &self.grains[i];
        let s = t.since(&gr.t, self.period());
        let [x, y] = gr.xy_after(s);
        let (z, vz) = match gr.mode {
            Mode::Free => {
                let g = self.g();
                (gr.r[2] + s * (gr.v[2] - 0.5 * g * s), gr.v[2] - g * s)
            }
            Mode::Ride(side) => (self.side_y(side) + self.solver.wall_offset(t.tau), self.solver.wall_velocity(t.tau)),
            Mode::Lean(k) => return self.lean_pos(i, k, t),
        };
        ([x, y, z], [gr.v[0], gr.v[1], vz])
    }

    #[inline(always)]
    pub(super) fn side_y(&self, side: Side) -> f64 {
        -side.normal() * self.d()
    }

    pub(super) fn set_mode(&mut self, i: usize, m: Mode) {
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

    /// Vertical state in the wall frame of a free grain at lab height `z`, velocity `v` at
    /// `t`, with the centre kept in [−d, d]: a grain on a wall converted from the lab frame can
    /// land a rounding error outside, and its flight would then end at once with a spurious
    /// impact of a receding grain.
    pub(super) fn wall_frame(&self, t: PhaseTime, z: f64, v: f64) -> VState {
        self.solver.state_in_gap(t, z, v)
    }

    /// Move grain `i`'s own time to `t`.
    pub(super) fn sync(&mut self, i: usize, t: PhaseTime) {
        let (r, v) = self.pos_at(i, t);
        let gr = &mut self.grains[i];
        gr.r = r;
        gr.v = v;
        gr.t = t;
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
                    // the search goes on from the grain's own parabola where the searched state
                    // would drift (`Solver::windows_on_lab_parabola`, as `map::Bouncer` does)
                    self.preds[i].vs = if self.solver.windows_on_lab_parabola() && self.grains[i].mode == Mode::Free {
                        let (r, v) = self.pos_at(i, t);
                        self.wall_frame(t, r[2], v[2])
                    } else {
                        self.preds[i].wall_state
                    };
                    self.defer_wall(i);
                    self.predict(i, t, Scan::All, NONE);
                }
                WallKind::Release => self.release(i),
                WallKind::LeanEnd => self.lean_end(i),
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

    /// [`Self::run_until`] that stops with a [`Stall`] instead of spinning: when
    /// `STALL_EVENTS` events in a row advance simulated time by less than `STALL_SPAN`, or at
    /// more than `STALL_RATE` events per grain and period, or for one grain (the spin probe).
    /// The windows of these checks run on across calls, so a run is checked alike however its
    /// caller slices it (one event per call, 10⁶, or the whole budget).
    pub fn run_checked(&mut self, until: PhaseTime, max_events: u64) -> Result<u64, Box<Stall>> {
        let unit = if self.period().is_finite() { self.period() } else { 1.0 };
        let least = stall_span(self.n());
        let mut taken = 0;
        while taken < max_events {
            let t0 = *self.watch.from.get_or_insert(self.now);
            let probing = self.watch.probe.is_some();
            let size = if probing { SPIN_PROBE } else { STALL_EVENTS };
            let want = (size - self.watch.events).min(max_events - taken);
            let k = match self.watch.probe.take() {
                Some(mut per) => {
                    let k = self.tally(until, want, &mut per, &mut 0);
                    self.watch.probe = Some(per);
                    k
                }
                None => self.run_until(until, want),
            };
            taken += k;
            self.watch.events += k;
            if self.watch.events == size {
                let per = self.watch.probe.take();
                // the next window starts now
                self.restart_checks();
                let advanced = self.now.since(&t0, self.period()) / unit;
                match per {
                    Some(per) => match spinner(advanced, &per) {
                        Some((g, most)) => {
                            self.watch.strikes += 1;
                            if self.watch.strikes >= SPIN_STRIKES || advanced < STALL_SPAN {
                                let mut stall = self.diagnose_stall(advanced, most as f64 / STALL_RATE);
                                stall.spinning = Some((g, most, self.watch.strikes));
                                return Err(Box::new(stall));
                            }
                        }
                        None => self.watch.strikes = 0,
                    },
                    None if advanced < least => return Err(Box::new(self.diagnose_stall(advanced, least))),
                    // the whole run is within the rate, but as fast as one grain at the limit:
                    // one grain may be spinning alone (say hopping on an elastic wall) among
                    // many that run
                    None if advanced < STALL_EVENTS as f64 / STALL_RATE => {
                        self.watch.probe = Some(HashMap::new());
                    }
                    None => self.watch.strikes = 0,
                }
            }
            if k < want {
                break;
            }
        }
        Ok(taken)
    }

    /// Start the stall checks' windows afresh at the current time (a run resumed here from a
    /// checkpoint starts them so). The spin probes found positive in a row so far are kept:
    /// they count the probes, not the events of a window.
    pub fn restart_checks(&mut self) {
        self.watch = Watch { strikes: self.watch.strikes, ..Watch::default() };
    }

    /// Run up to `n` events (none later than `until`), counting each grain's in `per` (as the
    /// event's grain or its partner): the events taken.
    fn tally(&mut self, until: PhaseTime, n: u64, per: &mut HashMap<u32, u64>, lean_ends: &mut u64) -> u64 {
        let mut k = 0;
        while k < n {
            let (i, _) = self.queue.peek();
            let p = &self.preds[i as usize];
            let partner = if p.next == Next::Pair && p.partner != NONE { Some(p.partner) } else { None };
            let lean_end = p.next == Next::Wall && p.wall_kind == WallKind::LeanEnd;
            if !self.step(until) {
                break;
            }
            k += 1;
            *lean_ends += lean_end as u64;
            *per.entry(i).or_default() += 1;
            if let Some(j) = partner {
                *per.entry(j).or_default() += 1;
            }
        }
        k
    }

    /// The next 10⁴ events of a stalled run, by grain and kind; the run's last `STALL_EVENTS`
    /// events advanced it by `advanced` periods, under the `least` required.
    fn diagnose_stall(&mut self, advanced: f64, least: f64) -> Stall {
        let c0 = self.counts;
        let mut per = HashMap::new();
        let mut lean_ends = 0;
        self.tally(NEVER, 10_000, &mut per, &mut lean_ends);
        let mut grains: Vec<(u32, u64)> = per.into_iter().collect();
        grains.sort_by_key(|&(g, k)| (std::cmp::Reverse(k), g));
        grains.truncate(8);
        let counts = self.counts.since(&c0);
        let contacts = self.touching(&grains.iter().map(|g| g.0 as usize).collect::<Vec<_>>(), self.now);
        // |w| below 10⁻¹² √(gσ) per √g of the field: normal speeds of round-off
        let still = 1e-12 * self.field_scale(self.solver.piece_of(self.now.tau), self.now.tau);
        let collapse =
            self.cfg.tc == 0.0 && advanced < STALL_SPAN && contacts.iter().any(|c| c.normal_speed.abs() < still);
        // (inelastic walls at constant r_n: the series the window ends converges)
        let chatter =
            (self.cfg.gw.rn < 1.0 && self.cfg.v0 == 0.0 && 2 * (counts.wall_bottom + counts.wall_top) >= counts.events)
                .then_some(self.cfg.chatter_window);
        Stall { t: self.now, advanced, least, grains, counts, lean_ends, contacts, spinning: None, collapse, chatter }
    }

    /// Pairs in contact at `t` (centres within 1 + 1e-9 σ) with at least one grain of `of`,
    /// each once, at most 8, with their normal relative speed.
    fn touching(&self, of: &[usize], t: PhaseTime) -> Vec<StallContact> {
        let mut found: Vec<StallContact> = Vec::new();
        for &i in of {
            let (ri, vi) = self.pos_at(i, t);
            for j in self.near(i, t, 1.0 + 1e-9, |j| !(of.contains(&j) && j < i)) {
                if found.len() == 8 {
                    return found;
                }
                let (rj, vj) = self.pos_at(j, t);
                let mut dr = [ri[0] - rj[0], ri[1] - rj[1], ri[2] - rj[2]];
                dr[0] = min_image(dr[0], self.cfg.lx);
                dr[1] = min_image(dr[1], self.cfg.ly);
                let d = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
                let vn = (0..3).map(|a| (vi[a] - vj[a]) * dr[a]).sum::<f64>() / d;
                let (a, b) = (i.min(j), i.max(j));
                found.push(StallContact {
                    grains: [a as u32, b as u32],
                    modes: [self.grains[a].mode, self.grains[b].mode],
                    normal_speed: vn,
                });
            }
        }
        found
    }

    pub(super) fn cross(&mut self, i: usize, axis: u8, dir: i8, t: PhaseTime) {
        self.counts.cross += 1;
        let a = axis as usize;
        let n = if a == 0 { self.cells.nx } else { self.cells.ny } as i64;
        let l = if a == 0 { self.cfg.lx } else { self.cfg.ly };
        let old = self.cells.index(self.grains[i].cell[0], self.grains[i].cell[1]);
        let gr = &mut self.grains[i];
        let mut c = gr.cell[a] as i64 + dir as i64;
        let mut shift = 0.0;
        if c < 0 {
            c += n;
            shift = l;
        } else if c >= n {
            c -= n;
            shift = -l;
        }
        gr.r[a] += shift;
        if let (Mode::Lean(k), true) = (gr.mode, shift != 0.0) {
            // a leaning grain's position is its contact's track plus its frame's offset
            let l = self.leans[k as usize].as_mut().expect("slot");
            match l.member(i as u32) {
                Some(m) => l.st.off_f[m][a] += shift,
                None => l.st.off_r[a] += shift,
            }
        }
        let gr = &mut self.grains[i];
        gr.cell[a] = c as u32;
        let new = self.cells.index(gr.cell[0], gr.cell[1]);
        self.cells.remove(i as u32, old);
        self.cells.insert(i as u32, new);
        self.predict(i, t, Scan::Edge(axis, dir), NONE);
    }

    /// The grains' indices in label order (`ids`): entry k is the grain labelled k.
    pub fn by_label(&self) -> Vec<u32> {
        let mut order = vec![0u32; self.ids.len()];
        for (i, &id) in self.ids.iter().enumerate() {
            order[id as usize] = i as u32;
        }
        order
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

    /// Largest overlap between any two grains at `t` (σ; −∞ when none overlap), over all pairs
    /// (O(N²): for tests and checks, not for the event loop).
    pub fn max_overlap_at(&self, t: PhaseTime) -> f64 {
        let snap = self.snapshot(t);
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.n() {
            for j in (i + 1)..self.n() {
                let (a, b) = (snap[i].0, snap[j].0);
                let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                d[0] = min_image(d[0], self.cfg.lx);
                d[1] = min_image(d[1], self.cfg.ly);
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if r2 < 1.0 {
                    worst = worst.max(1.0 - r2.sqrt());
                }
            }
        }
        worst
    }
}
