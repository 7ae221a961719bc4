//! Collision impulses for rough inelastic spheres (COLLISIONS.md, Walton-type rule). Pure
//! functions: contact and material in, new velocities out; the 1D wall rule is the special case.
use nalgebra::Vector3;

pub type V3 = Vector3<f64>;

/// Collision coefficients of one kind of contact (grain–grain or grain–wall).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Normal restitution r_n ∈ [0, 1].
    pub rn: f64,
    /// Tangential restitution r_t ∈ [−1, 1] (−1 smooth, 1 perfectly rough).
    pub rt: f64,
    /// Static friction μ_s ≥ 0 (decides stick or slide).
    pub mu_s: f64,
    /// Dynamic friction μ_d ∈ [0, μ_s] (sets the sliding impulse).
    pub mu_d: f64,
}

impl Material {
    /// Smooth (frictionless) contact with normal restitution `rn`.
    pub fn smooth(rn: f64) -> Self {
        Material { rn, rt: -1.0, mu_s: 0.0, mu_d: 0.0 }
    }

    /// The material at normal impact speed `vn` ≥ 0 with velocity-dependent restitution below
    /// `v0` (0: unchanged): r(v_n) = 1 − (1 − r_n)(v_n/v₀)^(3/4) for v_n < v₀, r_n above.
    // Bizon, Shattuck, Swift, McCormick & Swinney, PRL 80, 57 (1998): continuous at v₀, → 1
    // as v_n → 0 (slow impacts nearly elastic, as for viscoelastic spheres).
    #[inline]
    pub fn at_speed(&self, vn: f64, v0: f64) -> Self {
        if !(v0 > 0.0 && vn < v0) {
            return *self;
        }
        Material { rn: 1.0 - (1.0 - self.rn) * (vn / v0).powf(0.75), ..*self }
    }
}

/// 1D wall rule in the wall's frame: incoming relative velocity u → −r u; with a wall that
/// itself approaches at `kick` (sawtooth), v′ = W − r(v − W) with W = kick.
#[inline(always)]
pub fn wall_rebound_1d(u_in: f64, kick: f64, rn: f64) -> f64 {
    kick - rn * (u_in - kick)
}

/// Outcome of the tangential part: sticking (g_t′ = −r_t g_t) or Coulomb sliding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tangential {
    Stick,
    Slide,
}

/// Result of a collision: new velocities and spins, and which tangential branch applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairOutcome {
    pub v1: V3,
    pub w1: V3,
    pub v2: V3,
    pub w2: V3,
    pub branch: Tangential,
}

/// Tangential impulse per unit mass for an effective tangential mass factor `kt` (2/7 for one
/// sphere on a wall, 1/7 for a pair) and normal factor `kn` (1 wall, 1/2 pair).
#[inline(always)]
fn tangential(gt: V3, gn_abs: f64, kn: f64, kt: f64, m: &Material) -> (V3, Tangential) {
    let gt_abs = gt.norm();
    if gt_abs == 0.0 {
        return (V3::zeros(), Tangential::Stick);
    }
    // stick if the sticking impulse kt(1+r_t)|g_t| is ≤ μ_s kn(1+r_n)|g_n|
    if kt * (1.0 + m.rt) * gt_abs <= m.mu_s * kn * (1.0 + m.rn) * gn_abs {
        (-kt * (1.0 + m.rt) * gt, Tangential::Stick)
    } else {
        (-(m.mu_d * kn * (1.0 + m.rn) * gn_abs / gt_abs) * gt, Tangential::Slide)
    }
}

/// Sphere–sphere collision of equal spheres (diameter 1, mass 1, I = 1/10), `n` the unit vector
/// from sphere 2 to sphere 1. Returns `None` if they are not approaching (g·n ≥ 0).
#[inline]
pub fn collide_pair(v1: V3, w1: V3, v2: V3, w2: V3, n: V3, m: &Material) -> Option<PairOutcome> {
    // contact slip g = v1 − v2 + (σ/2) n × (ω1 + ω2)
    let g = v1 - v2 + 0.5 * n.cross(&(w1 + w2));
    let gn_s = g.dot(&n);
    if gn_s >= 0.0 {
        return None;
    }
    let gn = gn_s * n;
    let gt = g - gn;
    let jn = -0.5 * (1.0 + m.rn) * gn;
    let (jt, branch) = tangential(gt, -gn_s, 0.5, 1.0 / 7.0, m);
    let j = jn + jt;
    // Δω = −(5/(mσ)) n × J_t, the same for both spheres
    let dw = -5.0 * n.cross(&jt);
    Some(PairOutcome { v1: v1 + j, w1: w1 + dw, v2: v2 - j, w2: w2 + dw, branch })
}

/// Sphere–wall collision, wall of infinite mass moving with velocity `wall_v` ẑ; `n` is the wall
/// normal into the box (+ẑ bottom, −ẑ top). Returns `None` if the sphere is not approaching.
#[inline]
pub fn collide_wall(v: V3, w: V3, wall_v: f64, n: V3, m: &Material) -> Option<(V3, V3, Tangential)> {
    let g = v - V3::new(0.0, 0.0, wall_v) + 0.5 * n.cross(&w);
    let gn_s = g.dot(&n);
    if gn_s >= 0.0 {
        return None;
    }
    let gn = gn_s * n;
    let gt = g - gn;
    let jn = -(1.0 + m.rn) * gn;
    let (jt, branch) = tangential(gt, -gn_s, 1.0, 2.0 / 7.0, m);
    Some((v + jn + jt, w - 5.0 * n.cross(&jt), branch))
}
