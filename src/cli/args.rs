//! Flags shared by the single-grain commands.
use clap::{Args, ValueEnum};
use shallowbox::error::Result;
use shallowbox::units::{DriveInput, Profile, Setup, FLAG_NAMES};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProfileArg {
    Sine,
    Parabolic,
    Sawtooth,
}

impl From<ProfileArg> for Profile {
    fn from(p: ProfileArg) -> Profile {
        match p {
            ProfileArg::Sine => Profile::Sine,
            ProfileArg::Parabolic => Profile::Parabolic,
            ProfileArg::Sawtooth => Profile::Sawtooth,
        }
    }
}

/// Drive and box of one grain. Give any two of --amp --omega --gamma --zeta.
#[derive(Debug, Clone, Args)]
pub struct DriveArgs {
    /// Wall motion.
    #[arg(long, value_enum, default_value = "sine")]
    pub profile: ProfileArg,
    /// Asymmetry β ∈ (0,1) of the parabolic profile (default 0.5).
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Amplitude A in σ.
    #[arg(long, allow_hyphen_values = true)]
    pub amp: Option<f64>,
    /// Angular frequency ω in √(g/σ).
    #[arg(long, allow_hyphen_values = true)]
    pub omega: Option<f64>,
    /// Dimensionless acceleration Γ = Aω²/g.
    #[arg(long, allow_hyphen_values = true)]
    pub gamma: Option<f64>,
    /// Dimensionless velocity ζ = Aω/√(gσ).
    #[arg(long, allow_hyphen_values = true)]
    pub zeta: Option<f64>,
    /// Normal restitution r_n ∈ [0,1].
    #[arg(long, default_value_t = 0.8, allow_hyphen_values = true)]
    pub rn: f64,
    /// Inner box height h in σ (h > 1; h ≥ 2 is fine for one grain).
    #[arg(long, default_value_t = 1.82, allow_hyphen_values = true)]
    pub height: f64,
    /// Gravity in units of g (0 allowed).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub gravity: f64,
    /// Sawtooth wall speed V₀ (velocity unit when --gravity 0).
    #[arg(long, allow_hyphen_values = true)]
    pub v0_wall: Option<f64>,
}

impl DriveArgs {
    pub fn setup(&self) -> Result<Setup> {
        if self.beta.is_some() && self.profile != ProfileArg::Parabolic {
            return Err(shallowbox::error::Error::invalid(
                "--beta",
                "the asymmetry applies to the parabolic profile only (--profile parabolic)",
            ));
        }
        let drive = DriveInput { amp: self.amp, omega: self.omega, gamma: self.gamma, zeta: self.zeta };
        Setup::new(self.profile.into(), drive, self.beta, self.v0_wall, self.height, self.gravity, self.rn, &FLAG_NAMES)
    }
}
