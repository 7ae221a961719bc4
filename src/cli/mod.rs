//! Command-line interface: raw flags (clap) → validated configuration → command.
pub mod args;
pub mod classify;
pub mod edmd;
pub mod orbit;
pub mod output;
