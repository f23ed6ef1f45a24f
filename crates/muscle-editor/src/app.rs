//! The [`eframe::App`]: wires the panels to the state, the state to the settle thread, and
//! the file commands to the dialog and the disk. It holds no logic of its own beyond that.

use crate::file_dialog::{DialogOutcome, FileDialog, TypedPath};
use crate::state::frame_clock::FrameClock;
use crate::state::{Command, EditorState, FileAction, FilePurpose, Message, PathPrompt};
use crate::ui::status_ui::Status;
use crate::ui::{file_ui, menu_ui, shortcuts, sliders_ui, status_ui, view_ui};
use crate::view::{FaceGeometry, ViewFrame};
use crate::worker::{Reply, SettleWorker};
use crate::{EditorSetup, files};
use face::MuscleVector;
use std::path::PathBuf;

/// The face on screen: the last settled positions and the vector they were settled for.
#[derive(Clone, Debug, PartialEq)]
struct Shown {
    request: u64,
    muscles: MuscleVector,
    positions_cm: Vec<[f32; 3]>,
}

/// A screenshot on its way to a file.
struct PendingScreenshot {
    path: PathBuf,
    /// Frames to draw before asking for it.
    frames_left: u8,
    /// Where the image will come, once asked for.
    image: Option<std::sync::mpsc::Receiver<std::sync::Arc<egui::ColorImage>>>,
}

/// Frames drawn after the path prompt closes before a screenshot is taken, so the prompt
/// is not in it.
const SCREENSHOT_DELAY_FRAMES: u8 = 2;

/// The editor.
pub struct EditorApp {
    state: EditorState,
    geometry: FaceGeometry,
    worker: SettleWorker,
    shown: Shown,
    /// The vector last sent to the settle thread.
    requested: MuscleVector,
    /// The last request the thread answered, settled or failed.
    answered: u64,
    worker_stopped: bool,
    status: Status,
    frame_clock: FrameClock,
    dialog: Box<dyn FileDialog>,
    last_folder: PathBuf,
    screenshot: Option<PendingScreenshot>,
}

impl std::fmt::Debug for EditorApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EditorApp").field("state", &self.state).field("shown", &self.shown.request).finish()
    }
}

impl EditorApp {
    /// The editor for `setup`, with the face at rest; `notify` is called from the settle
    /// thread when a solve is done (pass `egui::Context::request_repaint`).
    pub fn new(setup: EditorSetup, notify: impl Fn() + Send + 'static) -> Self {
        let EditorSetup { face, presets, feature_points, backend, backend_notice } = setup;
        let state = EditorState::for_layout(&face.layout, &presets);
        let geometry = FaceGeometry::new(&face, &feature_points);
        let neutral = MuscleVector::neutral(&face.layout);
        let shown = Shown { request: 0, muscles: neutral.clone(), positions_cm: face.tissue.rest_positions_cm.clone() };
        let status = Status { solver_backend: backend.describe(), backend_notice, ..Status::default() };
        let worker = SettleWorker::spawn(face, backend, notify);
        Self {
            state,
            geometry,
            worker,
            shown,
            requested: neutral,
            answered: 0,
            worker_stopped: false,
            status,
            frame_clock: FrameClock::default(),
            dialog: Box::new(TypedPath),
            last_folder: std::env::current_dir().unwrap_or_default(),
            screenshot: None,
        }
    }

    /// Uses `dialog` to choose files.
    pub fn with_file_dialog(mut self, dialog: Box<dyn FileDialog>) -> Self {
        self.dialog = dialog;
        self
    }

    /// Names the adapter that draws the window, for the status bar.
    pub fn set_view_adapter(&mut self, adapter: String) {
        self.status.view_adapter = Some(adapter);
    }

    /// The editor's state.
    pub fn state(&self) -> &EditorState {
        &self.state
    }

    /// Every node's position in the face on screen (cm).
    pub fn shown_positions_cm(&self) -> &[[f32; 3]] {
        &self.shown.positions_cm
    }

    /// The vector the face on screen was settled for.
    pub fn shown_muscles(&self) -> &MuscleVector {
        &self.shown.muscles
    }

    /// Whether the settle thread has answered every request, so the face on screen is the
    /// edited vector's (or the last one that could be settled).
    pub fn is_settled(&self) -> bool {
        self.answered == self.worker.last_request() && self.state.muscles == self.requested
    }

    /// Carries out `command` as if a panel had sent it.
    pub fn apply(&mut self, ctx: &egui::Context, command: Command) {
        if let Some(action) = self.state.apply(command) {
            self.file_action(ctx, action);
        }
        if self.state.muscles != self.requested && !self.worker_stopped {
            self.requested = self.state.muscles.clone();
            if self.worker.request(self.requested.clone()).is_none() {
                self.worker_stopped = true;
            }
        }
    }

    /// Draws the editor into `ui` and carries out what the user did.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.receive_replies();
        self.take_screenshot(&ctx);
        self.frame_clock.tick(ctx.input(|i| i.time));
        self.status.frames_per_s = self.frame_clock.frames_per_s();
        self.status.settling = self.answered < self.worker.last_request();

