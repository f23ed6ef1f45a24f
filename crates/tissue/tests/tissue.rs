//! The layered tissue and its solver, on the canonical face: the MediaPipe canonical mesh
//! with the shipped `assets/tissue.toml`.

mod common;

use std::sync::Arc;
use tissue::{
    Drive, Layer, SettleMethod, SettleReport, SolveError, Solver, SurfaceMesh, Tissue, TissueParams, TissueState,
};

fn canonical_mesh() -> SurfaceMesh {
    SurfaceMesh::load(&common::asset("mediapipe-face/canonical_face_model.obj")).expect("the canonical mesh loads")
}

fn shipped_params() -> TissueParams {
    let path = common::asset("tissue.toml");
    let text = std::fs::read_to_string(&path).expect("assets/tissue.toml is readable");
    TissueParams::from_toml_str(&path.display().to_string(), &text).expect("assets/tissue.toml loads")
}

fn face() -> Arc<Tissue> {
    Arc::new(Tissue::build(canonical_mesh(), shipped_params()).expect("the canonical face builds"))
}

fn cpu(tissue: &Arc<Tissue>) -> Solver {
    Solver::new(tissue.clone(), gpu::Backend::Cpu)
}

/// Pulls the fascia under both mouth corners up and outward, as a smile would (N).
fn smile_pull(tissue: &Tissue, strength_n: f32) -> Drive {
    let mut drive = Drive::at_rest(tissue);
    drive.applied_force_n[tissue.fascia(291)] = [strength_n, strength_n, 0.0];
    drive.applied_force_n[tissue.fascia(61)] = [-strength_n, strength_n, 0.0];
    drive
}

