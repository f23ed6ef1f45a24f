//! The photograph pair: a neutral photograph and an expression photograph of one person, the
//! landmark file that may come with them, and which of the two is shown.
//!
//! Estimation needs both: it fits the face to the neutral photograph and reads the
//! expression from how the points moved between the two. The points come from coloured
//! markers in the photographs, or from the landmark file when one is given. Without either,
//! the face can still be fitted to a photograph by hand with pins (see [`pinned_fit`]) and
//! the sliders set by eye, as the paper's authors did.

use super::reference::{Fit, Reference, default_pins, fit_pins};
use std::path::PathBuf;

/// Which photograph of the pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PhotoRole {
    /// The face at rest.
    Neutral,
    /// The expression to estimate.
    #[default]
    Expression,
}

impl PhotoRole {
    /// Its name in the panel.
    pub fn label(self) -> &'static str {
        match self {
            PhotoRole::Neutral => "Neutral",
            PhotoRole::Expression => "Expression",
        }
    }
}

/// A photograph read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Photo {
    /// The file.
    pub path: PathBuf,
    /// The photograph, its points and fit.
    pub reference: Reference,
}

/// The pair; see the module documentation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhotoPair {
    /// The neutral photograph.
    pub neutral: Option<Photo>,
    /// The expression photograph.
    pub expression: Option<Photo>,
    /// Their landmarks, when they come from a file rather than markers.
    pub landmarks: Option<PathBuf>,
    /// The one shown.
    pub shown: PhotoRole,
}

impl PhotoPair {
    /// The photograph in `role`.
    pub fn get(&self, role: PhotoRole) -> Option<&Photo> {
        match role {
            PhotoRole::Neutral => self.neutral.as_ref(),
            PhotoRole::Expression => self.expression.as_ref(),
        }
    }

    /// The photograph in `role`, to change.
    pub fn get_mut(&mut self, role: PhotoRole) -> Option<&mut Photo> {
        match role {
            PhotoRole::Neutral => self.neutral.as_mut(),
            PhotoRole::Expression => self.expression.as_mut(),
        }
    }

    /// Puts `photo` in `role`. A new photograph invalidates the other's estimate too (the
    /// two were estimated together), so both go back to unfitted.
    pub fn set(&mut self, role: PhotoRole, photo: Photo) {
        for other in [&mut self.neutral, &mut self.expression].into_iter().flatten() {
            if matches!(other.reference.fit, Fit::Estimated(_)) {
                other.reference.fit = Fit::None;
                other.reference.measured_px.clear();
            }
        }
        match role {
            PhotoRole::Neutral => self.neutral = Some(photo),
            PhotoRole::Expression => self.expression = Some(photo),
        }
    }

    /// The photograph shown: the one chosen, else the other if only it is open.
    pub fn shown_photo(&self) -> Option<&Photo> {
        self.get(self.shown).or(self.neutral.as_ref()).or(self.expression.as_ref())
    }

    /// The shown photograph's reference.
    pub fn shown_reference(&self) -> Option<&Reference> {
        self.shown_photo().map(|p| &p.reference)
    }

    /// The photograph shown, to change.
    pub fn shown_mut(&mut self) -> Option<&mut Photo> {
        let role = if self.get(self.shown).is_some() {
            self.shown
        } else if self.neutral.is_some() {
            PhotoRole::Neutral
        } else {
            PhotoRole::Expression
        };
        self.get_mut(role)
    }

    /// Why the pair cannot be estimated yet, or `None` when it can.
    pub fn not_ready(&self) -> Option<&'static str> {
        match (&self.neutral, &self.expression) {
            (None, None) => Some("open a neutral and an expression photograph first"),
            (None, Some(_)) => Some("open the neutral photograph first"),
            (Some(_), None) => Some("open the expression photograph first"),
            (Some(_), Some(_)) => None,
        }
    }
}

/// Pins on `reference` where the face at rest (`rest_cm`) would be, and the camera they
/// give: a start for fitting by hand.
pub fn pinned_fit(reference: &Reference, rest_cm: &[[f32; 3]]) -> Fit {
    let [low, high] = reference.extent_px;
    let mut pins = default_pins(rest_cm, high - low);
    for pin in &mut pins {
        pin.at_px += low;
    }
    let projection = fit_pins(&pins, rest_cm);
    Fit::Pins { pins, projection }
}
