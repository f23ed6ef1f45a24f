//! The editor's state as plain data, without a single egui type: the muscle vector being
//! edited, the slider groups and mirror twins, undo and redo, the presets, the filter and
//! hovered muscle, the view options and orbit, the message shown and the path being asked
//! for.
//!
//! The panels read the state and send [`Command`]s; [`EditorState::apply`] carries them
//! out, so every change of the muscle vector goes through one place (and undo sees it). What
//! only changes how the face is looked at ([`ViewOptions`], [`Orbit`]) the view panel sets
//! directly. Files are the app's business: a command that needs one comes back from
//! [`EditorState::apply`] as an [`AppAction`].
//!
//! Beside the edited vector sit the photographs it is compared with ([`photo`]) and a
//! sequence on a timeline ([`timeline`]); with a timeline open, the edited vector is the
//! playhead's frame, an edit is kept as that frame's, and undo returns to the frame it was
//! made on.

pub mod frame_clock;
pub mod history;
pub mod muscle_file;
pub mod orbit;
pub mod photo;
pub mod reference;
pub mod timeline;

use face::{MuscleLayout, MuscleVector, PresetGroup, Presets, Region};
use glam::Vec2;
use history::History;
use muscle_file::MuscleFileError;
use orbit::Orbit;
use photo::{PhotoPair, PhotoRole};
use reference::{Fit, Reference, ReferenceLayout};
use std::path::PathBuf;
use timeline::Timeline;

/// What the editor knows of one muscle.
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleInfo {
    /// The layout's name, e.g. `zygomaticus_major_left`.
    pub name: String,
    /// Its region, which is its slider group.
    pub region: Region,
}

/// The sliders of one region, in layout order.
#[derive(Clone, Debug, PartialEq)]
pub struct SliderGroup {
    /// The region.
    pub region: Region,
    /// Its heading, e.g. "Left forehead".
    pub title: &'static str,
    /// Its muscles (indices into the layout).
    pub muscles: Vec<usize>,
}

/// The heading of a region's slider group.
pub fn region_title(region: Region) -> &'static str {
    match region {
        Region::LeftForehead => "Left forehead",
        Region::RightForehead => "Right forehead",
        Region::Mouth => "Mouth",
    }
}

/// A slider's label: the muscle's name in words (`zygomaticus major left`).
pub fn muscle_label(name: &str) -> String {
    name.replace('_', " ")
}

/// The muscle on the other side by name (`x_left` ↔ `x_right`), or `None` for a muscle of
/// the midline or one whose twin is not in `names`.
pub fn twin_by_name(names: &[String], muscle: usize) -> Option<usize> {
    let other = face::layout::mirror_name(&names[muscle])?;
    names.iter().position(|n| *n == other)
}

/// A preset as the menu offers it.
#[derive(Clone, Debug, PartialEq)]
pub struct PresetEntry {
    /// Its name, e.g. `happiness` or `a`.
    pub name: String,
    /// Expression or mouth shape.
    pub group: PresetGroup,
    /// Its muscle vector.
    pub muscles: MuscleVector,
}

/// Which of the tissue's three layers the view draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TissueLayer {
    /// The skin.
    #[default]
    Epidermis,
    /// The fascia, where the muscles pull.
    Fascia,
    /// The skull nodes (the mandible's turn with the jaw).
    Skull,
}

impl TissueLayer {
    /// Every layer, outermost first.
    pub const ALL: [TissueLayer; 3] = [TissueLayer::Epidermis, TissueLayer::Fascia, TissueLayer::Skull];

    /// Its name in the view menu.
    pub fn label(self) -> &'static str {
        match self {
            TissueLayer::Epidermis => "Skin",
            TissueLayer::Fascia => "Fascia",
            TissueLayer::Skull => "Skull",
        }
    }
}

/// What the view draws besides the shaded face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewOptions {
    /// The layer drawn.
    pub layer: TissueLayer,
    /// The mesh's edges over the shading.
    pub wireframe: bool,
    /// The feature points that estimation measures.
    pub feature_points: bool,
    /// Each muscle from origin to insertion, coloured by its contraction.
    pub muscle_lines: bool,
    /// The jaw's pivot and axis.
    pub jaw_pivot: bool,
    /// Whether and where the photograph or frame is shown.
    pub reference_layout: ReferenceLayout,
    /// The photograph's opacity, 0 to 1.
    pub photo_opacity: f32,
    /// The opacity of the face drawn over the photograph, 0 to 1.
    pub face_opacity: f32,
    /// The measured points and their errors over the photograph.
    pub point_errors: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            layer: TissueLayer::Epidermis,
            wireframe: false,
            feature_points: false,
            muscle_lines: false,
            jaw_pivot: false,
            reference_layout: ReferenceLayout::Face,
            photo_opacity: 1.0,
            face_opacity: 0.5,
            point_errors: true,
        }
    }
}

