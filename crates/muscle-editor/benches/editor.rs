//! The editor's speed, printed as a table: how long a slider change takes to come back as a
//! settled face, and how fast the view is drawn.
//!
//! ```text
//! cargo bench -p muscle-editor --bench editor
//! ```
//!
//! Rows:
//! * **slider step → settled surface**: 50 steps of 0.02 of zygomaticus major (both sides),
//!   each sent to the settle thread and waited for, the time from the request to the
//!   settled positions arriving on the requesting thread;
//! * **continuous drag at 60 Hz → settled surface**: a request every 16.7 ms for 3 s (the
//!   slider sweeping 0 → 1 → 0), each reply timed from when the request it answers was sent;
//!   requests that a newer one overtook are dropped by the thread, as in the editor.
//!
//!   Both with each of two warm starts, twice each and alternating: *carried* (the last
//!   settled state carried by the jaw) and *predicted* (the editor's, [`face::WarmStart`]:
//!   moved on along the last change as far as the new value goes).
//! * **view mesh**: building the shapes of one frame of the view (projection, shading, depth
//!   sort) at 1000 × 900 px, shaded alone and with every overlay.
//! * **whole frame, egui_kittest + wgpu**: the whole editor laid out, tessellated and
//!   rendered offscreen through wgpu (on this machine lavapipe, Mesa's software Vulkan) at
//!   1400 × 900 px, the image read back to memory each frame: while orbiting (a pointer drag
//!   over the view each frame) and while a slider moves (a drag over a slider each frame,
//!   the view showing whatever has settled). The read-back is not part of an on-screen
//!   frame, so these rates are lower bounds for the window.
//!
//! The solver's backend follows `MUSCLE_FACE_BACKEND` (default: a hardware GPU if any, else
//! the CPU).

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use face::MuscleVector;
use muscle_editor::state::ViewOptions;
use muscle_editor::state::orbit::Orbit;
use muscle_editor::view::{FaceGeometry, ViewFrame, face_shapes, projector};
use muscle_editor::worker::{Reply, SettleWorker};
use muscle_editor::{EditorApp, EditorSetup};
use std::time::{Duration, Instant};

const REPLY_TIMEOUT: Duration = Duration::from_secs(30);

