//! Two-parameter continuation of codimension-one curves of a periodic orbit: period doubling
//! (1 + tr M + det M = 0) and fold (1 − tr M + det M = 0). (Grazing and border curves are edges
//! of the orbit's domain, where a corrector's iterates step outside; `map::overlay` locates them
//! row by row instead.)
//!
//! Unknowns z = (θ₀, v₀/V, λ₁/Λ₁, λ₂/Λ₂); equations: the cycle residual F (2) and the test
//! function ψ (1), solved by pseudo-arclength steps in the plane of the two parameters. ∂F/∂x is
//! the exact Jacobian; ∂F/∂λ and all of ∂ψ are central differences of exactly evaluated functions
//! (step 1e-6 in scaled units), which makes Newton's method linearly (not quadratically)
//! convergent without moving its solution.
use super::continuation::adapt_step;
use super::cycle::{eval, Cycle, Eval, Fail, Family};
use super::linalg::{null_vector4, solve};

/// Which curve is followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurveKind {
    PeriodDoubling,
    Fold,
}

impl CurveKind {
    pub fn name(self) -> &'static str {
        match self {
            CurveKind::PeriodDoubling => "period_doubling",
            CurveKind::Fold => "fold",
        }
    }
}

/// A curve in the plane of the two parameters, with the orbit's start along it.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    pub lam: [f64; 2],
    pub x: [f64; 2],
    z: [f64; 4],
    tangent: [f64; 4],
}

/// Limits of a curve: the box [min, max] of each parameter, points per direction and steps
/// (scaled arclength).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveOptions {
    pub range: [[f64; 2]; 2],
    pub max_points: usize,
    pub step: f64,
    pub max_step: f64,
    pub min_step: f64,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions {
            range: [[f64::NEG_INFINITY, f64::INFINITY]; 2],
            max_points: 1000,
            step: 0.005,
            max_step: 0.02,
            min_step: 1e-6,
        }
    }
}

const DIFF: f64 = 1e-6;
const NEWTON_ITERS: usize = 12;
const NEWTON_TOL: f64 = 1e-12;
const MIN_COS: f64 = 0.95;

/// The extended system of one curve.
#[derive(Debug, Clone)]
pub struct Curve {
    pub family: Family,
    pub cycle: Cycle,
    pub kind: CurveKind,
    pub vs: f64,
    pub ls: [f64; 2],
}

impl Curve {
    /// `family` has the two parameters; `lam0` a point near the curve.
    pub fn new(family: Family, cycle: Cycle, kind: CurveKind, lam0: [f64; 2]) -> std::result::Result<Curve, Fail> {
        let setup = family.setup(&lam0).map_err(|_| Fail::Domain)?;
        let vs = 1.0 + setup.amp * setup.omega;
        Ok(Curve { family, cycle, kind, vs, ls: lam0.map(|l| l.abs().max(1e-3)) })
    }

    fn eval_z(&self, z: &[f64; 4]) -> std::result::Result<Eval, Fail> {
        let lam = [z[2] * self.ls[0], z[3] * self.ls[1]];
        eval(&self.family, &self.cycle, [z[0], z[1] * self.vs], &lam, false)
    }

    fn psi(&self, e: &Eval) -> f64 {
        let m = e.mono;
        let tr = m[0][0] + m[1][1];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        match self.kind {
            CurveKind::PeriodDoubling => 1.0 + tr + det,
            CurveKind::Fold => 1.0 - tr + det,
        }
    }

    fn resid(&self, e: &Eval) -> [f64; 3] {
        [e.f[0], e.f[1] / self.vs, self.psi(e)]
    }

    /// Residual and 3 × 4 Jacobian at z.
    fn system(&self, z: &[f64; 4]) -> std::result::Result<([f64; 3], [[f64; 4]; 3]), Fail> {
        let e = self.eval_z(z)?;
        let r = self.resid(&e);
        let mut j = [[0.0; 4]; 3];
        j[0][0] = e.fx[0][0];
        j[0][1] = e.fx[0][1] * self.vs;
        j[1][0] = e.fx[1][0] / self.vs;
        j[1][1] = e.fx[1][1];
        for k in 0..4 {
            let (mut a, mut b) = (*z, *z);
            a[k] += DIFF;
            b[k] -= DIFF;
            let (ra, rb, span) = match (self.eval_z(&a), self.eval_z(&b)) {
                (Ok(ea), Ok(eb)) => (self.resid(&ea), self.resid(&eb), 2.0 * DIFF),
                (Ok(ea), Err(_)) => (self.resid(&ea), r, DIFF),
                (Err(_), Ok(eb)) => (r, self.resid(&eb), DIFF),
                (Err(e), Err(_)) => return Err(e),
            };
            let rows = if k < 2 { 2..3 } else { 0..3 };
            for i in rows {
                j[i][k] = (ra[i] - rb[i]) / span;
            }
        }
        Ok((r, j))
    }

