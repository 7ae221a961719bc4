//! Pseudo-arclength continuation of a periodic orbit of the impact map in one parameter, with
//! its bifurcations located on the branch: period doubling (a multiplier through −1, with
//! branch switching onto the doubled orbit), fold (+1), Neimark–Sacker (a complex pair through
//! the unit circle), and the non-smooth ends of the orbit (grazing, chattering onset, sticking,
//! border crossings of the parabolic profile's joints).
//!
//! Unknowns z = (θ₀, v₀/V, λ/Λ): start phase in periods, start velocity and parameter in the
//! fixed scales V (1 + Aω at the start) and Λ (|λ₀|, at least 1e-3). Equations: the cycle residual
//! F = P^m(t₀, v₀) − (t₀ + nT, v₀) scaled the same way. ∂F/∂(θ₀, v₀) is the exact Jacobian;
//! ∂F/∂λ is a central difference of the exact residual (step 1e-6 Λ: the residual is exact to
//! round-off, so the difference is good to ~1e-9 relative, which slows Newton's quadratic
//! convergence to a fast linear one but does not move the solution).
use super::cycle::{eval, has_joints, Cycle, Eval, Fail, Family};
use super::jacobian::{multipliers_with_det, Mat2};
use super::linalg::{null_vector, solve};
use crate::impact::Solver;
use crate::with_solver;

/// What happens at a located point of a branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// A real multiplier through −1.
    PeriodDoubling,
    /// A real multiplier through +1 where the branch turns back in the parameter.
    Fold,
    /// A real multiplier through +1 where the branch goes on in the parameter: other branches
    /// meet it there (a symmetry-breaking pitchfork, or a transcritical point), and it changes
    /// stability.
    BranchPoint,
    /// A complex pair through the unit circle (det M = 1 while complex).
    NeimarkSacker,
    /// A flight touches a wall with zero relative velocity: the wall sequence changes.
    Grazing,
    /// An impact's relative velocity goes to zero: chattering begins.
    Chatter,
    /// The grain starts riding a wall.
    Sticking,
    /// An impact crosses a joint of the parabolic profile (its wall acceleration jumps).
    Border,
    /// The end of the requested parameter range.
    RangeEnd,
    /// The point budget is spent, or the corrector failed for an unexplained reason.
    Stopped,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            EventKind::PeriodDoubling => "period_doubling",
            EventKind::Fold => "fold",
            EventKind::BranchPoint => "branch_point",
            EventKind::NeimarkSacker => "neimark_sacker",
            EventKind::Grazing => "grazing",
            EventKind::Chatter => "chatter",
            EventKind::Sticking => "sticking",
            EventKind::Border => "border",
            EventKind::RangeEnd => "range_end",
            EventKind::Stopped => "stopped",
        }
    }
}

/// One point of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchPoint {
    pub lam: f64,
    /// Start phase θ₀ (periods) and lab start velocity v₀.
    pub x: [f64; 2],
    pub eval: Eval,
    /// Multipliers (re, im), larger modulus first.
    pub mult: [(f64, f64); 2],
    pub stable: bool,
    pub event: Option<EventKind>,
    z: [f64; 3],
    tangent: [f64; 3],
}

impl BranchPoint {
    /// The test functions (1 + tr M + det M, 1 − tr M + det M, det M − 1 while complex): each
    /// vanishes at a period doubling, fold and Neimark–Sacker point. (Along any cycle of a
    /// dissipative grain det M = r_n^{2m} < 1, so the third never vanishes for r_n < 1.)
    pub fn tests(&self) -> [f64; 3] {
        tests_of(&self.eval.mono)
    }
}

fn tests_of(m: &Mat2) -> [f64; 3] {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let ns = if tr * tr < 4.0 * det { det - 1.0 } else { f64::NAN };
    [1.0 + tr + det, 1.0 - tr + det, ns]
}

/// A followed branch: one cycle, its points in parameter order along the arclength.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    pub cycle: Cycle,
    pub points: Vec<BranchPoint>,
    /// The branch this one was switched from at a period doubling.
    pub parent: Option<usize>,
}

