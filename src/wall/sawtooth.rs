//! Sawtooth limit A → 0, ω → ∞ with Aω = V₀: walls stay at ±h/2 and approach the grain at V₀ at every hit.
use super::WallMotion;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sawtooth {
    /// Speed V₀ at which a wall approaches the grain at a hit.
    pub v0: f64,
}

impl WallMotion for Sawtooth {
    fn period(&self) -> f64 {
        f64::INFINITY
    }
    fn offset(&self, _tau: f64) -> f64 {
        0.0
    }
    fn velocity(&self, _tau: f64) -> f64 {
        0.0
    }
    fn accel(&self, _tau: f64) -> f64 {
        0.0
    }
    fn accel_bound(&self) -> f64 {
        0.0
    }
    fn joints(&self) -> Vec<f64> {
        Vec::new()
    }
}
