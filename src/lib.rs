//! shallowbox: grains in a vertically vibrated shallow box. Units: σ, m, g; times in √(σ/g)
//! internally, reported in box periods T = 2π/ω.
pub mod cli;
pub mod edmd;
pub mod error;
pub mod impact;
pub mod kernel;
pub mod map;
pub mod render;
pub mod time;
pub mod sweep;
pub mod units;
pub mod wall;

pub use error::{Error, Result};
