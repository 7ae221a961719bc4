//! Piecewise-parabolic drive with asymmetry β (paper eq. 2.2; MODEL.md table): four arcs of
//! constant acceleration, down during βT and up during (1−β)T.
use super::WallMotion;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parabolic {
    /// Amplitude A (σ).
    pub amp: f64,
    /// Angular frequency ω = 2π/T (√(g/σ)).
    pub omega: f64,
    /// Asymmetry β ∈ (0, 1).
    pub beta: f64,
    period: f64,
    /// Arc starts τ_k, k = 0..4 (τ_4 = T).
    bounds: [f64; 5],
    /// A α'' on each arc.
    acc: [f64; 4],
}

impl Parabolic {
    pub fn new(amp: f64, omega: f64, beta: f64) -> Self {
        let t = 2.0 * std::f64::consts::PI / omega;
        let bounds = [0.0, 0.5 * beta * t, beta * t, 0.5 * (1.0 + beta) * t, t];
        let ld = beta * t;
        let lu = (1.0 - beta) * t;
        let a_d = 8.0 * amp / (ld * ld);
        let a_u = 8.0 * amp / (lu * lu);
        Parabolic { amp, omega, beta, period: t, bounds, acc: [-a_d, a_d, a_u, -a_u] }
    }
    /// Arc starts τ_0 = 0 < τ_1 < τ_2 = βT < τ_3 < τ_4 = T.
    #[inline]
    pub fn bounds(&self) -> &[f64; 5] {
        &self.bounds
    }
    /// A α'' on arc k (constant).
    #[inline]
    pub fn arc_accel(&self, k: usize) -> f64 {
        self.acc[k]
    }
    /// The arc holding τ ∈ [0, T).
    #[inline]
    pub fn arc_of(&self, tau: f64) -> usize {
        let b = &self.bounds;
        if tau < b[2] {
            if tau < b[1] {
                0
            } else {
                1
            }
        } else if tau < b[3] {
            2
        } else {
            3
        }
    }
    /// Signed distance x from the arc's extremum and the arc's half-length L: α = ±(1 − 4x²/L²).
    #[inline]
    fn local(&self, tau: f64) -> (usize, f64, f64) {
        let k = self.arc_of(tau);
        let b = &self.bounds;
        match k {
            0 => (0, tau, b[2]),
            1 => (1, tau - b[2], b[2]),
            2 => (2, tau - b[2], b[4] - b[2]),
            _ => (3, tau - b[4], b[4] - b[2]),
        }
    }
}

impl WallMotion for Parabolic {
    fn period(&self) -> f64 {
        self.period
    }
    #[inline]
    fn offset(&self, tau: f64) -> f64 {
        let (k, x, l) = self.local(tau);
        let q = 4.0 * x * x / (l * l);
        // arcs 0, 3 sit around the top (α = 1 − q), arcs 1, 2 around the bottom (α = q − 1)
        if k == 0 || k == 3 {
            self.amp * (1.0 - q)
        } else {
            self.amp * (q - 1.0)
        }
    }
    #[inline]
    fn velocity(&self, tau: f64) -> f64 {
        let (k, x, _) = self.local(tau);
        self.acc[k] * x
    }
    #[inline]
    fn accel(&self, tau: f64) -> f64 {
        self.acc[self.arc_of(tau)]
    }
    fn accel_bound(&self) -> f64 {
        self.acc.iter().fold(0.0f64, |m, a| m.max(a.abs()))
    }
    fn joints(&self) -> Vec<f64> {
        self.bounds.to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The paper's table, written out literally, as an independent reference.
    fn alpha_paper(tau: f64, beta: f64, t: f64) -> f64 {
        let bt = beta * t;
        let ct = (1.0 - beta) * t;
        if tau <= bt / 2.0 {
            (bt * bt - 4.0 * tau * tau) / (bt * bt)
        } else if tau <= bt {
            (2.0 * tau - bt) * (2.0 * tau - 3.0 * bt) / (bt * bt)
        } else if tau <= (1.0 + beta) * t / 2.0 {
            (2.0 * tau + (1.0 - 3.0 * beta) * t) * (2.0 * tau - (1.0 + beta) * t) / (ct * ct)
        } else {
            (2.0 * tau - (3.0 - beta) * t) * ((1.0 + beta) * t - 2.0 * tau) / (ct * ct)
        }
    }

    #[test]
    fn matches_paper_table_and_is_c1() {
        for &beta in &[0.05, 0.2, 0.5, 0.8, 0.95] {
            let p = Parabolic::new(0.3, 8.0, beta);
            let t = p.period();
            for i in 0..=1000 {
                let tau = t * i as f64 / 1000.0 * 0.999_999;
                let a = p.offset(tau) / 0.3;
                assert!((a - alpha_paper(tau, beta, t)).abs() < 1e-12, "β={beta} τ={tau}");
            }
            // continuity of position and velocity across the joints, both sides
            for &j in &p.bounds()[1..4] {
                // across [j − e, j + e] a continuous position moves by at most 2e·max|v| and a
                // continuous velocity by 2e·max|a|; a jump would exceed that by far
                let e = 1e-9 * t;
                let vmax = p.velocity(j - e).abs().max(p.velocity(j + e).abs());
                assert!((p.offset(j - e) - p.offset(j + e)).abs() <= 2.0 * e * vmax * 1.001 + 1e-14, "β={beta}");
                let dv = (p.velocity(j - e) - p.velocity(j + e)).abs();
                assert!(dv <= 2.0 * e * p.accel_bound() * 1.001 + 1e-12, "β={beta} Δv={dv}");
            }
            assert!((p.offset(0.0) - 0.3).abs() < 1e-15);
            assert!((p.offset(beta * t) + 0.3).abs() < 1e-12);
            assert!(p.velocity(0.0).abs() < 1e-15 && p.velocity(beta * t).abs() < 1e-12);
            // accelerations ±2Aω²/(β²π²) and ±2Aω²/((1−β)²π²)
            let pi2 = std::f64::consts::PI.powi(2);
            let ad = 2.0 * 0.3 * 64.0 / (beta * beta * pi2);
            let au = 2.0 * 0.3 * 64.0 / ((1.0 - beta).powi(2) * pi2);
            let mid = |k: usize| 0.5 * (p.bounds()[k] + p.bounds()[k + 1]);
            assert!((p.accel(mid(0)) + ad).abs() < 1e-9 * ad);
            assert!((p.accel(mid(1)) - ad).abs() < 1e-9 * ad);
            assert!((p.accel(mid(2)) - au).abs() < 1e-9 * au);
            assert!((p.accel(mid(3)) + au).abs() < 1e-9 * au);
            // velocity is the derivative of position (central differences)
            for i in 1..200 {
                let tau = t * (i as f64 + 0.37) / 200.0;
                let h = 1e-6 * t;
                let fd = (p.offset(tau + h) - p.offset(tau - h)) / (2.0 * h);
                if p.arc_of(tau - h) == p.arc_of(tau + h) {
                    assert!((fd - p.velocity(tau)).abs() < 1e-6 * (1.0 + fd.abs()));
                }
            }
        }
    }
}
