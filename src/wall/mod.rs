//! Wall motion: both walls move rigidly, Z±(t) = ±h/2 + A α(t) (MODEL.md).
pub mod parabolic;
pub mod sawtooth;
pub mod sine;

pub use parabolic::Parabolic;
pub use sawtooth::Sawtooth;
pub use sine::Sine;

/// Which wall a grain touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Bottom,
    Top,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Bottom => "bottom",
            Side::Top => "top",
        }
    }
    /// The wall facing this one.
    pub fn other(self) -> Side {
        match self {
            Side::Bottom => Side::Top,
            Side::Top => Side::Bottom,
        }
    }
    /// +1 at the bottom wall (its normal points up into the box), −1 at the top.
    pub fn normal(self) -> f64 {
        match self {
            Side::Bottom => 1.0,
            Side::Top => -1.0,
        }
    }
}

/// Kinematics of the walls' common displacement A α(τ), τ = t mod T, internal units (σ, √(σ/g)).
pub trait WallMotion: Copy + Send + Sync {
    /// Period T; `f64::INFINITY` when the motion has none (sawtooth).
    fn period(&self) -> f64;
    /// Displacement A α(τ) in σ.
    fn offset(&self, tau: f64) -> f64;
    /// Velocity A α'(τ).
    fn velocity(&self, tau: f64) -> f64;
    /// Acceleration A α''(τ) (one-sided from the right at a joint).
    fn accel(&self, tau: f64) -> f64;
    /// Rigorous bound on |A α''| over all τ.
    fn accel_bound(&self) -> f64;
    /// Joints of the motion in [0, T]: where α'' is discontinuous (empty for smooth motions).
    fn joints(&self) -> Vec<f64>;
}
