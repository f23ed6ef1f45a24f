//! CPU twins of the WGSL kernels in `shaders/`, one file per kernel with the same name, and
//! the CPU's own quasi-Newton settle built on the twin's forces.

pub mod quasi_newton;
pub mod settle;
pub mod two_level;
