//! The collision kernel against COLLISIONS.md: energy-loss formulas (stick branch, pair and
//! wall), linear momentum, angular momentum about the contact point, stick and slide branches,
//! the conservative limits, and the 1D wall rule as the special case. Seeded random contacts;
//! tolerances are a few hundred ulps of the O(1) quantities involved.
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shallowbox::kernel::{collide_pair, collide_wall, wall_rebound_1d, Material, Tangential};

type V3 = Vector3<f64>;
const TOL: f64 = 1e-12;

fn rv(rng: &mut Xoshiro256PlusPlus, s: f64) -> V3 {
    V3::new(
        s * (2.0 * rng.random::<f64>() - 1.0),
        s * (2.0 * rng.random::<f64>() - 1.0),
        s * (2.0 * rng.random::<f64>() - 1.0),
    )
}

fn unit(rng: &mut Xoshiro256PlusPlus) -> V3 {
    loop {
        let v = rv(rng, 1.0);
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// Kinetic energy of a unit sphere (m = 1, I = 1/10).
fn ke(v: V3, w: V3) -> f64 {
    0.5 * v.norm_squared() + 0.05 * w.norm_squared()
}

/// Contact slip of a pair and its normal/tangential parts.
fn slip(v1: V3, w1: V3, v2: V3, w2: V3, n: V3) -> (V3, V3) {
    let g = v1 - v2 + 0.5 * n.cross(&(w1 + w2));
    let gn = g.dot(&n) * n;
    (gn, g - gn)
}

/// An approaching random pair contact.
fn pair_case(rng: &mut Xoshiro256PlusPlus) -> (V3, V3, V3, V3, V3) {
    loop {
        let (v1, w1, v2, w2, n) = (rv(rng, 2.0), rv(rng, 3.0), rv(rng, 2.0), rv(rng, 3.0), unit(rng));
        if (v1 - v2).dot(&n) < -0.05 {
            return (v1, w1, v2, w2, n);
        }
    }
}

const ROUGH: Material = Material { rn: 0.7, rt: 0.4, mu_s: 1e6, mu_d: 0.5 };

#[test]
fn pair_stick_energy_loss_formula() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for _ in 0..1000 {
        let (v1, w1, v2, w2, n) = pair_case(&mut rng);
        let o = collide_pair(v1, w1, v2, w2, n, &ROUGH).unwrap();
        assert_eq!(o.branch, Tangential::Stick);
        let (gn, gt) = slip(v1, w1, v2, w2, n);
        let de = ke(o.v1, o.w1) + ke(o.v2, o.w2) - ke(v1, w1) - ke(v2, w2);
        let m = ROUGH;
        let expect =
            -0.25 * (1.0 - m.rn * m.rn) * gn.norm_squared() - (1.0 / 14.0) * (1.0 - m.rt * m.rt) * gt.norm_squared();
        assert!((de - expect).abs() < TOL * 10.0, "{de} vs {expect}");
        // and the post-collision slip is (−r_n g_n, −r_t g_t)
        let (gn2, gt2) = slip(o.v1, o.w1, o.v2, o.w2, n);
        assert!((gn2 + m.rn * gn).norm() < TOL && (gt2 + m.rt * gt).norm() < TOL);
    }
}

#[test]
fn wall_stick_energy_loss_formula() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    for k in 0..1000 {
        let n = if k % 2 == 0 { V3::z() } else { -V3::z() };
        let wall = 2.0 * rng.random::<f64>() - 1.0;
        let (mut v, w) = (rv(&mut rng, 2.0), rv(&mut rng, 3.0));
        // approaching in the wall frame
        let rel = (v.z - wall) * n.z;
        if rel > -0.05 {
            v.z = wall - n.z * (0.05 + rel.abs());
        }
        let (v2, w2, br) = collide_wall(v, w, wall, n, &ROUGH).unwrap();
        assert_eq!(br, Tangential::Stick);
        let wz = V3::new(0.0, 0.0, wall);
        let g = v - wz + 0.5 * n.cross(&w);
        let gn = g.dot(&n) * n;
        let gt = g - gn;
        // energy in the wall frame
        let de = ke(v2 - wz, w2) - ke(v - wz, w);
        let m = ROUGH;
        let expect =
            -0.5 * (1.0 - m.rn * m.rn) * gn.norm_squared() - (1.0 / 7.0) * (1.0 - m.rt * m.rt) * gt.norm_squared();
        assert!((de - expect).abs() < TOL * 10.0, "{de} vs {expect}");
    }
}

