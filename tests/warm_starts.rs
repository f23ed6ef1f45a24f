//! Warm starts of the tissue solver on the default face, driven by its muscles and jaw: what
//! needs the `face` crate (the tissue crate's own tests are in `crates/tissue/tests/`).

use tissue::{Solver, Tissue, TissueState};

fn cpu(tissue: &std::sync::Arc<Tissue>) -> Solver {
    Solver::new(tissue.clone(), gpu::Backend::Cpu)
}

/// Two consecutive muscle vectors of a long estimate (39 contractions, then the jaw).
#[rustfmt::skip]
const FRAME_1705: [f32; 40] = [
    0.10140498, 0.11397726, 0.29748642, 0.09662394, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.35586736, 0.10716007,
    0.30578092, 0.14666624, 0.0, 0.0, 0.24359891, 0.06379394, 0.52678424, 0.2608765,
    0.07673402, 0.0, 0.22576615, 0.0, 0.056058437, 0.0938397, 0.0709577, 0.36200938,
    0.60181177, 1.0, 0.6692288, 0.0, 0.009146851, 0.0, 0.0, 0.58622193,
];
#[rustfmt::skip]
const FRAME_1706: [f32; 40] = [
    0.1356036, 0.108922355, 0.28408092, 0.06354648, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.35764793, 0.0,
    0.2363495, 0.11927035, 0.0, 0.0, 0.2185633, 0.031220743, 0.41188833, 0.103172034,
    0.1504321, 0.0, 0.07894818, 0.0, 0.14420241, 0.09166755, 0.14679973, 0.322505,
    0.4025843, 0.857973, 0.46708164, 0.0, 0.0, 0.0, 0.03481437, 0.59629345,
];

/// A warm start between two consecutive frames of a long estimate (a synthetic sequence,
/// frame 1706: the jaw opens a little further, the lips relax) is not taken for a diverging
/// solve and reaches the face a start from rest reaches. The divergence check watches the
/// energy, so the energy must be the whole potential the steps descend, the share of the
/// springs and prisms anchored on the skull included: without it, this settle's energy rose
/// from -0.003 to 0.02 N·cm while it converged.
#[test]
fn a_warm_start_as_the_jaw_opens_further_settles_to_the_face_a_cold_start_reaches() {
    let face = muscle_face::default_face().unwrap();
    let vector = |v: &[f32; 40]| face::MuscleVector { contractions: v[..39].to_vec(), jaw: v[39] };
    let (before, after) = (vector(&FRAME_1705), vector(&FRAME_1706));
    let mut solver = cpu(&face.tissue);
    let mut warm = TissueState::at_rest(&face.tissue);
    solver.settle(&mut warm, &face.drive(&before)).expect("the first frame settles from rest");
    solver.settle(&mut warm, &face.drive(&after)).expect("the next frame settles from the first");
    let mut cold = TissueState::at_rest(&face.tissue);
    solver.settle(&mut cold, &face.drive(&after)).expect("the next frame settles from rest");
    assert!(warm.max_relative_distance(&cold) < 1e-3, "{}", warm.max_relative_distance(&cold));
}

/// Over jaw changes of a closed face, opening and closing, small and large, the state carried by
/// the jaw settles in fewer steps than the state left where it was (measured: 617 against 661
/// steps in all, each change fewer; on the earlier, stiffer tissue 640 against 667, one change
/// alone a step more).
#[test]
fn a_warm_start_carried_by_the_jaw_reaches_the_same_face_in_fewer_steps() {
    let face = muscle_face::default_face().unwrap();
    let mut solver = cpu(&face.tissue);
    let (mut carried_steps, mut left_steps) = (0, 0);
    for (jaw_before, jaw_after) in [(0.1, 0.4), (0.0, 0.3), (0.1, 0.8), (0.3, 0.5), (0.5, 1.0), (0.6, 0.2)] {
        let closed = face::MuscleVector::neutral(&face.layout);
        let before = face::MuscleVector { jaw: jaw_before, ..closed.clone() };
        let after = face::MuscleVector { jaw: jaw_after, ..closed };
        let (from, to) = (face.drive(&before), face.drive(&after));
        let mut settled = face.start_state(&from);
        solver.settle(&mut settled, &from).expect("the first opening settles");
        let mut carried = face.carried_state(&settled, &from, &to);
        carried_steps += solver.settle(&mut carried, &to).expect("settles from the carried state").steps;
        let mut left = settled.clone();
        left_steps += solver.settle(&mut left, &to).expect("settles from the state left where it was").steps;
        let mut cold = face.start_state(&to);
        solver.settle(&mut cold, &to).expect("settles from rest");
        let apart = carried.max_relative_distance(&cold);
        assert!(apart < 1e-3, "jaw {jaw_before} -> {jaw_after}: {apart}");
    }
    assert!(carried_steps < left_steps, "carried {carried_steps} steps, left {left_steps}");
}

