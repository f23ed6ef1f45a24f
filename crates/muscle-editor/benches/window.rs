//! The editor's frame rate in a real window, printed as a table: the editor opens at
//! 1400 × 900 through eframe's wgpu renderer, and for three seconds each
//!
//! * **orbiting**: a pointer drag over the 3D view, injected into the window's input each
//!   frame, turns the view, repainted continuously;
//! * **a slider moving**: zygomaticus major sweeps 0 → 1 → 0, a new value every frame sent
//!   as the slider sends it (the settle thread re-solves as it goes, the view shows what has
//!   settled). Each value's latency to the screen is timed: from when it was sent to the
//!   start of the frame after the one that first drew its settled face (that frame has then
//!   been rendered and presented); values a newer one overtook before they were drawn are
//!   not counted;
//! * **idle**: nothing changes and nothing asks for a frame (the rate is the frames the
//!   editor draws on its own, which should be none).
//!
//! ```text
//! xvfb-run -s "-screen 0 1600x1000x24" cargo bench -p muscle-editor --bench window
//! ```
//!
//! It also times the start: from `main` (before the model is loaded) to the editor's first
//! pass, which the first frame on screen follows.
//!
//! It needs a display (X11 or Wayland); without one it says so and stops.

use muscle_editor::state::Command;
use muscle_editor::{EditorApp, EditorSetup};
use std::time::{Duration, Instant};

/// How long each scenario runs.
const SCENARIO: Duration = Duration::from_secs(3);
/// Frames left out at the start of a scenario (the first frames build pipelines and fonts).
const WARM_UP_FRAMES: usize = 5;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scenario {
    Orbiting,
    SliderMoving,
    Idle,
}

impl Scenario {
    const ALL: [Scenario; 3] = [Scenario::Orbiting, Scenario::SliderMoving, Scenario::Idle];

    fn name(self) -> &'static str {
        match self {
            Scenario::Orbiting => "orbiting (pointer drag over the view)",
            Scenario::SliderMoving => "a slider moving (a new value every frame)",
            Scenario::Idle => "idle (nothing changes)",
        }
    }
}

/// Each scenario's frame intervals and CPU times (ms).
type Results = std::sync::Arc<std::sync::Mutex<Vec<(Scenario, Vec<f64>, Vec<f64>)>>>;

struct Driver {
    app: EditorApp,
    started: Instant,
    scenario: usize,
    scenario_started: Option<Instant>,
    frame_times: Vec<Instant>,
    results: Results,
    slider: usize,
    frame: u64,
    pressed: bool,
    /// eframe's CPU time of each frame (the app's pass and tessellation, not the GPU's).
    cpu_ms: Vec<f64>,
    /// Slider values sent and when, not yet drawn.
    sent: Vec<(f32, Instant)>,
    /// The send time of the value the last frame drew first, if it did.
    drawn_last_frame: Option<Instant>,
    /// Slider change → settled face on screen (ms).
    latencies_ms: std::sync::Arc<std::sync::Mutex<Vec<f64>>>,
    process_start: Instant,
    first_pass: std::sync::Arc<std::sync::Mutex<Option<Duration>>>,
}