/// How a message matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Something done (a file saved).
    Info,
    /// Something refused or failed (a bad file, a failed solve).
    Error,
}

/// A message for the status bar.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    /// How it matters.
    pub severity: Severity,
    /// What it says.
    pub text: String,
}

impl Message {
    /// An information message.
    pub fn info(text: impl Into<String>) -> Self {
        Self { severity: Severity::Info, text: text.into() }
    }

    /// An error message.
    pub fn error(text: impl Into<String>) -> Self {
        Self { severity: Severity::Error, text: text.into() }
    }
}

/// What a file is chosen for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilePurpose {
    /// Reading a muscle vector.
    OpenMuscles,
    /// Writing the muscle vector.
    SaveMuscles,
    /// Writing a PNG of the window.
    SaveScreenshot,
    /// Reading the neutral photograph (PNG or JPEG).
    OpenNeutralPhoto,
    /// Reading the expression photograph.
    OpenExpressionPhoto,
    /// Reading the photographs' landmarks (tracks CSV or OpenFace CSV; its first frame is the
    /// neutral photograph's, its last the expression's).
    OpenPhotoLandmarks,
    /// Reading a sequence: a folder of frames, a tracks or OpenFace CSV, or an `estimate`
    /// result folder.
    OpenSequence,
    /// Writing the face as OBJ.
    ExportObj,
    /// Writing the face as binary glTF.
    ExportGltf,
    /// Writing the timeline as a binary glTF animation.
    ExportAnimation,
    /// Writing the timeline's muscle curves CSV.
    ExportCurves,
}

impl FilePurpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            FilePurpose::OpenMuscles => "Open muscle vector",
            FilePurpose::SaveMuscles => "Save muscle vector",
            FilePurpose::SaveScreenshot => "Save screenshot",
            FilePurpose::OpenNeutralPhoto => "Open neutral photograph",
            FilePurpose::OpenExpressionPhoto => "Open expression photograph",
            FilePurpose::OpenPhotoLandmarks => "Open the photographs' landmarks",
            FilePurpose::OpenSequence => "Open sequence",
            FilePurpose::ExportObj => "Export face as OBJ",
            FilePurpose::ExportGltf => "Export face as glTF",
            FilePurpose::ExportAnimation => "Export animation as glTF",
            FilePurpose::ExportCurves => "Export muscle curves",
        }
    }

    /// Whether the file is read (else written).
    pub fn reads(self) -> bool {
        matches!(
            self,
            FilePurpose::OpenMuscles
                | FilePurpose::OpenNeutralPhoto
                | FilePurpose::OpenExpressionPhoto
                | FilePurpose::OpenPhotoLandmarks
                | FilePurpose::OpenSequence
        )
    }

    /// The file name offered first.
    pub fn default_file_name(self) -> &'static str {
        match self {
            FilePurpose::OpenMuscles | FilePurpose::SaveMuscles => "muscles.json",
            FilePurpose::SaveScreenshot => "screenshot.png",
            FilePurpose::OpenNeutralPhoto => "neutral.png",
            FilePurpose::OpenExpressionPhoto => "expression.png",
            FilePurpose::OpenPhotoLandmarks => "landmarks.csv",
            FilePurpose::OpenSequence => "",
            FilePurpose::ExportObj => "face.obj",
            FilePurpose::ExportGltf => "face.glb",
            FilePurpose::ExportAnimation => "animation.glb",
            FilePurpose::ExportCurves => "muscles.csv",
        }
    }
}

/// A path being typed in, where no native file dialog is at hand.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PathPrompt {
    /// What the path is for.
    pub purpose: FilePurpose,
    /// The path as typed so far.
    pub path: String,
}

