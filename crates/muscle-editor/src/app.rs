//! The [`eframe::App`]: wires the panels to the state, the state to the settle thread and
//! the jobs, and the file commands to the dialog and the disk. It holds no logic of its own
//! beyond that, and the playback clock.

use crate::estimation::{self, PhotoEstimate};
use crate::file_dialog::{DialogOutcome, FileDialog, TypedPath};
use crate::jobs::Job;
use crate::state::frame_clock::FrameClock;
use crate::state::photo::PhotoRole;
use crate::state::reference::{Reference, ReferenceLayout};
use crate::state::timeline::Timeline;
use crate::state::{AppAction, Command, EditorState, FilePurpose, Message, PathPrompt, TissueLayer};
use crate::ui::reference_ui::ReferenceFrame;
use crate::ui::status_ui::Status;
use crate::ui::{file_ui, menu_ui, photo_ui, reference_ui, shortcuts, sliders_ui, status_ui, timeline_ui, view_ui};
use crate::view::{FaceGeometry, ViewFrame};
use crate::worker::{Reply, SettleWorker};
use crate::{EditorSetup, files};
use face::MuscleVector;
use muscle_face::estimate::Model;
use std::path::PathBuf;
use std::sync::Arc;

/// What a job ends with.
#[derive(Debug)]
pub enum JobOutcome {
    /// The photograph pair estimated.
    Photos(anyhow::Result<PhotoEstimate>),
    /// A sequence opened.
    Sequence(anyhow::Result<Timeline>),
    /// A file written.
    Exported(anyhow::Result<PathBuf>),
}

/// The image of the photograph or frame shown, on the GPU.
struct ImageTexture {
    key: String,
    texture: Option<egui::TextureHandle>,
}

/// Where playing started: the time (s) and the frame number at that time.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Playback {
    started_s: f64,
    from_frame: f64,
}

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

/// The longest a pass waits for the settle of a change it sent (see
/// `EditorApp::show_settled_now`), as a share of the time between the last two frames, and at
/// most [`MAX_SAME_FRAME_WAIT`]: half a frame, so that the frame rate drops by at most a third
/// while a change shows a frame sooner.
pub const SAME_FRAME_WAIT_SHARE: f32 = 0.5;
/// See [`SAME_FRAME_WAIT_SHARE`]: a change after a pause (a preset clicked) waits no longer.
pub const MAX_SAME_FRAME_WAIT: std::time::Duration = std::time::Duration::from_millis(25);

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
    /// How long the last settle took (ms).
    last_solve_ms: f32,
    worker_stopped: bool,
    status: Status,
    frame_clock: FrameClock,
    dialog: Box<dyn FileDialog>,
    last_folder: PathBuf,
    screenshot: Option<PendingScreenshot>,
    model: Model,
    backend: gpu::Backend,
    notify: Arc<dyn Fn() + Send + Sync>,
    job: Option<Job<JobOutcome>>,
    image: Option<ImageTexture>,
    playback: Option<Playback>,
}

impl std::fmt::Debug for EditorApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EditorApp").field("state", &self.state).field("shown", &self.shown.request).finish()
    }
}

impl EditorApp {
    /// The editor for `setup`, with the face at rest; `notify` is called from the settle
    /// thread when a solve is done (pass `egui::Context::request_repaint`).
    pub fn new(setup: EditorSetup, notify: impl Fn() + Send + Sync + 'static) -> Self {
        let EditorSetup { model, presets, backend, backend_notice } = setup;
        let face = model.face.clone();
        let mut state = EditorState::for_layout(&face.layout, &presets);
        state.rest_surface_cm = face.tissue.rest_positions_cm[..face.tissue.surface_count()].to_vec();
        let geometry = FaceGeometry::new(&face, &model.features);
        let neutral = MuscleVector::neutral(&face.layout);
        let shown = Shown { request: 0, muscles: neutral.clone(), positions_cm: face.tissue.rest_positions_cm.clone() };
        let status = Status { solver_backend: backend.describe(), backend_notice, ..Status::default() };
        let notify: Arc<dyn Fn() + Send + Sync> = Arc::new(notify);
        let worker_notify = notify.clone();
        let worker = SettleWorker::spawn(face, backend, move || worker_notify());
        Self {
            state,
            geometry,
            worker,
            shown,
            requested: neutral,
            answered: 0,
            last_solve_ms: 0.0,
            worker_stopped: false,
            status,
            frame_clock: FrameClock::default(),
            dialog: Box::new(TypedPath),
            last_folder: std::env::current_dir().unwrap_or_default(),
            screenshot: None,
            model,
            backend,
            notify,
            job: None,
            image: None,
            playback: None,
        }
    }

