//! The refinement options that `estimate`, `open_test` and `out_of_model` share, included by
//! each (`#[path]`) and flattened into its arguments.

use muscle_face::refine::RefineParams;

/// How the networks' estimate is refined (see `muscle_face::refine`).
#[derive(clap::Args, Debug)]
pub struct RefineArgs {
    /// Take the region networks' estimate as it is, as the paper does, instead of refining it
    /// against the measured points (faster, about twice the feature-point error).
    #[arg(long)]
    pub network_only: bool,
    /// Refine-and-settle rounds per frame: each round after the first refines the muscle
    /// vector again from the face the last one settled to, and settles again: nearer the
    /// measured points, slower (on the shipped track 1.9 times the solver's steps for 2).
    #[arg(
        long,
        default_value_t = 1,
        value_parser = clap::value_parser!(u32).range(1..),
        allow_negative_numbers = true,
        conflicts_with = "network_only"
    )]
    pub passes: u32,
}

impl RefineArgs {
    /// The refinement these options ask for, from `base` (`None` with `--network-only`).
    pub fn params(&self, base: RefineParams) -> Option<RefineParams> {
        (!self.network_only).then_some(RefineParams { passes: self.passes as usize, ..base })
    }
}
