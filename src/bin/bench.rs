//! Prints the speed tables of the README, all from one run: solver timings on the default face
//! (node and spring counts, one settle from rest to tolerance, and a batch of 143 settles, the
//! size of a region's training set) on each backend that is available; every preset settled
//! from rest on the CPU backend; the three networks' inference for one frame; and the
//! `estimate` binary beside this one on the shipped real landmark track and marker sample.
//!
//! `cargo run --release --bin bench [-- --repeats N --estimate-runs N]`

use anyhow::{Context, Result, bail};
use clap::Parser;
use std::time::{Duration, Instant};
use tissue::{Drive, SettleMethod, Solver, Tissue, TissueState};

#[derive(Parser, Debug)]
#[command(about = "Benchmark the tissue solver on the default face")]
struct Args {
    /// Repeats of the single settle; the table shows the median and the fastest.
    #[arg(long, default_value_t = 15)]
    repeats: usize,
    /// Simulations in the batch.
    #[arg(long, default_value_t = 143)]
    batch: usize,
    /// Skip the GPU backend even if an adapter exists.
    #[arg(long)]
    cpu_only: bool,
    /// Runs of `estimate` per input; the table shows the median and the range (0 skips them).
    #[arg(long, default_value_t = 5)]
    estimate_runs: usize,
}

/// A smile-like load: both mouth corners' fascia pulled up and outward, scaled per simulation.
fn drive(tissue: &Tissue, strength_n: f32) -> Drive {
    let mut drive = Drive::at_rest(tissue);
    for (vertex, side) in [(291usize, 1.0f32), (61, -1.0)] {
        drive.applied_force_n[tissue.fascia(vertex)] = [side * strength_n, strength_n, 0.0];
    }
    drive
}

fn median(mut samples: Vec<Duration>) -> Duration {
    samples.sort();
    samples[samples.len() / 2]
}

fn main() -> Result<()> {
    let args = Args::parse();
    let face = muscle_face::default_face()?;
    let tissue = face.tissue.clone();
    println!(
        "default face: {} surface vertices, {} nodes ({} free), {} springs, {} prism elements",
        tissue.surface_count(),
        tissue.node_count(),
        2 * tissue.surface_count(),
        tissue.springs.len(),
        tissue.elements.len()
    );
    let mut backends = vec![gpu::Backend::Cpu];
    if !args.cpu_only {
        match gpu::Backend::resolve(gpu::BackendRequest::Gpu, |_| {}) {
            Ok(backend) => backends.push(backend),
            Err(error) => println!("no GPU backend: {error}"),
        }
    }
    println!();
    println!(
        "| backend | settle steps | one settle, median | one settle, fastest | batch of {} | per settle in batch | mean steps in batch |",
        args.batch
    );
    println!("|---|---|---|---|---|---|---|");
    for backend in backends {
        let mut solver = Solver::new(tissue.clone(), backend);
        let single = drive(&tissue, 0.05);
        let mut state = TissueState::at_rest(&tissue);
        let report = solver.settle(&mut state, &single)?; // warm-up: pipelines, thread pool
        let mut samples = Vec::new();
        for _ in 0..args.repeats {
            let mut state = TissueState::at_rest(&tissue);
            let start = Instant::now();
            solver.settle(&mut state, &single)?;
            samples.push(start.elapsed());
        }
        let fastest = *samples.iter().min().expect("repeats ≥ 1");
        let drives: Vec<Drive> =
            (0..args.batch).map(|k| drive(&tissue, 0.01 + 0.07 * k as f32 / args.batch as f32)).collect();
        let mut states = vec![TissueState::at_rest(&tissue); args.batch];
        let start = Instant::now();
        let reports = solver.settle_batch(&mut states, &drives)?;
        let batch = start.elapsed();
        let batch_steps: u32 = reports.iter().map(|r| r.steps).sum();
        println!(
            "| {} | {} | {:.1} ms | {:.1} ms | {:.2} s | {:.1} ms | {:.0} |",
            solver.backend_name(),
            report.steps,
            median(samples).as_secs_f64() * 1e3,
            fastest.as_secs_f64() * 1e3,
            batch.as_secs_f64(),
            batch.as_secs_f64() * 1e3 / args.batch as f64,
            batch_steps as f64 / args.batch as f64
        );
    }
    settle_methods(&face, args.repeats)?;
    networks(&face, args.repeats)?;
    if args.estimate_runs > 0 {
        estimation(args.estimate_runs)?;
    }
    Ok(())
}

