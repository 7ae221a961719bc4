//! Single-grain spec tables: the fixed parameters of a setup and swept parameter axes. Unknown
//! keys are rejected by name; values are checked by the same rules as the CLI flags.
use crate::error::{check_order, check_range, Error, Result};
use crate::units::{DriveInput, Profile, Setup, KEY_NAMES};
use serde::{Deserialize, Serialize};

/// A parameter that can be fixed or swept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "lowercase")]
pub enum Param {
    Amp,
    Omega,
    Gamma,
    Zeta,
    Beta,
    Height,
    Rn,
}

impl Param {
    pub fn key(self) -> &'static str {
        match self {
            Param::Amp => "amp",
            Param::Omega => "omega",
            Param::Gamma => "gamma",
            Param::Zeta => "zeta",
            Param::Beta => "beta",
            Param::Height => "height",
            Param::Rn => "rn",
        }
    }
    /// Axis label with units, for figures.
    pub fn label(self) -> &'static str {
        match self {
            Param::Amp => "A (σ)",
            Param::Omega => "ω (√(g/σ))",
            Param::Gamma => "Γ = Aω²/g",
            Param::Zeta => "ζ = Aω/√(gσ)",
            Param::Beta => "β",
            Param::Height => "h (σ)",
            Param::Rn => "r_n",
        }
    }
}

/// The parameters of a single-grain setup as written in a spec (any two of amp, omega, gamma,
/// zeta). Missing rn/height/gravity take the CLI defaults 0.8, 1.82, 1.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fixed {
    pub profile: Option<Profile>,
    pub amp: Option<f64>,
    pub omega: Option<f64>,
    pub gamma: Option<f64>,
    pub zeta: Option<f64>,
    pub beta: Option<f64>,
    pub rn: Option<f64>,
    pub height: Option<f64>,
    pub gravity: Option<f64>,
    pub v0_wall: Option<f64>,
}

impl Fixed {
    /// The same with `p` set to `v`.
    pub fn with(&self, p: Param, v: f64) -> Fixed {
        let mut f = self.clone();
        let slot = match p {
            Param::Amp => &mut f.amp,
            Param::Omega => &mut f.omega,
            Param::Gamma => &mut f.gamma,
            Param::Zeta => &mut f.zeta,
            Param::Beta => &mut f.beta,
            Param::Height => &mut f.height,
            Param::Rn => &mut f.rn,
        };
        *slot = Some(v);
        f
    }

    pub fn get(&self, p: Param) -> Option<f64> {
        match p {
            Param::Amp => self.amp,
            Param::Omega => self.omega,
            Param::Gamma => self.gamma,
            Param::Zeta => self.zeta,
            Param::Beta => self.beta,
            Param::Height => self.height,
            Param::Rn => self.rn,
        }
    }

    /// The validated setup (errors name the spec key).
    pub fn setup(&self) -> Result<Setup> {
        let profile = self.profile.ok_or_else(|| Error::invalid("profile", "missing: sine, parabolic or sawtooth"))?;
        let drive = DriveInput { amp: self.amp, omega: self.omega, gamma: self.gamma, zeta: self.zeta };
        Setup::new(
            profile,
            drive,
            self.beta,
            self.v0_wall,
            self.height.unwrap_or(1.82),
            self.gravity.unwrap_or(1.0),
            self.rn.unwrap_or(0.8),
            &KEY_NAMES,
        )
    }
}

/// A swept axis: `n` values of `param` at the centres of `n` equal cells spanning [min, max].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    pub param: Param,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl AxisSpec {
    /// Check the axis itself (`name` is its key in the spec, e.g. "x").
    pub fn check(&self, name: &str) -> Result<()> {
        check_range(&format!("{name}.min"), self.min, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        check_range(&format!("{name}.max"), self.max, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        check_order(&format!("{name}.min"), self.min, &format!("{name}.max"), self.max)?;
        if self.n == 0 || self.n > 20_000 {
            return Err(Error::range(&format!("{name}.n"), self.n, "[1, 20000]"));
        }
        Ok(())
    }
    /// Value at cell i (its centre).
    pub fn value(&self, i: usize) -> f64 {
        self.min + (i as f64 + 0.5) * (self.max - self.min) / self.n as f64
    }
}

/// Validate a sweep before any work: every corner cell of the swept box must give a valid setup
/// (each parameter's domain is an interval, so the corners bound all points). The error names
/// the axis whose end leaves the domain.
pub fn check_corners(fixed: &Fixed, axes: &[(&str, AxisSpec)]) -> Result<()> {
    for (name, a) in axes {
        a.check(name)?;
        if fixed.get(a.param).is_some() {
            return Err(Error::invalid(a.param.key(), format!("is swept by {name} and also fixed")));
        }
    }
    let k = axes.len();
    for mask in 0..(1usize << k) {
        let mut f = fixed.clone();
        for (j, (_, a)) in axes.iter().enumerate() {
            let v = if mask >> j & 1 == 1 { a.value(a.n - 1) } else { a.value(0) };
            f = f.with(a.param, v);
        }
        f.setup().map_err(|e| {
            let names: Vec<String> = axes.iter().map(|(n, a)| format!("{n} ({})", a.param.key())).collect();
            Error::invalid(&names.join(", "), format!("a corner of the swept range is outside the model's domain: {e}"))
        })?;
    }
    Ok(())
}
