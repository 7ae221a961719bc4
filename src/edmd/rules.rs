//! Contact rules: what a wall impact, a release or a pair collision does to the grains.
//!
//! | rule | fires when | conserves |
//! |---|---|---|
//! | pair collision (`collide_pair`) | two grains touch approaching | pair momentum, angular momentum about the contact; energy falls (COLLISIONS.md) |
//! | TC model (`tc`, `tc_walls`) | either grain collided within t_c (pair collisions; wall impacts too with `tc_walls`) | as a pair collision, elastic and smooth: energy too |
//! | restitution r(v_n) (`v0`) | a pair impact slower than v₀, or a wall impact of a grain with a pair contact since its last real hop | as the collision it modifies (r ∈ [r_n, 1]: energy never rises) |
//! | graze | a predicted contact is found receding | nothing changes |
//! | zero-speed graze (`press_speed = 0`) | a free grain touches a riding one at zero normal speed (below 10⁻⁹ √(gσ), scaled) where the field no longer presses it in (y″q_z + \|q′\|² ≥ 0) | as the pressed contact at v_p = 0: horizontal momentum; removes what is left of the approach (energy within ½·10⁻¹⁸ gσ); the pair is timed again after the let-go delay |
//! | wall impact (`collide_wall`) | a free grain meets a wall | horizontal momentum with smooth walls; the wall takes the rest |
//! | chatter → riding (`plan_stick`) | the rebound series ends within `chatter_window` | the exact limit of the series (vertical only) |
//! | wall settling (`settle_speed`) | a grain with a pair contact meets a pushing wall slower than u_s·√(max(1, \|y″\|/g)) | plastic impact: only the wall's impulse (vertical, plus friction) |
//! | wall rest (`rest_speed`) | a grain with a pair contact rebounds off a pushing wall so slowly that its hop u²/(2\|y″\|) is below 4 ulps of its lab height, 4ε(\|z\| + d) (and at least below 10⁻⁸ √(gσ), scaled as u_s), and no chatter series ends there (r_n = 1, or r(v_n) → 1) | everything but that normal speed (energy within \|y″\|·4ε(\|z\| + d)); it rides from the impact |
//! | leaving from the wall (`leave_wall`) | a rider freed by a collision slower than the round-off of its lab height could make it (2\|y″\|δ ≥ u², and δ > 4ε·d, or δ ≤ 4ε(\|z\| + d) where that exceeds 16ε·d: a drive's amplitude well above σ) | everything but round-off: it puts the grain back at its wall exactly (y = ±d), where it rode, taking out the energy the round-off would add |
//! | riding pair | two riding grains touch | horizontal momentum (impulse in the plane; the walls take the vertical part); energy falls |
//! | enduring contact (`lean`, with `press_speed = 0`) | a free grain pressed into a riding one by the field meets it at zero normal speed (below 10⁻⁹ √(gσ)) | horizontal momentum exactly (the pair's centre of mass moves uniformly in the plane); energy in a static field; the rider's wall takes the vertical part; the start (the series' end, and the plastic stop of a grain sliding on the rider into its own wall) only loses energy |
//! | end of an enduring contact | an N_i vanishes, a grain reaches its own wall, or a grain from outside meets a member | nothing changes (positions and velocities continue; at its wall an ordinary impact follows; the others lean on, and the grain that let go is not joined back to them at once) |
//! | contact network (`press_speed = 0`) | an enduring contact would press a grain outside it at once | as the pressed contact at v_p = `lean::NETWORK_PRESS` = 0.01 |
//! | pressed contact (`press_speed`) | a free grain meets a riding one slower than v_p (scaled as u_s) | horizontal momentum (the rider recoils in the plane, its wall takes the vertical part); raises the wall-frame energy by at most ½v_p² |
//! | wedge | a free grain on its wall is pressed into it by a grain riding the other wall | horizontal momentum (plastic in the plane); energy falls |
//! | unwedge, release | a wedged grain's support is freed; a wall stops pushing | nothing changes (leaves at zero relative velocity) |
//!
//! A grain that never meets another only ever sees wall impacts, chatter riding and releases,
//! exactly as the single-grain map.
use super::cells::{min_image, NONE};
use super::lean::{Leaning, LEAN_SPEED, NETWORK_PRESS};
use super::schedule::Scan;
use super::state::{Mode, WallKind, NEVER};
use super::system::{System, WallHit};
use crate::impact::{Solver, VState};
use crate::kernel::{collide_pair, collide_wall, wall_rebound_1d, Material, Tangential, V3};
use crate::map::plan_stick;
use crate::time::PhaseTime;
use crate::wall::Side;

