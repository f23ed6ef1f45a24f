//! The path prompt: where no native file dialog is at hand, a small window asks for the
//! file's path.

use crate::state::{AppAction, Command, PathPrompt};
use std::path::PathBuf;

/// The prompt's confirm button for `prompt`.
pub fn confirm_label(prompt: &PathPrompt) -> &'static str {
    if prompt.purpose.reads() { "Open" } else { "Save" }
}

/// Draws the prompt window, if a path is being asked for.
pub fn file_ui(ctx: &egui::Context, prompt: Option<&PathPrompt>, commands: &mut Vec<Command>) {
    let Some(prompt) = prompt else { return };
    let mut open = true;
    egui::Window::new(prompt.purpose.title())
        .collapsible(false)
        .resizable(false)
        .open(&mut open)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .show(ctx, |ui| {
            let label = ui.label("Path of the file:");
            let mut path = prompt.path.clone();
            let edit = ui.add(egui::TextEdit::singleline(&mut path).desired_width(420.0)).labelled_by(label.id);
            if edit.changed() {
                commands.push(Command::EditPrompt(path.clone()));
            }
            let entered = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.horizontal(|ui| {
                let confirm = ui.add_enabled(!path.trim().is_empty(), egui::Button::new(confirm_label(prompt)));
                if (confirm.clicked() || entered) && !path.trim().is_empty() {
                    commands.push(Command::ClosePrompt);
                    commands.push(Command::App(AppAction::Use {
                        purpose: prompt.purpose,
                        path: PathBuf::from(path.trim()),
                    }));
                }
                if ui.button("Cancel").clicked() {
                    commands.push(Command::ClosePrompt);
                }
            });
        });
    if !open {
        commands.push(Command::ClosePrompt);
    }
}