/// Work a command asks of the app: files, and estimation, which runs off the UI thread.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AppAction {
    /// Estimate the expression photograph's muscles from the photograph pair.
    EstimatePhotos,
    /// Stop the estimation or export running.
    CancelJob,
    /// Choose a file for `purpose` (a dialog or the path prompt).
    Choose(FilePurpose),
    /// Use the file at `path` for `purpose`.
    Use {
        /// What for.
        purpose: FilePurpose,
        /// The file.
        path: PathBuf,
    },
    /// Estimate the marker sequence on the timeline again, the two picked vertices' markers
    /// exchanged on its neutral frame (after the exchanges made before).
    SwapMarkers,
}

/// A change the panels ask for.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Sets one muscle's contraction (and its twin's with the mirror link on).
    SetContraction {
        /// The muscle.
        muscle: usize,
        /// The contraction, clamped to [0, 1].
        value: f32,
    },
    /// Sets the jaw opening, clamped to [0, 1].
    SetJaw(f32),
    /// A drag begins: what changes until [`Command::EndGesture`] is one undo step.
    BeginGesture,
    /// The drag ends.
    EndGesture,
    /// Replaces the vector with preset `index` of [`EditorState::presets`].
    ApplyPreset(usize),
    /// Every muscle relaxed, the jaw closed.
    Reset,
    /// Back one step.
    Undo,
    /// Forward one step.
    Redo,
    /// Turns the left/right link on or off.
    SetMirrorLink(bool),
    /// Shows only the sliders whose label holds this text (any case).
    SetFilter(String),
    /// The muscle whose slider the pointer is over, highlighted in the view.
    Hover(Option<usize>),
    /// Replaces the vector (as read from a file): one undo step.
    Replace(MuscleVector),
    /// The path prompt's text changed.
    EditPrompt(String),
    /// The path prompt is closed without a file.
    ClosePrompt,
    /// Asks the app for file work.
    App(AppAction),
    /// Shows a message in the status bar.
    ShowMessage(Message),
    /// Clears the message.
    DismissMessage,
    /// Puts a photograph in its place (replacing the one there and its fit).
    SetPhoto(PhotoRole, Box<Reference>, PathBuf),
    /// Shows the neutral or the expression photograph.
    ShowPhoto(PhotoRole),
    /// Uses a landmark file for the photographs (or none).
    SetPhotoLandmarks(Option<PathBuf>),
    /// Drops the pins on the shown photograph where the face at rest would be, to fit the
    /// face by hand.
    PlacePins,
    /// Moves pin `pin` of the shown photograph to `to_px`, and refits its camera.
    MovePin {
        /// The pin.
        pin: usize,
        /// Where to (px).
        to_px: Vec2,
    },
    /// An estimate of the photographs came in: their fits, and the expression's muscles
    /// (one undo step).
    PhotosEstimated {
        /// The neutral photograph's measured points and fit.
        neutral: Box<(std::collections::BTreeMap<u32, Vec2>, Fit)>,
        /// The expression photograph's.
        expression: Box<(std::collections::BTreeMap<u32, Vec2>, Fit)>,
        /// The expression's estimated muscles.
        muscles: MuscleVector,
    },
    /// Opens a sequence on the timeline, at its first frame.
    OpenTimeline(Box<Timeline>),
    /// Closes the timeline.
    CloseTimeline,
    /// Moves the playhead to frame `index` of the timeline.
    SetFrame(usize),
    /// Starts or stops playing.
    SetPlaying(bool),
    /// Sets the timeline's smoothing (frames).
    SetSmoothing(f32),
    /// Gives the playhead's frame back to its curve, dropping its edit (one undo step).
    RevertFrame,
    /// Shows or hides the marker sequence's matching.
    ShowMarkerMatching(bool),
    /// Picks the vertex in `slot` (0 or 1) of the next marker swap, or clears it.
    PickMarkerSwap {
        /// The slot.
        slot: usize,
        /// The vertex (a feature point), or none.
        vertex: Option<u32>,
    },
}

/// What undo returns to: the vector and, on a timeline, the frame it was the vector of and
/// whether that frame was edited.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// The vector.
    pub muscles: MuscleVector,
    /// The timeline frame (an index), if a timeline was open.
    pub frame: Option<usize>,
    /// Whether that frame held an edit.
    pub edited: bool,
}