/// Step control and limits of a continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Parameter range [min, max] the branch is followed in.
    pub range: [f64; 2],
    /// Largest number of points per direction of a branch.
    pub max_points: usize,
    /// First, largest and smallest step in scaled arclength.
    pub step: f64,
    pub max_step: f64,
    pub min_step: f64,
    /// Period doublings followed by branch switching, nested (0: none).
    pub switch_depth: u32,
    /// Fill the grazing monitor at every point (~50 free flights per impact); without it the
    /// gaps are computed only where a branch ends, to name the event.
    pub watch_gaps: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            range: [f64::NEG_INFINITY, f64::INFINITY],
            max_points: 2000,
            step: 0.01,
            max_step: 0.05,
            min_step: 1e-5,
            switch_depth: 1,
            watch_gaps: true,
        }
    }
}

/// Relative step of the central difference in the parameter (units of Λ).
const DIFF: f64 = 1e-6;
/// Newton iterations per correction.
const NEWTON_ITERS: usize = 12;
/// A correction converges once its last step is below this (scaled units).
const NEWTON_TOL: f64 = 1e-12;
/// Cosine between successive tangents below which a step is retried shorter.
const MIN_COS: f64 = 0.95;
/// Rounds of the search for a branch's last point (each from the previous one).
const END_ROUNDS: usize = 40;
/// Located points: stop once the bracket in scaled arclength is below this.
const LOCATE_TOL: f64 = 1e-13;
/// Whether a cycle's impacts repeat with a shorter period (k impacts, k a proper divisor of m):
/// the same walls, phases within `tol` (modulo a period) and velocities within `tol`·(1 + |v|).
fn repeats_shorter(hits: &[crate::map::cycle::Hit], tol: f64) -> bool {
    let m = hits.len();
    (1..m).filter(|&k| m.is_multiple_of(k)).any(|k| {
        (0..m - k).all(|j| {
            let (p, q) = (&hits[j], &hits[j + k]);
            let dp = (p.phase - q.phase).abs();
            p.side == q.side && dp.min(1.0 - dp) <= tol && (p.v_out - q.v_out).abs() <= tol * (1.0 + p.v_out.abs())
        })
    })
}

/// A doubled branch that reaches a border where its cycle is, to this tolerance, its parent's
/// traversed twice has met its parent on the parent's border (a border-collision doubling):
/// beyond it the branch only retraces itself with its impacts relabelled, so it ends there.
const MEETS_PARENT: f64 = 1e-4;

/// Longest step, in smallest steps, that may cross a border (change the wall sequence).
const CROSS_STEPS: f64 = 16.0;

/// The cycle map at z, its scaled residual and the rows of its Jacobian.
type System = (Eval, [f64; 2], [[f64; 3]; 2]);

/// The one-parameter problem in scaled unknowns.
#[derive(Debug, Clone)]
pub struct Problem {
    pub family: Family,
    pub cycle: Cycle,
    /// Velocity and parameter scales V, Λ.
    pub vs: f64,
    pub ls: f64,
    joints: bool,
    /// Fill the grazing monitor at every branch point.
    watch: bool,
}

impl Problem {
    pub fn new(family: Family, cycle: Cycle, lam0: f64) -> std::result::Result<Problem, Fail> {
        let setup = family.setup(&[lam0]).map_err(|_| Fail::Domain)?;
        let vs = 1.0 + setup.amp * setup.omega;
        let joints = has_joints(&family, &[lam0]);
        Ok(Problem { family, cycle, vs, ls: lam0.abs().max(1e-3), joints, watch: true })
    }

    fn unscale(&self, z: &[f64; 3]) -> ([f64; 2], f64) {
        ([z[0], z[1] * self.vs], z[2] * self.ls)
    }

    fn residual(&self, z: &[f64; 3], watch: bool) -> std::result::Result<Eval, Fail> {
        let (x, lam) = self.unscale(z);
        eval(&self.family, &self.cycle, x, &[lam], watch)
    }

    /// Scaled residual (2) and Jacobian rows (2 × 3) at z.
    fn system(&self, z: &[f64; 3]) -> std::result::Result<System, Fail> {
        let e = self.residual(z, false)?;
        let r = [e.f[0], e.f[1] / self.vs];
        let fl = self.d_lambda(z, &e)?;
        let j = [[e.fx[0][0], e.fx[0][1] * self.vs, fl[0]], [e.fx[1][0] / self.vs, e.fx[1][1], fl[1]]];
        Ok((e, r, j))
    }