fn displacement_cm(tissue: &Tissue, state: &TissueState, node: usize) -> [f32; 3] {
    let p = state.positions_cm[node];
    let q = tissue.rest_positions_cm[node];
    [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
}

/// The largest node displacement in `reference`, and the largest distance between a node's
/// displacements in `reference` and `other` (cm).
fn displacements_apart_cm(tissue: &Tissue, reference: &TissueState, other: &TissueState) -> (f32, f32) {
    let displacement = |state: &TissueState, i: usize| glam::Vec3::from(displacement_cm(tissue, state, i));
    let largest = (0..tissue.node_count()).map(|i| displacement(reference, i).length()).fold(0.0, f32::max);
    let worst = (0..tissue.node_count())
        .map(|i| displacement(reference, i).distance(displacement(other, i)))
        .fold(0.0, f32::max);
    (largest, worst)
}

#[test]
fn the_canonical_face_has_three_nodes_per_vertex_and_two_prisms_per_triangle() {
    let tissue = face();
    assert_eq!(tissue.surface_count(), 468);
    assert_eq!(tissue.node_count(), 3 * 468);
    assert_eq!(tissue.elements.len(), 2 * tissue.surface.triangles.len());
    // Vertex numbering is MediaPipe's: vertex 1 is the nose tip, within 2 mm of the
    // frontmost point, and vertex 10 the top of the forehead.
    let nose = tissue.surface.positions_cm[1];
    assert!(tissue.surface.positions_cm.iter().all(|p| p[2] <= nose[2] + 0.2));
    assert!(tissue.surface.positions_cm.iter().all(|p| p[1] <= tissue.surface.positions_cm[10][1] + 1e-6));
    // Fascia lies 0.3 cm and skull 0.8 cm under the skin, along the normal.
    let skin = glam::Vec3::from(tissue.rest_positions_cm[10]);
    let fascia = glam::Vec3::from(tissue.rest_positions_cm[tissue.fascia(10)]);
    let skull = glam::Vec3::from(tissue.rest_positions_cm[tissue.skull(10)]);
    assert!((skin.distance(fascia) - 0.3).abs() < 1e-5);
    assert!((skin.distance(skull) - 0.8).abs() < 1e-5);
    assert!(skull.z < skin.z, "the skull is behind the forehead skin");
}

#[test]
fn with_no_force_the_tissue_stays_at_rest() {
    let tissue = face();
    let mut state = TissueState::at_rest(&tissue);
    let report = cpu(&tissue).settle(&mut state, &Drive::at_rest(&tissue)).expect("settles");
    assert_eq!(report.steps, 0, "a tissue at rest is already in equilibrium");
    assert_eq!(state, TissueState::at_rest(&tissue));
}

#[test]
fn a_pull_settles_to_an_equilibrium_whose_residual_is_under_the_tolerance() {
    let tissue = face();
    let drive = smile_pull(&tissue, 0.05);
    let mut state = TissueState::at_rest(&tissue);
    let mut solver = cpu(&tissue);
    let report = solver.settle(&mut state, &drive).expect("settles");
    assert!(report.max_residual_n <= tissue.params.force_tolerance_n);
    // Independently of the first solve's bookkeeping: a fresh solve from the settled
    // state, with nothing carried over but the positions, finds it already in equilibrium.
    let mut again =
        TissueState { positions_cm: state.positions_cm.clone(), steps_cm: vec![[0.0; 3]; tissue.node_count()] };
    let check = solver.settle(&mut again, &drive).expect("settles");
    assert_eq!(check.steps, 0, "residual {} N", check.max_residual_n);
    // The mouth corner follows the pull: up and outward.
    let corner = displacement_cm(&tissue, &state, 291);
    assert!(corner[0] > 0.0 && corner[1] > 0.0, "left corner moved {corner:?}");
}

/// Settles `drive` from each state by the Jacobi steps and by a candidate: the candidate reaches
/// the tolerance in at most a fifth of the Jacobi steps' count.
fn settles_in_a_fifth_of_the_jacobi_steps(
    tissue: &Tissue,
    (jacobi, a): (&mut Solver, &mut TissueState),
    (candidate, b): (&mut Solver, &mut TissueState),
    drive: &Drive,
) {
    let jacobi_report = jacobi.settle(a, drive).expect("settles");
    let report = candidate.settle(b, drive).expect("settles");
    assert!(report.max_residual_n <= tissue.params.force_tolerance_n);
    assert!(
        report.steps * 5 <= jacobi_report.steps,
        "{} evaluations against {} steps",
        report.steps,
        jacobi_report.steps
    );
}

#[test]
fn the_quasi_newton_candidate_reaches_the_jacobi_equilibrium_and_says_when_it_cannot() {
    let tissue = face();
    let mut jacobi = cpu(&tissue);
    let mut quasi_newton = cpu(&tissue).with_method(SettleMethod::QuasiNewton).expect("the rest stiffness factors");
    assert_eq!(quasi_newton.method(), SettleMethod::QuasiNewton);
    // The smile pull of 0.05 N strains the tissue little: the rest stiffness answers it well.
    let drive = smile_pull(&tissue, 0.05);
    let (mut a, mut b) = (TissueState::at_rest(&tissue), TissueState::at_rest(&tissue));
    settles_in_a_fifth_of_the_jacobi_steps(&tissue, (&mut jacobi, &mut a), (&mut quasi_newton, &mut b), &drive);
    let (largest, apart) = displacements_apart_cm(&tissue, &a, &b);
    assert!(apart < 3e-3 && largest > 0.05, "moved {largest} cm, {apart} cm apart");
    // Ten times the pull turns the tissue past what the rest stiffness knows: the settle
    // stalls and is an error that leaves the state as it was, not a wrong equilibrium.
    let drive = smile_pull(&tissue, 0.5);
    let mut state = TissueState::at_rest(&tissue);
    match quasi_newton.settle(&mut state, &drive) {
        Ok(report) => assert!(report.max_residual_n <= tissue.params.force_tolerance_n),
        Err(error) => {
            assert!(matches!(error, SolveError::NotConverged { .. } | SolveError::Unstable { .. }), "{error}");
            assert_eq!(state, TissueState::at_rest(&tissue));
        }
    }
}

/// Settles a next frame from the last (a strong smile pull, settled; the next pulls a little
/// harder) by the Jacobi steps and by `candidate`: both reach the tolerance, at the same
/// equilibrium. Their reports.
fn settle_the_next_frame(tissue: &Arc<Tissue>, candidate: &mut Solver) -> (SettleReport, SettleReport) {
    let mut jacobi = cpu(tissue);
    let mut last = TissueState::at_rest(tissue);
    jacobi.settle(&mut last, &smile_pull(tissue, 0.4)).expect("settles");
    let next = smile_pull(tissue, 0.44);
    let (mut a, mut b) = (last.clone(), last.clone());
    let jacobi_report = jacobi.settle(&mut a, &next).expect("settles");
    let report = candidate.settle(&mut b, &next).expect("settles");
    assert!(report.max_residual_n <= tissue.params.force_tolerance_n);
    let (_, moved) = displacements_apart_cm(tissue, &a, &last);
    let (_, apart) = displacements_apart_cm(tissue, &a, &b);
    assert!(apart < 5e-4 && moved > 0.01, "moved {moved} cm, {apart} cm from the Jacobi steps' equilibrium");
    (jacobi_report, report)
}

#[test]
fn the_tangent_candidate_settles_the_next_frame_from_the_last_in_a_fraction_of_the_jacobi_steps() {
    let tissue = face();
    let mut tangent = cpu(&tissue).with_method(SettleMethod::TangentQuasiNewton).expect("nothing to factor ahead");
    assert_eq!(tangent.method(), SettleMethod::TangentQuasiNewton);
    let (jacobi, report) = settle_the_next_frame(&tissue, &mut tangent);
    assert!(report.steps * 5 <= jacobi.steps, "{} evaluations against {} steps", report.steps, jacobi.steps);
}

#[test]
fn the_two_level_candidate_reaches_the_jacobi_equilibrium() {
    let tissue = face();
    let mut two_level = cpu(&tissue).with_method(SettleMethod::TwoLevel).expect("the coarse matrix factors");
    assert_eq!(two_level.method(), SettleMethod::TwoLevel);
    let drive = smile_pull(&tissue, 0.05);
    let (mut a, mut b) = (TissueState::at_rest(&tissue), TissueState::at_rest(&tissue));
    cpu(&tissue).settle(&mut a, &drive).expect("settles");
    let report = two_level.settle(&mut b, &drive).expect("settles");
    assert!(report.max_residual_n <= tissue.params.force_tolerance_n);
    let (largest, apart) = displacements_apart_cm(&tissue, &a, &b);
    assert!(apart < 3e-3 && largest > 0.05, "moved {largest} cm, {apart} cm apart");
}

#[test]
fn the_jacobi_scaled_candidate_reaches_the_jacobi_equilibrium_from_the_last_frame() {
    let tissue = face();
    let mut candidate = cpu(&tissue).with_method(SettleMethod::JacobiQuasiNewton).expect("nothing to factor");
    assert_eq!(candidate.method(), SettleMethod::JacobiQuasiNewton);
    settle_the_next_frame(&tissue, &mut candidate);
}

#[test]
fn energy_decreases_during_a_damped_settle() {
    let tissue = face();
    let mut state = TissueState::at_rest(&tissue);
    let report = cpu(&tissue).settle(&mut state, &smile_pull(&tissue, 0.05)).expect("settles");
    let energies = &report.energy_history_n_cm;
    assert!(energies.len() >= 3, "{energies:?}");
    // Non-increasing up to the rounding of an f32 sum over the nodes.
    for pair in energies.windows(2) {
        assert!(pair[1] <= pair[0] + 1e-6 * pair[0].abs(), "energy rose: {energies:?}");
    }
    assert!(energies.last().unwrap() < &0.0, "the pull did work: {energies:?}");
}

#[test]
fn a_warm_start_from_a_nearby_equilibrium_takes_fewer_steps() {
    let tissue = face();
    let mut solver = cpu(&tissue);
    let mut cold = TissueState::at_rest(&tissue);
    solver.settle(&mut cold, &smile_pull(&tissue, 0.05)).expect("settles");
    let mut warm = cold.clone();
    let warm_report = solver.settle(&mut warm, &smile_pull(&tissue, 0.0505)).expect("settles");
    let mut from_rest = TissueState::at_rest(&tissue);
    let cold_report = solver.settle(&mut from_rest, &smile_pull(&tissue, 0.0505)).expect("settles");
    assert!(
        warm_report.steps < cold_report.steps,
        "warm {} vs cold {}: {:?} vs {:?}",
        warm_report.steps,
        cold_report.steps,
        warm_report.residual_history_n,
        cold_report.residual_history_n
    );
    assert!(warm.max_relative_distance(&from_rest) < 1e-4);
}

#[test]
fn a_strong_inward_push_does_not_take_fascia_nodes_through_the_skull() {
    let tissue = face();
    let mut drive = Drive::at_rest(&tissue);
    // Push every epidermal node into the head with 0.2 N, 94 N in all.
    for v in 0..tissue.surface_count() {
        let n = tissue.normals[v];
        drive.applied_force_n[tissue.epidermal(v)] = [-0.2 * n[0], -0.2 * n[1], -0.2 * n[2]];
    }
    let mut state = TissueState::at_rest(&tissue);
    cpu(&tissue).settle(&mut state, &drive).expect("settles");
    let mut deepest_cm = f32::INFINITY;
    for v in 0..tissue.surface_count() {
        let fascia = glam::Vec3::from(state.positions_cm[tissue.fascia(v)]);
        let skull = glam::Vec3::from(state.positions_cm[tissue.skull(v)]);
        deepest_cm = deepest_cm.min((fascia - skull).dot(glam::Vec3::from(tissue.normals[v])));
    }
    assert!(deepest_cm >= -1e-5, "a fascia node went {deepest_cm} cm into the skull");
    // And the push really reached the skull somewhere.
    assert!(deepest_cm < 0.05, "the push never reached the skull: closest {deepest_cm} cm");
}

#[test]
fn element_volumes_stay_near_rest_under_compression() {
    let tissue = face();
    let mut drive = Drive::at_rest(&tissue);
    // Press the skin of the left cheek inward.
    let centre = glam::Vec3::from(tissue.surface.positions_cm[425]);
    for v in 0..tissue.surface_count() {
        if glam::Vec3::from(tissue.surface.positions_cm[v]).distance(centre) < 2.0 {
            let n = tissue.normals[v];
            drive.applied_force_n[tissue.epidermal(v)] = [-0.1 * n[0], -0.1 * n[1], -0.1 * n[2]];
        }
    }
    let mut state = TissueState::at_rest(&tissue);
    cpu(&tissue).settle(&mut state, &drive).expect("settles");
    let positions: Vec<[f32; 4]> = state.positions_cm.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect();
    let pressed = displacement_cm(&tissue, &state, 425);
    assert!(glam::Vec3::from(pressed).length() > 0.015, "the cheek was pressed in {pressed:?}");
    let worst = (0..tissue.elements.len())
        .map(|e| (tissue.element_volume_cm3(e, &positions) / tissue.elements[e].rest_volume_cm3 - 1.0).abs())
        .fold(0.0, f32::max);
    let worst_e = (0..tissue.elements.len())
        .max_by(|&a, &b| {
            ((tissue.element_volume_cm3(a, &positions) / tissue.elements[a].rest_volume_cm3 - 1.0).abs())
                .total_cmp(&(tissue.element_volume_cm3(b, &positions) / tissue.elements[b].rest_volume_cm3 - 1.0).abs())
        })
        .unwrap();
    eprintln!("largest element volume change: {:.2} % at element {worst_e}", worst * 100.0);
    assert!(worst < 0.15, "an element's volume changed by {:.1} %", worst * 100.0);
}

#[test]
fn a_batch_of_simulations_equals_the_same_simulations_run_one_by_one() {
    let tissue = face();
    let mut solver = cpu(&tissue);
    let drives: Vec<Drive> = [0.01, 0.03, 0.05, 0.08].iter().map(|&s| smile_pull(&tissue, s)).collect();
    let mut batch = vec![TissueState::at_rest(&tissue); drives.len()];
    let batch_reports = solver.settle_batch(&mut batch, &drives).expect("settles");
    for (k, drive) in drives.iter().enumerate() {
        let mut single = TissueState::at_rest(&tissue);
        let report = solver.settle(&mut single, drive).expect("settles");
        assert_eq!(single, batch[k], "simulation {k}");
        assert_eq!(report, batch_reports[k]);
    }
}

#[test]
fn results_are_deterministic_from_run_to_run() {
    let tissue = face();
    let drive = smile_pull(&tissue, 0.05);
    let run = || {
        let mut state = TissueState::at_rest(&tissue);
        cpu(&tissue).settle(&mut state, &drive).expect("settles");
        state
    };
    assert_eq!(run(), run());
}

/// A CPU solver for `tissue` that reports every `check_interval_steps` steps.
fn reporting_every(tissue: &Tissue, check_interval_steps: u32) -> Solver {
    let mut checked = tissue.clone();
    checked.params.check_interval_steps = check_interval_steps;
    cpu(&Arc::new(checked))
}

#[test]
fn how_often_the_solver_reports_does_not_change_the_states_it_steps_through() {
    let tissue = face();
    let drive = smile_pull(&tissue, 0.05);
    let run = |check_interval_steps: u32| {
        let mut states = vec![TissueState::at_rest(&tissue)];
        let reports = reporting_every(&tissue, check_interval_steps)
            .advance(&mut states, std::slice::from_ref(&drive), 60)
            .expect("integrates");
        (states.remove(0), reports[0].energy_history_n_cm.len())
    };
    let (reported_often, reports_often) = run(6);
    let (reported_once, reports_once) = run(60);
    assert_eq!((reports_often, reports_once), (11, 2), "a report on the start and after every chunk");
    assert_eq!(reported_often, reported_once);
}

#[test]
fn a_settle_ends_one_step_after_its_first_state_within_the_tolerance_not_at_the_next_check() {
    let tissue = face();
    let drive = smile_pull(&tissue, 0.05);
    let run = |check_interval_steps: u32| {
        let mut state = TissueState::at_rest(&tissue);
        let report = reporting_every(&tissue, check_interval_steps).settle(&mut state, &drive).expect("settles");
        assert_eq!(report.relaxation, tissue.params.relaxation, "settled without a retry");
        (state, report)
    };
    // Reported on after every step, the settle ends at its first state within the tolerance.
    let (first_within, every_step) = run(1);
    // In dispatches of 25 steps, the step that starts from that state ends the dispatch; the
    // report measures the state it reached, within the tolerance too.
    let (next, chunked) = run(25);
    let expected = if every_step.steps % 25 == 0 { every_step.steps } else { every_step.steps + 1 };
    assert_eq!(chunked.steps, expected, "{} steps in chunks, first within at {}", chunked.steps, every_step.steps);
    assert!(chunked.max_residual_n <= tissue.params.force_tolerance_n);
    let (_, apart) = displacements_apart_cm(&tissue, &first_within, &next);
    assert!(apart < 1e-4, "one step moved a node {apart} cm");
}

#[test]
fn gpu_and_cpu_backends_settle_to_the_same_positions() {
    let Some(context) = gpu::GpuContext::for_tests() else {
        return;
    };
    let tissue = face();
    let drives: Vec<Drive> = [0.02, 0.05, 0.08].iter().map(|&s| smile_pull(&tissue, s)).collect();
    let mut on_cpu = vec![TissueState::at_rest(&tissue); drives.len()];
    let mut on_gpu = on_cpu.clone();
    let cpu_reports = cpu(&tissue).settle_batch(&mut on_cpu, &drives).expect("cpu settles");
    let mut gpu_solver = Solver::new(tissue.clone(), gpu::Backend::Gpu(context));
    let gpu_reports = gpu_solver.settle_batch(&mut on_gpu, &drives).expect("gpu settles");
    for k in 0..drives.len() {
        let relative = on_gpu[k].max_relative_distance(&on_cpu[k]);
        assert!(relative <= 1e-4, "simulation {k}: relative difference {relative:e}");
        // Displacements, not only positions, agree: within 1 % of the largest one.
        let (largest, worst) = displacements_apart_cm(&tissue, &on_cpu[k], &on_gpu[k]);
        assert!(worst <= 0.01 * largest, "simulation {k}: displacements differ by {worst} cm of {largest} cm");
        let steps_apart = cpu_reports[k].steps.abs_diff(gpu_reports[k].steps);
        assert!(
            steps_apart <= tissue.params.check_interval_steps,
            "steps {} vs {}",
            cpu_reports[k].steps,
            gpu_reports[k].steps
        );
    }
}

/// A patch of 7 × 5 vertices 0.5 cm apart on a cylinder of radius 6 cm, with its last
/// `dropped` triangles left out.
fn curved_patch(dropped: usize) -> Arc<Tissue> {
    let (columns, rows) = (7u32, 5u32);
    let positions_cm = (0..rows)
        .flat_map(|r| {
            (0..columns).map(move |c| {
                let angle = (c as f32 - 3.0) * 0.5 / 6.0;
                [6.0 * angle.sin(), r as f32 * 0.5, 6.0 * angle.cos()]
            })
        })
        .collect();
    let mut faces = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..columns - 1 {
            let v = r * columns + c;
            faces.push(vec![v, v + 1, v + columns + 1]);
            faces.push(vec![v, v + columns + 1, v + columns]);
        }
    }
    faces.truncate(faces.len() - dropped);
    let surface = SurfaceMesh::from_parts("curved patch", positions_cm, faces, None).expect("a valid patch");
    Arc::new(Tissue::build(surface, TissueParams::default()).expect("a stable tissue"))
}

