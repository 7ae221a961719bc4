//! shallowbox: grains in a vertically vibrated shallow box. Units: σ, m, g; times in √(σ/g)
//! internally, reported in box periods T = 2π/ω.
// `!(a < b)` is used on purpose: it is true for NaN, which these guards must reject or stop on.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
pub mod edmd;
pub mod error;
pub mod impact;
pub mod kernel;
pub mod map;
pub mod math;
pub mod output;
pub mod render;
pub mod seed;
pub mod spec_file;
pub mod time;
pub mod units;
pub mod wall;

pub use error::{Error, Result};
