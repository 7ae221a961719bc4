//! What each grain does next: its wall flight (computed, or deferred behind a lower bound),
//! its earliest pair contact (a scan of the neighbouring cells) and its next cell crossing;
//! the earliest of the three is its queue entry.
use super::cells::NONE;
use super::lanes::{precedes, Probe, LANES};
use super::lean::LEAN_SPEED;
use super::predict::{free_riding, linear, Search};
use super::queue::Key;
use super::state::{Mode, Next, WallKind, NEVER};
use super::system::{after, earlier, System};
use crate::impact::{Flight, Solver};
use crate::time::PhaseTime;
use crate::wall::Side;

/// A free–riding or leaning pair that has just touched (a collision, a graze, a let-go) is not
/// met again within this time (√(σ/g)): a contact found sooner is the same one, seen again
/// through the round-off of a search that starts at zero gap and zero normal speed.
const REGRAZE: f64 = 1e-12;

/// Two riders touching whose approach h·w (in the plane: their vertical motion is the walls')
/// lies within the round-off of their velocities, 4ε(|v_i| + |v_j|) (L¹ norms of the
/// horizontal parts, |h| ≤ 1): at rest against each other, not a collision. Whether such a
/// pair approaches is decided by round-off, and a rider between two such neighbours (a floor
/// rider between two lid riders) met them in turn at one instant for ever, elastic under the
/// TC model. Not meeting them lets the pair close at most at that round-off speed.
#[inline]
fn still(h: [f64; 2], w: [f64; 2], vi: [f64; 3]) -> bool {
    let b = h[0] * w[0] + h[1] * w[1];
    // |v_j| from v_i and w = v_i − v_j
    let vj = [vi[0] - w[0], vi[1] - w[1]];
    let scale = vi[0].abs() + vi[1].abs() + vj[0].abs() + vj[1].abs();
    b > -4.0 * f64::EPSILON * scale
}

/// Which cells to scan when predicting a grain's pair events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Scan {
    All,
    /// only the column/row entered by a crossing along `axis` in direction `dir`
    Edge(u8, i8),
}