/// The editor's state; see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct EditorState {
    /// The muscles, in layout order.
    pub muscles_info: Vec<MuscleInfo>,
    /// Each muscle's twin on the other side, for the mirror link.
    pub twins: Vec<Option<usize>>,
    /// The slider groups: left forehead, right forehead, mouth.
    pub groups: Vec<SliderGroup>,
    /// The presets: the expressions, then the mouth shapes.
    pub presets: Vec<PresetEntry>,
    /// The vector being edited.
    pub muscles: MuscleVector,
    /// Undo and redo.
    pub history: History<Pose>,
    /// Whether moving a muscle moves its twin on the other side.
    pub mirror_link: bool,
    /// The slider filter's text.
    pub filter: String,
    /// The muscle whose slider the pointer is over.
    pub hovered: Option<usize>,
    /// What the view draws.
    pub view: ViewOptions,
    /// Where the view looks from.
    pub orbit: Orbit,
    /// The message in the status bar.
    pub message: Option<Message>,
    /// The path being typed, when a file is being chosen without a native dialog.
    pub prompt: Option<PathPrompt>,
    /// The photographs.
    pub photos: PhotoPair,
    /// The sequence on the timeline, if one is open.
    pub timeline: Option<Timeline>,
    /// The skin at rest (cm), where pins start and what they are fitted to.
    pub rest_surface_cm: Vec<[f32; 3]>,
}

impl EditorState {
    /// The state for `muscles` (layout order) and `presets`: every muscle relaxed, the jaw
    /// closed, the mirror link on.
    pub fn new(muscles: Vec<MuscleInfo>, presets: Vec<PresetEntry>) -> Self {
        let names: Vec<String> = muscles.iter().map(|m| m.name.clone()).collect();
        let twins = (0..names.len()).map(|i| twin_by_name(&names, i)).collect();
        let groups = Region::ALL
            .into_iter()
            .map(|region| SliderGroup {
                region,
                title: region_title(region),
                muscles: (0..muscles.len()).filter(|&i| muscles[i].region == region).collect(),
            })
            .filter(|group| !group.muscles.is_empty())
            .collect();
        let neutral = MuscleVector { contractions: vec![0.0; muscles.len()], jaw: 0.0 };
        Self {
            muscles_info: muscles,
            twins,
            groups,
            presets,
            muscles: neutral,
            history: History::default(),
            mirror_link: true,
            filter: String::new(),
            hovered: None,
            view: ViewOptions::default(),
            orbit: Orbit::front(),
            message: None,
            prompt: None,
            photos: PhotoPair::default(),
            timeline: None,
            rest_surface_cm: Vec::new(),
        }
    }

    /// The state for a face's `layout` and `presets`.
    pub fn for_layout(layout: &MuscleLayout, presets: &Presets) -> Self {
        let muscles = layout.muscles.iter().map(|m| MuscleInfo { name: m.name.clone(), region: m.region }).collect();
        let presets = presets
            .presets
            .iter()
            .map(|p| PresetEntry { name: p.name.clone(), group: p.group, muscles: p.muscles.clone() })
            .collect();
        Self::new(muscles, presets)
    }

    /// The photograph or frame the face is compared with: the timeline's frame at the
    /// playhead, else the photograph shown.
    pub fn reference(&self) -> Option<&Reference> {
        match &self.timeline {
            Some(timeline) => Some(&timeline.current_frame().reference),
            None => self.photos.shown_reference(),
        }
    }

    /// What undo would return to now.
    pub fn pose(&self) -> Pose {
        let frame = self.timeline.as_ref().map(|t| t.current);
        let edited = self.timeline.as_ref().is_some_and(|t| t.current_frame().edit.is_some());
        Pose { muscles: self.muscles.clone(), frame, edited }
    }

    /// The pose of timeline frame `frame` as it is now (the playhead's pose without one).
    fn pose_of(&self, frame: Option<usize>) -> Pose {
        match (&self.timeline, frame) {
            (Some(timeline), Some(f)) if f < timeline.frames.len() && f != timeline.current => {
                Pose { muscles: timeline.muscles(f), frame: Some(f), edited: timeline.frames[f].edit.is_some() }
            }
            _ => self.pose(),
        }
    }

    /// The layout's muscle names, in order.
    pub fn names(&self) -> Vec<String> {
        self.muscles_info.iter().map(|m| m.name.clone()).collect()
    }

    /// The index of the muscle called `name`.
    pub fn muscle_index(&self, name: &str) -> Option<usize> {
        self.muscles_info.iter().position(|m| m.name == name)
    }

    /// The index of the preset called `name`.
    pub fn preset_index(&self, name: &str) -> Option<usize> {
        self.presets.iter().position(|p| p.name == name)
    }

