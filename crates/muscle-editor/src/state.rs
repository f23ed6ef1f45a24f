//! The editor's state as plain data, without a single egui type: the muscle vector being
//! edited, the slider groups and mirror twins, undo and redo, the presets, the filter and
//! hovered muscle, the view options and orbit, the message shown and the path being asked
//! for.
//!
//! The panels read the state and send [`Command`]s; [`EditorState::apply`] carries them
//! out, so every change of the muscle vector goes through one place (and undo sees it). What
//! only changes how the face is looked at ([`ViewOptions`], [`Orbit`]) the view panel sets
//! directly. Files are the app's business: a command that needs one comes back from
//! [`EditorState::apply`] as a [`FileAction`].
//!
//! The edited vector is one pose; a sequence of them (a timeline) and a photograph behind
//! the face are meant to sit beside it here as more plain fields.

pub mod frame_clock;
pub mod history;
pub mod muscle_file;
pub mod orbit;

use face::{MuscleLayout, MuscleVector, PresetGroup, Presets, Region};
use history::History;
use muscle_file::MuscleFileError;
use orbit::Orbit;
use std::path::PathBuf;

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            layer: TissueLayer::Epidermis,
            wireframe: false,
            feature_points: false,
            muscle_lines: false,
            jaw_pivot: false,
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
}

impl FilePurpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            FilePurpose::OpenMuscles => "Open muscle vector",
            FilePurpose::SaveMuscles => "Save muscle vector",
            FilePurpose::SaveScreenshot => "Save screenshot",
        }
    }

    /// The file name offered first.
    pub fn default_file_name(self) -> &'static str {
        match self {
            FilePurpose::OpenMuscles | FilePurpose::SaveMuscles => "muscles.json",
            FilePurpose::SaveScreenshot => "screenshot.png",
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

/// File work a command asks of the app.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileAction {
    /// Choose a file for `purpose` (a dialog or the path prompt).
    Choose(FilePurpose),
    /// Use the file at `path` for `purpose`.
    Use {
        /// What for.
        purpose: FilePurpose,
        /// The file.
        path: PathBuf,
    },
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
    File(FileAction),
    /// Shows a message in the status bar.
    ShowMessage(Message),
    /// Clears the message.
    DismissMessage,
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
    pub history: History,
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
    pub fn apply(&mut self, command: Command) -> Option<FileAction> {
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
            Command::BeginGesture => self.history.begin_gesture(&self.muscles),
            Command::EndGesture => self.history.end_gesture(&self.muscles),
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
            Command::Undo => {
                if let Some(previous) = self.history.undo(&self.muscles) {
                    self.muscles = previous;
                }
            }
            Command::Redo => {
                if let Some(next) = self.history.redo(&self.muscles) {
                    self.muscles = next;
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
            Command::File(action) => return Some(action),
            Command::ShowMessage(message) => self.message = Some(message),
            Command::DismissMessage => self.message = None,
        }
        None
    }

    /// Replaces the whole vector as one step (the gesture, if one is open, is ended first).
    fn replace(&mut self, muscles: MuscleVector) {
        self.history.end_gesture(&self.muscles);
        let muscles = MuscleVector {
            contractions: muscles.contractions.into_iter().map(clamp_unit).collect(),
            jaw: clamp_unit(muscles.jaw),
        };
        self.edit(|v| *v = muscles);
    }

    /// Changes the vector through `change`, recording the step if it changed anything.
    fn edit(&mut self, change: impl FnOnce(&mut MuscleVector)) {
        let before = self.muscles.clone();
        change(&mut self.muscles);
        if self.muscles != before {
            self.history.record(before);
        }
    }
}

/// `value` clamped to [0, 1]; NaN becomes 0.
fn clamp_unit(value: f32) -> f32 {
    if value.is_nan() { 0.0 } else { value.clamp(0.0, 1.0) }
}
