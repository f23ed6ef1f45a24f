//! The solver on any muscle vector: 10,000 random vectors of the default face, the extremes
//! and all muscles at full strength among them, settle to a finite state within the force
//! tolerance, or fail saying so. It never hands back a NaN, and never a state that did not
//! converge without an error.

use proptest::prelude::*;
use std::sync::OnceLock;
use tissue::{SolveError, Solver};

/// Vectors settled per case, as one batch over the threads.
const BATCH: usize = 16;
/// Cases: 625 × 16 = 10,000 vectors.
const CASES: u32 = 625;
/// The vectors are drawn from this seed, so every run settles the same 10,000 and a failure
/// can be run again: with a fresh draw each run, one run of five here spent over 20 minutes
/// in this test instead of about 2, as proptest does when it shrinks a failing batch.
const SEED: u64 = 20_261_224;

fn face() -> &'static face::Face {
    static FACE: OnceLock<face::Face> = OnceLock::new();
    FACE.get_or_init(|| muscle_face::default_face().expect("the default face builds"))
}

/// A contraction: none, full, or anything between, each often enough to meet the others.
fn contraction() -> impl Strategy<Value = f32> {
    prop_oneof![1 => Just(0.0f32), 1 => Just(1.0f32), 3 => 0.0f32..=1.0]
}

fn muscle_vector() -> impl Strategy<Value = face::MuscleVector> {
    let muscles = face().layout.muscles.len();
    (prop::collection::vec(contraction(), muscles), contraction())
        .prop_map(|(contractions, jaw)| face::MuscleVector { contractions, jaw })
}

/// Settles `vectors` from rest as one batch and checks what comes back.
fn settles_or_says_why(vectors: &[face::MuscleVector]) -> Result<(), TestCaseError> {
    let face = face();
    let tolerance_n = face.tissue.params.force_tolerance_n;
    let mut solver = Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let drives: Vec<tissue::Drive> = vectors.iter().map(|v| face.drive(v)).collect();
    let mut states: Vec<tissue::TissueState> = drives.iter().map(|d| face.start_state(d)).collect();
    match solver.settle_batch(&mut states, &drives) {
        Ok(reports) => {
            for ((state, report), vector) in states.iter().zip(&reports).zip(vectors) {
                prop_assert!(
                    state.positions_cm.iter().flatten().all(|c| c.is_finite()),
                    "a non-finite position for {vector:?}"
                );
                prop_assert!(
                    report.max_residual_n <= tolerance_n,
                    "reported as settled with a residual of {} N > {tolerance_n} N for {vector:?}",
                    report.max_residual_n
                );
            }
            Ok(())
        }
        // A failure is allowed only as a stated divergence or non-convergence naming its vector.
        Err(error @ (SolveError::Unstable { .. } | SolveError::NotConverged { .. })) => {
            let simulation = error.simulation().expect("names the simulation");
            prop_assert!(simulation < vectors.len());
            Err(TestCaseError::fail(format!("{error} for {:?}", vectors[simulation])))
        }
        Err(error) => Err(TestCaseError::fail(format!("an unexpected error: {error}"))),
    }
}

#[test]
fn the_extremes_settle() {
    let layout = &face().layout;
    let none = face::MuscleVector::neutral(layout);
    let all = face::MuscleVector { contractions: vec![1.0; layout.muscles.len()], jaw: 1.0 };
    let all_but_jaw = face::MuscleVector { jaw: 0.0, ..all.clone() };
    let only_jaw = face::MuscleVector { jaw: 1.0, ..none.clone() };
    settles_or_says_why(&[none, all, all_but_jaw, only_jaw]).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: CASES,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
        // A failing batch is named after a few shrinks, not after hours of them.
        max_shrink_iters: 32,
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_muscle_vector_settles_to_a_finite_state_within_tolerance(
        vectors in prop::collection::vec(muscle_vector(), BATCH)
    ) {
        settles_or_says_why(&vectors)?;
    }
}