impl<S: Solver> System<S> {
    /// Predict the next wall event of a free grain from its vertical state.
    pub(super) fn compute_wall(&mut self, i: usize) {
        let p = &mut self.preds[i];
        let mut st = p.vs;
        let horizon = self.solver.horizon_from(&st, self.cfg.horizon);
        let kind = match self.solver.flight_cached(&mut st, horizon, &mut p.phase) {
            Flight::Impact { side, .. } => WallKind::Impact(side),
            Flight::Unconverged { side, .. } => {
                self.counts.unconverged += 1;
                WallKind::Impact(side)
            }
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
    pub(super) fn defer_wall(&mut self, i: usize) {
        if !(self.accel_bound > 0.0) {
            self.compute_wall(i);
            return;
        }
        let (m2, inv_m) = (2.0 * self.accel_bound, 1.0 / self.accel_bound);
        let (d, horizon, period) = (self.d(), self.cfg.horizon, self.period());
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

    /// Recompute grain `i`'s pair and crossing predictions and its queue entry. `exclude`: a
    /// partner it just collided with (a zero-time re-collision with it is round-off).
    pub(super) fn predict(&mut self, i: usize, now: PhaseTime, scan: Scan, exclude: u32) {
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
        let leans_live = self.n_lean > 0;
        let i_lean = leans_live && matches!(self.grains[i].mode, Mode::Lean(_));
        let all_free = i_free && self.n_riding == 0;
        let (grains, free, next) = (&self.grains[..], &self.free[..], self.cells.links());
        let (preds, period, horizon) = (&self.preds[..], self.period(), self.pair_horizon());
        let i_span = if i_free { 0.0 } else { preds[i].wall_t.since(&now, period).min(horizon) };
        // the heights of grains riding the bottom and the top wall now (a riding i only)
        let ride_z = if i_free {
            [0.0; 2]
        } else {
            let off = self.solver.wall_offset(now.tau);
            [self.side_y(Side::Bottom) + off, self.side_y(Side::Top) + off]
        };
        let probe = Probe { ri, vi, now_tau: now.tau, g: self.g(), pz: self.period_or_0, exclude };
        let mut best = (best_s, best_j);
        let lanes = &mut self.lanes;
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
                            let k = lanes.m;
                            lanes.j[k] = j;
                            lanes.dn[k] = (now.n - gj.t.n) as f64;
                            lanes.tau[k] = gj.t.tau;
                            for a in 0..3 {
                                lanes.r[a][k] = gj.r[a];
                                lanes.v[a][k] = gj.v[a];
                            }
                            lanes.shift[0][k] = sx;
                            lanes.shift[1][k] = sy;
                            lanes.m = k + 1;
                            if lanes.m == LANES {
                                lanes.flush(&probe, &mut best);
                            }
                        } else if leans_live && (i_lean || matches!(grains[ju].mode, Mode::Lean(_))) {
                            // a leaning grain moves on its contact's track: searched below
                            // (not against the grains it leans on or that lean on it: the track
                            // keeps them touching)
                            lanes.slow.push((j, [sx, sy]));
                        } else {
                            // a pair with a rider is ruled out here when it stays horizontally
                            // apart: until the rider's release (or the horizon) for a free and a
                            // riding grain, as their contact search would; for ever for two
                            // riders, whose separation is linear in time
                            let gj = &grains[ju];
                            let xy = gj.xy_after(now.since(&gj.t, period));
                            let h = [ri[0] - xy[0] - sx, ri[1] - xy[1] - sy];
                            let w = [vi[0] - gj.v[0], vi[1] - gj.v[1]];
                            if let (false, Mode::Ride(side)) = (i_free, gj.mode) {
                                // two riders: both move with the walls, so their vertical
                                // separation is fixed and the contact is the linear root (with
                                // the heights `pos_at` gives, hoisted out of the loop)
                                let zj = if side == Side::Bottom { ride_z[0] } else { ride_z[1] };
                                if let Some(s) = linear([h[0], h[1], ri[2] - zj], [w[0], w[1], 0.0]) {
                                    if !(j == exclude && s == 0.0)
                                        && precedes(s, j, best)
                                        && !(s == 0.0 && still(h, w, vi))
                                    {
                                        best = (s, j);
                                    }
                                }
                                j = next[ju];
                                continue;
                            }
                            let span = if i_free { preds[ju].wall_t.since(&now, period).min(horizon) } else { i_span };
                            if !horizontally_apart(h, w, span) {
                                lanes.slow.push((j, [sx, sy]));
                            }
                        }
                    }
                    j = next[ju];
                }
            }
        }
        lanes.flush(&probe, &mut best);
        if leans_live {
            // not against the grains i leans on or that lean on i
            let (grains, leans) = (&self.grains, &self.leans);
            self.lanes.slow.retain(|&(j, _)| !lean_tied(grains, leans, i, j as usize));
        }
        for k in 0..self.lanes.slow.len() {
            let (j, shift) = self.lanes.slow[k];
            // a free–riding pair: the free grain's flight ends the search window, so a pending
            // flight is computed now and kept (the same call from the same state as later)
            let f = if i_free { i } else { j as usize };
            if self.preds[f].wall_kind == WallKind::Pending {
                self.compute_wall(f);
            }
            let (s, jj) = match self.pair_time(i, j as usize, ri, vi, shift, now, j == exclude) {
                // a re-check of an undecided search is a partner-less pair event
                Some((s, recheck)) => (s, if recheck { NONE } else { j }),
                None => (f64::INFINITY, j),
            };
            if precedes(s, jj, best) {
                best = (s, jj);
            }
        }
        self.lanes.slow.clear();
        let (best_s, mut best_j) = best;
        let mut best_t = if best_s.is_finite() { after(now, best_s, self.period()) } else { NEVER };
        let mut best_stamp = if best_j == NONE { 0 } else { self.grains[best_j as usize].stamp };
        if let Scan::Edge(..) = scan {
            // the pair event predicted before the crossing stays if it is still first, with the
            // partner's stamp of its prediction (it is dropped as stale if the partner changed)
            let (old_t, old_j) = (self.preds[i].pair_t, self.preds[i].partner);
            if earlier(old_t, best_t) || (old_t == best_t && old_j < best_j) {
                best_t = old_t;
                best_j = old_j;
                best_stamp = self.preds[i].partner_stamp;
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
        p.partner_stamp = best_stamp;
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

    /// Contact time of grains i (at `ri`, `vi` at `now`) and j (image shifted by `shift`), one
    /// free and one riding a wall: the conservative search of `free_riding`.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pair_time(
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
        if self.n_lean > 0 && (matches!(mi, Mode::Lean(_)) || matches!(mj, Mode::Lean(_))) {
            let (end_i, end_j) = (self.preds[i].wall_t, self.preds[j].wall_t);
            let end = if earlier(end_i, end_j) { end_i } else { end_j };
            let window = end.since(&now, self.period()).min(self.pair_horizon()).max(0.0);
            return match self.lean_pair(i, j, shift, now, window, dr, dv) {
                Search::Contact(s) if just_collided && s <= REGRAZE => Some((self.retouch(dv), true)),
                Search::Contact(s) => Some((s, false)),
                Search::Recheck(s) => Some((s, true)),
                _ => None,
            };
        }
        // F − R with F the free one: +1 if i is F
        let sg = if mi == Mode::Free { 1.0 } else { -1.0 };
        let s = match (mi, mj) {
            (Mode::Free, Mode::Ride(side)) | (Mode::Ride(side), Mode::Free) => {
                let (f, r) = if mi == Mode::Free { (i, j) } else { (j, i) };
                let (zf, vf) = if f == i { (ri[2], vi[2]) } else { (rj[2], vj[2]) };
                // f's flight is computed (`predict` did it), not pending
                debug_assert!(self.preds[f].wall_kind != WallKind::Pending);
                let (end_f, end_r) = (self.preds[f].wall_t, self.preds[r].wall_t);
                let end = if earlier(end_f, end_r) { end_f } else { end_r };
                // up to the free grain's next wall event (its impact, or where its flight's
                // horizon, rounded up by its solver, ends): it is timed afresh there
                let window = end.since(&now, self.period()).min(self.pair_horizon());
                match free_riding(
                    &self.solver,
                    [sg * dr[0], sg * dr[1]],
                    [sg * dv[0], sg * dv[1]],
                    zf,
                    vf,
                    self.g(),
                    self.side_y(side),
                    now.tau,
                    &self.m_z,
                    self.d(),
                    window.max(0.0),
                ) {
                    Search::Contact(s) => Some(s),
                    Search::None => None,
                    Search::Recheck(s) => return Some((s, true)),
                }
            }
            // two free grains are timed in the lanes, two riders in the scan
            _ => unreachable!("pair_time is for a free and a riding grain"),
        }?;
        if s <= REGRAZE && (just_collided || self.leaving_rider(dr, dv, sg, now)) {
            return Some((self.retouch(dv), true));
        }
        Some((s, false))
    }

    /// With enduring contacts on (`press_speed = 0`): does a free grain F found touching a rider
    /// R (`dr`, `dv`: i − j, `sg` = +1 if i is F) at zero normal speed (below `LEAN_SPEED`,
    /// scaled) leave it, the field not pressing it in? Without a contact force F − R = q moves
    /// with q·q″ = y″q_z, against −|q′|² on the sphere |q| = σ: F leaves where
    /// y″q_z + |q′|² ≥ 0 (the normal force of its enduring contact would not be positive).
    /// Such a pair, like one that has just let go, is timed again after `retouch`: its gap opens
    /// at second order or slower, which a search from the contact cannot resolve, and met now it
    /// would only graze again.
    #[cold]
    #[inline(never)]
    fn leaving_rider(&self, dr: [f64; 3], dv: [f64; 3], sg: f64, now: PhaseTime) -> bool {
        if !self.leaning() {
            return false;
        }
        let norm = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
        let wn = (dr[0] * dv[0] + dr[1] * dv[1] + dr[2] * dv[2]) / norm;
        let piece = self.solver.piece_of(now.tau);
        if !(wn.abs() < LEAN_SPEED * self.field_scale(piece, now.tau)) {
            return false;
        }
        let qz = sg * dr[2] / norm;
        let v2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
        self.solver.rel_accel(piece, now.tau) * qz + v2 >= 0.0
    }

    /// The longest a pair with a free grain is timed for: a free grain's flight, searched one
    /// horizon at a time, may run past `cfg.horizon` to where its solver stops at no cost.
    #[inline(always)]
    fn pair_horizon(&self) -> f64 {
        self.solver.horizon_bound(self.cfg.horizon)
    }

    /// When the search of a pair that has just touched finds that contact again (within
    /// `REGRAZE`), the pair is searched again after this delay instead of being left out until
    /// one of the two has another event: after a let-go the gap opens only at third order, so a
    /// search from the contact cannot see past it, and a grain that rides on for good could
    /// otherwise be met again unseen. The delay, 10⁻³ of the time the field or the relative
    /// motion takes to change the contact (at most T/2000), is far shorter than any re-contact
    /// of a pair that is separating; a pair still touching then is a contact, and is resolved.
    fn retouch(&self, dv: [f64; 3]) -> f64 {
        let speed = (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]).sqrt();
        let scale = self.accel_bound.max(self.g()).max(1e-300).sqrt();
        let h = 1e-3 / scale.max(speed);
        if self.period().is_finite() {
            h.min(self.period() / 2000.0)
        } else {
            h
        }
    }

    /// Next cell crossing of grain i after `now`: (time, (axis, direction)).
    pub(super) fn crossing(&self, i: usize, now: PhaseTime) -> (PhaseTime, (u8, i8)) {
        let gr = &self.grains[i];
        let p = self.period();
        if self.n_lean > 0 && matches!(gr.mode, Mode::Lean(_)) {
            return match self.lean_crossing(i, now) {
                Some((s, c)) => (after(now, s, p), c),
                None => (NEVER, (0, 1)),
            };
        }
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
}

