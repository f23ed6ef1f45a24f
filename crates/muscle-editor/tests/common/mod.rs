//! What the editor's kittest specifications share: the default model built once, a file
//! dialog that picks the paths it is given, scratch folders, and the steps a user takes.

#![allow(dead_code)]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use muscle_editor::file_dialog::{DialogOutcome, FileDialog};
use muscle_editor::state::FilePurpose;
use muscle_editor::{EditorApp, EditorSetup};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Longest wait for a job or a settle (debug builds on a loaded machine are slow).
pub const TIMEOUT: Duration = Duration::from_secs(120);

/// The default model and presets, loaded once per test binary.
pub fn model_and_presets() -> &'static (muscle_face::estimate::Model, face::Presets) {
    static SETUP: OnceLock<(muscle_face::estimate::Model, face::Presets)> = OnceLock::new();
    SETUP.get_or_init(|| {
        let model = muscle_face::default_model().expect("the default model loads");
        let presets = muscle_face::default_presets(&model.face).expect("the default presets load");
        (model, presets)
    })
}

/// The default face on the CPU solver.
pub fn setup() -> EditorSetup {
    let (model, presets) = model_and_presets();
    EditorSetup { model: model.clone(), presets: presets.clone(), backend: gpu::Backend::Cpu, backend_notice: None }
}

/// A dialog that picks the paths it was given, in order (then cancels).
#[derive(Clone, Default)]
pub struct ScriptedDialog(Arc<Mutex<VecDeque<PathBuf>>>);

impl ScriptedDialog {
    /// The next dialog picks `path`.
    pub fn will_pick(&self, path: &Path) {
        self.0.lock().unwrap().push_back(path.to_path_buf());
    }
}

impl FileDialog for ScriptedDialog {
    fn choose(&mut self, _purpose: FilePurpose, _suggested: &Path) -> DialogOutcome {
        self.0.lock().unwrap().pop_front().map_or(DialogOutcome::Cancelled, DialogOutcome::Picked)
    }
}

/// A fresh folder for one test's files.
pub fn scratch_folder(test: &str) -> PathBuf {
    let folder = std::env::temp_dir().join(format!("muscle-editor-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// Steps until no job runs and the face on screen is the edited vector's.
pub fn wait_until_done(harness: &mut Harness<'_, EditorApp>) {
    let start = Instant::now();
    harness.step();
    while harness.state().is_busy() || !harness.state().is_settled() {
        assert!(start.elapsed() < TIMEOUT, "the job or the settle did not end within {TIMEOUT:?}");
        std::thread::sleep(Duration::from_millis(5));
        harness.step();
    }
    harness.run_ok();
}

/// Opens the menu `menu` and clicks its item whose label holds `item`.
pub fn click_menu(harness: &mut Harness<'_, EditorApp>, menu: &str, item: &str) {
    harness.get_by_label(menu).click();
    harness.run_ok();
    harness.get_by_label_contains(item).click();
    harness.run_ok();
}

/// File → the item holding `item`, the dialog picking `path`.
pub fn open_file(harness: &mut Harness<'_, EditorApp>, dialog: &ScriptedDialog, item: &str, path: &Path) {
    dialog.will_pick(path);
    click_menu(harness, "File", item);
}

/// Writes into `folder` frames of a face the model did not make (py-feat's happiness ramp)
/// with a skin texture and no markers, and the neutral frame's landmarks beside them as
/// `neutral.csv`: a markerless sequence.
pub fn markerless_happiness(folder: &Path) {
    let (model, _) = model_and_presets();
    let test = muscle_face::out_of_model::OutOfModel::of_model(model).unwrap();
    let happiness = muscle_face::out_of_model::EXPRESSIONS.iter().find(|e| e.name == "happiness").unwrap();
    let texture = muscle_face::out_of_model::skin_texture(model.camera.width_px(), model.camera.height_px());
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    let triangles = &model.face.tissue.surface.triangles;
    let images =
        muscle_face::out_of_model::textured_frames(&test, happiness, triangles, &texture, &mut renderer).unwrap();
    for (k, image) in images.iter().enumerate() {
        image.save(folder.join(format!("frame_{k:04}.png"))).unwrap();
    }
    let neutral = muscle_face::out_of_model::as_points(&test.ramp(happiness).unwrap()[..1], |_| true).remove(0);
    let rows = muscle_face::tracks::tracks_csv_rows(0, neutral.points_px.iter().map(|(&v, &p)| (v, Some(p))));
    std::fs::write(folder.join("neutral.csv"), format!("{}{rows}", muscle_face::tracks::TRACKS_CSV_HEADER)).unwrap();
}
