//! A strained face whose Jacobi steps swing instead of converging is caught within a few
//! checks and settled again at half the relaxation, and its report counts every step.

mod common;
use common::{face, vector};
use tissue::{RISE_WINDOW_CHECKS, STALL_WINDOW_CHECKS, Solver};

#[test]
fn a_swinging_settle_is_retried_within_a_few_checks_and_its_steps_count_every_attempt() {
    // Frame 360 of a long real sequence (472 frames of MediaPipe landmarks, a person crying
    // and laughing) as estimated: a lopsided grimace with the mouth wide open. From rest, the
    // shipped tissue's steps swing it (on the earlier, stiffer tissue relaxation 1.4 swung it
    // and 1.8 stalled instead).
    let muscles = vector(
        &[
            ("corrugator_left", 0.430),
            ("corrugator_right", 0.408),
            ("levator_palpebrae_left", 0.901),
            ("levator_palpebrae_right", 0.276),
            ("levator_labii_superioris_alaeque_nasi_left", 0.254),
            ("levator_labii_superioris_alaeque_nasi_right", 0.090),
            ("levator_labii_superioris_left", 0.858),
            ("levator_labii_superioris_right", 1.0),
            ("zygomaticus_minor_left", 0.541),
            ("zygomaticus_minor_right", 1.0),
            ("zygomaticus_major_right", 1.0),
            ("levator_anguli_oris_left", 0.412),
            ("levator_anguli_oris_right", 0.592),
            ("buccinator_right", 1.0),
            ("depressor_anguli_oris_right", 1.0),
            ("depressor_labii_inferioris_left", 0.099),
            ("depressor_labii_inferioris_right", 1.0),
            ("risorius_right", 1.0),
            ("incisivus_superior_left", 0.550),
            ("incisivus_inferior_left", 0.348),
            ("orbicularis_oculi_palpebral_left", 0.802),
        ],
        0.917,
    );
    let face = face();
    let params = &face.tissue.params;
    let drive = face.drive(&muscles);
    let mut state = face.start_state(&drive);
    let mut solver = Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let report = solver.settle(&mut state, &drive).expect("the retry settles");
    assert!(report.max_residual_n <= params.force_tolerance_n);
    assert!(report.relaxation < params.relaxation, "settled at the first relaxation, {}", report.relaxation);
    // The attempt that converged took its checks' steps, the last check's perhaps fewer (the
    // steps end at the first within the tolerance); the rest went to the failed ones, which
    // stopped within a few windows' checks (here after 104 to 128 steps: 479 in all, the
    // converged attempt's 15 checks 351 to 375), not after the stall window's.
    let interval = params.check_interval_steps;
    let checks = report.residual_history_n.len() as u32 - 1;
    let converged = (checks - 1) * interval + 1..=checks * interval;
    let failed = report.steps - converged.end()..=report.steps - converged.start();
    assert!(
        *failed.start() > 0
            && *failed.end() <= 3 * RISE_WINDOW_CHECKS as u32 * interval
            && *failed.end() < STALL_WINDOW_CHECKS as u32 * interval,
        "{} steps in all, {converged:?} in the attempt that converged",
        report.steps
    );
}