        let mut commands = Vec::new();
        shortcuts::shortcut_commands(&ctx, &mut commands);
        let (mut view, mut orbit) = (self.state.view, self.state.orbit);
        egui::Panel::top("menu").show(ui, |ui| menu_ui::menu_ui(ui, &self.state, &mut view, &mut orbit, &mut commands));
        egui::Panel::bottom("status").show(ui, |ui| {
            status_ui::status_ui(ui, &self.status, self.state.message.as_ref(), &mut commands);
        });
        egui::Panel::left("sliders")
            .default_size(340.0)
            .show(ui, |ui| sliders_ui::sliders_ui(ui, &self.state, &mut commands));
        // The central panel has no fill: the window is cleared to the view's background.
        let central = egui::Frame::central_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            view_ui::view_toolbar_ui(ui, &mut view, &mut orbit);
            let frame = ViewFrame {
                positions_cm: &self.shown.positions_cm,
                muscles: &self.shown.muscles,
                options: &view,
                hovered: self.state.hovered,
            };
            view_ui::view_ui(ui, &self.geometry, &frame, &mut orbit);
        });
        file_ui::file_ui(&ctx, self.state.prompt.as_ref(), &mut commands);
        (self.state.view, self.state.orbit) = (view, orbit);
        for command in commands {
            self.apply(&ctx, command);
        }
        if self.screenshot.is_some() || self.status.settling {
            ctx.request_repaint();
        }
    }

    fn receive_replies(&mut self) {
        let (replies, stopped) = self.worker.replies();
        for reply in replies {
            self.answered = self.answered.max(reply.request());
            match reply {
                Reply::Settled(settled) => {
                    self.status.last_solve = Some((settled.solve_ms, settled.steps));
                    self.shown = Shown {
                        request: settled.request,
                        muscles: settled.muscles,
                        positions_cm: settled.positions_cm,
                    };
                }
                Reply::Failed { message, .. } => {
                    self.state.message = Some(Message::error(format!("the face could not be settled: {message}")));
                }
            }
        }
        if stopped && !self.worker_stopped {
            self.worker_stopped = true;
            self.state.message = Some(Message::error("the solver has stopped; save your work and restart the editor"));
        }
    }

    fn file_action(&mut self, ctx: &egui::Context, action: FileAction) {
        match action {
            FileAction::Choose(purpose) => {
                let suggested = self.last_folder.join(purpose.default_file_name());
                match self.dialog.choose(purpose, &suggested) {
                    DialogOutcome::Picked(path) => self.file_action(ctx, FileAction::Use { purpose, path }),
                    DialogOutcome::Cancelled => {}
                    DialogOutcome::Unavailable => {
                        self.state.prompt = Some(PathPrompt { purpose, path: suggested.display().to_string() });
                    }
                }
            }
            FileAction::Use { purpose, path } => {
                if let Some(folder) = path.parent().filter(|f| !f.as_os_str().is_empty()) {
                    self.last_folder = folder.to_path_buf();
                }
                match purpose {
                    FilePurpose::OpenMuscles => match files::read_muscle_file(&path, &self.state) {
                        Ok(vector) => {
                            self.apply(ctx, Command::Replace(vector));
                            self.state.message = Some(Message::info(format!("opened {}", path.display())));
                        }
                        Err(message) => self.state.message = Some(Message::error(message)),
                    },
                    FilePurpose::SaveMuscles => {
                        self.state.message = Some(match files::write_muscle_file(&path, &self.state) {
                            Ok(()) => Message::info(format!("saved {}", path.display())),
                            Err(message) => Message::error(message),
                        });
                    }
                    FilePurpose::SaveScreenshot => {
                        self.screenshot =
                            Some(PendingScreenshot { path, frames_left: SCREENSHOT_DELAY_FRAMES, image: None });
                        ctx.request_repaint();
                    }
                }
            }
        }
    }

    /// Asks for the screenshot once the prompt is gone, and writes it when it comes.
    fn take_screenshot(&mut self, ctx: &egui::Context) {
        let Some(pending) = &mut self.screenshot else { return };
        if pending.frames_left > 0 {
            pending.frames_left -= 1;
            if pending.frames_left == 0 {
                let (sender, receiver) = std::sync::mpsc::channel();
                let repaint = ctx.clone();
                ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(move |image| {
                    let _ = sender.send(image);
                    repaint.request_repaint();
                })));
                pending.image = Some(receiver);
            }
            return;
        }
        let Some(receiver) = &pending.image else { return };
        let image = match receiver.try_recv() {
            Ok(image) => Ok(image),
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => Err("the window gave no image".to_string()),
        };
        let path = pending.path.clone();
        self.screenshot = None;
        self.state.message = Some(match image.and_then(|image| files::write_screenshot(&path, &image)) {
            Ok(()) => Message::info(format!("saved {}", path.display())),
            Err(message) => Message::error(message),
        });
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        EditorApp::ui(self, ui);
    }

    fn clear_color(&self, _visuals: &egui::Visuals) -> [f32; 4] {
        view_ui::BACKGROUND.to_normalized_gamma_f32()
    }
}
