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

#[cfg(test)]
mod tests {
    use super::*;

    /// Simple harmonic motion Aα = A cos ωτ: the velocity is the derivative of the displacement
    /// (central differences), the acceleration is −ω² times the displacement, and the bound on
    /// |Aα″| is its maximum Aω², reached at the top and bottom of the stroke (ωτ = 0, π).
    #[test]
    fn harmonic_kinematics_and_acceleration_bound() {
        for &(amp, omega) in &[(0.3, 8.0), (0.05, 3.0), (1.2, 0.7)] {
            let w = Sine { amp, omega };
            let t = w.period();
            assert!((t - 2.0 * std::f64::consts::PI / omega).abs() < 1e-15 * t);
            assert!((w.offset(0.0) - amp).abs() < 1e-15 && (w.offset(0.5 * t) + amp).abs() < 1e-14);
            let aw2 = amp * omega * omega;
            let mut peak = 0.0f64;
            for i in 0..400 {
                let tau = t * (i as f64 + 0.31) / 400.0;
                let h = 1e-6 * t;
                let fd = (w.offset(tau + h) - w.offset(tau - h)) / (2.0 * h);
                assert!((fd - w.velocity(tau)).abs() < 1e-7 * amp * omega, "ω={omega} τ={tau}");
                let fa = (w.velocity(tau + h) - w.velocity(tau - h)) / (2.0 * h);
                assert!((fa - w.accel(tau)).abs() < 1e-7 * aw2, "ω={omega} τ={tau}");
                assert!((w.accel(tau) + omega * omega * w.offset(tau)).abs() < 1e-13 * aw2);
                assert!(w.accel(tau).abs() <= w.accel_bound());
                peak = peak.max(w.accel(tau).abs());
            }
            for tau in [0.0, 0.5 * t] {
                assert!((w.accel(tau).abs() - w.accel_bound()).abs() < 1e-13 * aw2, "ω={omega}");
            }
            assert!(peak > 0.99 * w.accel_bound());
            assert!(w.joints().is_empty());
        }
    }
}
