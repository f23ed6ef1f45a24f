//! The editor's state without a window: what commands do to the muscle vector, undo and
//! redo, the mirror link, the filter, the orbit and the muscle vector file.

use face::{MuscleVector, PresetGroup, Region};
use muscle_editor::state::muscle_file::{self, MuscleFileError};
use muscle_editor::state::orbit::{MAX_PITCH_RAD, MIN_DISTANCE_CM, Orbit};
use muscle_editor::state::{Command, EditorState, MuscleInfo, PresetEntry, muscle_label, twin_by_name};

/// A small layout: a bilateral forehead muscle, a bilateral mouth muscle and a central one.
fn small_state() -> EditorState {
    let muscle = |name: &str, region| MuscleInfo { name: name.into(), region };
    let muscles = vec![
        muscle("frontalis_inner_left", Region::LeftForehead),
        muscle("frontalis_inner_right", Region::RightForehead),
        muscle("zygomaticus_major_left", Region::Mouth),
        muscle("zygomaticus_major_right", Region::Mouth),
        muscle("orbicularis_oris", Region::Mouth),
    ];
    let presets = vec![
        PresetEntry {
            name: "happiness".into(),
            group: PresetGroup::Expression,
            muscles: MuscleVector { contractions: vec![0.0, 0.0, 1.0, 1.0, 0.0], jaw: 0.0 },
        },
        PresetEntry {
            name: "a".into(),
            group: PresetGroup::Speech,
            muscles: MuscleVector { contractions: vec![0.0; 5], jaw: 0.8 },
        },
    ];
    EditorState::new(muscles, presets)
}

fn set(muscle: usize, value: f32) -> Command {
    Command::SetContraction { muscle, value }
}

#[test]
fn sliders_are_grouped_by_region_in_layout_order() {
    let state = small_state();
    let groups: Vec<(&str, Vec<usize>)> = state.groups.iter().map(|g| (g.title, g.muscles.clone())).collect();
    assert_eq!(groups, vec![("Left forehead", vec![0]), ("Right forehead", vec![1]), ("Mouth", vec![2, 3, 4])]);
}

#[test]
fn twins_are_found_by_their_side_suffix_and_central_muscles_have_none() {
    let names = small_state().names();
    assert_eq!(twin_by_name(&names, 0), Some(1));
    assert_eq!(twin_by_name(&names, 3), Some(2));
    assert_eq!(twin_by_name(&names, 4), None);
}

#[test]
fn with_the_link_on_a_left_muscle_moves_its_right_twin() {
    let mut state = small_state();
    state.apply(set(2, 0.6));
    assert_eq!(state.muscles.contractions, vec![0.0, 0.0, 0.6, 0.6, 0.0]);
    state.apply(Command::SetMirrorLink(false));
    state.apply(set(3, 0.2));
    assert_eq!(state.muscles.contractions, vec![0.0, 0.0, 0.6, 0.2, 0.0]);
}

#[test]
fn contractions_and_the_jaw_stay_in_the_unit_interval() {
    let mut state = small_state();
    state.apply(set(4, 1.7));
    state.apply(Command::SetJaw(-0.5));
    assert_eq!((state.muscles.contractions[4], state.muscles.jaw), (1.0, 0.0));
    state.apply(set(4, f32::NAN));
    assert_eq!(state.muscles.contractions[4], 0.0);
}

#[test]
fn a_drag_is_one_undo_step_however_many_values_it_passes() {
    let mut state = small_state();
    state.apply(Command::BeginGesture);
    for step in 1..=20 {
        state.apply(set(4, step as f32 * 0.05));
    }
    state.apply(Command::EndGesture);
    assert_eq!(state.history.undo_len(), 1);
    state.apply(Command::Undo);
    assert_eq!(state.muscles.contractions[4], 0.0);
    state.apply(Command::Redo);
    assert_eq!(state.muscles.contractions[4], 1.0);
}

#[test]
fn a_drag_that_ends_where_it_began_leaves_no_step() {
    let mut state = small_state();
    state.apply(Command::BeginGesture);
    state.apply(set(4, 0.5));
    state.apply(set(4, 0.0));
    state.apply(Command::EndGesture);
    assert_eq!(state.history.undo_len(), 0);
}

