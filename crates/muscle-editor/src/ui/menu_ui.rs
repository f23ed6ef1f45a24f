//! The menu bar: File (open and save a muscle vector, open photographs, landmarks and a
//! sequence, export the face, the animation and the curves, save a screenshot, quit), Edit (undo,
//! redo, reset), Presets (the expressions and the mouth shapes) and View (front and side,
//! the layer, the overlays).

use crate::state::{AppAction, Command, EditorState, FilePurpose, TissueLayer, ViewOptions, orbit::Orbit};
use crate::ui::shortcuts;
use face::PresetGroup;

/// Draws the menu bar. View options are set in place; everything else becomes commands.
pub fn menu_ui(
    ui: &mut egui::Ui,
    state: &EditorState,
    view: &mut ViewOptions,
    orbit: &mut Orbit,
    commands: &mut Vec<Command>,
) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            let file = |purpose| Command::App(AppAction::Choose(purpose));
            if shortcut_button(ui, "Open muscle vector…", &shortcuts::OPEN).clicked() {
                commands.push(file(FilePurpose::OpenMuscles));
            }
            if shortcut_button(ui, "Save muscle vector…", &shortcuts::SAVE).clicked() {
                commands.push(file(FilePurpose::SaveMuscles));
            }
            ui.separator();
            for purpose in [
                FilePurpose::OpenNeutralPhoto,
                FilePurpose::OpenExpressionPhoto,
                FilePurpose::OpenPhotoLandmarks,
                FilePurpose::OpenSequence,
            ] {
                if ui.button(format!("{}…", purpose.title())).clicked() {
                    commands.push(file(purpose));
                }
            }
            ui.separator();
            for purpose in [FilePurpose::ExportObj, FilePurpose::ExportGltf] {
                if ui.button(format!("{}…", purpose.title())).clicked() {
                    commands.push(file(purpose));
                }
            }
            let timeline = state.timeline.is_some();
            for purpose in [FilePurpose::ExportAnimation, FilePurpose::ExportCurves] {
                let button = ui.add_enabled(timeline, egui::Button::new(format!("{}…", purpose.title())));
                if button.on_disabled_hover_text("Open a sequence first").clicked() {
                    commands.push(file(purpose));
                }
            }
            if ui.button("Save screenshot…").clicked() {
                commands.push(file(FilePurpose::SaveScreenshot));
            }
            ui.separator();
            if shortcut_button(ui, "Quit", &shortcuts::QUIT).clicked() {
                ui.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        });
        ui.menu_button("Edit", |ui| {
            let undo = ui.add_enabled(state.history.undo_len() > 0, shortcut(ui, "Undo", &shortcuts::UNDO));
            if undo.clicked() {
                commands.push(Command::Undo);
            }
            let redo = ui.add_enabled(state.history.redo_len() > 0, shortcut(ui, "Redo", &shortcuts::REDO));
            if redo.clicked() {
                commands.push(Command::Redo);
            }
            ui.separator();
            if ui.button("Reset to neutral").clicked() {
                commands.push(Command::Reset);
            }
        });
        ui.menu_button("Presets", |ui| {
            for (heading, group) in [("Expressions", PresetGroup::Expression), ("Mouth shapes", PresetGroup::Speech)] {
                ui.label(egui::RichText::new(heading).strong());
                for (index, preset) in state.presets.iter().enumerate().filter(|(_, p)| p.group == group) {
                    if ui.button(preset_label(&preset.name, group)).clicked() {
                        commands.push(Command::ApplyPreset(index));
                    }
                }
                ui.separator();
            }
            ui.menu_button("Action units (FACS)", |ui| {
                let group = PresetGroup::ActionUnit;
                for (index, preset) in state.presets.iter().enumerate().filter(|(_, p)| p.group == group) {
                    if ui.button(preset_label(&preset.name, group)).clicked() {
                        commands.push(Command::ApplyPreset(index));
                    }
                }
            });
            ui.separator();
            if ui.button("Neutral").clicked() {
                commands.push(Command::Reset);
            }
        });
        ui.menu_button("View", |ui| {
            if ui.button("Front").clicked() {
                *orbit = Orbit::front();
            }
            if ui.button("Side").clicked() {
                *orbit = Orbit::side();
            }
            ui.separator();
            for layer in TissueLayer::ALL {
                ui.radio_value(&mut view.layer, layer, layer.label());
            }
            ui.separator();
            ui.checkbox(&mut view.wireframe, "Wireframe");
            ui.checkbox(&mut view.feature_points, "Feature points");
            ui.checkbox(&mut view.muscle_lines, "Muscle lines");
            ui.checkbox(&mut view.jaw_pivot, "Jaw pivot");
        });
    });
}

/// A preset's menu entry: the expression's name, the mouth shape's with its group, or the
/// action unit's code with its FACS name.
pub fn preset_label(name: &str, group: PresetGroup) -> String {
    match group {
        PresetGroup::Expression => {
            let mut chars = name.chars();
            chars.next().map(|c| c.to_uppercase().chain(chars).collect()).unwrap_or_default()
        }
        PresetGroup::Speech => format!("Mouth shape \"{name}\""),
        PresetGroup::ActionUnit => match muscle_face::aus::facs_name(name) {
            Some(facs) => format!("{name} {facs}"),
            None => name.to_string(),
        },
    }
}

fn shortcut<'a>(ui: &egui::Ui, text: &'a str, keys: &egui::KeyboardShortcut) -> egui::Button<'a> {
    egui::Button::new(text).shortcut_text(ui.ctx().format_shortcut(keys))
}

fn shortcut_button(ui: &mut egui::Ui, text: &str, keys: &egui::KeyboardShortcut) -> egui::Response {
    let button = shortcut(ui, text, keys);
    ui.add(button)
}
