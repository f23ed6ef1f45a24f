//! The editor as a user drives it, through egui_kittest: sliders re-settle the face off the
//! UI thread, presets set their sliders, a drag is one undo step, muscle vector files round
//! trip and a file from another layout is refused with a message. The solver runs on the
//! CPU, so no GPU is needed.

mod common;

use common::{ScriptedDialog, click_menu, scratch_folder, setup};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face::MuscleVector;
use muscle_editor::EditorApp;
use muscle_editor::state::Severity;
use std::time::{Duration, Instant};

/// Longest wait for the settle thread (a settle takes milliseconds; debug builds and a
/// loaded machine are slower).
const SETTLE_TIMEOUT: Duration = Duration::from_secs(30);

fn editor(app: EditorApp) -> Harness<'static, EditorApp> {
    Harness::builder().with_size([1400.0, 1000.0]).build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app)
}

/// Steps the harness until the face on screen is the edited vector's.
fn wait_until_settled(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    harness.step();
    while !harness.state().is_settled() {
        assert!(start.elapsed() < SETTLE_TIMEOUT, "the face did not settle within {SETTLE_TIMEOUT:?}");
        std::thread::sleep(Duration::from_millis(2));
        harness.step();
    }
    harness.step();
}

/// Drags the slider labelled `label` from its left end to `share` of its width, over a few
/// frames, as a hand would.
fn drag_slider(harness: &mut Harness<'_, EditorApp>, label: &str, share: f32) {
    let rect = harness.get_by_role_and_label(Role::Slider, label).rect();
    let at = |s: f32| egui::pos2(rect.left() + s * rect.width(), rect.center().y);
    harness.hover_at(at(0.0));
    harness.step();
    harness.drag_at(at(0.0));
    harness.step();
    for k in 1..=5 {
        harness.hover_at(at(share * k as f32 / 5.0));
        harness.step();
    }
    harness.drop_at(at(share));
    harness.step();
}

fn contraction(harness: &Harness<'_, EditorApp>, name: &str) -> f32 {
    let state = harness.state().state();
    state.muscles.contractions[state.muscle_index(name).expect("a muscle of the layout")]
}

#[test]
fn moving_a_slider_resettles_the_face_and_moves_the_skin() {
    let setup = setup();
    let rest = setup.model.face.tissue.rest_positions_cm.clone();
    let n = setup.model.face.tissue.surface_count();
    let mut harness = editor(EditorApp::new(setup, || {}));
    assert_eq!(harness.state().shown_positions_cm(), &rest[..], "the editor opens on the face at rest");

    drag_slider(&mut harness, "frontalis inner left", 0.8);
    let value = contraction(&harness, "frontalis_inner_left");
    assert!(value > 0.5, "the drag set the contraction ({value})");
    wait_until_settled(&mut harness);

    let shown = harness.state().shown_positions_cm();
    let moved_cm =
        (0..n).map(|v| glam::Vec3::from(shown[v]).distance(glam::Vec3::from(rest[v]))).fold(0.0f32, f32::max);
    assert!(moved_cm > 0.05, "the frontalis moved the skin by {moved_cm} cm");
    assert_eq!(harness.state().shown_muscles(), &harness.state().state().muscles);
}

#[test]
fn with_the_link_on_the_left_slider_moves_its_right_twin() {
    let mut harness = editor(EditorApp::new(setup(), || {}));
    drag_slider(&mut harness, "frontalis inner left", 0.6);
    let left = contraction(&harness, "frontalis_inner_left");
    assert!(left > 0.3);
    assert_eq!(contraction(&harness, "frontalis_inner_right"), left);
}

#[test]
fn the_happiness_preset_sets_its_sliders_and_lifts_the_mouth_corners() {
    let setup = setup();
    let expected = setup.presets.get("happiness").unwrap().muscles.clone();
    let corners = setup.model.face.layout.mouth_corners;
    let rest = setup.model.face.tissue.rest_positions_cm.clone();
    let mut harness = editor(EditorApp::new(setup, || {}));

    click_menu(&mut harness, "Presets", "Happiness");
    assert_eq!(harness.state().state().muscles, expected);
    assert_eq!(contraction(&harness, "zygomaticus_major_left"), 1.0);
    assert_eq!(contraction(&harness, "zygomaticus_major_right"), 1.0);

    wait_until_settled(&mut harness);
    let shown = harness.state().shown_positions_cm();
    for corner in corners {
        let rise_cm = shown[corner as usize][1] - rest[corner as usize][1];
        assert!(rise_cm > 0.1, "mouth corner {corner} rose by {rise_cm} cm");
    }
}

#[test]
fn a_mouth_shape_preset_opens_the_jaw() {
    let mut harness = editor(EditorApp::new(setup(), || {}));
    click_menu(&mut harness, "Presets", "Mouth shape \"a\"");
    assert!(harness.state().state().muscles.jaw > 0.3);
}

#[test]
fn one_drag_is_one_undo_step_and_the_shortcuts_undo_and_redo_it() {
    let mut harness = editor(EditorApp::new(setup(), || {}));
    drag_slider(&mut harness, "frontalis inner left", 0.7);
    let dragged = contraction(&harness, "frontalis_inner_left");
    assert!(dragged > 0.4);
    assert_eq!(harness.state().state().history.undo_len(), 1, "five frames of drag, one step");

    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run_ok();
    assert_eq!(contraction(&harness, "frontalis_inner_left"), 0.0);
    harness.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    harness.run_ok();
    assert_eq!(contraction(&harness, "frontalis_inner_left"), dragged);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run_ok();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Y);
    harness.run_ok();
    assert_eq!(contraction(&harness, "frontalis_inner_left"), dragged);
}

