//! Drive parameters: any two of A, ω, Γ = Aω²/g, ζ = Aω/√(gσ) fix the drive (MODEL.md).
//! Γ and ζ are always taken with the unit g (not the `--gravity` value).
use crate::error::{check_range, Error, Result};
use crate::impact::{AnySolver, Column, ParabolicSolver, SawtoothSolver, SineSolver};
use crate::wall::{Parabolic, Sawtooth, Sine};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    Sine,
    Parabolic,
    Sawtooth,
}

impl Profile {
    pub fn name(self) -> &'static str {
        match self {
            Profile::Sine => "sine",
            Profile::Parabolic => "parabolic",
            Profile::Sawtooth => "sawtooth",
        }
    }
}

/// The four ways to give the drive; exactly two of them must be set.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriveInput {
    pub amp: Option<f64>,
    pub omega: Option<f64>,
    pub gamma: Option<f64>,
    pub zeta: Option<f64>,
}

/// Field names used in error messages (flags for the CLI, keys for spec files).
#[derive(Debug, Clone, Copy)]
pub struct Names {
    pub amp: &'static str,
    pub omega: &'static str,
    pub gamma: &'static str,
    pub zeta: &'static str,
    pub beta: &'static str,
    pub rn: &'static str,
    pub height: &'static str,
    pub gravity: &'static str,
    pub v0_wall: &'static str,
}

pub const FLAG_NAMES: Names = Names {
    amp: "--amp",
    omega: "--omega",
    gamma: "--gamma",
    zeta: "--zeta",
    beta: "--beta",
    rn: "--rn",
    height: "--height",
    gravity: "--gravity",
    v0_wall: "--v0-wall",
};

pub const KEY_NAMES: Names = Names {
    amp: "amp",
    omega: "omega",
    gamma: "gamma",
    zeta: "zeta",
    beta: "beta",
    rn: "rn",
    height: "height",
    gravity: "gravity",
    v0_wall: "v0_wall",
};

impl DriveInput {
    /// Amplitude A (σ) and angular frequency ω (√(g/σ)) from exactly two of A, ω, Γ, ζ.
    /// The names of the drive parameters given, in the order A, ω, Γ, ζ.
    pub fn given(&self, n: &Names) -> Vec<&'static str> {
        [(self.amp, n.amp), (self.omega, n.omega), (self.gamma, n.gamma), (self.zeta, n.zeta)]
            .iter()
            .filter(|(v, _)| v.is_some())
            .map(|(_, k)| *k)
            .collect()
    }

    pub fn resolve(&self, n: &Names) -> Result<(f64, f64)> {
        let given = self.given(n);
        if given.len() != 2 {
            let got = if given.is_empty() { "none".to_string() } else { given.join(", ") };
            return Err(Error::invalid(
                &format!("{} {} {} {}", n.amp, n.omega, n.gamma, n.zeta),
                format!("give exactly two of them to fix the drive (got {got})"),
            ));
        }
        // each against its working range (as `check_drive` does once both are known), so that
        // a refusal states the real bound; `open`: 0 excluded (a divisor)
        let amp = |v: f64, open: bool| check_range(n.amp, v, 0.0, open, MAX_AMP, false);
        let gamma = |v: f64, open: bool| check_range(n.gamma, v, 0.0, open, MAX_GAMMA, false);
        let zeta = |v: f64, open: bool| check_range(n.zeta, v, 0.0, open, MAX_ZETA, false);
        let omega = |v: f64| check_range(n.omega, v, OMEGA_RANGE.0, false, OMEGA_RANGE.1, false);
        let (a, w) = match (self.amp, self.omega, self.gamma, self.zeta) {
            (Some(a), Some(w), None, None) => (amp(a, false)?, omega(w)?),
            (Some(a), None, Some(g), None) => {
                let a = amp(a, true)?;
                (a, (gamma(g, true)? / a).sqrt())
            }
            (Some(a), None, None, Some(z)) => {
                let a = amp(a, true)?;
                (a, zeta(z, true)? / a)
            }
            (None, Some(w), Some(g), None) => {
                let w = omega(w)?;
                (gamma(g, false)? / (w * w), w)
            }
            (None, Some(w), None, Some(z)) => {
                let w = omega(w)?;
                (zeta(z, false)? / w, w)
            }
            (None, None, Some(g), Some(z)) => {
                let g = gamma(g, true)?;
                let z = zeta(z, true)?;
                (z * z / g, g / z)
            }
            _ => unreachable!("exactly two are set"),
        };
        if !(a.is_finite() && w.is_finite() && w > 0.0) {
            return Err(Error::invalid(n.omega, "the drive gives no finite positive frequency"));
        }
        Ok((a, w))
    }
}

