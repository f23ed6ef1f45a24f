//! The main screens rendered through wgpu and compared with their snapshots in
//! `tests/snapshots/` (with a small colour tolerance): the face with a preset and its muscle
//! lines, a photograph pair estimated and shown side by side, a sequence on the timeline (with
//! markers, and without: followed by flow).
//! `UPDATE_SNAPSHOTS=1 cargo test -p muscle-editor --test snapshots` rewrites them; look at
//! them before committing.
//!
//! They need a wgpu adapter (lavapipe will do). Under CI a missing adapter fails the test;
//! elsewhere it is skipped with a notice.

mod common;

use common::{
    ScriptedDialog, markerless_happiness, model_and_presets, open_file, scratch_folder, setup, wait_until_done,
};
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use face::MuscleVector;
use muscle_editor::EditorApp;
use muscle_editor::state::Command;
use muscle_face::synthetic::{Curve, Generator, Keyframe, MarkerStyle, SequenceSpec};
use std::path::Path;

/// The editor in a 1600×1000 window rendered through wgpu, or `None` (outside CI) without
/// an adapter.
fn editor(dialog: &ScriptedDialog) -> Option<Harness<'static, EditorApp>> {
    let app = EditorApp::new(setup(), || {}).with_file_dialog(Box::new(dialog.clone())).without_timings();
    let mut harness =
        Harness::builder().with_size([1600.0, 1000.0]).wgpu().build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    match harness.render() {
        Ok(_) => Some(harness),
        Err(error) if std::env::var_os("CI").is_none() => {
            eprintln!("notice: no wgpu adapter ({error}); the snapshots are not compared");
            None
        }
        Err(error) => panic!("no wgpu adapter under CI: {error}"),
    }
}

/// The comparison: a pixel fails past the default colour distance, and a few hundred may
/// (the software rasteriser's anti-aliasing of thin lines varies by a pixel here and there).
fn snapshot(harness: &mut Harness<'_, EditorApp>, name: &str) {
    let options = SnapshotOptions::new().max_failed_pixels(400);
    harness.snapshot_options(name, &options);
}

#[test]
fn the_face_with_a_preset_and_its_muscle_lines() {
    let dialog = ScriptedDialog::default();
    let Some(mut harness) = editor(&dialog) else { return };
    let happiness = harness.state().state().preset_index("happiness").unwrap();
    harness.state_mut().apply(&egui::Context::default(), Command::ApplyPreset(happiness));
    harness.get_by_label("Muscle lines").click();
    wait_until_done(&mut harness);
    snapshot(&mut harness, "face_happiness_muscle_lines");
}

#[test]
fn a_photograph_pair_estimated_side_by_side() {
    let folder = std::env::temp_dir().join(format!("muscle-editor-snapshots-{}", std::process::id()));
    std::fs::create_dir_all(&folder).unwrap();
    let (model, presets) = model_and_presets();
    let smile = &presets.presets.iter().find(|p| p.name == "happiness").unwrap().muscles;
    let smile =
        MuscleVector { contractions: smile.contractions.iter().map(|c| 0.5 * c).collect(), jaw: 0.5 * smile.jaw };
    let mut generator = Generator::new((*model.face).clone(), model.camera, gpu::Backend::Cpu);
    let markers = MarkerStyle::green(model.features.points.iter().map(|p| p.vertex).collect());
    let spec = SequenceSpec {
        muscles: Curve::new(vec![
            Keyframe { frame: 0, value: MuscleVector::neutral(&model.face.layout) },
            Keyframe { frame: 1, value: smile },
        ])
        .unwrap(),
        ..SequenceSpec::still(&model.face, markers, 2)
    };
    let paths = [folder.join("neutral.png"), folder.join("expression.png")];
    for (frame, path) in generator.frames(&spec).zip(&paths) {
        std::fs::write(path, frame.unwrap().image.encode_png().unwrap()).unwrap();
    }
    let dialog = ScriptedDialog::default();
    let Some(mut harness) = editor(&dialog) else { return };
    open_file(&mut harness, &dialog, "Open neutral photograph", &paths[0]);
    open_file(&mut harness, &dialog, "Open expression photograph", &paths[1]);
    harness.get_by_label("Estimate").click();
    wait_until_done(&mut harness);
    harness.state_mut().apply(&egui::Context::default(), Command::DismissMessage);
    harness.run_ok();
    snapshot(&mut harness, "photograph_pair_estimated");
}

/// The sequence at `path` opened on the timeline, at `frame`, against the snapshot `name`.
fn timeline_snapshot(path: &Path, frame: usize, name: &str) {
    let dialog = ScriptedDialog::default();
    let Some(mut harness) = editor(&dialog) else { return };
    open_file(&mut harness, &dialog, "Open sequence", path);
    wait_until_done(&mut harness);
    harness.state_mut().apply(&egui::Context::default(), Command::SetFrame(frame));
    harness.state_mut().apply(&egui::Context::default(), Command::DismissMessage);
    wait_until_done(&mut harness);
    snapshot(&mut harness, name);
}

#[test]
fn a_sequence_on_the_timeline() {
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/samples/markers-smile/frames");
    timeline_snapshot(&frames, 20, "sequence_timeline");
}

#[test]
fn a_marker_sequences_matching_on_its_neutral_frame() {
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/samples/markers-smile/frames");
    let dialog = ScriptedDialog::default();
    let Some(mut harness) = editor(&dialog) else { return };
    open_file(&mut harness, &dialog, "Open sequence", &frames);
    wait_until_done(&mut harness);
    let ctx = egui::Context::default();
    harness.state_mut().apply(&ctx, Command::DismissMessage);
    harness.state_mut().apply(&ctx, Command::ShowMarkerMatching(true));
    harness.state_mut().apply(&ctx, Command::PickMarkerSwap { slot: 0, vertex: Some(287) });
    harness.state_mut().apply(&ctx, Command::PickMarkerSwap { slot: 1, vertex: Some(57) });
    wait_until_done(&mut harness);
    snapshot(&mut harness, "marker_matching");
}

#[test]
fn a_sequence_without_markers_on_the_timeline() {
    let folder = scratch_folder("snapshot-markerless");
    markerless_happiness(&folder);
    timeline_snapshot(&folder, 10, "sequence_without_markers");
}