/// Every preset settled from rest on the CPU backend by both settle methods: steps (force
/// evaluations) and time, their ratio, and how far apart the two equilibria are; then the
/// residual curves of the two methods on the slowest preset.
fn settle_methods(face: &face::Face, repeats: usize) -> Result<()> {
    let tissue = face.tissue.clone();
    let mut jacobi = Solver::new(tissue.clone(), gpu::Backend::Cpu);
    let mut quasi_newton = Solver::new(tissue.clone(), gpu::Backend::Cpu).with_method(SettleMethod::QuasiNewton)?;
    println!();
    println!("Presets settled from rest on the CPU backend ({repeats} repeats each, medians):");
    println!();
    println!(
        "| preset | Jacobi steps | Jacobi time | quasi-Newton steps | quasi-Newton time | steps×time, quasi-Newton / Jacobi | equilibria apart |"
    );
    println!("|---|---|---|---|---|---|---|");
    let (mut converged, mut count) = (0, 0);
    let mut slowest_ms = 0.0;
    let mut curves: Option<(String, Vec<f32>, Vec<f32>)> = None;
    for preset in &muscle_face::default_presets(face)?.presets {
        let drive = face.drive(&preset.muscles);
        let timed = |solver: &mut Solver| -> (Result<tissue::SettleReport, tissue::SolveError>, f64, TissueState) {
            let mut samples = Vec::new();
            let (mut outcome, mut state) = (None, face.start_state(&drive));
            for _ in 0..repeats {
                state = face.start_state(&drive);
                let start = Instant::now();
                outcome = Some(solver.settle(&mut state, &drive));
                samples.push(start.elapsed());
            }
            (outcome.expect("repeats ≥ 1"), median(samples).as_secs_f64() * 1e3, state)
        };
        let (jacobi_report, jacobi_ms, jacobi_state) = timed(&mut jacobi);
        let jacobi_report = jacobi_report?;
        let (qn_report, qn_ms, qn_state) = timed(&mut quasi_newton);
        count += 1;
        let qn = match &qn_report {
            Ok(report) => {
                converged += 1;
                if jacobi_ms > slowest_ms {
                    slowest_ms = jacobi_ms;
                    curves = Some((
                        preset.name.clone(),
                        jacobi_report.residual_history_n.clone(),
                        report.residual_history_n.clone(),
                    ));
                }
                let apart_cm = jacobi_state
                    .positions_cm
                    .iter()
                    .zip(&qn_state.positions_cm)
                    .map(|(a, b)| glam::Vec3::from(*a).distance(glam::Vec3::from(*b)))
                    .fold(0.0f32, f32::max);
                format!(
                    "{} | {qn_ms:.1} ms | {:.2} | {apart_cm:.1e} cm",
                    report.steps,
                    (report.steps as f64 * qn_ms) / (jacobi_report.steps as f64 * jacobi_ms)
                )
            }
            Err(error) => format!("failed: {error} | {qn_ms:.1} ms | | "),
        };
        println!("| {} | {} | {jacobi_ms:.1} ms | {qn} |", preset.name, jacobi_report.steps);
    }
    println!();
    println!("The quasi-Newton method settled {converged} of {count} presets.");
    if let Some((name, jacobi_curve, qn_curve)) = curves {
        println!();
        println!(
            "Largest residual (N) on {name}, the slowest preset both settle: Jacobi after every {} steps, quasi-Newton after every step:",
            tissue.params.check_interval_steps
        );
        println!();
        let show = |curve: &[f32]| curve.iter().map(|r| format!("{r:.1e}")).collect::<Vec<_>>().join(", ");
        println!("- Jacobi: {}", show(&jacobi_curve));
        println!("- quasi-Newton: {}", show(&qn_curve));
    }
    Ok(())
}