#[test]
fn the_cpu_twin_agrees_with_the_kernel_when_the_springs_or_prisms_do_not_fill_its_lanes() {
    // The whole patch has 2 springs over whole groups of four; without its last triangle it
    // has 2 prisms over (on a disc the two cannot both be off: E + V and the triangle count
    // differ in parity).
    let patches = [curved_patch(0), curved_patch(1)];
    assert_eq!(patches[0].springs.len() % 4, 2, "{} springs", patches[0].springs.len());
    assert_eq!(patches[1].elements.len() % 4, 2, "{} prisms", patches[1].elements.len());
    let Some(context) = gpu::GpuContext::for_tests() else {
        return;
    };
    for tissue in patches {
        let mut drive = Drive::at_rest(&tissue);
        // The last vertex's fascia (in the last springs and prisms) and a middle one pulled.
        let last = tissue.surface_count() - 1;
        drive.applied_force_n[tissue.fascia(last)] = [0.03, 0.01, 0.02];
        drive.applied_force_n[tissue.fascia(17)] = [-0.02, 0.02, 0.0];
        let mut on_cpu = TissueState::at_rest(&tissue);
        let mut on_gpu = on_cpu.clone();
        cpu(&tissue).settle(&mut on_cpu, &drive).expect("cpu settles");
        Solver::new(tissue.clone(), gpu::Backend::Gpu(context)).settle(&mut on_gpu, &drive).expect("gpu settles");
        let (largest, worst) = displacements_apart_cm(&tissue, &on_cpu, &on_gpu);
        assert!(largest > 0.01, "the pull moves the patch: {largest} cm");
        assert!(worst <= 0.01 * largest, "displacements differ by {worst} cm of {largest} cm");
    }
}

