//! Independent slow reference for the first wall impact, written from MODEL.md's formulas only
//! (no call into the crate's wall motions or solvers), shared by the solver tests.
#![allow(dead_code)]
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shallowbox::impact::{Column, Flight, ParabolicSolver, SineSolver, Solver, VState};
use shallowbox::time::PhaseTime;
use shallowbox::wall::{Parabolic, Side, Sine};
use std::f64::consts::PI;

/// Which wall, for the reference (kept apart from the crate's `Side` on purpose).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wall {
    Bottom,
    Top,
}

/// A drive written out from MODEL.md: Z±(t) = ±h/2 + A α(t).
#[derive(Debug, Clone, Copy)]
pub enum Drive {
    /// α = cos ωt.
    Sine { amp: f64, omega: f64 },
    /// The four arcs of MODEL.md's table, literally.
    Parabolic { amp: f64, omega: f64, beta: f64 },
}

impl Drive {
    pub fn period(&self) -> f64 {
        match *self {
            Drive::Sine { omega, .. } | Drive::Parabolic { omega, .. } => 2.0 * PI / omega,
        }
    }
    pub fn amp(&self) -> f64 {
        match *self {
            Drive::Sine { amp, .. } | Drive::Parabolic { amp, .. } => amp,
        }
    }

    /// (A α(t), A α′(t)) for any t ≥ 0.
    pub fn wall(&self, t: f64) -> (f64, f64) {
        match *self {
            Drive::Sine { amp, omega } => {
                let (s, c) = (omega * t).sin_cos();
                (amp * c, -amp * omega * s)
            }
            Drive::Parabolic { amp, omega, beta } => {
                let tp = 2.0 * PI / omega;
                let tau = t - (t / tp).floor() * tp;
                let (b, c) = (beta * tp, (1.0 - beta) * tp);
                // MODEL.md's table, α and its derivative arc by arc
                let (a, da) = if tau <= b / 2.0 {
                    ((b * b - 4.0 * tau * tau) / (b * b), -8.0 * tau / (b * b))
                } else if tau <= b {
                    ((2.0 * tau - b) * (2.0 * tau - 3.0 * b) / (b * b), (8.0 * tau - 8.0 * b) / (b * b))
                } else if tau <= (1.0 + beta) * tp / 2.0 {
                    let (p, q) = (2.0 * tau + (1.0 - 3.0 * beta) * tp, 2.0 * tau - (1.0 + beta) * tp);
                    (p * q / (c * c), (2.0 * q + 2.0 * p) / (c * c))
                } else {
                    let (p, q) = (2.0 * tau - (3.0 - beta) * tp, (1.0 + beta) * tp - 2.0 * tau);
                    (p * q / (c * c), (2.0 * q - 2.0 * p) / (c * c))
                };
                (amp * a, amp * da)
            }
        }
    }

    /// max |A α″|: Aω² for the sine, 8A/(min(β, 1−β) T)² for the parabolic arcs.
    pub fn accel_bound(&self) -> f64 {
        match *self {
            Drive::Sine { amp, omega } => amp * omega * omega,
            Drive::Parabolic { amp, omega, beta } => {
                let l = beta.min(1.0 - beta) * 2.0 * PI / omega;
                8.0 * amp / (l * l)
            }
        }
    }
}

/// A grain in flight from lab height z0 and velocity v0 at time t0, half-gap d, gravity g.
#[derive(Debug, Clone, Copy)]
pub struct Problem {
    pub drive: Drive,
    pub d: f64,
    pub g: f64,
    pub t0: f64,
    pub z0: f64,
    pub v0: f64,
}

/// What the reference concluded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefOutcome {
    /// First contact with `wall` after `s`; `rate` = gap slope there (< 0), `scale` bounds the
    /// magnitude of the terms the gap is summed from (for its rounding error).
    Hit { wall: Wall, s: f64, rate: f64, scale: f64 },
    /// No contact in (0, horizon].
    Miss,
    /// A near-tangency the bound could not decide at the finest cell: do not compare.
    Ambiguous,
}

impl Problem {
    /// Gap to `wall` and its slope after s: bottom z − Aα + d, top d + Aα − z (MODEL.md:
    /// centre in [Z₋ + ½, Z₊ − ½], z(s) = z0 + v0 s − g s²/2).
    pub fn gap(&self, wall: Wall, s: f64) -> (f64, f64) {
        let z = self.z0 + self.v0 * s - 0.5 * self.g * s * s;
        let v = self.v0 - self.g * s;
        let (w, wv) = self.drive.wall(self.t0 + s);
        match wall {
            Wall::Bottom => (z - w + self.d, v - wv),
            Wall::Top => (self.d + w - z, wv - v),
        }
    }

