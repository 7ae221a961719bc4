//! The single-grain bounce map: impact-to-impact iteration with exact sticking.
pub mod bounce;
pub mod classify;
pub mod jacobian;
pub use bounce::{plan_stick, Bouncer, Event, StickPlan};