    /// Whether `label` passes the filter (an empty filter passes everything).
    pub fn filter_passes(&self, label: &str) -> bool {
        let filter = self.filter.trim().to_lowercase().replace('_', " ");
        filter.is_empty() || label.to_lowercase().contains(&filter)
    }

    /// The muscles of `group` that pass the filter.
    pub fn visible_muscles(&self, group: &SliderGroup) -> Vec<usize> {
        group
            .muscles
            .iter()
            .copied()
            .filter(|&i| self.filter_passes(&muscle_label(&self.muscles_info[i].name)))
            .collect()
    }

    /// The vector as a muscle vector file (see [`muscle_file`]).
    pub fn muscle_file_text(&self) -> String {
        muscle_file::to_json_string(&self.names(), &self.muscles)
    }

    /// Reads a muscle vector file's text for this layout.
    pub fn read_muscle_file(&self, text: &str) -> Result<MuscleVector, MuscleFileError> {
        muscle_file::from_json_str(&self.names(), text)
    }

    /// Carries out `command`; file work comes back for the app to do.
    pub fn apply(&mut self, command: Command) -> Option<AppAction> {
        match command {
            Command::SetContraction { muscle, value } => {
                if muscle < self.muscles.contractions.len() {
                    let value = clamp_unit(value);
                    let twin = if self.mirror_link { self.twins[muscle] } else { None };
                    self.edit(|v| {
                        v.contractions[muscle] = value;
                        if let Some(twin) = twin {
                            v.contractions[twin] = value;
                        }
                    });
                }
            }
            Command::SetJaw(opening) => {
                let opening = clamp_unit(opening);
                self.edit(|v| v.jaw = opening);
            }
            Command::BeginGesture => {
                let pose = self.pose();
                self.history.begin_gesture(&pose);
            }
            Command::EndGesture => self.end_gesture(),
            Command::ApplyPreset(index) => {
                if let Some(preset) = self.presets.get(index) {
                    let muscles = preset.muscles.clone();
                    self.replace(muscles);
                }
            }
            Command::Reset => {
                let neutral = MuscleVector { contractions: vec![0.0; self.muscles.contractions.len()], jaw: 0.0 };
                self.replace(neutral);
            }
            // What becomes redoable (undoable) is the step's frame as it is now, which need not
            // be the frame at the playhead.
            Command::Undo => {
                self.end_gesture();
                let now = self.pose_of(self.history.next_undo().and_then(|p| p.frame));
                if let Some(previous) = self.history.undo(&now) {
                    self.restore(previous);
                }
            }
            Command::Redo => {
                self.end_gesture();
                let now = self.pose_of(self.history.next_redo().and_then(|p| p.frame));
                if let Some(next) = self.history.redo(&now) {
                    self.restore(next);
                }
            }
            Command::SetMirrorLink(on) => self.mirror_link = on,
            Command::SetFilter(text) => self.filter = text,
            Command::Hover(muscle) => self.hovered = muscle,
            Command::Replace(muscles) => {
                if muscles.contractions.len() == self.muscles.contractions.len() {
                    self.replace(muscles);
                }
            }
            Command::EditPrompt(text) => {
                if let Some(prompt) = &mut self.prompt {
                    prompt.path = text;
                }
            }
            Command::ClosePrompt => self.prompt = None,
            Command::App(action) => return Some(action),
            Command::ShowMessage(message) => self.message = Some(message),
            Command::DismissMessage => self.message = None,
            Command::SetPhoto(role, reference, path) => {
                self.photos.set(role, photo::Photo { path, reference: *reference });
                self.photos.shown = role;
            }
            Command::ShowPhoto(role) => self.photos.shown = role,
            Command::SetPhotoLandmarks(path) => self.photos.landmarks = path,
            Command::PlacePins => {
                let rest = self.rest_surface_cm.clone();
                if let Some(photo) = self.photos.shown_mut() {
                    photo.reference.fit = photo::pinned_fit(&photo.reference, &rest);
                }
            }
            Command::MovePin { pin, to_px } => {
                let rest = self.rest_surface_cm.clone();
                if let Some(photo) = self.photos.shown_mut()
                    && let Fit::Pins { pins, projection } = &mut photo.reference.fit
                    && let Some(p) = pins.get_mut(pin)
                    && to_px.is_finite()
                {
                    p.at_px = to_px;
                    *projection = reference::fit_pins(pins, &rest);
                }
            }
            Command::PhotosEstimated { neutral, expression, muscles } => {
                for (role, fitted) in [(PhotoRole::Neutral, *neutral), (PhotoRole::Expression, *expression)] {
                    if let Some(photo) = self.photos.get_mut(role) {
                        (photo.reference.measured_px, photo.reference.fit) = fitted;
                    }
                }
                self.photos.shown = PhotoRole::Expression;
                if muscles.contractions.len() == self.muscles.contractions.len() {
                    self.replace(muscles);
                }
                if self.view.reference_layout == ReferenceLayout::Face {
                    self.view.reference_layout = ReferenceLayout::SideBySide;
                }
            }
            Command::OpenTimeline(timeline) => {
                self.history.end_gesture(&self.pose());
                // Undo steps of another sequence or of the photographs would land on the
                // wrong frames.
                self.history = History::default();
                self.timeline = Some(*timeline);
                self.show_frame();
                if self.view.reference_layout == ReferenceLayout::Face {
                    self.view.reference_layout = ReferenceLayout::SideBySide;
                }
            }
            Command::CloseTimeline => {
                self.history.end_gesture(&self.pose());
                self.history = History::default();
                self.timeline = None;
            }
            Command::SetFrame(index) => {
                self.end_gesture();
                if let Some(timeline) = &mut self.timeline {
                    timeline.current = index.min(timeline.frames.len() - 1);
                }
                self.show_frame();
            }
            Command::SetPlaying(on) => {
                if let Some(timeline) = &mut self.timeline {
                    timeline.playing = on;
                }
            }
            Command::SetSmoothing(frames) => {
                if let Some(timeline) = &mut self.timeline {
                    timeline.set_smoothing(frames);
                }
                self.show_frame();
            }
            Command::RevertFrame => {
                self.end_gesture();
                let before = self.pose();
                if let Some(timeline) = &mut self.timeline
                    && timeline.frames[timeline.current].edit.take().is_some()
                {
                    self.history.record(before);
                    self.show_frame();
                }
            }
            Command::ShowMarkerMatching(shown) => {
                if let Some(markers) = self.timeline.as_mut().and_then(|t| t.markers.as_mut()) {
                    markers.shown = shown;
                }
            }
            Command::PickMarkerSwap { slot, vertex } => {
                if let Some(markers) = self.timeline.as_mut().and_then(|t| t.markers.as_mut())
                    && slot < 2
                {
                    markers.picked[slot] = vertex;
                }
            }
        }
        None
    }

