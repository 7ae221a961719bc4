//! Time kept as whole box periods plus a phase, so that phases never lose digits in long runs.
use crate::math::round::floor;

/// A time instant: `n` whole periods plus `tau` ∈ [0, T) (internal units √(σ/g)).
/// For a wall motion without period (sawtooth) `n` stays 0 and `tau` grows.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseTime {
    pub n: i64,
    pub tau: f64,
}

impl PhaseTime {
    pub const ZERO: PhaseTime = PhaseTime { n: 0, tau: 0.0 };
    /// Later than every reachable instant (an event that never happens).
    pub const NEVER: PhaseTime = PhaseTime { n: i64::MAX, tau: f64::INFINITY };
    /// Periods beyond which an advanced time is `NEVER` (no run gets near 2⁶⁰ periods; the
    /// period count itself would overflow at 2⁶³).
    pub const FAR: f64 = 1.152_921_504_606_847e18;

    /// From a plain time `t` (internal units) for period `period`.
    pub fn from_time(t: f64, period: f64) -> Self {
        if !period.is_finite() {
            return PhaseTime { n: 0, tau: t };
        }
        let n = floor(t / period);
        let mut tau = t - n * period;
        let mut n = n as i64;
        if tau >= period {
            tau -= period;
            n += 1;
        }
        if tau < 0.0 {
            tau = 0.0;
        }
        PhaseTime { n, tau }
    }

    /// Time in box periods (phase digits are lost beyond ~1e8 periods; use `n` and `phase`).
    pub fn periods(&self, period: f64) -> f64 {
        if period.is_finite() {
            self.n as f64 + self.tau / period
        } else {
            self.tau
        }
    }

    /// Phase τ/T ∈ [0, 1).
    pub fn phase(&self, period: f64) -> f64 {
        if period.is_finite() {
            self.tau / period
        } else {
            0.0
        }
    }

    /// Plain time in internal units (loses digits for large n; for differences use `since`).
    pub fn as_time(&self, period: f64) -> f64 {
        if period.is_finite() {
            self.n as f64 * period + self.tau
        } else {
            self.tau
        }
    }

    /// `self - earlier` in internal units, exact for nearby instants.
    pub fn since(&self, earlier: &PhaseTime, period: f64) -> f64 {
        if period.is_finite() {
            (self.n - earlier.n) as f64 * period + (self.tau - earlier.tau)
        } else {
            self.tau - earlier.tau
        }
    }

    /// Advance by `dt` ≥ 0; a time more than [`Self::FAR`] periods on (or not finite) becomes
    /// [`Self::NEVER`], never a wrapped period count.
    #[inline]
    pub fn advance(&mut self, dt: f64, period: f64) {
        self.tau += dt;
        if self.tau >= period {
            let k = floor(self.tau / period);
            if !(k < Self::FAR) || self.n > i64::MAX / 2 {
                *self = Self::NEVER;
                return;
            }
            self.tau -= k * period;
            self.n += k as i64;
            if self.tau >= period {
                self.tau -= period;
                self.n += 1;
            }
            if self.tau < 0.0 {
                self.tau = 0.0;
            }
        }
    }
}

impl PartialOrd for PhaseTime {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        match self.n.cmp(&other.n) {
            std::cmp::Ordering::Equal => self.tau.partial_cmp(&other.tau),
            o => Some(o),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn a_huge_delay_is_never_not_a_wrapped_count() {
        let t = 2.0;
        for dt in [1e19 * t, 1e300, f64::INFINITY] {
            let mut p = PhaseTime { n: 452, tau: 0.3 };
            p.advance(dt, t);
            assert_eq!(p, PhaseTime::NEVER);
        }
        // far but representable: exact period count
        let mut p = PhaseTime { n: 452, tau: 0.5 };
        p.advance(1e15 * t, t);
        assert_eq!(p.n, 452 + 1_000_000_000_000_000);
        assert_eq!(p.tau, 0.5);
        let mut q = PhaseTime::NEVER;
        q.advance(1.0, t);
        assert_eq!(q, PhaseTime::NEVER);
    }
    #[test]
    fn advance_wraps_and_keeps_phase() {
        let t = 0.7;
        let mut p = PhaseTime::ZERO;
        for _ in 0..10_000_000 {
            p.advance(0.1, t);
        }
        // 10^6 time units = 1428571 periods + 0.3 time units (exactly 1e6/0.7 = 1428571.428...)
        assert_eq!(p.n, 1_428_571);
        assert!((p.tau - 0.3).abs() < 1e-6, "tau {}", p.tau);
        let q = PhaseTime::from_time(1.5, 0.7);
        assert_eq!(q.n, 2);
        assert!((q.tau - 0.1).abs() < 1e-15);
        assert!((q.since(&PhaseTime { n: 1, tau: 0.5 }, 0.7) - 0.3).abs() < 1e-15);
    }
}
