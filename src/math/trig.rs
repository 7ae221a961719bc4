//! sin and cos together for the bounded arguments of the sine solver (|x| ≲ 100): Cody–Waite
//! reduction by π/2 in two parts, Taylor polynomials on |r| ≤ π/4 (truncation below 1e-17
//! relative to the tails sin r − r and cos r − 1), quadrant swap. Within ~1 ulp of libm (tested), full relative precision for tiny x,
//! and the same bits on every machine.

// π/2 ≈ P1 + P2: P1 has 33 significant bits, so k·P1 is exact for |k| < 2^20
const P1: f64 = f64::from_bits(std::f64::consts::FRAC_PI_2.to_bits() & !0xF_FFFF);
// the remainder π/2 − P1 to double precision (the next part, 2.0e-21, is below what is needed)
const P2: f64 = 6.077_100_506_303_966e-11;

#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let t = sin_cos_m1(x);
    (t.0, t.1)
}

/// (sin x, cos x, sin x − x, cos x − 1), the last two without cancellation for small x.
#[inline(always)]
pub fn sin_cos_m1(x: f64) -> (f64, f64, f64, f64) {
    // round to nearest: adding 1.5·2⁵² leaves the integer part in the low mantissa bits
    // (valid for |y| < 2⁵¹; f64::round is a libcall here, `as i64` a saturating conversion)
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let y = x * std::f64::consts::FRAC_2_PI;
    let shifted = y + SHIFT;
    let k = shifted - SHIFT;
    let quadrant = shifted.to_bits() & 3;
    // the omitted third part of π/2 (≈ 2e-21·k) is below the absolute precision needed here;
    // r = x exactly when k = 0
    let r = (x - k * P1) - k * P2;
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    // Estrin's scheme (short dependency chains): sin r = r + r z (S3 + S5 z + … + S17 z⁷),
    // cos r = 1 − z/2 + z² (C4 + C6 z + … + C16 z⁶), S_n = ±1/n!, C_n = ±1/n!
    const S3: f64 = -1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const S7: f64 = -1.0 / 5_040.0;
    const S9: f64 = 1.0 / 362_880.0;
    const S11: f64 = -1.0 / 39_916_800.0;
    const S13: f64 = 1.0 / 6_227_020_800.0;
    const S15: f64 = -1.0 / 1_307_674_368_000.0;
    const S17: f64 = 1.0 / 355_687_428_096_000.0;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = -1.0 / 720.0;
    const C8: f64 = 1.0 / 40_320.0;
    const C10: f64 = -1.0 / 3_628_800.0;
    const C12: f64 = 1.0 / 479_001_600.0;
    const C14: f64 = -1.0 / 87_178_291_200.0;
    const C16: f64 = 1.0 / 20_922_789_888_000.0;
    let ps = ((S3 + S5 * z) + z2 * (S7 + S9 * z)) + z4 * ((S11 + S13 * z) + z2 * (S15 + S17 * z));
    let pc = ((C4 + C6 * z) + z2 * (C8 + C10 * z)) + z4 * ((C12 + C14 * z) + z2 * C16);
    let s_tail = r * z * ps;
    let s = r + s_tail;
    let c_m1 = -0.5 * z + z2 * pc;
    let c = 1.0 + c_m1;
    match quadrant {
        // no reduction: r = x, so the tails are sin x − x and cos x − 1 exactly as computed
        0 if k == 0.0 => (s, c, s_tail, c_m1),
        0 => (s, c, s - x, c - 1.0),
        1 => (c, -s, c - x, -s - 1.0),
        2 => (-s, -c, -s - x, -c - 1.0),
        _ => (-c, s, -c - x, s - 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tails_without_cancellation() {
        for &x in &[1e-9f64, 1e-4, 0.1, 0.5, 0.78, -0.3, 1.0, 2.0, 5.0] {
            let (_, _, smx, cm1) = sin_cos_m1(x);
            // references: series for small x, direct where no cancellation
            let smx_ref = if x.abs() < 0.5 {
                -x.powi(3) / 6.0 + x.powi(5) / 120.0 - x.powi(7) / 5040.0 + x.powi(9) / 362880.0
                    - x.powi(11) / 39916800.0
            } else {
                x.sin() - x
            };
            let cm1_ref = -2.0 * (0.5 * x).sin().powi(2);
            assert!((smx - smx_ref).abs() <= 1e-14 * smx_ref.abs(), "{x}: {smx} vs {smx_ref}");
            assert!((cm1 - cm1_ref).abs() <= 1e-15 * cm1_ref.abs(), "{x}: {cm1} vs {cm1_ref}");
        }
    }

    #[test]
    fn split_of_half_pi() {
        // P1 + P2 rounds to FRAC_PI_2
        assert_eq!(P1 + P2, std::f64::consts::FRAC_PI_2);
        assert_eq!(P1.to_bits() & 0xF_FFFF, 0);
    }

    #[test]
    fn agrees_with_libm_to_an_ulp_or_two() {
        let mut worst: f64 = 0.0;
        for i in 0..400_000 {
            let x = -20.0 + 40.0 * (i as f64 + 0.37) / 400_000.0;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // absolute error against 1-ulp-of-1 scale (values are O(1))
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst <= 4.0 * f64::EPSILON, "worst {worst:e}");
        // tiny arguments keep relative precision
        for &x in &[1e-300, 1e-12, 3e-8, 1e-3] {
            let (s, c) = sin_cos(x);
            assert!((s / x.sin() - 1.0).abs() <= 2.0 * f64::EPSILON, "{x}");
            assert!((c - x.cos()).abs() <= f64::EPSILON);
        }
        // near multiples of π/2 the small value is accurate in absolute terms (what the solver needs)
        let (s, _) = sin_cos(std::f64::consts::PI);
        assert!((s - std::f64::consts::PI.sin()).abs() < 1e-20);
    }
}