    /// Bound M on |gap″| = |−g − Aα″|: g + max |Aα″| (the gap is C¹ with M-Lipschitz slope,
    /// also across the parabolic joints).
    pub fn curvature_bound(&self) -> f64 {
        self.g + self.drive.accel_bound()
    }

    /// Magnitude of the terms the gap is summed from after s.
    pub fn scale(&self, s: f64) -> f64 {
        self.z0.abs() + (self.v0 * s).abs() + 0.5 * self.g * s * s + self.drive.amp() + self.d
    }

    /// Earliest contact with either wall in (0, horizon]. `leaving`: the grain starts on that
    /// wall moving away from it (its contact at s = 0 is the one just left and never counts).
    pub fn first_impact(&self, horizon: f64, leaving: Option<Wall>) -> RefOutcome {
        let mut best: Option<(Wall, f64, f64)> = None;
        let mut end = horizon;
        for wall in [Wall::Bottom, Wall::Top] {
            match self.first_root(wall, end, leaving == Some(wall)) {
                Root::Found(s, rate) => {
                    best = Some((wall, s, rate));
                    end = s;
                }
                Root::None => {}
                Root::Ambiguous => return RefOutcome::Ambiguous,
            }
        }
        match best {
            Some((wall, s, rate)) => RefOutcome::Hit { wall, s, rate, scale: self.scale(s) },
            None => RefOutcome::Miss,
        }
    }

    // Dense sampling made rigorous by the curvature bound M ≥ |f″| (f the gap):
    // on a cell [a, b] of width h with f(a), f(b) > 0 there is no root if
    //   (i)  min(f(a), f(b)) > M h²/8  (f lies above its chord minus M h²/8), or
    //   (ii) f′(a) ≥ M h (f′ ≥ 0 on the cell, so f ≥ f(a)), or
    //   (iii) f′(b) ≤ −M h (f′ ≤ 0 on the cell, so f ≥ f(b));
    // a cell with f(a) > 0 ≥ f(b) and f′(a) + M h < 0 has f strictly decreasing, so its root is
    // unique and bisection finds it to the last bit. Any other cell is halved, left half first,
    // so the first root is never passed; a cell narrower than `H_MIN` that none of these tests
    // decides is a tangency within ~M H_MIN² of zero and is reported as ambiguous.
    fn first_root(&self, wall: Wall, horizon: f64, leaving: bool) -> Root {
        let m = self.curvature_bound();
        let mut a = 0.0;
        let (mut fa, mut fpa) = self.gap(wall, 0.0);
        if leaving {
            // f(0) = 0, f′(0) > 0: f(s) ≥ f′(0) s − M s²/2 ≥ f′(0) s / 2 > 0 on (0, f′(0)/M]
            assert!(fpa > 0.0, "a leaving start must move away from its wall");
            a = fpa / m;
            if a >= horizon {
                return Root::None;
            }
            (fa, fpa) = self.gap(wall, a);
            assert!(fa > 0.0, "gap {fa} after leaving: too close to round-off");
        } else {
            assert!(fa > 0.0, "the reference starts strictly inside the box");
        }
        let cell = (0.02 * self.drive.period()).min(0.01);
        while a < horizon {
            let b = (a + cell).min(horizon);
            let (fb, fpb) = self.gap(wall, b);
            match self.cell(wall, m, a, b, fa, fpa, fb, fpb) {
                Root::None => {}
                r => return r,
            }
            (a, fa, fpa) = (b, fb, fpb);
        }
        Root::None
    }

    #[allow(clippy::too_many_arguments)]
    fn cell(&self, wall: Wall, m: f64, a: f64, b: f64, fa: f64, fpa: f64, fb: f64, fpb: f64) -> Root {
        let h = b - a;
        if fb > 0.0 && (fa.min(fb) > 0.125 * m * h * h || fpa >= m * h || fpb <= -m * h) {
            return Root::None;
        }
        if fb <= 0.0 && fpa + m * h < 0.0 {
            return self.bisect(wall, a, b);
        }
        if h < H_MIN {
            return Root::Ambiguous;
        }
        let c = a + 0.5 * h;
        let (fc, fpc) = self.gap(wall, c);
        if fc <= 0.0 {
            return self.cell(wall, m, a, c, fa, fpa, fc, fpc);
        }
        match self.cell(wall, m, a, c, fa, fpa, fc, fpc) {
            Root::None => self.cell(wall, m, c, b, fc, fpc, fb, fpb),
            r => r,
        }
    }

