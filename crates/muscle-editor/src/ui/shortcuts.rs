//! The keyboard shortcuts: Ctrl+Z undo, Ctrl+Shift+Z or Ctrl+Y redo, Ctrl+O open,
//! Ctrl+S save, Ctrl+Q quit (Cmd on macOS), Space to play or pause the timeline. They are left to a text field that has the
//! keyboard (the filter box has its own undo).

use crate::state::{AppAction, Command, FilePurpose};
use egui::{Key, KeyboardShortcut, Modifiers};

/// Undo.
pub const UNDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
/// Redo.
pub const REDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);
/// Redo, the other way.
pub const REDO_Y: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
/// Open a muscle vector.
pub const OPEN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
/// Save the muscle vector.
pub const SAVE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
/// Play or pause the timeline.
pub const PLAY: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::Space);
/// Quit.
pub const QUIT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Q);

/// Takes this frame's shortcuts out of the input and turns them into commands; `playing` is
/// whether the timeline plays, `None` without a timeline.
pub fn shortcut_commands(ctx: &egui::Context, playing: Option<bool>, commands: &mut Vec<Command>) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    ctx.input_mut(|input| {
        // Matching ignores extra Shift, so Ctrl+Shift+Z is taken before Ctrl+Z.
        if input.consume_shortcut(&REDO) || input.consume_shortcut(&REDO_Y) {
            commands.push(Command::Redo);
        }
        if input.consume_shortcut(&UNDO) {
            commands.push(Command::Undo);
        }
        if input.consume_shortcut(&OPEN) {
            commands.push(Command::App(AppAction::Choose(FilePurpose::OpenMuscles)));
        }
        if input.consume_shortcut(&SAVE) {
            commands.push(Command::App(AppAction::Choose(FilePurpose::SaveMuscles)));
        }
        if let Some(playing) = playing
            && input.consume_shortcut(&PLAY)
        {
            commands.push(Command::SetPlaying(!playing));
        }
    });
    if ctx.input_mut(|input| input.consume_shortcut(&QUIT)) {
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}