#[test]
fn changes_outside_a_drag_are_a_step_each() {
    let mut state = small_state();
    state.apply(set(4, 0.3));
    state.apply(Command::SetJaw(0.4));
    state.apply(Command::ApplyPreset(0));
    assert_eq!(state.history.undo_len(), 3);
    state.apply(Command::Undo);
    assert_eq!(state.muscles, MuscleVector { contractions: vec![0.0, 0.0, 0.0, 0.0, 0.3], jaw: 0.4 });
}

#[test]
fn a_new_edit_after_undo_forgets_the_redo() {
    let mut state = small_state();
    state.apply(set(4, 0.3));
    state.apply(Command::Undo);
    assert_eq!(state.history.redo_len(), 1);
    state.apply(set(4, 0.9));
    assert_eq!(state.history.redo_len(), 0);
    state.apply(Command::Redo);
    assert_eq!(state.muscles.contractions[4], 0.9);
}

#[test]
fn undo_during_a_drag_ends_the_drag_and_undoes_it() {
    let mut state = small_state();
    state.apply(Command::BeginGesture);
    state.apply(set(4, 0.7));
    state.apply(Command::Undo);
    assert_eq!(state.muscles.contractions[4], 0.0);
    assert!(!state.history.in_gesture());
}

#[test]
fn a_preset_replaces_the_whole_vector_and_reset_relaxes_everything() {
    let mut state = small_state();
    state.apply(set(0, 0.5));
    state.apply(Command::ApplyPreset(1));
    assert_eq!(state.muscles, MuscleVector { contractions: vec![0.0; 5], jaw: 0.8 });
    state.apply(Command::ApplyPreset(0));
    assert_eq!(state.muscles.contractions, vec![0.0, 0.0, 1.0, 1.0, 0.0]);
    state.apply(Command::Reset);
    assert_eq!(state.muscles, MuscleVector { contractions: vec![0.0; 5], jaw: 0.0 });
}

#[test]
fn the_filter_keeps_the_sliders_whose_label_holds_it_in_any_case() {
    let mut state = small_state();
    state.apply(Command::SetFilter("ZYGO".into()));
    let visible: Vec<Vec<usize>> = state.groups.iter().map(|g| state.visible_muscles(g)).collect();
    assert_eq!(visible, vec![vec![], vec![], vec![2, 3]]);
    state.apply(Command::SetFilter("major_left".into()));
    assert_eq!(state.visible_muscles(&state.groups[2]), vec![2]);
    assert_eq!(muscle_label("zygomaticus_major_left"), "zygomaticus major left");
}

#[test]
fn the_orbit_keeps_pitch_short_of_the_poles_and_distance_within_bounds() {
    let mut orbit = Orbit::front();
    orbit.rotate(0.0, 10.0);
    assert_eq!(orbit.pitch_rad, MAX_PITCH_RAD);
    orbit.zoom(1e-6);
    assert_eq!(orbit.distance_cm, MIN_DISTANCE_CM);
    let camera = orbit.camera(800.0, 600.0);
    assert!(camera.depth_cm(orbit.target_cm) > 0.0, "the target is in front of the camera");
}

#[test]
fn the_front_view_sees_the_subjects_right_on_the_left_and_the_side_view_sees_the_face_in_profile() {
    let front = Orbit::front().camera(800.0, 600.0);
    let right_cheek = front.project([-5.0, 0.0, 3.0]).unwrap();
    let left_cheek = front.project([5.0, 0.0, 3.0]).unwrap();
    assert!(right_cheek[0] < left_cheek[0]);
    let chin = front.project([0.0, -9.0, 4.0]).unwrap();
    let brow = front.project([0.0, 6.0, 4.0]).unwrap();
    assert!(brow[1] < chin[1], "up in the world is up on screen");
    let side = Orbit::side().camera(800.0, 600.0);
    let nose_tip = side.project([0.0, 0.0, 7.0]).unwrap();
    let ear = side.project([7.0, 0.0, -2.0]).unwrap();
    assert!(nose_tip[0] < ear[0], "seen from the subject's left the nose points to the left of the screen");
}