#[test]
fn pair_momentum_and_contact_angular_momentum_conserved_both_branches() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (mut sticks, mut slides) = (0, 0);
    for k in 0..2000 {
        let m = Material {
            rn: rng.random::<f64>(),
            rt: 2.0 * rng.random::<f64>() - 1.0,
            mu_s: if k % 2 == 0 { 0.05 } else { 5.0 },
            mu_d: 0.04,
        };
        let (v1, w1, v2, w2, n) = pair_case(&mut rng);
        let o = collide_pair(v1, w1, v2, w2, n, &m).unwrap();
        match o.branch {
            Tangential::Stick => sticks += 1,
            Tangential::Slide => slides += 1,
        }
        assert!((o.v1 + o.v2 - v1 - v2).norm() < TOL);
        // about the contact point: sphere 1's centre is at +n/2 from it, sphere 2's at −n/2
        let l1 = |v: V3, w: V3| 0.1 * w + 0.5 * n.cross(&v);
        let l2 = |v: V3, w: V3| 0.1 * w - 0.5 * n.cross(&v);
        assert!((l1(o.v1, o.w1) - l1(v1, w1)).norm() < TOL, "sphere 1");
        assert!((l2(o.v2, o.w2) - l2(v2, w2)).norm() < TOL, "sphere 2");
    }
    assert!(sticks > 100 && slides > 100, "{sticks} {slides}");
}

#[test]
fn wall_contact_angular_momentum_conserved() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    for _ in 0..1000 {
        let n = V3::z();
        let (mut v, w) = (rv(&mut rng, 2.0), rv(&mut rng, 3.0));
        v.z = -0.1 - v.z.abs();
        let m = Material { rn: 0.8, rt: 0.3, mu_s: 0.2, mu_d: 0.15 };
        let (v2, w2, _) = collide_wall(v, w, 0.0, n, &m).unwrap();
        let l = |v: V3, w: V3| 0.1 * w + 0.5 * n.cross(&v);
        assert!((l(v2, w2) - l(v, w)).norm() < TOL);
    }
}

#[test]
fn slide_branch_is_coulomb_and_stays_short_of_sticking() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    // r_n ≠ r_t as well, so that a normal impulse written with r_t shows
    for m in [
        Material { rn: 0.9, rt: 0.9, mu_s: 0.1, mu_d: 0.08 },
        Material { rn: 0.4, rt: 0.85, mu_s: 0.1, mu_d: 0.08 },
        Material { rn: 0.95, rt: 0.3, mu_s: 0.12, mu_d: 0.1 },
    ] {
        pair_slide_is_coulomb(&mut rng, &m);
    }
}

fn pair_slide_is_coulomb(rng: &mut Xoshiro256PlusPlus, m: &Material) {
    let mut seen = 0;
    for _ in 0..2000 {
        let (v1, w1, v2, w2, n) = pair_case(rng);
        let (gn, gt) = slip(v1, w1, v2, w2, n);
        let o = collide_pair(v1, w1, v2, w2, n, m).unwrap();
        let stick_impulse = (1.0 / 7.0) * (1.0 + m.rt) * gt.norm();
        let jn = 0.5 * (1.0 + m.rn) * gn.norm();
        assert_eq!(o.branch == Tangential::Stick, stick_impulse <= m.mu_s * jn);
        if o.branch == Tangential::Slide {
            seen += 1;
            let j = o.v1 - v1;
            let jt = j - j.dot(&n) * n;
            assert!((jt.norm() - m.mu_d * jn).abs() < TOL);
            let (_, gt2) = slip(o.v1, o.w1, o.v2, o.w2, n);
            // g_t′ = λ g_t, λ = 1 − 7 μ_d J_n/|g_t|: the sliding impulse is below the sticking
            // one, so λ ∈ (−r_t, 1) — slip can reverse for r_t > 0, but less than sticking would
            // (COLLISIONS.md's "never reverses" holds only for r_t ≤ 0)
            let lam = gt2.dot(&gt) / gt.norm_squared();
            assert!(lam > -m.rt && lam < 1.0, "{lam}");
            assert!((gt2 - lam * gt).norm() < TOL);
        }
    }
    assert!(seen > 100);
}

