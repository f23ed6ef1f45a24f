//! CPU twins of the WGSL kernels in `shaders/`, one file per kernel with the same name.

pub mod settle;