    /// ∂(scaled F)/∂(λ/Λ) by a central difference of the exact residual (`e0` at z); one-sided
    /// where the orbit ends within the step on one side, or an impact crosses a joint of the
    /// wall motion there (the residual is only piecewise smooth), so that a branch is followed
    /// up to its end or its border and not DIFF short of it.
    fn d_lambda(&self, z: &[f64; 3], e0: &Eval) -> std::result::Result<[f64; 2], Fail> {
        let (mut a, mut b) = (*z, *z);
        a[2] += DIFF;
        b[2] -= DIFF;
        let f0 = &e0.f;
        let same = |e: std::result::Result<Eval, Fail>| match e {
            Ok(e) if self.joints && e.hits.iter().zip(&e0.hits).any(|(p, q)| p.piece != q.piece) => Err(Fail::Sequence),
            r => r,
        };
        let (fa, fb, span) = match (same(self.residual(&a, false)), same(self.residual(&b, false))) {
            (Ok(ea), Ok(eb)) => (ea.f, eb.f, 2.0 * DIFF),
            (Ok(ea), Err(_)) => (ea.f, *f0, DIFF),
            (Err(_), Ok(eb)) => (*f0, eb.f, DIFF),
            (Err(e), Err(_)) => return Err(e),
        };
        Ok([(fa[0] - fb[0]) / span, (fa[1] - fb[1]) / (span * self.vs)])
    }

    /// Newton on F = 0 with λ fixed (the start of a branch).
    pub fn converge_at(&self, x: [f64; 2], lam: f64) -> std::result::Result<[f64; 3], Fail> {
        let mut z = [x[0], x[1] / self.vs, lam / self.ls];
        for _ in 0..NEWTON_ITERS {
            let (_, r, j) = self.system(&z)?;
            let dz = solve(&[[j[0][0], j[0][1]], [j[1][0], j[1][1]]], &[-r[0], -r[1]]).ok_or(Fail::Newton)?;
            z[0] += dz[0];
            z[1] += dz[1];
            if dz[0].abs().max(dz[1].abs()) < NEWTON_TOL {
                return Ok(z);
            }
            if !(dz[0].abs() < 0.2 && dz[1].abs() < 0.5) {
                return Err(Fail::Newton);
            }
        }
        Err(Fail::Newton)
    }

    /// Pseudo-arclength correction: F(z) = 0 on the hyperplane t·(z − zp) = 0.
    fn correct(&self, zp: &[f64; 3], t: &[f64; 3]) -> std::result::Result<([f64; 3], usize), Fail> {
        let mut z = *zp;
        for it in 0..NEWTON_ITERS {
            let (_, r, j) = self.system(&z)?;
            let c = t[0] * (z[0] - zp[0]) + t[1] * (z[1] - zp[1]) + t[2] * (z[2] - zp[2]);
            let dz = solve(&[j[0], j[1], *t], &[-r[0], -r[1], -c]).ok_or(Fail::Newton)?;
            for k in 0..3 {
                z[k] += dz[k];
            }
            let size = dz.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if size < NEWTON_TOL {
                return Ok((z, it + 1));
            }
            if !(size < 0.2) {
                return Err(Fail::Newton);
            }
        }
        Err(Fail::Newton)
    }

    /// The branch point at z with its tangent oriented along `prev`.
    fn point(&self, z: [f64; 3], prev: &[f64; 3]) -> std::result::Result<BranchPoint, Fail> {
        let (_, _, j) = self.system(&z)?;
        let mut t = null_vector(&j).ok_or(Fail::Newton)?;
        if dot(&t, prev) < 0.0 {
            t = t.map(|x| -x);
        }
        self.point_along(z, t)
    }

    /// The branch point at z given its tangent `t` (where the system's null space is not one
    /// line, at a branch point, the tangent of a neighbour).
    fn point_along(&self, z: [f64; 3], t: [f64; 3]) -> std::result::Result<BranchPoint, Fail> {
        let e = self.residual(&z, self.watch)?;
        let (x, lam) = self.unscale(&z);
        let mult = multipliers_with_det(e.mono, e.det);
        let stable = mult.iter().all(|(re, im)| re.hypot(*im) < 1.0);
        Ok(BranchPoint { lam, x, eval: e, mult, stable, event: None, z, tangent: t })
    }