/// Wall contact, both branches against COLLISIONS.md with r_n ≠ r_t (so that a threshold written
/// with the wrong coefficient shows): the wall's normal impulse is J_n = m(1 + r_n)|g_n|, twice a
/// pair's; the contact sticks exactly when the sticking impulse (2m/7)(1 + r_t)|g_t| is at most
/// μ_s J_n; a sliding contact takes the Coulomb impulse |J_t| = μ_d J_n against the slip.
#[test]
fn wall_slide_branch_is_coulomb_with_the_wall_normal_impulse() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let (mut sticks, mut slides) = (0, 0);
    for k in 0..4000 {
        let mu_s = 0.05 + 0.5 * rng.random::<f64>();
        let m = Material {
            rn: 0.2 + 0.8 * rng.random::<f64>(),
            rt: 2.0 * rng.random::<f64>() - 1.0,
            mu_s,
            mu_d: mu_s * rng.random::<f64>(),
        };
        let (n, side) = if k % 2 == 0 { (V3::z(), 1.0) } else { (-V3::z(), -1.0) };
        let wall = 2.0 * rng.random::<f64>() - 1.0;
        let (mut v, w) = (rv(&mut rng, 1.0), rv(&mut rng, 1.0));
        v.z = wall - side * (0.05 + 2.0 * rng.random::<f64>());
        let g = v - V3::new(0.0, 0.0, wall) + 0.5 * n.cross(&w);
        let gn = g.dot(&n) * n;
        let gt = g - gn;
        let jn = (1.0 + m.rn) * gn.norm();
        let stick_impulse = (2.0 / 7.0) * (1.0 + m.rt) * gt.norm();
        let (v2, w2, br) = collide_wall(v, w, wall, n, &m).unwrap();
        // far from the threshold the branch is decided without round-off
        if (stick_impulse - m.mu_s * jn).abs() > 1e-9 {
            assert_eq!(br == Tangential::Stick, stick_impulse <= m.mu_s * jn, "{m:?}");
        }
        let j = v2 - v;
        assert!((j.dot(&n) - jn).abs() < TOL, "normal impulse {} vs {jn}", j.dot(&n));
        let jt = j - j.dot(&n) * n;
        let g2 = v2 - V3::new(0.0, 0.0, wall) + 0.5 * n.cross(&w2);
        let gt2 = g2 - g2.dot(&n) * n;
        match br {
            Tangential::Stick => {
                sticks += 1;
                assert!((gt2 + m.rt * gt).norm() < TOL);
            }
            Tangential::Slide => {
                slides += 1;
                assert!((jt.norm() - m.mu_d * jn).abs() < TOL, "{} vs {}", jt.norm(), m.mu_d * jn);
                assert!((jt + jt.norm() * gt / gt.norm()).norm() < TOL, "sliding impulse opposes the slip");
            }
        }
    }
    assert!(sticks > 500 && slides > 500, "{sticks} {slides}");
}

/// Pair contact with r_n ≠ r_t: the branch is Stick exactly when the sticking impulse
/// (m/7)(1 + r_t)|g_t| is at most μ_s times the normal impulse (m/2)(1 + r_n)|g_n|
/// (COLLISIONS.md's threshold (7/2) μ_s (1 + r_n)/(1 + r_t) |g_n|).
#[test]
fn pair_stick_threshold_weighs_rt_against_rn() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let (mut sticks, mut slides) = (0, 0);
    for _ in 0..4000 {
        let m = Material {
            rn: 0.2 + 0.8 * rng.random::<f64>(),
            rt: 2.0 * rng.random::<f64>() - 1.0,
            mu_s: 0.05 + 0.5 * rng.random::<f64>(),
            mu_d: 0.04,
        };
        let (v1, w1, v2, w2, n) = pair_case(&mut rng);
        let (gn, gt) = slip(v1, w1, v2, w2, n);
        let stick_impulse = (1.0 / 7.0) * (1.0 + m.rt) * gt.norm();
        let jn = 0.5 * (1.0 + m.rn) * gn.norm();
        let o = collide_pair(v1, w1, v2, w2, n, &m).unwrap();
        if (stick_impulse - m.mu_s * jn).abs() > 1e-9 {
            assert_eq!(o.branch == Tangential::Stick, stick_impulse <= m.mu_s * jn, "{m:?}");
        }
        match o.branch {
            Tangential::Stick => sticks += 1,
            Tangential::Slide => slides += 1,
        }
    }
    assert!(sticks > 500 && slides > 500, "{sticks} {slides}");
}

