//! Choosing a file: a native dialog where one is plugged in, else a path typed into the
//! editor's own prompt.
//!
//! The editor ships without a native dialog (the crates that offer one need GTK or a desktop
//! portal on Linux); [`TypedPath`] says so and the editor opens its path prompt instead. A
//! native dialog, or a test's scripted one, implements [`FileDialog`].

use crate::state::FilePurpose;
use std::path::PathBuf;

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
