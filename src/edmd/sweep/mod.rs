//! Sweeps of the EDMD density contrast over scene parameters. Modules in dependency order:
//! `spec` (the spec file and its points), `table` (the CSV columns and rows, figure checks),
//! `plot` (figures from the CSV, per-point traces), `run` (parallel resumable runs, shards,
//! merging).
pub mod plot;
pub mod run;
pub mod spec;
pub mod table;