    /// Ends the open gesture, if any.
    fn end_gesture(&mut self) {
        let pose = self.pose();
        self.history.end_gesture(&pose);
    }

    /// Shows the timeline's frame at the playhead: its vector becomes the edited one.
    fn show_frame(&mut self) {
        if let Some(timeline) = &self.timeline {
            self.muscles = timeline.current_muscles();
        }
    }

    /// Returns to `pose`: on its frame, with its edit or without.
    fn restore(&mut self, pose: Pose) {
        if let (Some(timeline), Some(frame)) = (&mut self.timeline, pose.frame)
            && frame < timeline.frames.len()
        {
            timeline.current = frame;
            timeline.frames[frame].edit = pose.edited.then(|| pose.muscles.clone());
            self.muscles = timeline.current_muscles();
        } else {
            self.muscles = pose.muscles;
        }
    }

    /// Replaces the whole vector as one step (the gesture, if one is open, is ended first).
    fn replace(&mut self, muscles: MuscleVector) {
        self.end_gesture();
        let muscles = MuscleVector {
            contractions: muscles.contractions.into_iter().map(clamp_unit).collect(),
            jaw: clamp_unit(muscles.jaw),
        };
        self.edit(|v| *v = muscles);
    }

    /// Changes the vector through `change`, recording the step if it changed anything; on a
    /// timeline the changed vector is the playhead frame's edit.
    fn edit(&mut self, change: impl FnOnce(&mut MuscleVector)) {
        let before = self.pose();
        change(&mut self.muscles);
        if self.muscles != before.muscles {
            if let Some(timeline) = &mut self.timeline {
                timeline.frames[timeline.current].edit = Some(self.muscles.clone());
            }
            self.history.record(before);
        }
    }
}

/// `value` clamped to [0, 1]; NaN becomes 0.
fn clamp_unit(value: f32) -> f32 {
    if value.is_nan() { 0.0 } else { value.clamp(0.0, 1.0) }
}