/// The three region networks' inference for one frame, on the inputs of the neutral frame.
fn networks(face: &face::Face, repeats: usize) -> Result<()> {
    let features = muscle_face::default_feature_points(face)?;
    let estimator = muscle_face::load_estimator(face, &features)?;
    println!();
    println!("| network | shape | one inference, median |");
    println!("|---|---|---|");
    for wired in &estimator.networks {
        let network = &wired.network;
        let input = vec![0.01f32; network.input_count()];
        let (mut scratch, mut output) = (mlp::Scratch::new(network), vec![0.0; network.output_count()]);
        let rounds = 10_000;
        let mut samples = Vec::new();
        for _ in 0..repeats {
            let start = Instant::now();
            for _ in 0..rounds {
                network.forward_into(std::hint::black_box(&input), &mut scratch, &mut output)?;
                std::hint::black_box(&output);
            }
            samples.push(start.elapsed() / rounds);
        }
        println!("| {} | {} | {:.2} µs |", wired.region.name(), shape(network), median(samples).as_secs_f64() * 1e6);
    }
    Ok(())
}

fn shape(network: &mlp::Network) -> String {
    let mut sizes = vec![network.input_count()];
    sizes.extend(network.layers().iter().map(|layer| layer.outputs()));
    sizes.iter().map(usize::to_string).collect::<Vec<_>>().join("-")
}

/// `estimate` (the binary beside this one, CPU backend) on the shipped inputs: frames per
/// second as its report gives them, and solver steps per frame.
fn estimation(runs: usize) -> Result<()> {
    let binary = std::env::current_exe()?.with_file_name(format!("estimate{}", std::env::consts::EXE_SUFFIX));
    if !binary.exists() {
        bail!("{} is missing: build it with `cargo build --release --bins`", binary.display());
    }
    let scratch = std::env::temp_dir().join(format!("muscle-face-bench-{}", std::process::id()));
    let samples = muscle_face::assets::checkout_dir().join("samples/markers-smile/frames");
    let inputs: Vec<(&str, Vec<String>)> = vec![
        ("real landmark track, 72 frames, `--no-frames`", vec!["--no-frames".into()]),
        ("marker sample, 30 frames, regenerated frames written", vec![samples.display().to_string()]),
    ];
    println!();
    println!("`estimate` on the CPU backend, {runs} runs each:");
    println!();
    println!("| input | frames/s, median | range | solver steps a frame |");
    println!("|---|---|---|---|");
    for (label, args) in inputs {
        let mut rates = Vec::new();
        let mut steps = 0.0;
        for _ in 0..runs {
            let out = scratch.join("out");
            let output = std::process::Command::new(&binary)
                .args(&args)
                .arg("--out")
                .arg(&out)
                .env("MUSCLE_FACE_BACKEND", "cpu")
                .output()
                .with_context(|| format!("cannot run {}", binary.display()))?;
            if !output.status.success() {
                bail!("{} {args:?} failed: {}", binary.display(), String::from_utf8_lossy(&output.stderr));
            }
            let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json"))?)?;
            rates.push(report["frames_per_second"].as_f64().context("report.json without frames_per_second")?);
            let per_frame = report["per_frame"].as_array().context("report.json without per_frame")?;
            steps = per_frame.iter().filter_map(|f| f["solver_steps"].as_f64()).sum::<f64>() / per_frame.len() as f64;
        }
        rates.sort_by(f64::total_cmp);
        println!(
            "| {label} | {:.0} | {:.0}–{:.0} | {steps:.0} |",
            rates[rates.len() / 2],
            rates[0],
            rates[rates.len() - 1]
        );
    }
    std::fs::remove_dir_all(&scratch).ok();
    Ok(())
}