#[test]
fn the_gpu_backend_is_deterministic_and_its_batch_equals_single_runs() {
    let Some(context) = gpu::GpuContext::for_tests() else {
        return;
    };
    let tissue = face();
    let mut solver = Solver::new(tissue.clone(), gpu::Backend::Gpu(context));
    let drives: Vec<Drive> = [0.02, 0.06].iter().map(|&s| smile_pull(&tissue, s)).collect();
    let mut batch = vec![TissueState::at_rest(&tissue); 2];
    solver.settle_batch(&mut batch, &drives).expect("settles");
    let mut single = TissueState::at_rest(&tissue);
    solver.settle(&mut single, &drives[1]).expect("settles");
    assert_eq!(single, batch[1]);
    let mut again = TissueState::at_rest(&tissue);
    solver.settle(&mut again, &drives[1]).expect("settles");
    assert_eq!(single, again);
}

#[test]
fn the_dynamics_move_the_tissue_toward_the_settled_equilibrium() {
    let tissue = face();
    let drive = smile_pull(&tissue, 0.05);
    let mut solver = cpu(&tissue);
    let mut settled = TissueState::at_rest(&tissue);
    solver.settle(&mut settled, &drive).expect("settles");
    let mut moving = vec![TissueState::at_rest(&tissue)];
    solver.advance(&mut moving, std::slice::from_ref(&drive), 2000).expect("integrates");
    let target = displacement_cm(&tissue, &settled, 291);
    let reached = displacement_cm(&tissue, &moving[0], 291);
    let error = glam::Vec3::from(target).distance(glam::Vec3::from(reached));
    assert!(
        error < 0.2 * glam::Vec3::from(target).length(),
        "after 0.4 s the corner is at {reached:?}, equilibrium {target:?}"
    );
}