    /// The point at arclength s from `a` along its tangent.
    fn at_arclength(&self, a: &BranchPoint, s: f64) -> std::result::Result<BranchPoint, Fail> {
        let zp = add(&a.z, &a.tangent, s);
        let (z, _) = self.correct(&zp, &a.tangent)?;
        self.point(z, &a.tangent)
    }

    /// Root of `f` along the arclength from `a` (f(0) = fa) to s = h (f = fb), opposite signs:
    /// Illinois regula falsi, to LOCATE_TOL in s.
    fn locate(
        &self,
        a: &BranchPoint,
        h: f64,
        fa: f64,
        fb: f64,
        f: &dyn Fn(&BranchPoint) -> f64,
    ) -> std::result::Result<BranchPoint, Fail> {
        let (mut s0, mut f0, mut s1, mut f1) = (0.0, fa, h, fb);
        let mut best: Option<BranchPoint> = None;
        let mut side = 0i8;
        for _ in 0..100 {
            let mut s = s1 - f1 * (s1 - s0) / (f1 - f0);
            if !(s > s0.min(s1) && s < s0.max(s1)) {
                s = 0.5 * (s0 + s1);
            }
            // the corrector failing inside the bracket (a singular point, as a branch point
            // is): the last point found there, else the failure
            let p = match self.at_arclength(a, s) {
                Ok(p) => p,
                Err(e) => return best.ok_or(e),
            };
            let fp = f(&p);
            let done = fp == 0.0 || (s1 - s0).abs() < LOCATE_TOL;
            if (fp < 0.0) == (f1 < 0.0) {
                s1 = s;
                f1 = fp;
                if side == 1 {
                    f0 *= 0.5;
                }
                side = 1;
            } else {
                s0 = s;
                f0 = fp;
                if side == -1 {
                    f1 *= 0.5;
                }
                side = -1;
            }
            best = Some(p);
            if done || (s1 - s0).abs() < LOCATE_TOL {
                break;
            }
        }
        best.ok_or(Fail::Newton)
    }

    /// The last good point between `a` (good) and arclength h (fails), by bisection to
    /// LOCATE_TOL in s; with the failure met just beyond it.
    fn locate_end(&self, a: &BranchPoint, h: f64, sig: &[usize]) -> (BranchPoint, Fail) {
        let (mut lo, mut hi) = (0.0, h);
        let mut good = a.clone();
        let mut why = Fail::Newton;
        while hi - lo > LOCATE_TOL {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            match self.at_arclength(a, mid) {
                Ok(p) if self.sig(&p) == sig && cos(&p.tangent, &a.tangent) > 0.0 => {
                    lo = mid;
                    good = p;
                }
                Ok(_) => {
                    why = Fail::Sequence;
                    hi = mid;
                }
                Err(e) => {
                    why = e;
                    hi = mid;
                }
            }
        }
        (good, why)
    }