#[test]
fn conservative_limits_conserve_energy() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
    let cases = [
        Material::smooth(1.0),
        Material { rn: 1.0, rt: 1.0, mu_s: 1e9, mu_d: 0.3 }, // perfectly rough, always sticking
        Material { rn: 1.0, rt: 0.5, mu_s: 0.0, mu_d: 0.0 }, // μ = 0
    ];
    for m in cases {
        for _ in 0..1000 {
            let (v1, w1, v2, w2, n) = pair_case(&mut rng);
            let o = collide_pair(v1, w1, v2, w2, n, &m).unwrap();
            let de = ke(o.v1, o.w1) + ke(o.v2, o.w2) - ke(v1, w1) - ke(v2, w2);
            assert!(de.abs() < TOL * 10.0, "{m:?}: {de}");
            let mut v = rv(&mut rng, 2.0);
            v.z = -0.1 - v.z.abs();
            let w = rv(&mut rng, 3.0);
            let (v2, w2, _) = collide_wall(v, w, 0.0, V3::z(), &m).unwrap();
            assert!((ke(v2, w2) - ke(v, w)).abs() < TOL * 10.0);
        }
    }
}

#[test]
fn wall_rule_reduces_to_the_1d_map_without_slip() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let m = Material { rn: 0.8, rt: 0.6, mu_s: 0.3, mu_d: 0.2 };
    for k in 0..1000 {
        let (n, side) = if k % 2 == 0 { (V3::z(), 1.0) } else { (-V3::z(), -1.0) };
        let wall = 2.0 * rng.random::<f64>() - 1.0;
        let vz = wall - side * (0.01 + 3.0 * rng.random::<f64>());
        // purely vertical
        let (v2, w2, _) = collide_wall(V3::new(0.0, 0.0, vz), V3::zeros(), wall, n, &m).unwrap();
        let u = wall_rebound_1d(vz - wall, 0.0, m.rn) + wall;
        assert!((v2.z - u).abs() < TOL && v2.x == 0.0 && v2.y == 0.0 && w2 == V3::zeros());
        // rolling without slip: horizontal velocity cancelled at the contact by the spin
        let vh = V3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.0);
        // (1/2) n × w = −vh  ⇒  w = 2 (n × vh) / |n|² · (−1)·(−1) = 2 n × vh
        let w = 2.0 * n.cross(&vh);
        let g = V3::new(vh.x, vh.y, vz - wall) - V3::new(0.0, 0.0, 0.0) + 0.5 * n.cross(&w);
        assert!((g - V3::new(0.0, 0.0, vz - wall)).norm() < 1e-15);
        let (v3, w3, _) = collide_wall(V3::new(vh.x, vh.y, vz), w, wall, n, &m).unwrap();
        assert!((v3.z - u).abs() < TOL);
        assert!((v3.x - vh.x).abs() < TOL && (v3.y - vh.y).abs() < TOL && (w3 - w).norm() < TOL);
    }
}

/// Velocity-dependent restitution (Bizon et al. 1998): r(v_n) = 1 − (1 − r)(v_n/v₀)^(3/4)
/// below v₀, r above; continuous at v₀, elastic in the limit v_n → 0.
#[test]
fn velocity_dependent_restitution_follows_the_three_quarter_law() {
    let m = Material { rn: 0.6, rt: 0.5, mu_s: 0.3, mu_d: 0.2 };
    let v0 = 0.08;
    // (1/16)^(3/4) = 1/8
    approx::assert_relative_eq!(m.at_speed(v0 / 16.0, v0).rn, 1.0 - 0.4 / 8.0, max_relative = 1e-15);
    approx::assert_relative_eq!(m.at_speed(v0 * (1.0 - 1e-12), v0).rn, 0.6, max_relative = 1e-11);
    assert_eq!(m.at_speed(v0, v0), m);
    assert_eq!(m.at_speed(3.0 * v0, v0), m);
    assert_eq!(m.at_speed(0.0, v0).rn, 1.0);
    // off, and the other coefficients untouched
    assert_eq!(m.at_speed(1e-6, 0.0), m);
    let s = m.at_speed(0.01, v0);
    assert_eq!((s.rt, s.mu_s, s.mu_d), (m.rt, m.mu_s, m.mu_d));
    // monotone: slower impacts are more elastic
    assert!(m.at_speed(0.01, v0).rn > m.at_speed(0.02, v0).rn);
}
