//! Small numerical kernels shared by the wall motions and the impact solvers.
pub mod round;
pub mod trig;