    /// Follow the branch from the converged point z0 in direction `dir` (±1 along the tangent's
    /// λ component, or `seed` if given) until an end event. The first point is z0 itself.
    pub fn follow(&self, z0: [f64; 3], seed: [f64; 3], opts: &Options) -> Vec<BranchPoint> {
        let mut out = Vec::new();
        let Ok(mut a) = self.point(z0, &seed) else { return out };
        let mut sig = self.sig(&a);
        let mut h = opts.step;
        out.push(a.clone());
        while out.len() < opts.max_points {
            let b = match self.at_arclength(&a, h) {
                Ok(b) if cos(&b.tangent, &a.tangent) >= MIN_COS || h <= opts.min_step => Ok(b),
                Ok(_) => Err(Fail::Newton),
                Err(e) => Err(e),
            };
            let b = match b {
                Ok(b) => b,
                Err(_) if h > opts.min_step => {
                    h = (0.5 * h).max(opts.min_step);
                    continue;
                }
                Err(_) => {
                    // a genuine end: the orbit stops existing with this wall sequence. Near a
                    // grazing impact the branch bends sharply (the impact velocity goes as the
                    // square root of the distance to the end), so the last good point is sought
                    // again from each one found, with its own tangent, until it stops moving
                    let (mut p, mut why) = self.locate_end(&a, h, &sig);
                    for _ in 0..END_ROUNDS {
                        if !((p.lam - a.lam).abs() > LOCATE_TOL * self.ls) || out.len() + 1 >= opts.max_points {
                            break;
                        }
                        out.push(p.clone());
                        a = p;
                        (p, why) = self.locate_end(&a, h, &sig);
                    }
                    // or a border the arclength steps cannot cross: across a joint the branch's
                    // tangent can turn so far (the multipliers jump) that no hyperplane normal
                    // to the tangent on this side meets the branch on the other. Where the
                    // branch goes on in the parameter, a point at a fixed parameter just beyond
                    // the border, converged from its last point here, is on the other side
                    let meets_parent = repeats_shorter(&p.eval.hits, MEETS_PARENT);
                    if let Some(b) =
                        self.hop_border(&p, &sig, opts).filter(|_| !meets_parent && out.len() + 2 <= opts.max_points)
                    {
                        out.push(BranchPoint { event: Some(EventKind::Border), ..p });
                        out.push(b.clone());
                        sig = self.sig(&b);
                        h = opts.min_step;
                        a = b;
                        continue;
                    }
                    // a doubled branch ending where its cycle has become its parent's traversed
                    // twice ends on its parent's border, where the steps stall short of it
                    let kind = if meets_parent { EventKind::Border } else { self.end_kind(&p, why) };
                    out.push(BranchPoint { event: Some(kind), ..p });
                    return out;
                }
            };
            // border crossings (parabolic joints): a step that changes the wall sequence is
            // taken again, shorter, until it is at most CROSS_STEPS smallest steps long, so
            // that it cannot pass a border and a bend beyond it (a non-smooth fold, where the
            // branch turns back at the border) in one step and land elsewhere on the branch;
            // then the border is located and the branch goes on
            let sb = self.sig(&b);
            let cross = (CROSS_STEPS * opts.min_step).min(opts.step);
            if self.joints && sb != sig && h > cross {
                h = (0.5 * h).max(cross);
                continue;
            }
            // events are kept only inside the parameter range (a step that leaves the range
            // ends the branch at its end, below, and may have met events beyond it)
            let [lo, hi] = opts.range;
            let inside = |p: &BranchPoint| p.lam >= lo && p.lam <= hi;
            let mut border: Option<[f64; 3]> = None;
            if self.joints && sb != sig {
                let (p, _) = self.locate_end(&a, h, &sig);
                border = Some(p.z);
                let meets_parent = repeats_shorter(&p.eval.hits, MEETS_PARENT);
                if inside(&p) {
                    out.push(BranchPoint { event: Some(EventKind::Border), ..p });
                }
                if meets_parent {
                    return out;
                }
                sig = sb;
            }
            // smooth events, in the order met along the step
            let (ta, tb) = (a.tests(), b.tests());
            let mut found: Vec<BranchPoint> = Vec::new();
            for (k, kind) in [EventKind::PeriodDoubling, EventKind::Fold, EventKind::NeimarkSacker].iter().enumerate() {
                if ta[k].is_finite() && tb[k].is_finite() && (ta[k] < 0.0) != (tb[k] < 0.0) {
                    // +1 without a turn in the parameter (the tangent's parameter component
                    // keeps its sign): a branch point, not a fold
                    let turns = (a.tangent[2] > 0.0) != (b.tangent[2] > 0.0);
                    let kind = if *kind == EventKind::Fold && !turns { EventKind::BranchPoint } else { *kind };
                    // at a branch point the corrector's system is singular: where it fails
                    // there, the event is the step's end nearer the crossing (it is never dropped)
                    let p = if kind == EventKind::BranchPoint {
                        self.locate_branch_point(&a, &b)
                    } else {
                        self.locate(&a, h, ta[k], tb[k], &|p: &BranchPoint| p.tests()[k]).ok()
                    };
                    let p = p.unwrap_or_else(|| if ta[k].abs() <= tb[k].abs() { a.clone() } else { b.clone() });
                    found.push(BranchPoint { event: Some(kind), ..p });
                }
            }
            // a test function that changes sign at the border itself does so by a jump of the
            // multipliers (the wall acceleration jumps), not by a smooth crossing: that event is
            // the border, already recorded
            if let Some(zb) = border {
                found.retain(|p| sub(&p.z, &zb).iter().any(|d| d.abs() > 1e-9));
            }
            found.retain(inside);
            found.sort_by(|p, q| dot(&sub(&p.z, &a.z), &a.tangent).total_cmp(&dot(&sub(&q.z, &a.z), &a.tangent)));
            out.extend(found);
            // range end
            if !inside(&b) {
                let bound = if b.lam < lo { lo } else { hi };
                let f = |p: &BranchPoint| p.lam - bound;
                if let Ok(p) = self.locate(&a, h, a.lam - bound, b.lam - bound, &f) {
                    out.push(BranchPoint { event: Some(EventKind::RangeEnd), ..p });
                }
                return out;
            }
            out.push(b.clone());
            h = adapt_step(cos(&b.tangent, &a.tangent), h, opts.min_step, opts.max_step);
            a = b;
        }
        if let Some(last) = out.last_mut() {
            last.event = Some(EventKind::Stopped);
        }
        out
    }

