//! The left panel: the filter box, the left/right link, and a slider for every muscle, in
//! one collapsible group per region, and the jaw's. Each slider shows its value.
//!
//! A drag is one undo step: the slider sends [`Command::BeginGesture`] when the drag starts
//! and [`Command::EndGesture`] when it stops, and the changes in between are recorded once.

use crate::state::{Command, EditorState, muscle_label};

/// The jaw slider's label.
pub const JAW_LABEL: &str = "jaw opening";
/// The link checkbox's label.
pub const MIRROR_LABEL: &str = "Link left and right";
/// The filter box's hint.
pub const FILTER_HINT: &str = "Filter muscles";

/// Draws the panel's contents.
pub fn sliders_ui(ui: &mut egui::Ui, state: &EditorState, commands: &mut Vec<Command>) {
    ui.horizontal(|ui| {
        let mut filter = state.filter.clone();
        let response = ui.add(egui::TextEdit::singleline(&mut filter).hint_text(FILTER_HINT).desired_width(170.0));
        if response.changed() {
            commands.push(Command::SetFilter(filter));
        }
        if !state.filter.is_empty() && ui.small_button("Clear").clicked() {
            commands.push(Command::SetFilter(String::new()));
        }
    });
    let mut mirror = state.mirror_link;
    if ui
        .checkbox(&mut mirror, MIRROR_LABEL)
        .on_hover_text("Moving a muscle on one side moves its twin on the other")
        .changed()
    {
        commands.push(Command::SetMirrorLink(mirror));
    }
    ui.separator();
    let mut hovered = None;
    egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
        ui.spacing_mut().slider_width = 130.0;
        for group in &state.groups {
            let visible = state.visible_muscles(group);
            if visible.is_empty() {
                continue;
            }
            egui::CollapsingHeader::new(format!("{} ({})", group.title, visible.len()))
                .id_salt(group.title)
                .default_open(true)
                .show(ui, |ui| {
                    for muscle in visible {
                        let label = muscle_label(&state.muscles_info[muscle].name);
                        let value = state.muscles.contractions[muscle];
                        let response =
                            unit_slider(ui, value, &label, commands, |value| Command::SetContraction { muscle, value });
                        if response.hovered() || response.dragged() {
                            hovered = Some(muscle);
                        }
                    }
                });
        }
        if state.filter_passes(JAW_LABEL) {
            egui::CollapsingHeader::new("Jaw").default_open(true).show(ui, |ui| {
                unit_slider(ui, state.muscles.jaw, JAW_LABEL, commands, Command::SetJaw);
            });
        }
        if state.groups.iter().all(|g| state.visible_muscles(g).is_empty()) && !state.filter_passes(JAW_LABEL) {
            ui.weak("No muscle matches the filter.");
        }
    });
    if hovered != state.hovered {
        commands.push(Command::Hover(hovered));
    }
}

/// A slider over [0, 1] showing `value`; what the user does with it becomes commands.
fn unit_slider(
    ui: &mut egui::Ui,
    value: f32,
    label: &str,
    commands: &mut Vec<Command>,
    set: impl FnOnce(f32) -> Command,
) -> egui::Response {
    let mut edited = value;
    // Shown to two decimals, but not rounded: a slider that rounds its value (as egui's does
    // with a fixed number of decimals) would change every estimated or loaded vector it shows.
    let slider = egui::Slider::new(&mut edited, 0.0..=1.0).text(label).custom_formatter(|v, _| format!("{v:.2}"));
    let response = ui.add(slider);
    if response.drag_started() {
        commands.push(Command::BeginGesture);
    }
    if response.changed() && edited != value {
        commands.push(set(edited));
    }
    if response.drag_stopped() {
        commands.push(Command::EndGesture);
    }
    response
}