    fn bisect(&self, wall: Wall, mut lo: f64, mut hi: f64) -> Root {
        loop {
            let mid = lo + 0.5 * (hi - lo);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.gap(wall, mid).0 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let s = 0.5 * (lo + hi);
        Root::Found(s, self.gap(wall, s).1)
    }
}

/// Narrowest cell the reference halves to (internal time units).
pub const H_MIN: f64 = 1e-9;

enum Root {
    Found(f64, f64),
    None,
    Ambiguous,
}

/// Unit roundoff of f64.
pub const EPS: f64 = f64::EPSILON;

/// Time tolerance for comparing a solver's impact time with the reference's: 1e-12 relative,
/// plus the conditioning of the root itself. Each side sums the gap from terms of size ≤ `scale`
/// with error ≲ 4 ε scale, which moves a root with slope `rate` by that over |rate|; the two
/// computations are independent, hence twice that. Negligible (≲ 1e-15) unless the contact is
/// nearly tangent.
pub fn time_tol(s: f64, rate: f64, scale: f64) -> f64 {
    1e-12 * s + 8.0 * EPS * scale / rate.abs()
}

// ---- comparison harness: a solver against the reference on seeded random states ----

/// One parameter point: the drive, box height and gravity.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub drive: Drive,
    pub h: f64,
    pub g: f64,
}

#[derive(Debug, Default)]
pub struct Tally {
    pub flights: usize,
    pub impacts: usize,
    pub horizons: usize,
    pub ambiguous: usize,
    /// max |s − s_ref| / s_ref over all impacts
    pub max_rel: f64,
    /// the same over well-conditioned impacts (rounding term of the tolerance < 1e-13 s)
    pub max_rel_well: f64,
    pub n_well: usize,
    /// max |s − s_ref| / tolerance
    pub max_ratio: f64,
    /// max |u_in − u_ref| / (1 + |u_ref|)
    pub max_du: f64,
}

pub fn wall_of(side: Side) -> Wall {
    match side {
        Side::Bottom => Wall::Bottom,
        Side::Top => Wall::Top,
    }
}

/// Fly `st` with the solver and with the reference; assert they agree. Returns the solver's
/// outcome, or `None` when the reference could not decide (a tangency to ~1e-18).
pub fn compare<S: Solver>(
    s: &S,
    c: &Case,
    st: &mut VState,
    horizon: f64,
    leaving: Option<Wall>,
    tally: &mut Tally,
) -> Option<Flight> {
    let d = s.column().d;
    let period = c.drive.period();
    let t0 = st.t;
    // lab values from MODEL.md's wall formulas (the crate's own are not used by the reference)
    let (w, wv) = c.drive.wall(t0.tau);
    let p = Problem { drive: c.drive, d, g: c.g, t0: t0.tau, z0: st.y + w, v0: st.u + wv };
    let want = p.first_impact(horizon, leaving);
    let before = *st;
    let got = s.flight(st, horizon);
    let elapsed = st.t.since(&t0, period);
    tally.flights += 1;
    let ctx =
        || format!("{c:?}\nstart {before:?} horizon {horizon}\nref {want:?}\ngot {got:?} after {elapsed} → {st:?}");
    match (want, got) {
        (RefOutcome::Ambiguous, _) => {
            tally.ambiguous += 1;
            return None;
        }
        (RefOutcome::Hit { wall, s: sr, rate, scale }, Flight::Impact { side, u_in }) => {
            assert_eq!(wall_of(side), wall, "wrong wall\n{}", ctx());
            let tol = time_tol(sr, rate, scale);
            let err = (elapsed - sr).abs();
            assert!(err <= tol, "time off by {err:e} (tol {tol:e})\n{}", ctx());
            // the solver's u_in is the wall-frame velocity; the reference's rate is the gap slope
            let u_ref = if wall == Wall::Bottom { rate } else { -rate };
            // u_in moves by |y″| ≤ M over the time tolerance, plus rounding of its terms
            let du = (u_in - u_ref).abs();
            let du_tol = p.curvature_bound() * tol + 16.0 * EPS * (p.v0.abs() + c.g * sr + c.drive.amp() * 50.0 + 1.0);
            assert!(du <= du_tol, "u_in off by {du:e} (tol {du_tol:e})\n{}", ctx());
            assert_eq!(st.y, if side == Side::Bottom { -d } else { d }, "{}", ctx());
            assert!(st.t.tau >= 0.0 && st.t.tau < period, "{}", ctx());
            assert_eq!(st.piece, s.piece_of(st.t.tau), "{}", ctx());
            tally.impacts += 1;
            tally.max_rel = tally.max_rel.max(err / sr);
            if tol - 1e-12 * sr < 1e-13 * sr {
                tally.n_well += 1;
                tally.max_rel_well = tally.max_rel_well.max(err / sr);
            }
            tally.max_ratio = tally.max_ratio.max(err / tol);
            tally.max_du = tally.max_du.max(du / (1.0 + u_ref.abs()));
        }
        (RefOutcome::Miss, Flight::Horizon) => {
            assert!((elapsed - horizon).abs() <= 1e-12 * horizon, "horizon {elapsed}\n{}", ctx());
            // the state was carried to the horizon: lab height against MODEL.md's formulas
            let (w1, wv1) = c.drive.wall(t0.tau + elapsed);
            let z = p.z0 + p.v0 * elapsed - 0.5 * c.g * elapsed * elapsed;
            let v = p.v0 - c.g * elapsed;
            let tol = 1e-12 * p.scale(elapsed);
            assert!((st.y + w1 - z).abs() <= tol, "z at horizon\n{}", ctx());
            assert!(
                (st.u + wv1 - v).abs() <= 1e-12 * (1.0 + v.abs() + p.curvature_bound() * elapsed),
                "v at horizon\n{}",
                ctx()
            );
            tally.horizons += 1;
        }
        // a contact within rounding of the horizon may fall on either side of it
        (RefOutcome::Hit { s: sr, rate, scale, .. }, Flight::Horizon)
            if (sr - horizon).abs() <= time_tol(sr, rate, scale) => {}
        (RefOutcome::Miss, Flight::Impact { .. }) if (elapsed - horizon).abs() <= 1e-12 * horizon => {}
        _ => panic!("outcomes differ\n{}", ctx()),
    }
    Some(got)
}