/// Zygomaticus major (both sides) at `value`, every other muscle relaxed.
fn smile(face: &face::Face, value: f32) -> face::MuscleVector {
    let mut v = face::MuscleVector::neutral(&face.layout);
    for name in ["zygomaticus_major_left", "zygomaticus_major_right"] {
        v.contractions[face.layout.index_of(name).expect("the default layout has it")] = value;
    }
    v
}

/// A slider dragged in steps of 0.02, as the Muscle Editor's settle thread settles it: each
/// step predicted along the last reaches the face a start from rest reaches, its first
/// residual is smaller than the carried state's, and the steps take fewer solver steps.
#[test]
fn a_slider_step_predicted_along_the_last_reaches_the_same_face_in_fewer_steps() {
    let face = muscle_face::default_face().unwrap();
    let mut solver = cpu(&face.tissue);
    let (mut predicted, mut carried) = (face::WarmStart::at_rest(&face), face::WarmStart::at_rest(&face));
    carried = carried.without_prediction();
    let (mut predicted_steps, mut carried_steps) = (0, 0);
    for k in 1..=6 {
        let to = smile(&face, 0.02 * k as f32);
        let drive = face.drive(&to);
        let share = predicted.secant_share(&to);
        assert!((share - if k == 1 { 0.0 } else { 1.0 }).abs() < 1e-4, "step {k}: share {share}");
        assert_eq!(carried.secant_share(&to), 0.0);
        let mut p = predicted.start(&face, &to, &drive);
        let mut c = carried.start(&face, &to, &drive);
        let p_report = solver.settle(&mut p, &drive).expect("settles from the predicted start");
        let c_report = solver.settle(&mut c, &drive).expect("settles from the carried start");
        if k > 1 {
            let (p0, c0) = (p_report.residual_history_n[0], c_report.residual_history_n[0]);
            assert!(p0 < 0.8 * c0, "step {k}: first residual {p0} N predicted, {c0} N carried");
            predicted_steps += p_report.steps;
            carried_steps += c_report.steps;
        }
        let mut cold = face.start_state(&drive);
        solver.settle(&mut cold, &drive).expect("settles from rest");
        assert!(p.max_relative_distance(&cold) < 1e-3, "step {k}: {}", p.max_relative_distance(&cold));
        predicted.settled(to.clone(), &drive, p);
        carried.settled(to, &drive, c);
    }
    assert!(predicted_steps < carried_steps, "predicted {predicted_steps} steps, carried {carried_steps}");
}

/// The prediction takes only the part of a change along the last one: another slider moved
/// next starts from the carried state, a step back goes back along the line, and a jump far
/// along it is not extrapolated beyond twice the last change.
#[test]
fn only_the_change_along_the_last_is_predicted_and_no_further_than_twice_it() {
    let face = muscle_face::default_face().unwrap();
    let mut warm = face::WarmStart::at_rest(&face);
    for value in [0.1, 0.2] {
        let to = smile(&face, value);
        let drive = face.drive(&to);
        let mut state = face.start_state(&drive);
        cpu(&face.tissue).settle(&mut state, &drive).expect("settles from rest");
        warm.settled(to, &drive, state);
    }
    let mut across = smile(&face, 0.2);
    across.contractions[face.layout.index_of("corrugator_left").unwrap()] = 0.3;
    assert_eq!(warm.secant_share(&across), 0.0);
    let drive = face.drive(&across);
    assert_eq!(
        warm.start(&face, &across, &drive).positions_cm,
        face.carried_state(warm.last_state(), &face.drive(&smile(&face, 0.2)), &drive).positions_cm
    );
    assert!((warm.secant_share(&smile(&face, 0.15)) + 0.5).abs() < 1e-5);
    assert_eq!(warm.secant_share(&smile(&face, 1.0)), face::warm_start::MAX_SECANT_SHARE);
    assert_eq!(warm.clone().without_prediction().secant_share(&smile(&face, 0.3)), 0.0);
}