    /// A branch point between `a` and `b` (the fold test 1 − tr M + det M changes sign without a
    /// turn in the parameter). There the pseudo-arclength corrector is singular, so it is
    /// located on the branch at fixed parameters instead (Newton's method at fixed λ is regular
    /// on either side): the test's sign is bisected in λ, from the bracket's chord, until the
    /// bracket is 1e-13 of the parameter's scale or Newton fails next to the point; the point
    /// is then the root of the test's chord over the last bracket. None without a bracket.
    fn locate_branch_point(&self, a: &BranchPoint, b: &BranchPoint) -> Option<BranchPoint> {
        // Newton's basin shrinks with the distance to the point (F_x is singular there), so it
        // starts from the chord between the bracket's ends, whose error is of second order
        let at = |lam: f64, lo: &BranchPoint, hi: &BranchPoint| -> Option<BranchPoint> {
            let w = (lam - lo.lam) / (hi.lam - lo.lam);
            let x = [lo.x[0] + w * (hi.x[0] - lo.x[0]), lo.x[1] + w * (hi.x[1] - lo.x[1])];
            let z = self.converge_at(x, lam).ok()?;
            self.point_along(z, a.tangent).ok()
        };
        let (mut lo, mut hi) = (a.clone(), b.clone());
        let (mut flo, mut fhi) = (lo.tests()[1], hi.tests()[1]);
        if !(flo.is_finite() && fhi.is_finite()) || (flo < 0.0) == (fhi < 0.0) {
            return None;
        }
        for _ in 0..200 {
            if !((hi.lam - lo.lam).abs() > 1e-13 * self.ls) {
                break;
            }
            let mid = 0.5 * (lo.lam + hi.lam);
            // Newton failing at the middle, next to the point: the middle between the chord's
            // root and the end farther from it, where F_x is better conditioned
            let p = at(mid, &lo, &hi).or_else(|| {
                let root = lo.lam + (flo / (flo - fhi)).clamp(0.0, 1.0) * (hi.lam - lo.lam);
                let far = if (root - lo.lam).abs() >= (hi.lam - root).abs() { lo.lam } else { hi.lam };
                at(0.5 * (root + far), &lo, &hi)
            });
            let Some(p) = p else { break };
            let fp = p.tests()[1];
            if fp == 0.0 {
                return Some(p);
            }
            if (fp < 0.0) == (flo < 0.0) {
                (lo, flo) = (p, fp);
            } else {
                (hi, fhi) = (p, fp);
            }
        }
        // within a few 1e-5 of the point Newton's method fails (F_x's smallest singular value
        // falls to the residual's round-off over the step); the test is smooth along the
        // branch, so its root is the chord's between the last ends converged, to the second
        // order in the bracket, and the state there the chord's between theirs
        let w = if fhi != flo { (flo / (flo - fhi)).clamp(0.0, 1.0) } else { 0.5 };
        let lam = lo.lam + w * (hi.lam - lo.lam);
        if let Some(p) = at(lam, &lo, &hi) {
            return Some(p);
        }
        let near = if w <= 0.5 { lo.clone() } else { hi.clone() };
        let mix = |p: f64, q: f64| p + w * (q - p);
        let z = [mix(lo.z[0], hi.z[0]), mix(lo.z[1], hi.z[1]), mix(lo.z[2], hi.z[2])];
        Some(BranchPoint { lam, x: self.unscale(&z).0, z, ..near })
    }

