//! The layered facial tissue of the muscle-constraint face model, and its solver.
//!
//! Per node the paper's equation m ẍ + γ ẋ + g + q + s + h = f: springs g, volume
//! preservation q, skull penetration s, nodal restoration h, applied (muscle) forces f.
//! [`Solver::settle_batch`] brings B independent simulations of one tissue to their
//! quasi-static equilibrium; [`Solver::advance`] integrates the dynamics in time. Both run the
//! kernel `shaders/settle.wgsl` on the GPU or its CPU twin (`cpu/settle.rs`), chosen by the
//! `gpu` crate's `Backend`.
//!
//! The modules, each taking only from those before it: `host` (the structs and constants
//! shared with the kernel), `geometry` (the prism volume), [`mesh`] and [`params`] (the
//! inputs), `layered` (the tissue built from them), `cpu` and `gpu` (the two backends) and
//! `solver`.
//!
//! Architecture invariant: this crate knows nothing of muscles' names, networks, images,
//! windows or command lines. Its only file access is [`SurfaceMesh::load`].

mod cpu;
mod envelope;
mod geometry;
mod gpu;
mod host;
mod layered;
pub mod mesh;
pub mod params;
mod solver;

pub use envelope::NotPositiveDefinite;
pub use host::{CM_PER_M, Element, Layer, NodeStatic, Spring};
pub use layered::{SpringLayer, StabilityError, Tissue};
pub use mesh::{MeshError, SurfaceMesh};
pub use params::{ParamsError, TissueParams};
pub use solver::{
    Drive, ENERGY_SLACK_N_CM, ENERGY_START_FRACTION, MAX_STEP_CM, RISE_CHECKS_ABOVE_BEST, RISE_CHECKS_ABOVE_START,
    RISE_FACTOR, RISE_WINDOW_CHECKS, SETTLE_RETRIES, STALL_WINDOW_CHECKS, SettleMethod, SettleReport, SolveError,
    Solver, TissueState,
};