    /// Whether a job (an estimation, an export) is running.
    pub fn is_busy(&self) -> bool {
        self.job.is_some()
    }

    /// The skin on screen (cm), one position per surface vertex.
    pub fn shown_skin_cm(&self) -> &[[f32; 3]] {
        self.geometry.layer_positions(&self.shown.positions_cm, TissueLayer::Epidermis)
    }

    /// Uses `dialog` to choose files.
    pub fn with_file_dialog(mut self, dialog: Box<dyn FileDialog>) -> Self {
        self.dialog = dialog;
        self
    }

    /// Leaves the timings (the last solve's, the frame rate) out of the status bar, so that
    /// two images of the same screen are the same (snapshots, documentation).
    pub fn without_timings(mut self) -> Self {
        self.status.hide_timings = true;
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
        // A pass run again to show a face settled in the first (see `show_settled_now`) is
        // the same frame: it is not counted, nor does it move a screenshot on.
        if ctx.current_pass_index() == 0 {
            self.take_screenshot(&ctx);
            self.frame_clock.tick(ctx.input(|i| i.time));
        }
        self.status.frames_per_s = self.frame_clock.frames_per_s().filter(|_| !self.status.hide_timings);
        self.status.settling = self.answered < self.worker.last_request();

        let mut commands = Vec::new();
        self.poll_job(&mut commands);
        self.play(&ctx, &mut commands);
        let playing = self.state.timeline.as_ref().map(|t| t.playing);
        shortcuts::shortcut_commands(&ctx, playing, &mut commands);
        let (mut view, mut orbit) = (self.state.view, self.state.orbit);
        let busy = self.job.is_some();
        let job = self.job.as_ref().map(|job| (job.label.as_str(), job.progress(), job.is_stopping()));
        // No panel fills its background: the window is cleared to the panels' colour (see
        // `clear_color`). A software rasteriser spends as long on a filled rectangle as on
        // what is drawn in it, and the panels together are the whole window.
        let panel = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        egui::Panel::top("menu")
            .frame(panel)
            .show(ui, |ui| menu_ui::menu_ui(ui, &self.state, &mut view, &mut orbit, &mut commands));
        egui::Panel::bottom("status").frame(panel).show(ui, |ui| {
            status_ui::status_ui(ui, &self.status, self.state.message.as_ref(), job, &mut commands);
        });
        if self.state.timeline.is_some() {
            egui::Panel::bottom("timeline")
                .frame(panel)
                .resizable(true)
                .default_size(220.0)
                .show(ui, |ui| timeline_ui::timeline_ui(ui, &self.state, busy, &mut commands));
        }
        egui::Panel::left("sliders")
            .frame(panel)
            .default_size(340.0)
            .show(ui, |ui| sliders_ui::sliders_ui(ui, &self.state, &mut commands));
        let texture = self.reference_texture(&ctx, &mut commands);
        let skin = self.geometry.layer_positions(&self.shown.positions_cm, TissueLayer::Epidermis);
        egui::Panel::right("estimation").frame(panel).default_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| photo_ui::photo_ui(ui, &self.state, busy, skin, &mut commands));
        });
        let central = egui::Frame::central_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            let reference = self.state.reference();
            view_ui::view_toolbar_ui(ui, &mut view, &mut orbit, reference.is_some());
            let frame = ViewFrame {
                positions_cm: &self.shown.positions_cm,
                muscles: &self.shown.muscles,
                options: &view,
                hovered: self.state.hovered,
            };
            let layout = if reference.is_some() { view.reference_layout } else { ReferenceLayout::Face };
            // The neutral frame's markers are labelled while the matching is shown.
            let matching = self
                .state
                .timeline
                .as_ref()
                .filter(|t| t.current == 0)
                .and_then(|t| t.markers.as_ref())
                .filter(|m| m.shown);
            let reference_frame = reference.map(|reference| ReferenceFrame {
                reference,
                texture: texture.as_ref(),
                skin_cm: skin,
                options: &view,
                matching,
            });
            match (layout, reference_frame) {
                (ReferenceLayout::Overlay, Some(r)) => {
                    reference_ui::reference_ui(ui, &self.geometry, &r, &mut commands)
                }
                (ReferenceLayout::SideBySide, Some(r)) => {
                    ui.columns(2, |columns| {
                        reference_ui::reference_ui(&mut columns[0], &self.geometry, &r, &mut commands);
                        view_ui::view_ui(&mut columns[1], &self.geometry, &frame, &mut orbit);
                    });
                }
                _ => view_ui::view_ui(ui, &self.geometry, &frame, &mut orbit),
            }
        });
        if let Some(markers) = self.state.timeline.as_ref().and_then(|t| t.markers.as_ref()) {
            crate::ui::markers_ui::markers_ui(&ctx, markers, busy, &mut commands);
        }
        file_ui::file_ui(&ctx, self.state.prompt.as_ref(), &mut commands);
        (self.state.view, self.state.orbit) = (view, orbit);
        for command in commands {
            self.apply(&ctx, command);
        }
        self.show_settled_now(&ctx);
        let playing = self.state.timeline.as_ref().is_some_and(|t| t.playing);
        if self.screenshot.is_some() || self.status.settling || playing {
            ctx.request_repaint();
        }
    }

    /// While the timeline plays, moves the playhead with the clock (looping at the end).
    fn play(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        let Some(timeline) = self.state.timeline.as_ref().filter(|t| t.playing) else {
            self.playback = None;
            return;
        };
        let now = ctx.input(|i| i.time);
        let playback = *self
            .playback
            .get_or_insert(Playback { started_s: now, from_frame: timeline.current_frame().frame as f64 });
        let (first, last) = (timeline.frames[0].frame as f64, timeline.frames[timeline.frames.len() - 1].frame as f64);
        let mut frame = playback.from_frame + (now - playback.started_s) * f64::from(timeline.fps);
        if frame > last + 0.5 {
            // Loop: start again from the first frame now.
            self.playback = Some(Playback { started_s: now, from_frame: first });
            frame = first;
        }
        let index = timeline.index_near(frame);
        if index != timeline.current {
            commands.push(Command::SetFrame(index));
        }
    }

    /// The texture of the photograph or frame shown, loading it when it changed.
    fn reference_texture(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) -> Option<egui::TextureHandle> {
        enum Source<'a> {
            Memory(&'a Arc<image::RgbImage>),
            File(&'a std::path::Path),
        }
        let source = match &self.state.timeline {
            Some(timeline) => timeline.current_frame().image_path.as_deref().map(Source::File),
            None => self.state.photos.shown_reference().and_then(|r| r.image.as_ref()).map(Source::Memory),
        }?;
        let key = match &source {
            Source::Memory(image) => format!("photo {:p}", Arc::as_ptr(image)),
            Source::File(path) => path.display().to_string(),
        };
        if self.image.as_ref().is_none_or(|i| i.key != key) {
            let image = match source {
                Source::Memory(image) => Ok(image.clone()),
                Source::File(path) => files::read_image(path).map(Arc::new),
            };
            let texture = match image {
                Ok(image) => {
                    let size = [image.width() as usize, image.height() as usize];
                    let colour = egui::ColorImage::from_rgb(size, image.as_raw());
                    Some(ctx.load_texture("reference", colour, egui::TextureOptions::LINEAR))
                }
                Err(message) => {
                    commands.push(Command::ShowMessage(Message::error(message)));
                    None
                }
            };
            self.image = Some(ImageTexture { key, texture });
        }
        self.image.as_ref().and_then(|i| i.texture.clone())
    }

    /// Starts `work` as the job, unless one is running.
    fn start_job(
        &mut self,
        label: &str,
        work: impl FnOnce(&mut crate::jobs::JobProgress) -> JobOutcome + Send + 'static,
    ) {
        if self.job.is_some() {
            self.state.message = Some(Message::error("wait for the job running to end, or stop it"));
            return;
        }
        self.job = Some(Job::start(label, self.notify.clone(), work));
    }

    /// Takes the job's outcome, if it has ended, as commands and a message.
    fn poll_job(&mut self, commands: &mut Vec<Command>) {
        let Some(job) = &self.job else { return };
        let Some(outcome) = job.try_finish() else { return };
        let label = job.label.clone();
        self.job = None;
        let message = match outcome {
            Err(()) => Message::error(format!("{label}: the job stopped without an answer")),
            Ok(JobOutcome::Photos(Ok(estimate))) => {
                let text = format!(
                    "estimated the expression: feature points {:.2} px from the photograph on average",
                    estimate.feature_error_px
                );
                commands.push(Command::PhotosEstimated {
                    neutral: Box::new(estimate.neutral),
                    expression: Box::new(estimate.expression),
                    muscles: estimate.muscles,
                });
                Message::info(text)
            }
            Ok(JobOutcome::Sequence(Ok(mut timeline))) => {
                let mut text = format!("opened {}: {} frames estimated", timeline.name, timeline.frames.len());
                if let Some(focal_px) = timeline.focal_px {
                    text += &format!(
                        ", the head turning in perspective (a focal length of {focal_px:.0} px, from the sequence)"
                    );
                }
                // Estimated again after a correction: the matching stays in view.
                let shown = self.state.timeline.as_ref().and_then(|t| t.markers.as_ref()).filter(|m| m.shown);
                let source = shown.map(|m| m.source.clone());
                if let Some(markers) = &mut timeline.markers {
                    markers.shown = source.as_ref() == Some(&markers.source);
                }
                commands.push(Command::OpenTimeline(Box::new(timeline)));
                Message::info(text)
            }
            Ok(JobOutcome::Exported(Ok(path))) => Message::info(format!("saved {}", path.display())),
            Ok(JobOutcome::Photos(Err(e)) | JobOutcome::Sequence(Err(e)) | JobOutcome::Exported(Err(e))) => {
                Message::error(format!("{label}: {e:#}"))
            }
        };
        commands.push(Command::ShowMessage(message));
    }

    fn receive_replies(&mut self) {
        let (replies, stopped) = self.worker.replies();
        for reply in replies {
            self.take_reply(reply);
        }
        if stopped && !self.worker_stopped {
            self.worker_stopped = true;
            self.state.message = Some(Message::error("the solver has stopped; save your work and restart the editor"));
        }
    }

    fn take_reply(&mut self, reply: Reply) {
        self.answered = self.answered.max(reply.request());
        match reply {
            Reply::Settled(settled) => {
                self.last_solve_ms = settled.solve_ms;
                if !self.status.hide_timings {
                    self.status.last_solve = Some((settled.solve_ms, settled.steps));
                }
                self.shown =
                    Shown { request: settled.request, muscles: settled.muscles, positions_cm: settled.positions_cm };
            }
            Reply::Failed { message, .. } => {
                self.state.message = Some(Message::error(format!("the face could not be settled: {message}")));
            }
        }
    }

    /// When the last request is not answered yet and the last settle took less than the
    /// pass can wait ([`SAME_FRAME_WAIT_SHARE`] of the last frame's time, at most
    /// [`MAX_SAME_FRAME_WAIT`]), waits for the answer that long and, when it comes, runs the
    /// pass again (`request_discard`), so that the frame in which a slider moved shows the
    /// face it moved to rather than the one before: on screen a change then takes one frame
    /// instead of two. A settle slower than that is not waited for (every frame would wait in
    /// vain), nor is one in a pass already run again.
    fn show_settled_now(&mut self, ctx: &egui::Context) {
        let last = self.worker.last_request();
        let frame_s = ctx.input(|i| i.unstable_dt);
        let wait =
            MAX_SAME_FRAME_WAIT.min(std::time::Duration::from_secs_f32(SAME_FRAME_WAIT_SHARE * frame_s.max(0.0)));
        let fits = self.last_solve_ms < wait.as_secs_f32() * 1e3;
        if self.answered >= last || !fits || ctx.current_pass_index() > 0 || self.worker_stopped {
            return;
        }
        let deadline = std::time::Instant::now() + wait;
        while self.answered < last {
            let Some(left) = deadline.checked_duration_since(std::time::Instant::now()) else { return };
            let Some(reply) = self.worker.wait_reply(left) else { return };
            self.take_reply(reply);
        }
        ctx.request_discard("show the face the change just settled to");
    }

    fn file_action(&mut self, ctx: &egui::Context, action: AppAction) {
        match action {
            AppAction::EstimatePhotos => {
                let photos = &self.state.photos;
                let image = |role| photos.get(role).and_then(|p| p.reference.image.clone());
                let (Some(neutral), Some(expression)) = (image(PhotoRole::Neutral), image(PhotoRole::Expression))
                else {
                    let why = photos.not_ready().unwrap_or("open both photographs first");
                    self.state.message = Some(Message::error(format!("cannot estimate: {why}")));
                    return;
                };
                let landmarks = photos.landmarks.clone();
                let (model, backend) = (self.model.clone(), self.backend);
                self.start_job("Estimating the photographs", move |progress| {
                    JobOutcome::Photos(estimation::estimate_photos(
                        &model,
                        backend,
                        &neutral,
                        &expression,
                        landmarks.as_deref(),
                        progress,
                    ))
                });
            }
            AppAction::SwapMarkers => {
                let markers = self.state.timeline.as_ref().and_then(|t| t.markers.as_ref());
                let Some((path, swaps)) = markers.and_then(|m| Some((m.source.clone(), m.next_swaps()?))) else {
                    self.state.message = Some(Message::error("pick two different feature points to swap first"));
                    return;
                };
                let (model, backend) = (self.model.clone(), self.backend);
                self.start_job(&format!("Estimating {} again", files::file_name(&path)), move |progress| {
                    JobOutcome::Sequence(estimation::open_sequence(&model, backend, &path, &swaps, progress))
                });
            }
            AppAction::CancelJob => {
                if let Some(job) = &self.job {
                    job.stop();
                }
            }
            AppAction::Choose(purpose) => {
                let suggested = self.last_folder.join(purpose.default_file_name());
                match self.dialog.choose(purpose, &suggested) {
                    DialogOutcome::Picked(path) => self.file_action(ctx, AppAction::Use { purpose, path }),
                    DialogOutcome::Cancelled => {}
                    DialogOutcome::Unavailable => {
                        self.state.prompt = Some(PathPrompt { purpose, path: suggested.display().to_string() });
                    }
                }
            }
            AppAction::Use { purpose, path } => {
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
                    FilePurpose::OpenNeutralPhoto | FilePurpose::OpenExpressionPhoto => {
                        let role = if purpose == FilePurpose::OpenNeutralPhoto {
                            PhotoRole::Neutral
                        } else {
                            PhotoRole::Expression
                        };
                        match files::read_image(&path) {
                            Ok(image) => {
                                let label = format!("{} ({})", files::file_name(&path), role.label().to_lowercase());
                                let reference = Reference::photo(label, Arc::new(image));
                                self.apply(ctx, Command::SetPhoto(role, Box::new(reference), path.clone()));
                                if self.state.view.reference_layout == ReferenceLayout::Face {
                                    self.state.view.reference_layout = ReferenceLayout::SideBySide;
                                }
                                self.state.message = Some(Message::info(format!("opened {}", path.display())));
                            }
                            Err(message) => self.state.message = Some(Message::error(message)),
                        }
                    }
                    FilePurpose::OpenPhotoLandmarks => match estimation::landmark_format(&path) {
                        Ok(_) => {
                            self.apply(ctx, Command::SetPhotoLandmarks(Some(path.clone())));
                            self.state.message =
                                Some(Message::info(format!("the photographs' points come from {}", path.display())));
                        }
                        Err(e) => self.state.message = Some(Message::error(format!("{e:#}"))),
                    },
                    FilePurpose::OpenSequence => {
                        let (model, backend) = (self.model.clone(), self.backend);
                        self.start_job(&format!("Opening {}", files::file_name(&path)), move |progress| {
                            JobOutcome::Sequence(estimation::open_sequence(&model, backend, &path, &[], progress))
                        });
                    }
                    FilePurpose::ExportObj | FilePurpose::ExportGltf => {
                        let skin = self.shown_skin_cm();
                        let written = files::export_face(
                            &path,
                            purpose == FilePurpose::ExportGltf,
                            skin,
                            &self.geometry.triangles,
                        );
                        self.state.message = Some(match written {
                            Ok(()) => Message::info(format!("saved {}", path.display())),
                            Err(message) => Message::error(message),
                        });
                    }
                    FilePurpose::ExportCurves => {
                        let Some(timeline) = &self.state.timeline else { return };
                        let text =
                            timeline.muscle_curves_csv(&muscle_face::tracks::muscle_csv_header(&self.model.face));
                        self.state.message = Some(match muscle_face::output::write_file(&path, text.as_bytes()) {
                            Ok(()) => Message::info(format!("saved {}", path.display())),
                            Err(e) => Message::error(format!("cannot save {}: {e:#}", path.display())),
                        });
                    }
                    FilePurpose::ExportAnimation => {
                        let Some(timeline) = &self.state.timeline else { return };
                        let vectors: Vec<MuscleVector> =
                            (0..timeline.frames.len()).map(|i| timeline.muscles(i)).collect();
                        let (name, fps) = (timeline.name.clone(), timeline.fps);
                        let (face, backend) = (self.model.face.clone(), self.backend);
                        let triangles = self.geometry.triangles.clone();
                        self.start_job("Exporting the animation", move |progress| {
                            JobOutcome::Exported(files::export_animation(
                                &path, &name, &face, backend, &vectors, &triangles, fps, progress,
                            ))
                        });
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

    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }
}
