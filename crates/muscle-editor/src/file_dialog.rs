//! Choosing a file: the desktop's own dialog where there is one, else a path typed into the
//! editor's own prompt.
//!
//! [`SystemDialog`] runs the desktop's file chooser as a program (`zenity`, which GNOME and
//! most Linux desktops have, or KDE's `kdialog`), so the editor links no toolkit; where
//! neither is installed it answers [`DialogOutcome::Unavailable`] and the editor opens its
//! path prompt ([`TypedPath`] always does). A test's scripted dialog implements
//! [`FileDialog`] too.

use crate::state::FilePurpose;
use std::path::{Path, PathBuf};

/// What choosing a file came to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DialogOutcome {
    /// This file.
    Picked(PathBuf),
    /// The user closed the dialog.
    Cancelled,
    /// There is no dialog here: ask for a typed path.
    Unavailable,
}

/// Something that lets the user choose a file.
pub trait FileDialog {
    /// Asks for a file for `purpose`, starting in or at `suggested`.
    fn choose(&mut self, purpose: FilePurpose, suggested: &std::path::Path) -> DialogOutcome;
}

/// No native dialog: every file is a typed path.
#[derive(Clone, Copy, Debug, Default)]
pub struct TypedPath;

impl FileDialog for TypedPath {
    fn choose(&mut self, _purpose: FilePurpose, _suggested: &std::path::Path) -> DialogOutcome {
        DialogOutcome::Unavailable
    }
}

/// The desktop's file chooser, run as a program; see the module documentation.
#[derive(Clone, Copy, Debug, Default)]
pub struct SystemDialog;

/// A file chooser program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chooser {
    /// GNOME's (and most desktops') `zenity`.
    Zenity,
    /// KDE's `kdialog`.
    Kdialog,
}

impl Chooser {
    /// The program's name.
    pub fn program(self) -> &'static str {
        match self {
            Chooser::Zenity => "zenity",
            Chooser::Kdialog => "kdialog",
        }
    }

    /// The arguments that ask for a file for `purpose`, starting at `suggested`. A sequence
    /// may be a folder of frames: pick one of its frames (see [`sequence_path`]).
    pub fn arguments(self, purpose: FilePurpose, suggested: &Path) -> Vec<String> {
        let start = suggested.display().to_string();
        let filter = file_filter(purpose);
        match self {
            Chooser::Zenity => {
                let mut args = vec!["--file-selection".to_string(), format!("--title={}", purpose.title())];
                args.push(format!("--filename={start}"));
                if !purpose.reads() {
                    args.extend(["--save".to_string(), "--confirm-overwrite".to_string()]);
                }
                if let Some((name, patterns)) = filter {
                    args.push(format!("--file-filter={name} | {}", patterns.join(" ")));
                }
                args
            }
            Chooser::Kdialog => {
                let verb = if purpose.reads() { "--getopenfilename" } else { "--getsavefilename" };
                let mut args = vec![verb.to_string(), start];
                if let Some((name, patterns)) = filter {
                    args.push(format!("{name} ({})", patterns.join(" ")));
                }
                args.extend(["--title".to_string(), purpose.title().to_string()]);
                args
            }
        }
    }
}

/// The kinds of file offered for `purpose`: a name and its patterns.
pub fn file_filter(purpose: FilePurpose) -> Option<(&'static str, &'static [&'static str])> {
    match purpose {
        FilePurpose::OpenMuscles | FilePurpose::SaveMuscles => Some(("Muscle vectors", &["*.json"])),
        FilePurpose::SaveScreenshot => Some(("PNG images", &["*.png"])),
        FilePurpose::OpenNeutralPhoto | FilePurpose::OpenExpressionPhoto => {
            Some(("Photographs", &["*.png", "*.jpg", "*.jpeg", "*.PNG", "*.JPG", "*.JPEG"]))
        }
        FilePurpose::OpenPhotoLandmarks | FilePurpose::ExportCurves => Some(("CSV files", &["*.csv"])),
        FilePurpose::ExportObj => Some(("OBJ meshes", &["*.obj"])),
        FilePurpose::ExportGltf | FilePurpose::ExportAnimation => Some(("Binary glTF", &["*.glb"])),
        FilePurpose::OpenSequence => None,
    }
}

/// What a path picked as a sequence stands for: a frame image stands for its folder of
/// frames (a file chooser picks files, and a sequence of frames is a folder); anything else
/// for itself.
pub fn sequence_path(picked: PathBuf) -> PathBuf {
    let is_frame = picked.is_file()
        && picked
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"));
    match picked.parent() {
        Some(folder) if is_frame => folder.to_path_buf(),
        _ => picked,
    }
}

impl FileDialog for SystemDialog {
    fn choose(&mut self, purpose: FilePurpose, suggested: &Path) -> DialogOutcome {
        for chooser in [Chooser::Zenity, Chooser::Kdialog] {
            let output =
                std::process::Command::new(chooser.program()).args(chooser.arguments(purpose, suggested)).output();
            let Ok(output) = output else { continue };
            // Both exit with 1 when the user cancels.
            if !output.status.success() {
                return if output.status.code() == Some(1) {
                    DialogOutcome::Cancelled
                } else {
                    DialogOutcome::Unavailable
                };
            }
            let text = String::from_utf8_lossy(&output.stdout);
            let path = text.trim_end_matches(['\n', '\r']);
            if path.is_empty() {
                return DialogOutcome::Cancelled;
            }
            let path = PathBuf::from(path);
            return DialogOutcome::Picked(if purpose == FilePurpose::OpenSequence {
                sequence_path(path)
            } else {
                path
            });
        }
        DialogOutcome::Unavailable
    }
}