/// The least wall-rest speed (√(gσ) at 1 g, times √(|y″|/g)): a hop of height u²/(2|y″|) ≤
/// 5·10⁻¹⁷σ, below the round-off of a position in the gap (`System::rest_speed`).
pub const REST_SPEED: f64 = 1e-8;

/// The round-off of a lab height z that the wall rest allows for, in units of ε(|z| + d): a
/// grain with pair contacts has its wall-frame height rebuilt from its lab height z at each of
/// them, and the wall's offset is subtracted from z, so a hop lower than a few ulps of |z| + d
/// is not resolved.
const REST_ULPS: f64 = 4.0;

/// What the wall settling rule makes of a slow wall impact (`System::settles`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Settle {
    /// an ordinary rebound
    No,
    /// plastic; the grain rides its wall, which pushes it
    Ride,
    /// plastic; the grain rides its wall, held there by a riding grain on the other wall
    Wedge,
}

impl<S: Solver> System<S> {
    pub(super) fn wall_impact(&mut self, i: usize, side: Side) {
        let ws = self.preds[i].wall_state;
        let t = ws.t;
        self.sync(i, t);
        let u_in = ws.u;
        let kick = self.solver.kick(side);
        let had_contact = self.grains[i].contact;
        let how = if kick == 0.0 && had_contact { self.settles(i, &ws, side) } else { Settle::No };
        let settle = how != Settle::No;
        // a settling impact is plastic: no normal rebound, friction with the impulse of r_n = 0
        // r(v_n) only for a grain in a contact network: a lone grain keeps the single-grain
        // map's constant r_n, whose chatter series `plan_stick` sums exactly (with r → 1 at slow
        // impacts a chatter series would take ~10⁷ impacts to settle)
        let gw = if settle {
            Material { rn: 0.0, ..self.cfg.gw }
        } else if self.grains[i].contact {
            self.cfg.gw.at_speed((u_in - kick).abs(), self.cfg.v0)
        } else {
            self.cfg.gw
        };
        let gr = &mut self.grains[i];
        let n = V3::new(0.0, 0.0, side.normal());
        let v = V3::new(gr.v[0], gr.v[1], u_in);
        let (vh_in, w_in) = ([gr.v[0], gr.v[1]], gr.w);
        let mut taken = None;
        let u_out = match collide_wall(v, V3::from(gr.w), kick, n, &gw) {
            Some((v2, w2, branch)) => {
                gr.v[0] = v2.x;
                gr.v[1] = v2.y;
                gr.w = [w2.x, w2.y, w2.z];
                taken = Some(branch);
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
        if self.cfg.tc_walls {
            gr.last_hit = t;
        }
        if let Some(log) = self.wall_log.as_mut() {
            let vh_out = [gr.v[0], gr.v[1]];
            let w_out = gr.w;
            log.push(WallHit {
                grain: i as u32,
                side,
                t,
                u_in,
                u_out,
                vh_in,
                vh_out,
                w_in,
                w_out,
                settled: settle,
                branch: taken,
            });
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
        let mut plan =
            if kick == 0.0 { plan_stick(&self.solver, gw.rn, self.cfg.chatter_window, &vs, side, u_out) } else { None };
        if plan.is_none() && kick == 0.0 && had_contact && u_out * u_out < self.rest_speed_sq(ws.piece, t.tau, z) {
            // wall rest: a rebound (reached through pair contacts) off a wall that pushes, too
            // slow for its hop to show in a lab height. With r_n = 1 (or r(v_n) → 1) the series
            // never ends: 10⁹ and more impacts per period, or none apart at all. The grain
            // rests on the wall, as at the end of a chatter series. A lone grain never has
            // `contact`, so the single-grain map is untouched
            plan = plan_stick(&self.solver, gw.rn, self.cfg.chatter_window, &vs, side, 0.0);
        }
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
    pub(super) fn settles(&self, i: usize, ws: &VState, side: Side) -> Settle {
        let us = self.cfg.settle_speed * self.field_scale(ws.piece, ws.t.tau);
        // elastic walls (r_n = 1) are left alone: their rebounds never converge, nothing collapses
        if !(us > 0.0 && self.cfg.gw.rn < 1.0 && ws.u.abs() < us) {
            return Settle::No;
        }
        if self.solver.rel_accel(ws.piece, ws.t.tau) * side.normal() < 0.0 {
            return Settle::Ride;
        }
        let other = side.other();
        if self.grains[i].pressed && !self.riding_near(i, ws.t, |s| s == other).is_empty() {
            Settle::Wedge
        } else {
            Settle::No
        }
    }

    /// The wall-rest speed of a rebound off `side` at `t` (√(gσ)): a grain with a pair contact
    /// whose rebound off a wall that pushes it is slower rests on that wall (wall rest).
    pub fn rest_speed(&self, side: Side, t: PhaseTime) -> f64 {
        let z = self.side_y(side) + self.solver.wall_offset(t.tau);
        self.rest_speed_sq(self.solver.piece_of(t.tau), t.tau, z).sqrt()
    }

    /// The square of [`Self::rest_speed`] at lab height `z`: the speed u whose hop, of height
    /// u²/(2|y″|), is `REST_ULPS` ulps of |z| + d, the round-off of a wall-frame height rebuilt
    /// from z; at least `REST_SPEED` scaled with the field (a hop of 5·10⁻¹⁷σ). At the
    /// committed drives (|z| < σ) the first is 4.4·10⁻⁸ √(gσ) at 1 g; with an amplitude of
    /// 13σ, 1.6·10⁻⁷.
    #[inline]
    pub(super) fn rest_speed_sq(&self, piece: usize, tau: f64, z: f64) -> f64 {
        let field = self.solver.rel_accel(piece, tau).abs();
        // the larger of the hop over the round-off and (REST_SPEED · field_scale)²
        (2.0 * field * self.lab_round_off(z)).max(REST_SPEED * REST_SPEED * self.field_scale_sq(field))
    }

    /// √(|y″|/g), at least 1: the factor by which the contact speeds `settle_speed` and
    /// `press_speed` (set for 1 g) grow in the walls' frame at a relative acceleration y″, so
    /// that the hop they stand for, of height u²/(2|y″|), keeps the same size (1 without
    /// gravity).
    #[inline]
    pub(super) fn field_scale(&self, piece: usize, tau: f64) -> f64 {
        self.field_scale_sq(self.solver.rel_accel(piece, tau).abs()).sqrt()
    }

    /// The square of [`Self::field_scale`] at |y″| = `field`: |y″|/g, at least 1.
    #[inline]
    fn field_scale_sq(&self, field: f64) -> f64 {
        let g = self.g();
        if !(g > 0.0) {
            return 1.0;
        }
        (field / g).max(1.0)
    }

    /// The round-off of a wall-frame height rebuilt from lab height `z`: `REST_ULPS` ulps of
    /// |z| + d (the wall's offset is subtracted from z).
    #[inline]
    fn lab_round_off(&self, z: f64) -> f64 {
        REST_ULPS * f64::EPSILON * (z.abs() + self.d())
    }

    /// Grains within 1.001σ of grain `k` at `t` that ride a wall `side` accepts.
    pub(super) fn riding_near(&self, k: usize, t: PhaseTime, accept: impl Fn(Side) -> bool) -> Vec<usize> {
        self.near(k, t, 1.001, |j| matches!(self.grains[j].mode, Mode::Ride(s) if accept(s)))
    }

    /// Grains other than `k` whose centres lie within `reach` (σ) of k's at `t` (nearest
    /// periodic image) and that `accept` takes, each once, from the 3 × 3 cells around k.
    pub(super) fn near(&self, k: usize, t: PhaseTime, reach: f64, accept: impl Fn(usize) -> bool) -> Vec<usize> {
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
                    if ju != k && accept(ju) && !found.contains(&ju) {
                        let (rj, _) = self.pos_at(ju, t);
                        let mut dr = [rj[0] - rk[0], rj[1] - rk[1], rj[2] - rk[2]];
                        dr[0] = min_image(dr[0], self.cfg.lx);
                        dr[1] = min_image(dr[1], self.cfg.ly);
                        if dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2] < reach * reach {
                            found.push(ju);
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
    pub(super) fn ride_wall(&mut self, i: usize, side: Side, t: PhaseTime) {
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

    pub(super) fn release(&mut self, i: usize) {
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

    pub(super) fn pair_collision(&mut self, i: usize, j: usize, t: PhaseTime) {
        // a grain met while it leans ends its enduring contact here; the partner it leaves is
        // predicted once the collision is done
        if self.n_lean == 0 {
            self.collide(i, j, t);
            return;
        }
        let left = [self.break_lean(i, t), self.break_lean(j, t)];
        // a rider met while grains lean on it: they may be joined by the grain meeting it
        self.lean_join = (NONE, Vec::new());
        for (r, fs) in left.iter().flatten() {
            if *r == i || *r == j {
                self.lean_join = (*r as u32, fs.clone());
            }
        }
        self.collide(i, j, t);
        self.lean_join = (NONE, Vec::new());
        for (r, fs) in left.into_iter().flatten() {
            for k in fs.into_iter().chain([r]) {
                if k != i && k != j {
                    self.predict(k, t, Scan::All, NONE);
                }
            }
        }
    }

    #[inline(always)]
    fn collide(&mut self, i: usize, j: usize, t: PhaseTime) {
        self.sync(i, t);
        self.sync(j, t);
        let (gi, gj) = (self.grains[i], self.grains[j]);
        let mut dr = [gi.r[0] - gj.r[0], gi.r[1] - gj.r[1], gi.r[2] - gj.r[2]];
        dr[0] = min_image(dr[0], self.cfg.lx);
        dr[1] = min_image(dr[1], self.cfg.ly);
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
        let p = self.period();
        let tc =
            self.cfg.tc > 0.0 && (t.since(&gi.last_hit, p) < self.cfg.tc || t.since(&gj.last_hit, p) < self.cfg.tc);
        if gi.mode != Mode::Free && gj.mode != Mode::Free {
            self.riding_pair(i, j, n, t, tc);
            return;
        }
        self.grains[i].pressed = false;
        self.grains[j].pressed = false;
        let vn = -(V3::from(gi.v) - V3::from(gj.v)).dot(&n);
        let mat = if tc { Material::smooth(1.0) } else { self.cfg.gg.at_speed(vn, self.cfg.v0) };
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
                a.last_hit = t;
                let b = &mut self.grains[j];
                b.v = [o.v2.x, o.v2.y, o.v2.z];
                b.w = [o.w2.x, o.w2.y, o.w2.z];
                b.last_hit = t;
            }
            None => {
                // touching without approaching: no impulse, both trajectories stay as they are
                // (freeing a riding grain here would only put it back on its wall at once)
                self.counts.pair_graze += 1;
                self.predict(i, t, Scan::All, j as u32);
                self.predict(j, t, Scan::All, i as u32);
                return;
            }
        }
        let was_riding = [gi.mode != Mode::Free, gj.mode != Mode::Free];
        for k in [i, j] {
            self.grains[k].stamp += 1;
            self.set_free(k, t);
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
    /// wall behind it) keeps riding. `n` points from j to i. The kicks stand for the enduring
    /// frictionless contact of hard spheres (the free grain sliding on the riding one until the
    /// normal force vanishes) and converge onto it as `press_speed` → 0 (tests/edmd_slide.rs).
    pub(super) fn pressed(&mut self, i: usize, j: usize, n: V3, t: PhaseTime) -> Option<()> {
        let (mi, mj) = (self.grains[i].mode, self.grains[j].mode);
        let (f, r, nf, side_r) = match (mi, mj) {
            (Mode::Free, Mode::Ride(s)) => (i, j, n, s),
            (Mode::Ride(s), Mode::Free) => (j, i, -n, s),
            _ => return None,
        };
        let scale = self.field_scale(self.solver.piece_of(t.tau), t.tau);
        let mut vs = self.cfg.press_speed * scale;
        let (mut vf, mut vr) = (V3::from(self.grains[f].v), V3::from(self.grains[r].v));
        let mut wn = (vf - vr).dot(&nf);
        let mut network = false;
        if self.leaning() && wn > -LEAN_SPEED * scale && nf.z * side_r.normal() > 0.0 {
            // the valve is off: the collision series has converged, the pair stays in contact
            match self.lean_on(f, r, side_r, t) {
                Leaning::Started => {
                    self.grains[f].pressed = false;
                    return Some(());
                }
                Leaning::NotPressed => {
                    // a contact at zero normal speed that the field does not press: F is
                    // leaving R (its normal force has vanished). What is left of the approach
                    // is stopped as by the valve at v_p = 0 (R recoils in the plane, its wall
                    // takes the vertical part) and the two part on their own. A collision here
                    // would free R for a vanishing impulse, its wall would put it back at once
                    // and the pair would meet again at the same instant, for ever
                    self.counts.pair_graze += 1;
                    self.stop_approach(f, r, nf, wn.min(0.0), 0.0, t);
                    return Some(());
                }
                Leaning::Declined => {}
                Leaning::Network => {
                    network = true;
                    vs = NETWORK_PRESS * scale;
                    (vf, vr) = (V3::from(self.grains[f].v), V3::from(self.grains[r].v));
                    wn = (vf - vr).dot(&nf);
                }
            }
        }
        // the riding grain's wall must be able to take the vertical part of −J nf
        if !(wn > -vs) || vs <= 0.0 || nf.z * side_r.normal() < 0.0 {
            return None;
        }
        self.counts.pair_pressed += 1;
        self.counts.lean_network += network as u64;
        if let Some(side) = self.wedged(f, nf, t) {
            self.wedge(f, r, nf, side, t);
            return Some(());
        }
        self.stop_approach(f, r, nf, wn, vs, t);
        Some(())
    }

    /// Free grain `f` meets grain `r` riding its wall at normal speed `wn` (`nf` from r to f):
    /// impulse J nf on f and −J nf on r, whose wall takes the vertical part, so that they part
    /// at normal speed `vs`. r recoils in the plane only, so the normal separation speed gains
    /// J(1 + |nf_h|²); horizontal momentum is kept, and r keeps riding.
    fn stop_approach(&mut self, f: usize, r: usize, nf: V3, wn: f64, vs: f64, t: PhaseTime) {
        let vf = V3::from(self.grains[f].v);
        let nh = V3::new(nf.x, nf.y, 0.0);
        let jmp = (vs - wn) / (1.0 + nh.norm_squared());
        let v2 = vf + jmp * nf;
        let gf = &mut self.grains[f];
        gf.v = [v2.x, v2.y, v2.z];
        gf.stamp += 1;
        gf.pressed = true;
        let (z, vz) = (gf.r[2], gf.v[2]);
        self.preds[f].vs = self.wall_frame(t, z, vz);
        let gr = &mut self.grains[r];
        gr.v[0] -= jmp * nh.x;
        gr.v[1] -= jmp * nh.y;
        gr.stamp += 1;
        self.defer_wall(f);
        self.predict(f, t, Scan::All, r as u32);
        self.predict(r, t, Scan::All, f as u32);
    }

    /// Free grain `f` leans on riding grain `r` (with the grains that were leaning on `r` when
    /// this collision freed them).
    #[cold]
    #[inline(never)]
    fn lean_on(&mut self, f: usize, r: usize, side: Side, t: PhaseTime) -> Leaning {
        let mut fs: Vec<usize> = Vec::new();
        if self.lean_join.0 == r as u32 {
            fs.extend(self.lean_join.1.iter().copied());
        }
        fs.push(f);
        self.start_lean(&fs, r, side, t, false, NONE)
    }

    /// Two riding grains meet (`n` from j to i; their vertical velocities are equal, the
    /// walls' own). Each is pressed into its wall by the other (opposite walls: the vertical
    /// part of ±J n points into each one's wall; same wall: n is horizontal), so the walls take
    /// the vertical impulse and the collision acts in the plane: J = −(1 + e)(Δv·n)/(2|n_h|²)
    /// along n_h, with e = r_n (1 under the TC model), frictionless (spins frozen, as while
    /// riding). Both keep riding: freeing them would only start a zero-time series of wall
    /// impacts and re-settling.
    pub(super) fn riding_pair(&mut self, i: usize, j: usize, n: V3, t: PhaseTime, tc: bool) {
        let (gi, gj) = (self.grains[i], self.grains[j]);
        let dv = V3::from(gi.v) - V3::from(gj.v);
        let wn = dv.x * n.x + dv.y * n.y;
        let nh2 = n.x * n.x + n.y * n.y;
        if wn < 0.0 && nh2 > 0.0 {
            let e = if tc { 1.0 } else { self.cfg.gg.at_speed(-wn, self.cfg.v0).rn };
            let k = -0.5 * (1.0 + e) * wn / nh2;
            self.counts.pair += 1;
            if tc {
                self.counts.pair_tc += 1;
            }
            self.counts.pair_riding += 1;
            let a = &mut self.grains[i];
            a.v[0] += k * n.x;
            a.v[1] += k * n.y;
            a.last_hit = t;
            let b = &mut self.grains[j];
            b.v[0] -= k * n.x;
            b.v[1] -= k * n.y;
            b.last_hit = t;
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
    pub(super) fn wedged(&self, f: usize, nf: V3, t: PhaseTime) -> Option<Side> {
        let vs = self.preds[f].vs;
        let d = self.d();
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
    pub(super) fn wedge(&mut self, f: usize, r: usize, nf: V3, side: Side, t: PhaseTime) {
        self.counts.wedge += 1;
        // f takes its wall's vertical velocity (its wall's impulse), then the two meet
        // plastically in the plane (equal and opposite impulses along nf_h; |nf_h| ≥ 0.6
        // since the walls are < 1σ apart)
        let vr = V3::from(self.grains[r].v);
        let mut v = V3::from(self.grains[f].v);
        v.z = self.solver.wall_velocity(t.tau);
        let wn = (v - vr).dot(&nf);
        let nh2 = nf.x * nf.x + nf.y * nf.y;
        let k = if wn < 0.0 { -0.5 * wn / nh2 } else { 0.0 };
        v.x += k * nf.x;
        v.y += k * nf.y;
        let gf = &mut self.grains[f];
        gf.v = [v.x, v.y, v.z];
        gf.stamp += 1;
        gf.pressed = true;
        self.ride_wall(f, side, t);
        let gr = &mut self.grains[r];
        gr.v[0] -= k * nf.x;
        gr.v[1] -= k * nf.y;
        gr.stamp += 1;
        self.predict(f, t, Scan::All, r as u32);
        self.predict(r, t, Scan::All, f as u32);
    }

    /// Grain `k`, synced to `t`, flies free from there: its wall-frame state is rebuilt from its
    /// lab state, and a grain that rode a wall leaves from it (`leave_wall`).
    #[inline(always)]
    pub(super) fn set_free(&mut self, k: usize, t: PhaseTime) {
        let was = self.grains[k].mode;
        self.set_mode(k, Mode::Free);
        let (z, vz) = (self.grains[k].r[2], self.grains[k].v[2]);
        self.preds[k].vs = self.wall_frame(t, z, vz);
        if let Mode::Ride(side) = was {
            self.leave_wall(k, side);
        }
    }

    /// A grain that rode wall `side` and leaves it slower than the round-off of its height
    /// could make it leaves from the wall itself (y = ±d exactly). Its wall-frame state is
    /// rebuilt from its lab height, which carries the round-off of the wall's offset: an ulp of
    /// 1.8·10⁻¹⁵σ at A = 13σ, against the few 10⁻¹⁷σ of a position in the gap that the
    /// zero-speed thresholds allow for. Starting ε inside the gap, a grain leaving at u falls
    /// back with √(u² + 2|y″|ε); where that is mostly round-off it came back faster than it
    /// left (a rebound of 7·10⁻⁷ returned at 4.5·10⁻⁶ √(gσ) in a field of 1.5·10⁴ g, settled,
    /// was freed again, and the cycle repeated at one instant). So is a height inside the
    /// round-off of the lab height, `REST_ULPS` ulps of |z| + d, where that round-off is over
    /// four times the gap's (|z| + d > 4d: an amplitude above 3d): a rider freed at rest by a
    /// grain pressed onto it at 44 g under a lid at 15.7σ started 2.5·10⁻¹⁶σ inside, fell
    /// back at 1.5·10⁻⁷ √(gσ) and settled while the grain on it, falling as far, met it
    /// again at that speed, elastic under the TC model, every 8·10⁻¹⁰ T for ever. A height
    /// within 4ε·d of the wall (ε the machine epsilon: the round-off of a drive of amplitude up
    /// to about σ) or a faster grain is kept as rebuilt.
    fn leave_wall(&mut self, k: usize, side: Side) {
        let y = self.side_y(side);
        let vs = self.preds[k].vs;
        let inside = (vs.y - y) * side.normal();
        let d = self.d();
        let gap_ulps = 4.0 * f64::EPSILON * d;
        if !(inside > 0.0) || 2.0 * self.solver.rel_accel(vs.piece, vs.t.tau).abs() * inside < vs.u * vs.u {
            return;
        }
        let round_off = inside > gap_ulps || {
            let lab = self.lab_round_off(y + self.solver.wall_offset(vs.t.tau));
            lab > 4.0 * gap_ulps && inside <= lab
        };
        if round_off {
            self.preds[k].vs.y = y;
        }
    }

    /// Free the wedged grains (riding a wall that does not push them) in contact with grain
    /// `k`, which a collision has just freed from riding: their support is gone, so they leave
    /// their wall with zero relative velocity at `t`.
    pub(super) fn unwedge(&mut self, k: usize, t: PhaseTime) {
        let a = self.solver.rel_accel(self.solver.piece_of(t.tau), t.tau);
        let found = self.riding_near(k, t, |s| a * s.normal() >= 0.0);
        for j in found {
            self.sync(j, t);
            self.grains[j].stamp += 1;
            self.set_free(j, t);
            self.compute_wall(j);
            self.predict(j, t, Scan::All, NONE);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::system::{Config, System};
    use crate::impact::{Column, ParabolicSolver, Solver};
    use crate::kernel::Material;
    use crate::wall::Parabolic;

    /// Contact speeds scale as √(|y″|/g): on the parabolic profile β = 0.9, A = 0.29σ, ω̃ = 10
    /// (Fig. 5) the walls' acceleration is ∓2Aω²/(β²π²) = ∓7.25 g on the two arcs of the down
    /// stroke and ±2Aω²/((1−β)²π²) = ±588 g on those of the up stroke, so |y″| = |g + Aα″| is
    /// 6.25 g on the first arc, 589 g and 587 g on the up stroke's.
    #[test]
    fn contact_speeds_grow_with_the_square_root_of_the_field() {
        let (amp, omega, beta) = (0.29, 10.0, 0.9);
        let s = ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(1.8, 1.0));
        let t = s.period();
        let cfg = Config {
            lx: 10.0,
            ly: 10.0,
            horizon: t,
            tc: 0.0,
            tc_walls: false,
            v0: 0.0,
            chatter_window: 1e-9,
            press_speed: 0.01,
            settle_speed: 0.01,
            gg: Material::smooth(0.5),
            gw: Material::smooth(0.5),
        };
        let sys = System::new(s, cfg, &[[5.0, 5.0, 0.0]], &[[0.0; 3]], &[[0.0; 3]]);
        let pi2 = std::f64::consts::PI.powi(2);
        let down = 2.0 * amp * omega * omega / (beta * beta * pi2);
        let up = 2.0 * amp * omega * omega / ((1.0 - beta) * (1.0 - beta) * pi2);
        for (tau, want) in
            [(0.2 * t, (down - 1.0).sqrt()), (0.92 * t, (up + 1.0).sqrt()), (0.97 * t, (up - 1.0).sqrt())]
        {
            let k = sys.solver.piece_of(tau);
            approx::assert_relative_eq!(sys.field_scale(k, tau), want, max_relative = 1e-12);
        }
        // a weak field never lowers the speeds set for 1 g
        let weak = ParabolicSolver::new(Parabolic::new(0.01, 3.0, 0.5), Column::new(1.8, 1.0));
        let tw = weak.period();
        let sys = System::new(weak, Config { horizon: tw, ..cfg }, &[[5.0, 5.0, 0.0]], &[[0.0; 3]], &[[0.0; 3]]);
        assert_eq!(sys.field_scale(0, 0.1 * tw), 1.0);
    }
}
