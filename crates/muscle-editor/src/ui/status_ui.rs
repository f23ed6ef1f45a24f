//! The status bar: the solver's backend and the view's adapter, the last solve's time, the
//! frame rate, the job running with its progress and a Stop button, and the message of the
//! moment (a refused file, a failed solve).

use crate::state::{AppAction, Command, Message, Severity};

/// A job as the bar shows it: what it does, (frames done, total when known), whether it
/// was asked to stop.
pub type JobLine<'a> = (&'a str, (usize, Option<usize>), bool);

/// What the status bar shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// The solver's backend, e.g. "cpu".
    pub solver_backend: String,
    /// Why the backend is not the one asked for, if it is not.
    pub backend_notice: Option<String>,
    /// The adapter that draws the window, where known.
    pub view_adapter: Option<String>,
    /// The last solve's time (ms) and steps.
    pub last_solve: Option<(f32, u32)>,
    /// Whether a solve is running for a vector newer than the one shown.
    pub settling: bool,
    /// Frames drawn per second.
    pub frames_per_s: Option<f64>,
    /// Whether the timings are left out (see [`crate::EditorApp::without_timings`]).
    pub hide_timings: bool,
}

/// Draws the bar.
pub fn status_ui(
    ui: &mut egui::Ui,
    status: &Status,
    message: Option<&Message>,
    job: Option<JobLine<'_>>,
    commands: &mut Vec<Command>,
) {
    ui.horizontal(|ui| {
        let backend = ui.label(format!("solver: {}", status.solver_backend));
        if let Some(notice) = &status.backend_notice {
            backend.on_hover_text(notice);
            ui.weak("(why?)").on_hover_text(notice);
        }
        if let Some(adapter) = &status.view_adapter {
            ui.separator();
            ui.label(format!("view: {adapter}"));
        }
        if !status.hide_timings {
            ui.separator();
            match status.last_solve {
                Some((ms, steps)) => ui.label(format!("last solve {ms:.1} ms ({steps} steps)")),
                None => ui.label("last solve —"),
            };
            if status.settling {
                ui.spinner();
            }
            ui.separator();
            match status.frames_per_s {
                Some(fps) => ui.label(format!("{fps:.0} frames/s")),
                None => ui.label("idle").on_hover_text("No frame is drawn while nothing changes"),
            };
        }
        if let Some((label, (done, total), stopping)) = job {
            ui.separator();
            ui.spinner();
            match total {
                Some(total) => ui.add(
                    egui::ProgressBar::new(done as f32 / total.max(1) as f32)
                        .desired_width(160.0)
                        .text(format!("{label}: {done}/{total}")),
                ),
                None => ui.label(format!("{label}…")),
            };
            if ui.add_enabled(!stopping, egui::Button::new("Stop")).clicked() {
                commands.push(Command::App(AppAction::CancelJob));
            }
        }
        if let Some(message) = message {
            ui.separator();
            let colour = match message.severity {
                Severity::Info => ui.visuals().text_color(),
                Severity::Error => ui.visuals().error_fg_color,
            };
            ui.label(egui::RichText::new(&message.text).color(colour));
            if ui.small_button("Dismiss").clicked() {
                commands.push(Command::DismissMessage);
            }
        }
    });
}