/// Working ranges of the model (README, "Working ranges", gives the reason for each).
pub const MAX_HEIGHT: f64 = 100.0;
pub const MAX_GRAVITY: f64 = 100.0;
pub const MAX_AMP: f64 = 100.0;
pub const OMEGA_RANGE: (f64, f64) = (1e-2, 1e4);
pub const MAX_GAMMA: f64 = 1e6;
pub const MAX_ZETA: f64 = 1e3;
pub const MAX_WALL_SPEED: f64 = 1e3;
pub const MIN_BETA: f64 = 1e-3;
/// Largest number of drive periods in one free fall across the gap, ω√(2(h − σ)/g)/2π: the
/// solvers step through every period of a flight.
pub const MAX_FALL_PERIODS: f64 = 1e4;

/// The derived drive quantities against their working ranges. A value computed from the given
/// ones names them, e.g. `Γ = Aω² (from --amp, --omega)`.
fn check_drive(d: DriveInput, amp: f64, omega: f64, height: f64, gravity: f64, n: &Names) -> Result<()> {
    let from = d.given(n).join(", ");
    let name = |key: &str, sym: &str, set: Option<f64>| {
        if set.is_some() {
            key.to_string()
        } else {
            format!("{sym} (from {from})")
        }
    };
    check_range(&name(n.amp, "A", d.amp), amp, 0.0, false, MAX_AMP, false)?;
    check_range(&name(n.omega, "ω", d.omega), omega, OMEGA_RANGE.0, false, OMEGA_RANGE.1, false)?;
    check_range(&name(n.gamma, "Γ = Aω²", d.gamma), amp * omega * omega, 0.0, false, MAX_GAMMA, false)?;
    check_range(&name(n.zeta, "ζ = Aω", d.zeta), amp * omega, 0.0, false, MAX_ZETA, false)?;
    if gravity > 0.0 {
        let fall = omega * (2.0 * (height - 1.0) / gravity).sqrt() / (2.0 * std::f64::consts::PI);
        if !(fall <= MAX_FALL_PERIODS) {
            return Err(Error::range(
                &format!("ω√(2(h − σ)/g)/2π (from {from}, {}, {})", n.height, n.gravity),
                format!("{fall:.4e}"),
                &format!("[0, {MAX_FALL_PERIODS:e}] periods in one free fall across the gap"),
            ));
        }
    }
    Ok(())
}

/// A complete single-column setup: profile, drive, box height, gravity, normal restitution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    pub profile: Profile,
    pub amp: f64,
    pub omega: f64,
    pub beta: f64,
    pub v0_wall: f64,
    pub height: f64,
    pub gravity: f64,
    pub rn: f64,
}