/// Whether grains i and j are held together by a leaning contact (one leans on the other), so
/// that no pair event is predicted between them.
#[inline(never)]
#[cold]
fn lean_tied(grains: &[super::state::Grain], leans: &[Option<super::lean::Lean>], i: usize, j: usize) -> bool {
    match (grains[i].mode, grains[j].mode) {
        (Mode::Lean(a), Mode::Lean(b)) if a == b => {
            let l = leans[a as usize].as_ref().expect("slot");
            l.st.r == i as u32 || l.st.r == j as u32
        }
        _ => false,
    }
}

/// Whether |h + w s|² stays above 1 + 1e-6 for every s ∈ [0, span]: a horizontal separation `h`
/// changing at the rate `w` keeps two grains out of contact. (The margin keeps the free–riding
/// search, which counts f < 1e-13 as a contact, well away from the decision.)
#[inline]
fn horizontally_apart(h: [f64; 2], w: [f64; 2], span: f64) -> bool {
    let a = w[0] * w[0] + w[1] * w[1];
    let b = h[0] * w[0] + h[1] * w[1];
    let s = if a > 0.0 && b < 0.0 { (-b / a).min(span.max(0.0)) } else { 0.0 };
    let (x, y) = (h[0] + w[0] * s, h[1] + w[1] * s);
    x * x + y * y > 1.0 + 1e-6
}