    /// The branch beyond a border next to `a` (an impact of `a` on a joint of the wall motion),
    /// where arclength steps fail: Newton's method at a fixed parameter 1, 4 or 16 smallest
    /// steps on in the direction the branch runs, from `a`'s start. Taken only if it converges
    /// close to `a` (its start within 0.05 in scaled units), with another wall-motion piece
    /// sequence (the other side) and inside the range, and not a shorter cycle run more than once
    /// (a doubled branch that ends on its parent's border meets its parent traversed twice
    /// there); its tangent runs on in the parameter.
    fn hop_border(&self, a: &BranchPoint, sig: &[usize], opts: &Options) -> Option<BranchPoint> {
        if !self.joints || !self.at_joint(a) || a.tangent[2] == 0.0 {
            return None;
        }
        let dir = a.tangent[2].signum();
        let [lo, hi] = opts.range;
        for k in [1.0, 4.0, 16.0] {
            let lam = a.lam + dir * k * opts.min_step * self.ls;
            if !(lam >= lo && lam <= hi) {
                return None;
            }
            let Ok(z) = self.converge_at(a.x, lam) else { continue };
            if !(sub(&z, &a.z)[..2].iter().all(|d| d.abs() <= 0.05)) {
                continue;
            }
            let Ok(b) = self.point(z, &[0.0, 0.0, dir]) else { continue };
            if self.sig(&b) != sig && b.tangent[2] * dir > 0.0 && !repeats_shorter(&b.eval.hits, 1e-9) {
                return Some(b);
            }
        }
        None
    }

    /// Which non-smooth event ends the branch at its last good point `p`, failing beyond with `why`.
    fn end_kind(&self, p: &BranchPoint, why: Fail) -> EventKind {
        let scale = self.vs;
        let d = self.family.setup(&[p.lam]).map(|s| s.column().d).unwrap_or(1.0);
        let min_gap =
            if self.watch { p.eval.min_gap } else { self.residual(&p.z, true).map_or(f64::INFINITY, |e| e.min_gap) };
        let gap = min_gap / d.max(1e-300);
        let slow = p.eval.min_u_in / scale;
        match why {
            Fail::Sticks => EventKind::Sticking,
            _ if self.joints && self.at_joint(p) => EventKind::Border,
            _ if gap < 1e-3 && gap <= slow => EventKind::Grazing,
            _ if slow < 1e-3 => EventKind::Chatter,
            Fail::Domain => EventKind::RangeEnd,
            _ => EventKind::Stopped,
        }
    }

    /// The piece of each impact where pieces are joints of the wall motion (else empty).
    fn sig(&self, p: &BranchPoint) -> Vec<usize> {
        if self.joints {
            p.eval.hits.iter().map(|h| h.piece).collect()
        } else {
            Vec::new()
        }
    }

    /// Whether an impact of `p` sits on a joint of the wall motion (to 1e-9 T).
    fn at_joint(&self, p: &BranchPoint) -> bool {
        let Ok(setup) = self.family.setup(&[p.lam]) else { return false };
        with_solver!(&setup.solver(), s => {
            let period = s.period();
            p.eval.hits.iter().any(|h| {
                (0..=s.n_pieces()).any(|k| (h.phase * period - s.piece_start(k)).abs() <= 1e-9 * period)
            })
        })
    }

    /// The whole branch through the converged start z0, both directions, in arclength order.
    pub fn branch(&self, z0: [f64; 3], opts: &Options) -> std::result::Result<Vec<BranchPoint>, Fail> {
        if self.watch != opts.watch_gaps {
            return Problem { watch: opts.watch_gaps, ..self.clone() }.branch(z0, opts);
        }
        let (_, _, j) = self.system(&z0)?;
        let t = null_vector(&j).ok_or(Fail::Newton)?;
        let t = if t[2] < 0.0 { t.map(|x| -x) } else { t };
        let fwd = self.follow(z0, t, opts);
        let mut back = self.follow(z0, t.map(|x| -x), opts);
        back.reverse();
        back.pop(); // z0 again
        back.extend(fwd);
        Ok(back)
    }