/// `n_random` independent random states, then `n_chains` chains of `chain_len` flights, each
/// starting on the wall just hit with the rebound u → −r u (the "contact just left" path).
pub fn run_case<S: Solver>(s: &S, c: &Case, seed: u64, n_random: usize, n_chains: usize, chain_len: usize) -> Tally {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let d = s.column().d;
    let period = c.drive.period();
    let amp_v = c.drive.amp() * 2.0 * std::f64::consts::PI / period; // A ω
    let umax = 3.0 + 2.0 * amp_v;
    let mut tally = Tally::default();
    let horizon = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..4) {
        0 => rng.random_range(0.01..0.5) * period,
        1 => 2.0 * period,
        _ => 20.0,
    };
    for i in 0..n_random + n_chains {
        let tau = rng.random_range(0.0..period);
        let on_wall = i >= n_random || rng.random_range(0..5) == 0;
        let (y, u, leaving) = if on_wall {
            // on a wall, moving away from it
            let speed = rng.random_range(1e-2..umax);
            if rng.random_range(0..2) == 0 {
                (-d, speed, Some(Wall::Bottom))
            } else {
                (d, -speed, Some(Wall::Top))
            }
        } else {
            (rng.random_range(-0.999..0.999) * d, rng.random_range(-umax..umax), None)
        };
        let mut st = VState { t: PhaseTime { n: 0, tau }, piece: s.piece_of(tau), y, u };
        let steps = if i >= n_random { chain_len } else { 1 };
        let mut leaving = leaving;
        for _ in 0..steps {
            let hz = horizon(&mut rng);
            match compare(s, c, &mut st, hz, leaving, &mut tally) {
                Some(Flight::Impact { side, u_in }) => {
                    let r = rng.random_range(0.3..1.0);
                    st.u = -r * u_in;
                    // the reference needs a resolvable lift-off: f′(0)²/2M well above rounding
                    let m = c.g + c.drive.accel_bound();
                    if st.u * st.u / (2.0 * m) < 1e-10 {
                        break;
                    }
                    leaving = Some(wall_of(side));
                }
                _ => break,
            }
        }
    }
    tally
}

pub fn check(name: &str, t: &Tally, min_impacts: usize) {
    println!(
        "{name}: {} flights, {} impacts, {} horizons, {} ambiguous; max rel. time error {:.2e} ({:.2e} over the {} well-conditioned), max err/tol {:.2e}, max Δu_in {:.2e}",
        t.flights, t.impacts, t.horizons, t.ambiguous, t.max_rel, t.max_rel_well, t.n_well, t.max_ratio, t.max_du
    );
    assert!(t.impacts >= min_impacts, "{name}: only {} impacts compared", t.impacts);
    assert!(t.horizons > 0, "{name}: no horizon outcome exercised");
    assert!(t.ambiguous * 100 <= t.flights, "{name}: too many undecidable states");
}

pub fn sine_case(amp: f64, omega: f64, h: f64, g: f64) -> (SineSolver, Case) {
    (SineSolver::new(Sine { amp, omega }, Column::new(h, g)), Case { drive: Drive::Sine { amp, omega }, h, g })
}

pub fn parabolic_case(amp: f64, omega: f64, beta: f64, h: f64, g: f64) -> (ParabolicSolver, Case) {
    (
        ParabolicSolver::new(Parabolic::new(amp, omega, beta), Column::new(h, g)),
        Case { drive: Drive::Parabolic { amp, omega, beta }, h, g },
    )
}
