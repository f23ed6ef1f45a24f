//! A marker sequence's matching of its neutral frame's markers to the feature points: how
//! sure it is (markers matched, how far each is from where the fitted face put it, the
//! matches another marker nearly took), and its correction: two feature points picked, their
//! markers exchanged, the sequence estimated again.

use crate::state::timeline::MarkerMatching;
use crate::state::{AppAction, Command};

/// The button on the timeline's bar that shows or hides the matching.
pub fn markers_button_ui(ui: &mut egui::Ui, markers: &MarkerMatching, commands: &mut Vec<Command>) {
    let result = &markers.result;
    let to_check =
        if result.ambiguous.is_empty() { String::new() } else { format!(", {} to check", result.ambiguous.len()) };
    let label = format!("Markers {}/{}{to_check}", result.matched, result.expected);
    let button = ui
        .selectable_label(markers.shown, label)
        .on_hover_text("How the neutral frame's markers were matched to the feature points, and how to correct it");
    if button.clicked() {
        commands.push(Command::ShowMarkerMatching(!markers.shown));
    }
}

/// The matching's window, while it is shown.
pub fn markers_ui(ctx: &egui::Context, markers: &MarkerMatching, busy: bool, commands: &mut Vec<Command>) {
    if !markers.shown {
        return;
    }
    let mut open = true;
    // Below the frame, clear of the sliders.
    let area = ctx.content_rect();
    let at = area.min + egui::vec2(0.3 * area.width(), 0.5 * area.height());
    let window = egui::Window::new("Marker matching").open(&mut open).default_pos(at).default_width(320.0);
    window.resizable(false).show(ctx, |ui| {
        let result = &markers.result;
        let (mean, max) = result.residual_summary_px();
        ui.label(format!(
            "{} of {} feature points have a marker on the neutral frame.",
            result.matched, result.expected
        ));
        ui.label(format!("Each is {mean:.2} px on average, at most {max:.2} px, from where the fitted face put it."));
        if result.ambiguous.is_empty() {
            ui.label("No marker had a rival nearly as near.");
        } else {
            let list: Vec<String> = result.ambiguous.iter().map(u32::to_string).collect();
            ui.colored_label(
                crate::ui::reference_ui::AMBIGUOUS_COLOUR,
                format!("To check (another marker as near, or nearer): vertices {}", list.join(", ")),
            );
        }
        if !result.unmatched_px.is_empty() {
            ui.label(format!("{} markers were left unmatched (grey rings).", result.unmatched_px.len()));
        }
        if !result.swapped.is_empty() {
            let list: Vec<String> = result.swapped.iter().map(|(a, b)| format!("{a} with {b}")).collect();
            ui.label(format!("Swapped: {}", list.join(", ")));
        }
        ui.separator();
        ui.label("On the neutral frame (frame 0) the pointer over a marker names its vertex.");
        let mut vertices: Vec<u32> = result.markers_px.iter().map(|m| m.0).collect();
        vertices.sort_unstable();
        ui.label("Swap the markers of two feature points:");
        for (slot, name) in ["first feature point", "second feature point"].into_iter().enumerate() {
            let picked = markers.picked[slot];
            let text = picked.map_or("vertex…".to_string(), |v| v.to_string());
            egui::ComboBox::from_label(name).selected_text(text).show_ui(ui, |ui| {
                // The matches to check first.
                for &v in result.ambiguous.iter().chain(vertices.iter().filter(|v| !result.ambiguous.contains(v))) {
                    let label = if result.ambiguous.contains(&v) { format!("{v} (to check)") } else { v.to_string() };
                    if ui.selectable_label(picked == Some(v), label).clicked() {
                        commands.push(Command::PickMarkerSwap { slot, vertex: Some(v) });
                    }
                }
            });
        }
        let ready = markers.next_swaps().is_some() && !busy;
        let button = ui.add_enabled(ready, egui::Button::new("Swap and estimate again")).on_hover_text(
            "Estimates the sequence again with the two markers exchanged; edits on the timeline are lost",
        );
        if button.clicked() {
            commands.push(Command::App(AppAction::SwapMarkers));
        }
    });
    if !open {
        commands.push(Command::ShowMarkerMatching(false));
    }
}