    /// The doubled orbit born at the period-doubling point `p`: a point on it near p (offset by
    /// `eps` along the −1 eigenvector, corrected on the hyperplane across it) and the direction
    /// leading away from p.
    pub fn switch_at(&self, p: &BranchPoint, eps: f64) -> Option<(Problem, [f64; 3], [f64; 3])> {
        let m = p.eval.mono;
        // (M + I) e = 0
        let (a, b, c, d) = (m[0][0] + 1.0, m[0][1], m[1][0], m[1][1] + 1.0);
        let e = if a.hypot(b) >= c.hypot(d) { [b, -a] } else { [-d, c] };
        // to scaled coordinates: θ = t/T, ṽ = v/V
        let es = [e[0] / p.eval.period, e[1] / self.vs];
        let n = es[0].hypot(es[1]);
        if !(n > 0.0) {
            return None;
        }
        let dir = [es[0] / n, es[1] / n, 0.0];
        let double = Problem { cycle: self.cycle.doubled(), ..self.clone() };
        for sign in [1.0, -1.0] {
            let zp = add(&p.z, &dir, sign * eps);
            let Ok((z, _)) = double.correct(&zp, &dir) else { continue };
            // a genuine doubled orbit: its half-cycle does not close
            let Ok(e) = double.residual(&z, false) else { continue };
            let half = &e.hits[self.cycle.sides.len() - 1];
            if (half.v_out - z[1] * self.vs).abs() > 1e-3 * eps * self.vs {
                return Some((double, z, dir.map(|x| x * sign)));
            }
        }
        None
    }

    /// The branch from z0 and, up to `opts.switch_depth` nested levels, the doubled branches
    /// switched onto at its period doublings.
    pub fn branches(&self, z0: [f64; 3], opts: &Options) -> std::result::Result<Vec<Branch>, Fail> {
        if self.watch != opts.watch_gaps {
            return Problem { watch: opts.watch_gaps, ..self.clone() }.branches(z0, opts);
        }
        let pts = self.branch(z0, opts)?;
        let mut out = vec![Branch { cycle: self.cycle.clone(), points: pts, parent: None }];
        let mut todo = vec![(0usize, self.clone(), 0u32)];
        while let Some((idx, prob, depth)) = todo.pop() {
            if depth >= opts.switch_depth {
                continue;
            }
            let pds: Vec<BranchPoint> =
                out[idx].points.iter().filter(|p| p.event == Some(EventKind::PeriodDoubling)).cloned().collect();
            for pd in pds {
                let Some((double, z, dir)) = prob.switch_at(&pd, 1e-3) else { continue };
                let mut pts = vec![BranchPoint { event: Some(EventKind::PeriodDoubling), ..pd.clone() }];
                // the switch point itself carries the doubled cycle's monodromy M²
                if let Ok(p) = double.point(pd.z, &dir) {
                    pts[0] = BranchPoint { event: Some(EventKind::PeriodDoubling), ..p };
                }
                pts.extend(double.follow(z, dir, opts));
                out.push(Branch { cycle: double.cycle.clone(), points: pts, parent: Some(idx) });
                todo.push((out.len() - 1, double.clone(), depth + 1));
            }
        }
        Ok(out)
    }
}

/// The next pseudo-arclength step after one whose tangent turned by an angle of cosine `c`:
/// the corrector's effort, measured by that turn, grows a straight step by 1.5 and shrinks a
/// bent one by 0.7, within [min, max].
pub(super) fn adapt_step(c: f64, h: f64, min: f64, max: f64) -> f64 {
    if c > 0.999 {
        (1.5 * h).min(max)
    } else if c < 0.99 {
        (0.7 * h).max(min)
    } else {
        h
    }
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cos(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    dot(a, b) / (dot(a, a) * dot(b, b)).sqrt()
}

fn add(a: &[f64; 3], t: &[f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * t[0], a[1] + s * t[1], a[2] + s * t[2]]
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