#[test]
fn panning_moves_the_target_but_keeps_the_view_direction() {
    let mut orbit = Orbit::front();
    let before = orbit;
    orbit.pan(100.0, 0.0, 800.0, 600.0);
    assert!(orbit.target_cm[0] < before.target_cm[0], "dragging right moves the face right");
    assert_eq!(
        (orbit.yaw_rad, orbit.pitch_rad, orbit.distance_cm),
        (before.yaw_rad, before.pitch_rad, before.distance_cm)
    );
}

#[test]
fn a_muscle_file_reads_back_the_vector_it_was_written_from() {
    let mut state = small_state();
    state.apply(Command::ApplyPreset(0));
    state.apply(Command::SetJaw(0.25));
    let text = state.muscle_file_text();
    assert_eq!(state.read_muscle_file(&text), Ok(state.muscles.clone()));
}

#[test]
fn a_muscle_file_of_another_layout_is_refused_naming_the_unknown_and_missing_muscles() {
    let state = small_state();
    let other = vec!["frontalis_left".to_string(), "zygomaticus_major_left".to_string()];
    let text = muscle_file::to_json_string(&other, &MuscleVector { contractions: vec![0.5, 0.5], jaw: 0.0 });
    let error = state.read_muscle_file(&text).unwrap_err();
    let MuscleFileError::OtherLayout { unknown, missing } = &error else { panic!("{error}") };
    assert_eq!(unknown, &["frontalis_left"]);
    assert_eq!(
        missing,
        &["frontalis_inner_left", "frontalis_inner_right", "zygomaticus_major_right", "orbicularis_oris"]
    );
    let message = error.to_string();
    assert!(message.contains("unknown muscles frontalis_left") && message.contains("missing muscles"), "{message}");
}

#[test]
fn a_muscle_file_with_a_value_out_of_range_or_the_wrong_shape_is_refused() {
    let state = small_state();
    let good = state.muscle_file_text();
    let out_of_range = good.replace("\"jaw\": 0.0", "\"jaw\": 1.5");
    assert!(
        matches!(state.read_muscle_file(&out_of_range), Err(MuscleFileError::OutOfRange { name, .. }) if name == "jaw")
    );
    let not_a_number = good.replacen("0.0", "\"half\"", 1);
    assert!(matches!(state.read_muscle_file(&not_a_number), Err(MuscleFileError::OutOfRange { .. })));
    for text in ["", "[1, 2]", "{\"format\": \"something else\"}", "{\"contractions\": {}"] {
        assert!(matches!(state.read_muscle_file(text), Err(MuscleFileError::Format(_))), "{text:?}");
    }
    let newer = good.replace("\"version\": 1", "\"version\": 2");
    assert!(matches!(state.read_muscle_file(&newer), Err(MuscleFileError::Version { .. })));
}

#[test]
fn the_desktop_file_chooser_is_asked_to_open_or_to_save_with_the_purposes_file_kinds() {
    use muscle_editor::file_dialog::{Chooser, sequence_path};
    use muscle_editor::state::FilePurpose;
    use std::path::Path;
    let open = Chooser::Zenity.arguments(FilePurpose::OpenNeutralPhoto, Path::new("/photos/neutral.png"));
    assert!(open.contains(&"--filename=/photos/neutral.png".to_string()), "{open:?}");
    assert!(!open.contains(&"--save".to_string()));
    assert!(open.iter().any(|a| a.starts_with("--file-filter=Photographs |") && a.contains("*.jpg")), "{open:?}");
    let save = Chooser::Zenity.arguments(FilePurpose::ExportAnimation, Path::new("/out/animation.glb"));
    assert!(save.contains(&"--save".to_string()) && save.contains(&"--confirm-overwrite".to_string()));
    let kde = Chooser::Kdialog.arguments(FilePurpose::SaveMuscles, Path::new("/m.json"));
    assert_eq!(&kde[..2], ["--getsavefilename", "/m.json"]);
    // A frame picked for a sequence stands for its folder; a CSV for itself.
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/samples/markers-smile/frames");
    assert_eq!(sequence_path(frames.join("frame_0000.png")), frames);
    let csv = frames.join("../truth_tracks.csv");
    assert_eq!(sequence_path(csv.clone()), csv);
}
