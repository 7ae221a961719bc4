//! `floor` and `round` by integer conversion. Without SSE4.1 (the x86-64 baseline this crate is
//! built for) `f64::floor` and `f64::round` are library calls of some 20 instructions each; the
//! period counts of the hot loops take them on every window and every advanced time. Both give
//! the same bits as the library functions, signed zeros included: |x| < 2⁵² is converted to an
//! integer and back (exact), larger, infinite and NaN arguments (already integral or NaN) go
//! to the library function.

/// Magnitude below which a double may have a fractional part (2⁵²).
const FRACTIONAL: f64 = 4_503_599_627_370_496.0;

/// `x.floor()`, bit for bit.
#[inline(always)]
pub fn floor(x: f64) -> f64 {
    if x.abs() < FRACTIONAL {
        let t = (x as i64) as f64;
        if t > x {
            t - 1.0
        } else {
            t.copysign(x)
        }
    } else {
        x.floor()
    }
}

/// `x.round()` (half away from zero), bit for bit.
#[inline(always)]
pub fn round(x: f64) -> f64 {
    if x.abs() < FRACTIONAL {
        let t = (x as i64) as f64;
        let d = x - t; // exact: t and x share sign and exponent range
        let r = if d >= 0.5 {
            t + 1.0
        } else if d <= -0.5 {
            t - 1.0
        } else {
            t
        };
        r.copysign(x)
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Against the library functions on the cases that need care (signed zeros, halves, the
    /// ends of the fractional range, integers, infinities, NaN) and on seeded random doubles
    /// of every magnitude.
    #[test]
    fn floor_and_round_match_the_library_bit_for_bit() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.3,
            -0.3,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            1.0,
            -1.0,
            3.0,
            -7.0,
            FRACTIONAL - 0.5,
            -(FRACTIONAL - 0.5),
            FRACTIONAL,
            -FRACTIONAL,
            FRACTIONAL * 2.0 + 2.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        use rand::{Rng, RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for _ in 0..200_000 {
            // doubles of every magnitude (uniform bit patterns)
            xs.push(f64::from_bits(rng.next_u64()));
            // the ranges the solvers meet: period counts up to 1e6, halves included
            let y = (rng.random::<f64>() - 0.5) * 2e6;
            xs.push(y);
            xs.push(y.trunc() + 0.5);
        }
        for &x in &xs {
            assert!(same(floor(x), x.floor()), "floor({x:e}) = {} against {}", floor(x), x.floor());
            assert!(same(round(x), x.round()), "round({x:e}) = {} against {}", round(x), x.round());
        }
    }
}
