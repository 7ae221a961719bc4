//! Parameter sweeps of the single-grain map: spec files, rasters.
pub mod raster;
pub mod spec;