fn main() -> anyhow::Result<()> {
    let (backend, notice) = muscle_editor::backend_from_env();
    if let Some(notice) = &notice {
        eprintln!("{notice}");
    }
    let setup = EditorSetup::default_face(backend, notice)?;
    let mut rows: Vec<(String, String)> = Vec::new();

    let zygomaticus = ["zygomaticus_major_left", "zygomaticus_major_right"]
        .map(|n| setup.model.face.layout.index_of(n).expect("the default layout has zygomaticus major"));
    let vector_at = |value: f32| {
        let mut v = MuscleVector::neutral(&setup.model.face.layout);
        for &i in &zygomaticus {
            v.contractions[i] = value;
        }
        v
    };

    // Both warm starts in one run, each twice and alternating, since this machine's speed
    // drifts: from the last settled state carried by the jaw, and the editor's, moved on
    // along the last change.
    let face = setup.model.face.clone();
    let mut runs = [("carried", true), ("predicted", false)]
        .map(|(name, carried_only)| (carried_only, WarmStartRuns { name, ..WarmStartRuns::default() }));
    for _round in 0..2 {
        for (carried_only, run) in &mut runs {
            let warm = face::WarmStart::at_rest(&face);
            let warm = if *carried_only { warm.without_prediction() } else { warm };
            let mut worker = SettleWorker::spawn_with(face.clone(), backend, warm, || {});
            for k in 1..=50 {
                let started = Instant::now();
                worker.request(vector_at(0.02 * k as f32));
                match worker.wait_reply(REPLY_TIMEOUT) {
                    Some(Reply::Settled(settled)) => {
                        run.step_ms.push(started.elapsed().as_secs_f64() * 1e3);
                        run.steps.push(settled.steps as f64);
                    }
                    other => anyhow::bail!("step {k}: no settled face: {other:?}"),
                }
            }
            run.drag_ms.extend(continuous_drag(&mut worker, &vector_at)?);
        }
    }
    for (_, run) in &runs {
        let name = run.name;
        rows.push((
            format!("slider step → settled surface, {name}, median / p95"),
            format!("{:.1} / {:.1} ms", percentile(&run.step_ms, 0.5), percentile(&run.step_ms, 0.95)),
        ));
        rows.push((
            format!("  solver steps per slider step, {name}, median / mean"),
            format!(
                "{:.0} / {:.1}",
                percentile(&run.steps, 0.5),
                run.steps.iter().sum::<f64>() / run.steps.len() as f64
            ),
        ));
        rows.push((
            format!("continuous drag at 60 Hz → settled surface, {name}, median / p95"),
            format!(
                "{:.1} / {:.1} ms ({} of {} requests settled, the rest overtaken)",
                percentile(&run.drag_ms, 0.5),
                percentile(&run.drag_ms, 0.95),
                run.drag_ms.len(),
                2 * DRAG_FRAMES
            ),
        ));
    }

    let geometry = FaceGeometry::new(&setup.model.face, &setup.model.features);
    let positions = setup.model.face.tissue.rest_positions_cm.clone();
    let muscles = vector_at(0.5);
    let rect = egui::Rect::from_min_size(egui::pos2(350.0, 30.0), egui::vec2(1000.0, 900.0));
    let everything = ViewOptions {
        wireframe: true,
        feature_points: true,
        muscle_lines: true,
        jaw_pivot: true,
        ..ViewOptions::default()
    };
    for (name, options) in [("shaded", ViewOptions::default()), ("shaded + wireframe + every overlay", everything)] {
        let frame = ViewFrame { positions_cm: &positions, muscles: &muscles, options: &options, hovered: None };
        let mut orbit = Orbit::front();
        let times_ms: Vec<f64> = (0..200)
            .map(|_| {
                orbit.rotate(0.01, 0.0);
                let started = Instant::now();
                std::hint::black_box(face_shapes(&geometry, &frame, &projector(&orbit, rect)));
                started.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let median = percentile(&times_ms, 0.5);
        rows.push((format!("view mesh, {name}, median"), format!("{median:.3} ms ({:.0} per second)", 1e3 / median)));
    }

    for (name, fps) in whole_frame_rates(setup)? {
        rows.push((name, fps));
    }

    let width = rows.iter().map(|(name, _)| name.chars().count()).max().unwrap_or(0);
    println!("\n| {:width$} | result |", "what");
    println!("|{}|--------|", "-".repeat(width + 2));
    for (name, value) in rows {
        println!("| {name:width$} | {value} |");
    }
    Ok(())
}

/// What one warm start's runs measured: each slider step's latency (ms) and solver steps, and
/// each settled drag request's latency (ms).
#[derive(Default)]
struct WarmStartRuns {
    name: &'static str,
    step_ms: Vec<f64>,
    steps: Vec<f64>,
    drag_ms: Vec<f64>,
}

/// Requests sent in the continuous drag: 3 s at 60 Hz.
const DRAG_FRAMES: u32 = 180;

/// Sends a request every 16.7 ms for 3 s, the slider sweeping 0 → 1 → 0, and between sends
/// takes the replies as they come; returns, per settled reply, the time from the sending of
/// the request it answers to its arrival (ms).
fn continuous_drag(worker: &mut SettleWorker, vector_at: &dyn Fn(f32) -> MuscleVector) -> anyhow::Result<Vec<f64>> {
    let period = Duration::from_secs_f64(1.0 / 60.0);
    let start = Instant::now();
    let mut sent_at = std::collections::HashMap::new();
    let mut latencies_ms = Vec::new();
    let mut take = |reply: Reply, sent_at: &std::collections::HashMap<u64, Instant>| match reply {
        Reply::Settled(settled) => {
            latencies_ms.push(sent_at[&settled.request].elapsed().as_secs_f64() * 1e3);
            Ok(settled.request)
        }
        Reply::Failed { message, .. } => Err(anyhow::anyhow!("continuous drag: {message}")),
    };
    for k in 0..DRAG_FRAMES {
        let phase = k as f32 / DRAG_FRAMES as f32;
        let value = 1.0 - (2.0 * phase - 1.0).abs();
        if let Some(id) = worker.request(vector_at(value)) {
            sent_at.insert(id, Instant::now());
        }
        let next = start + period * (k + 1);
        while let Some(wait) = next.checked_duration_since(Instant::now()) {
            if let Some(reply) = worker.wait_reply(wait) {
                take(reply, &sent_at)?;
            }
        }
    }
    let last = worker.last_request();
    while let Some(reply) = worker.wait_reply(REPLY_TIMEOUT) {
        if take(reply, &sent_at)? == last {
            break;
        }
    }
    Ok(latencies_ms)
}

/// Frames per second of the whole editor rendered through egui_kittest's wgpu renderer.
fn whole_frame_rates(setup: EditorSetup) -> anyhow::Result<Vec<(String, String)>> {
    let app = EditorApp::new(setup, || {});
    let mut harness =
        Harness::builder().with_size([1400.0, 900.0]).wgpu().build_ui_state(|ui, app: &mut EditorApp| app.ui(ui), app);
    harness.render().map_err(|e| anyhow::anyhow!("no wgpu renderer: {e}"))?;
    let view_centre = egui::pos2(900.0, 450.0);
    let slider = harness.get_by_role_and_label(egui::accesskit::Role::Slider, "zygomaticus major left").rect();
    let mut rows = Vec::new();
    for scenario in ["orbiting", "a slider moving"] {
        let frames = 60;
        let (press, step_px) = match scenario {
            "orbiting" => (view_centre, egui::vec2(4.0, 1.0)),
            _ => (egui::pos2(slider.left() + 2.0, slider.center().y), egui::vec2(slider.width() / frames as f32, 0.0)),
        };
        harness.hover_at(press);
        harness.drag_at(press);
        harness.step();
        let (mut step_s, mut render_s) = (0.0, 0.0);
        for k in 1..=frames {
            harness.hover_at(press + step_px * k as f32);
            let started = Instant::now();
            harness.step();
            step_s += started.elapsed().as_secs_f64();
            let started = Instant::now();
            harness.render().map_err(|e| anyhow::anyhow!("render failed: {e}"))?;
            render_s += started.elapsed().as_secs_f64();
        }
        harness.drop_at(press + step_px * frames as f32);
        harness.step();
        let per_frame_ms = |s: f64| s * 1e3 / frames as f64;
        rows.push((
            format!("whole frame, egui_kittest + wgpu, {scenario}"),
            format!(
                "{:.0} frames/s (egui pass {:.1} ms + render and read-back {:.1} ms)",
                frames as f64 / (step_s + render_s),
                per_frame_ms(step_s),
                per_frame_ms(render_s)
            ),
        ));
    }
    Ok(rows)
}

fn percentile(values: &[f64], share: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[((sorted.len() - 1) as f64 * share).round() as usize]
}