#[test]
fn the_filter_hides_the_sliders_it_does_not_match() {
    let mut harness = editor(EditorApp::new(setup(), || {}));
    harness.get_by_role_and_label(Role::Slider, "corrugator left");
    harness.get_by_role(Role::TextInput).focus();
    harness.run_ok();
    harness.get_by_role(Role::TextInput).type_text("zygomaticus");
    harness.run_ok();
    assert!(harness.query_by_role_and_label(Role::Slider, "corrugator left").is_none());
    harness.get_by_role_and_label(Role::Slider, "zygomaticus major left");
    harness.get_by_role_and_label(Role::Slider, "zygomaticus minor right");
}

#[test]
fn a_saved_muscle_vector_opens_again_as_it_was() {
    let folder = scratch_folder("round-trip");
    let path = folder.join("smile.json");
    let dialog = ScriptedDialog::default();
    let mut harness = editor(EditorApp::new(setup(), || {}).with_file_dialog(Box::new(dialog.clone())));
    click_menu(&mut harness, "Presets", "Happiness");
    drag_slider(&mut harness, "corrugator left", 0.4);
    let saved = harness.state().state().muscles.clone();

    dialog.will_pick(&path);
    click_menu(&mut harness, "File", "Save muscle vector");
    assert!(path.exists(), "the file was written");
    click_menu(&mut harness, "Edit", "Reset to neutral");
    assert_ne!(harness.state().state().muscles, saved);

    dialog.will_pick(&path);
    click_menu(&mut harness, "File", "Open muscle vector");
    assert_eq!(harness.state().state().muscles, saved);
    let message = harness.state().state().message.clone().unwrap();
    assert_eq!(message.severity, Severity::Info, "{}", message.text);
    let _ = std::fs::remove_dir_all(folder);
}

#[test]
fn a_muscle_vector_of_another_layout_is_refused_with_a_message_naming_the_muscles() {
    let folder = scratch_folder("foreign");
    let path = folder.join("foreign.json");
    let names = vec!["frontalis_left".to_string(), "frontalis_right".to_string()];
    let foreign = muscle_editor::state::muscle_file::to_json_string(
        &names,
        &MuscleVector { contractions: vec![1.0, 1.0], jaw: 0.0 },
    );
    std::fs::write(&path, foreign).unwrap();
    let dialog = ScriptedDialog::default();
    let mut harness = editor(EditorApp::new(setup(), || {}).with_file_dialog(Box::new(dialog.clone())));
    click_menu(&mut harness, "Presets", "Surprise");
    let before = harness.state().state().muscles.clone();

    dialog.will_pick(&path);
    click_menu(&mut harness, "File", "Open muscle vector");
    assert_eq!(harness.state().state().muscles, before, "the vector is left as it was");
    let message = harness.state().state().message.clone().unwrap();
    assert_eq!(message.severity, Severity::Error);
    assert!(
        message.text.contains("frontalis_left") && message.text.contains("zygomaticus_major_left"),
        "{}",
        message.text
    );
    harness.get_by_label_contains("written for another muscle layout");
    let _ = std::fs::remove_dir_all(folder);
}

#[test]
fn files_that_are_not_muscle_vectors_get_a_message_not_a_panic() {
    let folder = scratch_folder("bad-files");
    let binary = folder.join("image.json");
    std::fs::write(&binary, [0xff, 0xd8, 0xff, 0xe0, 0, 0x10]).unwrap();
    let truncated = folder.join("truncated.json");
    std::fs::write(&truncated, "{\"format\": \"muscle-face muscle vector\", \"version\": 1, \"contr").unwrap();
    let dialog = ScriptedDialog::default();
    let mut harness = editor(EditorApp::new(setup(), || {}).with_file_dialog(Box::new(dialog.clone())));
    for path in [binary, truncated, folder.join("absent.json"), folder.clone()] {
        dialog.will_pick(&path);
        click_menu(&mut harness, "File", "Open muscle vector");
        let message = harness.state().state().message.clone().unwrap();
        assert_eq!(message.severity, Severity::Error, "{}", message.text);
        assert!(message.text.contains(&path.display().to_string()), "the message names the file: {}", message.text);
    }
    let _ = std::fs::remove_dir_all(folder);
}

#[test]
fn without_a_native_dialog_the_path_is_typed_into_a_prompt() {
    let folder = scratch_folder("prompt");
    let path = folder.join("typed.json");
    let mut harness = editor(EditorApp::new(setup(), || {}));
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    harness.run_ok();
    harness.get_by_role_and_label(Role::TextInput, "Path of the file:").focus();
    harness.run_ok();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.run_ok();
    harness.get_by_role_and_label(Role::TextInput, "Path of the file:").type_text(&path.display().to_string());
    harness.run_ok();
    harness.get_by_role_and_label(Role::Button, "Save").click();
    harness.run_ok();
    assert!(path.exists(), "the file was written where the prompt said");
    assert!(harness.state().state().prompt.is_none(), "the prompt closed");
    let _ = std::fs::remove_dir_all(folder);
}