#[cfg(test)]
mod tests {
    use super::horizontally_apart;

    #[test]
    fn horizontal_rejection_is_exact() {
        // passing by at closest distance b (reached at s = 2): apart iff b² > 1 + 1e-6
        for (b, apart) in [(1.01, true), (0.99, false), (1.0, false), (1.0000006, true)] {
            assert_eq!(horizontally_apart([-2.0, b], [1.0, 0.0], 10.0), apart, "b = {b}");
        }
        // the closest approach lies beyond the span: only the distance at its end counts
        assert!(horizontally_apart([-2.0, 0.0], [1.0, 0.0], 0.9));
        assert!(!horizontally_apart([-2.0, 0.0], [1.0, 0.0], 1.0));
        // receding, or at rest: the distance now decides
        assert!(horizontally_apart([1.5, 0.0], [1.0, 0.0], 100.0));
        assert!(!horizontally_apart([0.9, 0.0], [1.0, 0.0], 100.0));
        assert!(horizontally_apart([0.0, 1.2], [0.0, 0.0], 100.0));
        // against a brute-force scan of the span
        let mut x = 0.5f64;
        for _ in 0..2000 {
            let mut r = || {
                x = (x * 3.9 * (1.0 - x)).clamp(1e-9, 1.0 - 1e-9);
                4.0 * x - 2.0
            };
            let (h, w, span) = ([r(), r()], [r(), r()], 1.0 + 0.5 * r());
            let min = (0..=20_000)
                .map(|k| {
                    let s = span * k as f64 / 20_000.0;
                    (h[0] + w[0] * s).powi(2) + (h[1] + w[1] * s).powi(2)
                })
                .fold(f64::INFINITY, f64::min);
            if (min - 1.0).abs() > 1e-3 {
                assert_eq!(horizontally_apart(h, w, span), min > 1.0, "h {h:?} w {w:?} span {span}");
            }
        }
    }
}
