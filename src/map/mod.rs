//! The single-grain bounce map: impact-to-impact iteration with exact sticking, classification of
//! its steady states, continuation of its periodic orbits, and regime maps over two parameters
//! (`raster`, specs in `spec`).
pub mod bounce;
pub mod classify;
pub mod continuation;
pub mod curves;
pub mod cycle;
pub mod jacobian;
pub mod linalg;
pub mod overlay;
pub mod raster;
pub mod spec;
pub use bounce::{plan_stick, Bouncer, Event, StickPlan};