impl Setup {
    /// Validated setup. `drive` is ignored for the sawtooth, `v0_wall` for the others.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        profile: Profile,
        drive: DriveInput,
        beta: Option<f64>,
        v0_wall: Option<f64>,
        height: f64,
        gravity: f64,
        rn: f64,
        n: &Names,
    ) -> Result<Setup> {
        check_range(n.height, height, 1.0, true, MAX_HEIGHT, false)?;
        check_range(n.gravity, gravity, 0.0, false, MAX_GRAVITY, false)?;
        check_range(n.rn, rn, 0.0, false, 1.0, false)?;
        let (mut amp, mut omega, mut b, mut v0) = (0.0, 1.0, 0.5, 0.0);
        match profile {
            Profile::Sawtooth => {
                v0 = check_range(n.v0_wall, v0_wall.unwrap_or(1.0), 0.0, false, MAX_WALL_SPEED, false)?;
                if let Some(&given) = drive.given(n).first() {
                    return Err(Error::invalid(
                        given,
                        format!(
                            "the sawtooth takes no drive amplitude or frequency; give its wall speed with {}",
                            n.v0_wall
                        ),
                    ));
                }
            }
            _ => {
                if v0_wall.is_some() {
                    return Err(Error::invalid(
                        n.v0_wall,
                        format!(
                            "the wall speed applies to the sawtooth only; the {} drive is fixed by two of A, ω, Γ, ζ",
                            profile.name()
                        ),
                    ));
                }
                (amp, omega) = drive.resolve(n)?;
                check_drive(drive, amp, omega, height, gravity, n)?;
                if profile == Profile::Parabolic {
                    b = check_range(n.beta, beta.unwrap_or(0.5), MIN_BETA, false, 1.0 - MIN_BETA, false)?;
                } else if let Some(x) = beta {
                    if x != 0.5 {
                        return Err(Error::invalid(n.beta, "the asymmetry applies to the parabolic profile only"));
                    }
                }
            }
        }
        Ok(Setup { profile, amp, omega, beta: b, v0_wall: v0, height, gravity, rn })
    }

    pub fn column(&self) -> Column {
        Column::new(self.height, self.gravity)
    }

    /// Period T in internal units (infinite for the sawtooth).
    pub fn period(&self) -> f64 {
        match self.profile {
            Profile::Sawtooth => f64::INFINITY,
            _ => 2.0 * std::f64::consts::PI / self.omega,
        }
    }

    pub fn gamma(&self) -> f64 {
        self.amp * self.omega * self.omega
    }

    pub fn zeta(&self) -> f64 {
        self.amp * self.omega
    }

    pub fn solver(&self) -> AnySolver {
        let col = self.column();
        match self.profile {
            Profile::Sine => AnySolver::Sine(SineSolver::new(Sine { amp: self.amp, omega: self.omega }, col)),
            Profile::Parabolic => {
                AnySolver::Parabolic(ParabolicSolver::new(Parabolic::new(self.amp, self.omega, self.beta), col))
            }
            Profile::Sawtooth => AnySolver::Sawtooth(SawtoothSolver::new(Sawtooth { v0: self.v0_wall }, col)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn any_two_fix_the_drive() {
        let (a, w) = (0.29, 10.0);
        let (g, z) = (a * w * w, a * w);
        let n = &FLAG_NAMES;
        let cases = [
            DriveInput { amp: Some(a), omega: Some(w), ..Default::default() },
            DriveInput { amp: Some(a), gamma: Some(g), ..Default::default() },
            DriveInput { amp: Some(a), zeta: Some(z), ..Default::default() },
            DriveInput { omega: Some(w), gamma: Some(g), ..Default::default() },
            DriveInput { omega: Some(w), zeta: Some(z), ..Default::default() },
            DriveInput { gamma: Some(g), zeta: Some(z), ..Default::default() },
        ];
        for c in cases {
            let (a2, w2) = c.resolve(n).unwrap();
            assert!((a2 - a).abs() < 1e-14 && (w2 - w).abs() < 1e-13, "{c:?}");
        }
        let three = DriveInput { amp: Some(a), omega: Some(w), gamma: Some(g), zeta: None };
        assert!(three.resolve(n).is_err());
        assert!(DriveInput { amp: Some(a), ..Default::default() }.resolve(n).is_err());
        assert!(DriveInput { amp: Some(-0.1), omega: Some(w), ..Default::default() }.resolve(n).is_err());
        assert!(DriveInput { amp: Some(0.1), omega: Some(0.0), ..Default::default() }.resolve(n).is_err());
        assert!(DriveInput { amp: Some(f64::NAN), omega: Some(1.0), ..Default::default() }.resolve(n).is_err());
    }

    /// A free fall from rest across the gap h − σ takes √(2(h − σ)/g), which is
    /// ω√(2(h − σ)/g)/2π periods: a setup is refused just above MAX_FALL_PERIODS of them, with
    /// the count in its message, and taken just below.
    #[test]
    fn a_free_fall_may_span_at_most_max_fall_periods() {
        let (amp, omega, height) = (0.01, 100.0, 1.8);
        // the gravity whose free fall spans `periods` periods
        let gravity = |periods: f64| 2.0 * (height - 1.0) * (omega / (2.0 * std::f64::consts::PI * periods)).powi(2);
        let setup = |periods: f64| {
            let drive = DriveInput { amp: Some(amp), omega: Some(omega), ..Default::default() };
            Setup::new(Profile::Sine, drive, None, None, height, gravity(periods), 0.8, &FLAG_NAMES)
        };
        assert!(setup(0.99 * MAX_FALL_PERIODS).is_ok());
        let e = setup(1.01 * MAX_FALL_PERIODS).unwrap_err().to_string();
        assert!(e.contains("1.0100e4") && e.contains("periods in one free fall across the gap"), "{e}");
    }
}
