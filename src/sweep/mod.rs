//! Parameter sweeps of the single-grain map: spec files, rasters.
pub mod contrast_plot;
pub mod contrast_run;
pub mod contrast_spec;
pub mod raster;
pub mod spec;