impl eframe::App for Driver {
    fn raw_input_hook(&mut self, _ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        // A drag over the middle of the view, a few points a frame, while orbiting.
        let x = 800.0 + 150.0 * ((self.frame as f32) * 0.05).sin();
        let at = egui::pos2(x, 420.0);
        let orbiting = Scenario::ALL.get(self.scenario) == Some(&Scenario::Orbiting)
            && self.started.elapsed() >= Duration::from_secs(2);
        if orbiting != self.pressed {
            raw_input.events.push(egui::Event::PointerButton {
                pos: at,
                button: egui::PointerButton::Primary,
                pressed: orbiting,
                modifiers: egui::Modifiers::NONE,
            });
            self.pressed = orbiting;
        }
        if orbiting {
            raw_input.events.push(egui::Event::PointerMoved(at));
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.first_pass.lock().unwrap().get_or_insert_with(|| self.process_start.elapsed());
        if ctx.current_pass_index() > 0 {
            // The editor ran the pass again to show a face that settled in the first: the
            // same frame, so nothing is sent or timed, but what it draws counts.
            self.app.ui(ui);
            self.note_drawn();
            return;
        }
        self.frame += 1;
        let now = Instant::now();
        if self.started.elapsed() < Duration::from_secs(2) {
            // Let the window settle and the first frames build their pipelines.
            self.app.ui(ui);
            ctx.request_repaint();
            return;
        }
        let Some(&scenario) = Scenario::ALL.get(self.scenario) else {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            self.app.ui(ui);
            return;
        };
        let started = *self.scenario_started.get_or_insert(now);
        self.frame_times.push(now);
        if let Some(cpu_s) = frame.info().cpu_usage {
            self.cpu_ms.push(f64::from(cpu_s) * 1e3);
        }
        if let Some(sent_at) = self.drawn_last_frame.take() {
            self.latencies_ms.lock().unwrap().push((now - sent_at).as_secs_f64() * 1e3);
        }
        if scenario == Scenario::SliderMoving {
            let t = (now - started).as_secs_f32() / SCENARIO.as_secs_f32();
            let value = 1.0 - (2.0 * t - 1.0).abs();
            self.app.apply(&ctx, Command::SetContraction { muscle: self.slider, value });
            self.sent.push((value, now));
        }
        self.app.ui(ui);
        if scenario == Scenario::SliderMoving {
            self.note_drawn();
        }
        if scenario != Scenario::Idle {
            ctx.request_repaint();
        } else {
            // Idle: only a timer frame to end the scenario.
            ctx.request_repaint_after(SCENARIO);
        }
        if now - started >= SCENARIO {
            let times: Vec<f64> = self
                .frame_times
                .windows(2)
                .skip(WARM_UP_FRAMES.min(self.frame_times.len().saturating_sub(2)))
                .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
                .collect();
            let cpu = std::mem::take(&mut self.cpu_ms);
            self.results.lock().unwrap().push((scenario, times, cpu));
            self.frame_times.clear();
            self.scenario += 1;
            self.scenario_started = None;
            ctx.request_repaint();
        }
    }
}

impl Driver {
    /// The face this pass drew: the value it was settled for, and the ones before it, which
    /// it overtook, are done with.
    fn note_drawn(&mut self) {
        let shown = self.app.shown_muscles().contractions[self.slider];
        if let Some(k) = self.sent.iter().position(|(v, _)| *v == shown) {
            self.drawn_last_frame = Some(self.sent[k].1);
            self.sent.drain(..=k);
        }
    }
}

fn percentile(values: &[f64], share: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.get(((sorted.len().max(1) - 1) as f64 * share).round() as usize).copied().unwrap_or(f64::NAN)
}

fn main() -> anyhow::Result<()> {
    let process_start = Instant::now();
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        eprintln!("no display (DISPLAY or WAYLAND_DISPLAY): run this under a display, e.g. xvfb-run");
        return Ok(());
    }
    let (backend, notice) = muscle_editor::backend_from_env();
    if let Some(notice) = &notice {
        eprintln!("{notice}");
    }
    let setup = EditorSetup::default_face(backend, notice)?;
    let slider = setup.model.face.layout.index_of("zygomaticus_major_left").expect("the default layout");
    let results: Results = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let adapter = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1400.0, 900.0]).with_title("Muscle Editor bench"),
        ..Default::default()
    };
    let first_pass = std::sync::Arc::new(std::sync::Mutex::new(None));
    let latencies = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let driver_latencies = latencies.clone();
    let (driver_results, driver_adapter, driver_first_pass) = (results.clone(), adapter.clone(), first_pass.clone());
    eframe::run_native(
        "Muscle Editor bench",
        options,
        Box::new(move |cc| {
            let ctx = cc.egui_ctx.clone();
            let mut app = EditorApp::new(setup, move || ctx.request_repaint());
            if let Some(render_state) = &cc.wgpu_render_state {
                let info = render_state.adapter.get_info();
                let name = format!("{} ({:?})", info.name, info.backend);
                app.set_view_adapter(name.clone());
                *driver_adapter.lock().unwrap() = name;
            }
            Ok(Box::new(Driver {
                app,
                started: Instant::now(),
                scenario: 0,
                scenario_started: None,
                frame_times: Vec::new(),
                results: driver_results,
                slider,
                frame: 0,
                pressed: false,
                cpu_ms: Vec::new(),
                sent: Vec::new(),
                drawn_last_frame: None,
                latencies_ms: driver_latencies,
                process_start,
                first_pass: driver_first_pass,
            }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not be opened: {e}"))?;

    println!("window 1400 × 900, drawn by {}; solver: {}", adapter.lock().unwrap(), backend.describe());
    if let Some(first) = *first_pass.lock().unwrap() {
        println!("start → the editor's first pass: {:.2} s", first.as_secs_f64());
    }
    let latencies = latencies.lock().unwrap();
    println!(
        "slider change → settled face on screen: median {:.1} ms, p95 {:.1} ms ({} values drawn)",
        percentile(&latencies, 0.5),
        percentile(&latencies, 0.95),
        latencies.len()
    );
    println!();
    println!("| scenario | frames/s | frame time median / p95 (ms) | CPU time of a frame, median (ms) |");
    println!("|---|---|---|---|");
    for (scenario, times, cpu) in results.lock().unwrap().iter() {
        let total_ms: f64 = times.iter().sum();
        let rate = if total_ms > 0.0 { times.len() as f64 * 1e3 / total_ms } else { 0.0 };
        let rate = if *scenario == Scenario::Idle { times.len() as f64 / SCENARIO.as_secs_f64() } else { rate };
        println!(
            "| {} | {rate:.1} | {:.1} / {:.1} | {:.1} |",
            scenario.name(),
            percentile(times, 0.5),
            percentile(times, 0.95),
            percentile(cpu, 0.5)
        );
    }
    Ok(())
}
