//! The main screens rendered through wgpu and compared with their snapshots in
//! `tests/snapshots/` (with a small colour tolerance): the face with a preset and its muscle
//! lines, a photograph pair estimated and shown side by side, and a sequence on the timeline.
//! `UPDATE_SNAPSHOTS=1 cargo test -p muscle-editor --test snapshots` rewrites them; look at
//! them before committing.
//!
//! They need a wgpu adapter (lavapipe will do). Under CI a missing adapter fails the test;
//! elsewhere it is skipped with a notice.

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use face::MuscleVector;
use muscle_editor::file_dialog::{DialogOutcome, FileDialog};
use muscle_editor::state::{Command, FilePurpose};
use muscle_editor::{EditorApp, EditorSetup};
use muscle_face::synthetic::{Curve, Generator, Keyframe, MarkerStyle, SequenceSpec};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_secs(120);

fn setup() -> EditorSetup {
    let model = muscle_face::default_model().expect("the default model loads");
    let presets = muscle_face::default_presets(&model.face).expect("the default presets load");
    EditorSetup { model, presets, backend: gpu::Backend::Cpu, backend_notice: None }
}

#[derive(Clone, Default)]
struct ScriptedDialog(Arc<Mutex<VecDeque<PathBuf>>>);

impl FileDialog for ScriptedDialog {
    fn choose(&mut self, _purpose: FilePurpose, _suggested: &Path) -> DialogOutcome {
        self.0.lock().unwrap().pop_front().map_or(DialogOutcome::Cancelled, DialogOutcome::Picked)
    }
}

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

fn wait_until_done(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    harness.step();
    while harness.state().is_busy() || !harness.state().is_settled() {
        assert!(start.elapsed() < TIMEOUT, "the job or the settle did not end within {TIMEOUT:?}");
        std::thread::sleep(Duration::from_millis(5));
        harness.step();
    }
    harness.run_ok();
}

fn open_file(harness: &mut Harness<'_, EditorApp>, dialog: &ScriptedDialog, item: &str, path: &Path) {
    dialog.0.lock().unwrap().push_back(path.to_path_buf());
    harness.get_by_label("File").click();
    harness.run_ok();
    harness.get_by_label_contains(item).click();
    harness.run_ok();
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
    let model = muscle_face::default_model().unwrap();
    let presets = muscle_face::default_presets(&model.face).unwrap();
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

#[test]
fn a_sequence_on_the_timeline() {
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/samples/markers-smile/frames");
    let dialog = ScriptedDialog::default();
    let Some(mut harness) = editor(&dialog) else { return };
    open_file(&mut harness, &dialog, "Open sequence", &frames);
    wait_until_done(&mut harness);
    harness.state_mut().apply(&egui::Context::default(), Command::SetFrame(20));
    harness.state_mut().apply(&egui::Context::default(), Command::DismissMessage);
    wait_until_done(&mut harness);
    snapshot(&mut harness, "sequence_timeline");
}
