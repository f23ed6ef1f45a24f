//! The estimation panel: the photograph pair and its landmarks, the Estimate button, fitting
//! by hand with pins, the per-point errors, and opening a sequence.

use crate::state::photo::PhotoRole;
use crate::state::reference::{Fit, summarise};
use crate::state::{AppAction, Command, EditorState, FilePurpose};

/// Points listed in the error table, worst first.
pub const LISTED_POINTS: usize = 12;

/// Draws the panel. `busy` says a job is running (nothing new starts); `skin_cm` is the
/// skin on screen, for the errors.
pub fn photo_ui(ui: &mut egui::Ui, state: &EditorState, busy: bool, skin_cm: &[[f32; 3]], commands: &mut Vec<Command>) {
    let choose = |purpose| Command::App(AppAction::Choose(purpose));
    ui.heading("Photographs");
    egui::Grid::new("photos").num_columns(3).show(ui, |ui| {
        for (role, purpose) in [
            (PhotoRole::Neutral, FilePurpose::OpenNeutralPhoto),
            (PhotoRole::Expression, FilePurpose::OpenExpressionPhoto),
        ] {
            let photo = state.photos.get(role);
            let shown = state.timeline.is_none() && photo.is_some() && state.photos.shown_photo() == photo;
            if ui.add_enabled(photo.is_some(), egui::RadioButton::new(shown, role.label())).clicked() {
                commands.push(Command::ShowPhoto(role));
            }
            match photo {
                Some(p) => {
                    let image = p.reference.image.as_ref();
                    let size = image.map_or(String::new(), |i| format!(" ({}×{})", i.width(), i.height()));
                    ui.label(format!("{}{size}", file_name(&p.path))).on_hover_text(p.path.display().to_string());
                }
                None => {
                    ui.weak("none");
                }
            }
            if ui.add_enabled(!busy, egui::Button::new("Open…")).clicked() {
                commands.push(choose(purpose));
            }
            ui.end_row();
        }
        ui.label("Landmarks");
        match &state.photos.landmarks {
            Some(path) => {
                ui.label(file_name(path)).on_hover_text(path.display().to_string());
            }
            None => {
                ui.weak("markers in the photographs").on_hover_text(
                    "Without a landmark file, the points are the coloured markers found in the photographs",
                );
            }
        }
        ui.horizontal(|ui| {
            if ui.add_enabled(!busy, egui::Button::new("Open…")).clicked() {
                commands.push(choose(FilePurpose::OpenPhotoLandmarks));
            }
            if state.photos.landmarks.is_some() && ui.small_button("Clear").on_hover_text("Use the markers").clicked() {
                commands.push(Command::SetPhotoLandmarks(None));
            }
        });
        ui.end_row();
    });
    ui.horizontal(|ui| {
        let why = state.photos.not_ready();
        let estimate = ui
            .add_enabled(why.is_none() && !busy, egui::Button::new("Estimate"))
            .on_hover_text("Estimate the expression photograph's muscles and set the sliders")
            .on_disabled_hover_text(why.unwrap_or("an estimation is running"));
        if estimate.clicked() {
            commands.push(Command::App(AppAction::EstimatePhotos));
        }
        let can_pin = state.timeline.is_none() && state.photos.shown_photo().is_some();
        let pins = ui
            .add_enabled(can_pin, egui::Button::new("Place pins"))
            .on_hover_text("Fit the face to the photograph shown by hand: drag the pins onto the eye corners, nose tip, mouth corners and chin");
        if pins.clicked() {
            commands.push(Command::PlacePins);
        }
    });

    if let Some(reference) = state.reference() {
        ui.separator();
        ui.strong(format!("Point errors: {}", reference.label));
        let errors = reference.point_errors(skin_cm);
        match summarise(&errors) {
            Some(s) => {
                ui.label(format!(
                    "{} points: mean {:.2} px, median {:.2} px, largest {:.2} px",
                    s.points, s.mean_px, s.median_px, s.max_px
                ));
                if matches!(reference.fit, Fit::Recorded(_)) {
                    ui.weak(
                        "The regenerated points are as the result folder recorded them; they do not follow an edit.",
                    );
                }
                egui::Grid::new("errors").striped(true).num_columns(2).show(ui, |ui| {
                    ui.strong("vertex");
                    ui.strong("error (px)");
                    ui.end_row();
                    for e in errors.iter().take(LISTED_POINTS) {
                        ui.label(e.vertex.to_string());
                        ui.label(format!("{:.2}", e.error_px));
                        ui.end_row();
                    }
                });
            }
            None => {
                ui.weak(match reference.fit {
                    Fit::Pins { .. } => "Fitted by hand: no measured points to compare.",
                    _ => "No measured points yet: press Estimate.",
                });
            }
        }
    }

    ui.separator();
    ui.heading("Sequence");
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!busy, egui::Button::new("Open a sequence…"))
            .on_hover_text(
                "A folder of frames or a video (MP4, MOV, …) with markers, or without them and with the neutral frame's landmarks beside them (neutral.csv in the folder, NAME.neutral.csv beside the video NAME.mp4), a tracks or OpenFace CSV, or a result folder that estimate wrote",
            )
            .clicked()
        {
            commands.push(choose(FilePurpose::OpenSequence));
        }
        if state.timeline.is_some() && ui.button("Close").clicked() {
            commands.push(Command::CloseTimeline);
        }
    });
}

fn file_name(path: &std::path::Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}