    fn correct(&self, zp: &[f64; 4], t: &[f64; 4]) -> std::result::Result<[f64; 4], Fail> {
        let mut z = *zp;
        for _ in 0..NEWTON_ITERS {
            let (r, j) = self.system(&z)?;
            let c: f64 = (0..4).map(|k| t[k] * (z[k] - zp[k])).sum();
            let dz = solve(&[j[0], j[1], j[2], *t], &[-r[0], -r[1], -r[2], -c]).ok_or(Fail::Newton)?;
            for k in 0..4 {
                z[k] += dz[k];
            }
            let size = dz.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if size < NEWTON_TOL {
                return Ok(z);
            }
            if !(size < 0.2) {
                return Err(Fail::Newton);
            }
        }
        Err(Fail::Newton)
    }

    fn point(&self, z: [f64; 4], prev: &[f64; 4]) -> std::result::Result<CurvePoint, Fail> {
        let (_, j) = self.system(&z)?;
        let mut t = null_vector4(&j).ok_or(Fail::Newton)?;
        if (0..4).map(|k| t[k] * prev[k]).sum::<f64>() < 0.0 {
            t = t.map(|x| -x);
        }
        Ok(CurvePoint { lam: [z[2] * self.ls[0], z[3] * self.ls[1]], x: [z[0], z[1] * self.vs], z, tangent: t })
    }

    /// The curve point nearest a start (x, λ) known to lie close to it (a point located on a
    /// one-parameter branch): corrected with λ₂ held, i.e. on the hyperplane of constant λ₂.
    pub fn start(&self, x: [f64; 2], lam: [f64; 2]) -> std::result::Result<[f64; 4], Fail> {
        let zp = [x[0], x[1] / self.vs, lam[0] / self.ls[0], lam[1] / self.ls[1]];
        self.correct(&zp, &[0.0, 0.0, 0.0, 1.0])
    }

    fn follow(&self, z0: [f64; 4], seed: [f64; 4], o: &CurveOptions) -> Vec<CurvePoint> {
        let mut out = Vec::new();
        let Ok(mut a) = self.point(z0, &seed) else { return out };
        out.push(a.clone());
        let mut h = o.step;
        while out.len() < o.max_points {
            let zp: [f64; 4] = std::array::from_fn(|k| a.z[k] + h * a.tangent[k]);
            let b = self.correct(&zp, &a.tangent).and_then(|z| self.point(z, &a.tangent));
            let b = match b {
                Ok(b) if cos4(&a.tangent, &b.tangent) >= MIN_COS || h <= o.min_step => b,
                _ if h > o.min_step => {
                    h = (0.5 * h).max(o.min_step);
                    continue;
                }
                _ => break,
            };
            let inside = (0..2).all(|i| b.lam[i] >= o.range[i][0] && b.lam[i] <= o.range[i][1]);
            if !inside {
                // the curve ends where it leaves the range: its point on the range's edge
                // (the step's point is kept where that cannot be found)
                out.push(self.edge_point(&a, &b, o).unwrap_or(b));
                break;
            }
            out.push(b.clone());
            h = adapt_step(cos4(&a.tangent, &b.tangent), h, o.min_step, o.max_step);
            a = b;
        }
        out
    }

    /// Where the curve from `a` (inside the range) to `b` (outside) crosses the range's edge: the
    /// step's point interpolated to the first edge crossed, corrected on the curve with that
    /// parameter held at the edge; None if the corrector fails or lands outside the other range.
    fn edge_point(&self, a: &CurvePoint, b: &CurvePoint, o: &CurveOptions) -> Option<CurvePoint> {
        // (fraction of the step, parameter, edge) of the first edge crossed
        let mut first: Option<(f64, usize, f64)> = None;
        for i in 0..2 {
            for edge in o.range[i] {
                let (da, db) = (a.lam[i] - edge, b.lam[i] - edge);
                if da * db < 0.0 || (db == 0.0 && da != 0.0) {
                    let f = da / (da - db);
                    if first.is_none_or(|(g, ..)| f < g) {
                        first = Some((f, i, edge));
                    }
                }
            }
        }
        let (f, i, edge) = first?;
        let mut zp: [f64; 4] = std::array::from_fn(|k| a.z[k] + f * (b.z[k] - a.z[k]));
        zp[2 + i] = edge / self.ls[i];
        let mut held = [0.0; 4];
        held[2 + i] = 1.0;
        let z = self.correct(&zp, &held).ok()?;
        let p = self.point(z, &a.tangent).ok()?;
        let j = 1 - i;
        (p.lam[j] >= o.range[j][0] && p.lam[j] <= o.range[j][1]).then_some(p)
    }

    /// The whole curve through the converged z0, both directions, in arclength order.
    pub fn curve(&self, z0: [f64; 4], o: &CurveOptions) -> std::result::Result<Vec<CurvePoint>, Fail> {
        let (_, j) = self.system(&z0)?;
        let t = null_vector4(&j).ok_or(Fail::Newton)?;
        let fwd = self.follow(z0, t, o);
        let mut back = self.follow(z0, t.map(|x| -x), o);
        back.reverse();
        back.pop();
        back.extend(fwd);
        Ok(back)
    }
}

fn cos4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let d = |p: &[f64; 4], q: &[f64; 4]| (0..4).map(|k| p[k] * q[k]).sum::<f64>();
    d(a, b) / (d(a, a) * d(b, b)).sqrt()
}
