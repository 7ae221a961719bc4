//! Sweeps of the EDMD density contrast over scene parameters: spec files, parallel resumable
//! runs, figures.
pub mod plot;
pub mod run;
pub mod spec;
