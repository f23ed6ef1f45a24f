//! The Muscle Editor: sliders for every muscle of the face model and the jaw, a 3D view of
//! the face they settle to, presets, undo and redo, and muscle vector files.
//!
//! * [`state`]: the editor's state as plain data (no egui), changed by [`state::Command`]s.
//! * [`worker`]: the settle thread, which owns the solver so the UI never waits for it.
//! * [`view`]: the settled face projected and shaded into an egui mesh, and its overlays.
//! * [`ui`]: one file per panel; each draws from the state and sends commands.
//! * [`estimation`]: estimating photographs and sequences, and settling a timeline for
//!   export, without a window; [`jobs`] runs them off the UI thread.
//! * [`app`]: the [`eframe::App`] that wires them together; [`files`] and [`file_dialog`]:
//!   the disk and choosing a file.
//!
//! The editor is an application: it reads and writes the files the user names, and nothing
//! else.

pub mod app;
pub mod estimation;
pub mod file_dialog;
pub mod files;
pub mod jobs;
pub mod state;
pub mod ui;
pub mod view;
pub mod worker;

pub use app::EditorApp;

/// What the editor is started with.
#[derive(Debug)]
pub struct EditorSetup {
    /// The face, its feature points and the networks that estimate it.
    pub model: muscle_face::estimate::Model,
    /// Its presets.
    pub presets: face::Presets,
    /// Where the solver runs.
    pub backend: gpu::Backend,
    /// Why the backend is not the one asked for, if it is not.
    pub backend_notice: Option<String>,
}

impl EditorSetup {
    /// The default model and presets (built in, or from `MUSCLE_FACE_ASSETS`) solved on
    /// `backend`.
    pub fn default_face(backend: gpu::Backend, backend_notice: Option<String>) -> anyhow::Result<Self> {
        let model = muscle_face::default_model()?;
        let presets = muscle_face::default_presets(&model.face)?;
        Ok(Self { model, presets, backend, backend_notice })
    }
}

/// The backend `MUSCLE_FACE_BACKEND` asks for, and the notice to show if it is not the one
/// asked for. A request that cannot be met (a bad name, no adapter) falls back to the CPU with
/// the reason as the notice: the editor opens either way.
pub fn backend_from_env() -> (gpu::Backend, Option<String>) {
    let mut notice = None;
    let resolved =
        gpu::BackendRequest::from_env().and_then(|request| gpu::Backend::resolve(request, |n| notice = Some(n.into())));
    match resolved {
        Ok(backend) => (backend, notice),
        Err(error) => (gpu::Backend::Cpu, Some(format!("{error}; using the CPU backend."))),
    }
}
