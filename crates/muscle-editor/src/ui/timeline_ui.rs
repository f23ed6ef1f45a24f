//! The timeline: play and pause, step, scrub, the smoothing, reverting a frame's edit, the
//! exports, and the muscle curves plotted with the playhead (a click on the plot moves it).

use crate::state::timeline::{MAX_SMOOTHING_FRAMES, Timeline};
use crate::state::{AppAction, Command, EditorState, FilePurpose, muscle_label};
use crate::ui::shortcuts;

/// Curves plotted when the filter box is empty: the muscles that move most.
pub const MAX_CURVES: usize = 8;
/// A curve that moves less than this (contraction) is left out when the filter box is empty.
pub const MIN_CURVE_RANGE: f32 = 0.02;

/// The curves to plot: (label, muscle or `None` for the jaw), the muscles passing the filter,
/// or with an empty filter the ones that move most.
pub fn plotted_curves(state: &EditorState, timeline: &Timeline) -> Vec<(String, Option<usize>)> {
    let range = |muscle: Option<usize>| {
        let values = timeline.curve(muscle);
        let (low, high) =
            values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[1]), h.max(p[1])));
        (high - low) as f32
    };
    let mut curves: Vec<(String, Option<usize>, f32)> = (0..state.muscles_info.len())
        .map(|m| (muscle_label(&state.muscles_info[m].name), Some(m)))
        .chain([("jaw".to_string(), None)])
        .filter(|(label, _)| state.filter.trim().is_empty() || state.filter_passes(label))
        .map(|(label, m)| (label, m, range(m)))
        .collect();
    if state.filter.trim().is_empty() {
        curves.retain(|c| c.2 >= MIN_CURVE_RANGE);
        curves.sort_by(|a, b| b.2.total_cmp(&a.2));
        curves.truncate(MAX_CURVES);
    }
    curves.into_iter().map(|(label, m, _)| (label, m)).collect()
}

/// Draws the timeline of `state`'s open sequence.
pub fn timeline_ui(ui: &mut egui::Ui, state: &EditorState, busy: bool, commands: &mut Vec<Command>) {
    let Some(timeline) = &state.timeline else { return };
    let last = timeline.frames.len() - 1;
    let current = timeline.current;
    ui.horizontal(|ui| {
        let play = if timeline.playing { "Pause" } else { "Play" };
        let shortcut = ui.ctx().format_shortcut(&shortcuts::PLAY);
        if ui.button(play).on_hover_text(format!("Play or pause ({shortcut})")).clicked() {
            commands.push(Command::SetPlaying(!timeline.playing));
        }
        if ui.add_enabled(current > 0, egui::Button::new("Previous")).on_hover_text("Previous frame").clicked() {
            commands.push(Command::SetFrame(current - 1));
        }
        if ui.add_enabled(current < last, egui::Button::new("Next")).on_hover_text("Next frame").clicked() {
            commands.push(Command::SetFrame(current + 1));
        }
        let mut index = current;
        let scrub = ui.add(
            egui::Slider::new(&mut index, 0..=last)
                .custom_formatter(|i, _| timeline.frames.get(i as usize).map_or(String::new(), |f| f.frame.to_string()))
                .text("frame"),
        );
        if scrub.changed() {
            commands.push(Command::SetFrame(index));
        }
        ui.label(format!("of {} ({} frames/s)", timeline.frames.last().map_or(0, |f| f.frame), timeline.fps));
        ui.separator();
        let mut smoothing = timeline.smoothing_frames;
        let smooth = ui
            .add(egui::Slider::new(&mut smoothing, 0.0..=MAX_SMOOTHING_FRAMES).text("smoothing (frames)"))
            .on_hover_text("A centred Gaussian over the estimated curves; frames edited by hand keep their edit");
        if smooth.changed() {
            commands.push(Command::SetSmoothing(smoothing));
        }
        ui.separator();
        let edited = timeline.current_frame().edit.is_some();
        if ui
            .add_enabled(edited, egui::Button::new("Revert frame"))
            .on_hover_text("Give this frame back to its curve")
            .clicked()
        {
            commands.push(Command::RevertFrame);
        }
        ui.label(format!("{} edited", timeline.edited_frames()));
        ui.separator();
        if let Some(markers) = &timeline.markers {
            crate::ui::markers_ui::markers_button_ui(ui, markers, commands);
            ui.separator();
        }
        let export = |purpose| Command::App(AppAction::Choose(purpose));
        if ui.add_enabled(!busy, egui::Button::new("Export glTF…")).clicked() {
            commands.push(export(FilePurpose::ExportAnimation));
        }
        if ui.button("Export curves…").clicked() {
            commands.push(export(FilePurpose::ExportCurves));
        }
        if !timeline.missing.is_empty() {
            let frames: usize = timeline.missing.iter().map(|(a, b, _)| b - a + 1).sum();
            let list: Vec<String> =
                timeline.missing.iter().take(8).map(|(a, b, why)| format!("{a}–{b}: {why}")).collect();
            ui.weak(format!("{frames} frames not estimated")).on_hover_text(list.join("\n"));
        }
    });

    let curves = plotted_curves(state, timeline);
    let playhead = timeline.current_frame().frame as f64;
    let plot = egui_plot::Plot::new("curves")
        .height(ui.available_height().max(80.0))
        .include_y(0.0)
        .include_y(1.0)
        .allow_scroll(false)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .show_background(false)
        .legend(egui_plot::Legend::default().position(egui_plot::Corner::RightTop))
        .x_axis_label("frame")
        .y_axis_label("contraction");
    let response = plot.show(ui, |plot_ui| {
        for (label, muscle) in &curves {
            let hovered = muscle.is_some() && *muscle == state.hovered;
            let line =
                egui_plot::Line::new(label.clone(), timeline.curve(*muscle)).width(if hovered { 3.0 } else { 1.5 });
            plot_ui.line(line);
        }
        plot_ui.vline(egui_plot::VLine::new("", playhead).color(egui::Color32::WHITE).width(1.5));
        plot_ui.pointer_coordinate()
    });
    if (response.response.clicked() || response.response.dragged())
        && let Some(at) = response.inner
    {
        let index = timeline.index_near(at.x);
        if index != current {
            commands.push(Command::SetFrame(index));
        }
    }
}