#[test]
fn a_diverging_solve_is_an_error_and_leaves_the_state_untouched() {
    let tissue = face();
    let mut drive = Drive::at_rest(&tissue);
    drive.applied_force_n[tissue.epidermal(1)] = [0.0, 0.0, 3.0e37];
    let mut state = TissueState::at_rest(&tissue);
    let error = cpu(&tissue).settle(&mut state, &drive).expect_err("cannot settle");
    assert!(matches!(error, SolveError::Unstable { simulation: 0, .. }), "{error}");
    assert_eq!(state, TissueState::at_rest(&tissue));
}

#[test]
fn a_non_finite_drive_is_rejected_before_solving() {
    let tissue = face();
    let mut drive = Drive::at_rest(&tissue);
    drive.applied_force_n[5][1] = f32::NAN;
    let mut states = vec![TissueState::at_rest(&tissue); 2];
    let error = cpu(&tissue).settle_batch(&mut states, &[Drive::at_rest(&tissue), drive]).expect_err("rejected");
    assert!(matches!(error, SolveError::NonFiniteInput { simulation: 1 }), "{error}");
}

#[test]
fn parameters_that_would_make_the_dynamics_unstable_are_rejected() {
    let params = TissueParams { time_step_s: 5e-3, ..TissueParams::default() };
    let error = Tissue::build(canonical_mesh(), params).expect_err("unstable");
    assert!(error.to_string().contains("time_step_s"), "{error}");
}

#[test]
fn the_shipped_parameter_file_loads_and_bad_values_name_their_field() {
    assert!(shipped_params().force_tolerance_n > 0.0);
    let error = TissueParams::from_toml_str("bad.toml", "momentum = 1.5").unwrap_err().to_string();
    assert!(error.contains("bad.toml") && error.contains("momentum"), "{error}");
    let error = TissueParams::from_toml_str("bad.toml", "stifness = 1").unwrap_err().to_string();
    assert!(error.contains("bad.toml") && error.contains("stifness"), "{error}");
}

#[test]
fn skull_nodes_are_fixed_and_every_free_node_has_springs() {
    let tissue = face();
    for i in 0..tissue.node_count() {
        let links = tissue.topology[i + 1] - tissue.topology[i];
        match tissue.layer(i) {
            Layer::Skull => assert_eq!(tissue.node_static[i].restoration_n_per_cm, 0.0),
            _ => assert!(links >= 3, "node {i} has {links} springs"),
        }
    }
}
