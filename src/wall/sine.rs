//! Sine drive: α(τ) = cos ωτ.
use super::WallMotion;
use crate::math::trig::sin_cos;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude A (σ).
    pub amp: f64,
    /// Angular frequency ω (√(g/σ)).
    pub omega: f64,
}

impl WallMotion for Sine {
    fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega
    }
    #[inline]
    fn offset(&self, tau: f64) -> f64 {
        self.amp * sin_cos(self.omega * tau).1
    }
    #[inline]
    fn velocity(&self, tau: f64) -> f64 {
        -self.amp * self.omega * sin_cos(self.omega * tau).0
    }
    #[inline]
    fn accel(&self, tau: f64) -> f64 {
        -self.amp * self.omega * self.omega * sin_cos(self.omega * tau).1
    }
    fn accel_bound(&self) -> f64 {
        self.amp * self.omega * self.omega
    }
    fn joints(&self) -> Vec<f64> {
        Vec::new()
    }
}
