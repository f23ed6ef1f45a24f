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

/// Every preset settled from rest on the CPU backend by the Jacobi steps and by each candidate
/// settle method: steps (force evaluations) and time, the candidate's time over the Jacobi
/// steps', and how far apart the equilibria are; then the residual curves on the slowest
/// preset that every candidate settles.
fn settle_methods(face: &face::Face, repeats: usize) -> Result<()> {
    let tissue = face.tissue.clone();
    let mut solvers = vec![Solver::new(tissue.clone(), gpu::Backend::Cpu)];
    let candidates = [("quasi-Newton", SettleMethod::QuasiNewton), ("two-level", SettleMethod::TwoLevel)];
    for (_, method) in candidates {
        solvers.push(Solver::new(tissue.clone(), gpu::Backend::Cpu).with_method(method)?);
    }
    println!();
    println!("Presets settled from rest on the CPU backend ({repeats} repeats each, medians):");
    println!();
    let mut header = String::from("| preset | Jacobi steps | Jacobi time |");
    let mut rule = String::from("|---|---|---|");
    for (name, _) in candidates {
        header += &format!(" {name}: steps, time, time / Jacobi's, equilibria apart |");
        rule += "---|";
    }
    println!("{header}");
    println!("{rule}");
    let mut settled = vec![0; candidates.len()];
    let mut totals_ms = vec![0.0f64; solvers.len()];
    let mut count = 0;
    let mut slowest_ms = 0.0;
    let mut curves: Option<(String, Vec<Vec<f32>>)> = None;
    for preset in &muscle_face::default_presets(face)?.presets {
        let drive = face.drive(&preset.muscles);
        count += 1;
        let mut results = Vec::new();
        for solver in &mut solvers {
            let mut samples = Vec::new();
            let (mut outcome, mut state) = (None, face.start_state(&drive));
            for _ in 0..repeats {
                state = face.start_state(&drive);
                let start = Instant::now();
                outcome = Some(solver.settle(&mut state, &drive));
                samples.push(start.elapsed());
            }
            results.push((outcome.expect("repeats ≥ 1"), median(samples).as_secs_f64() * 1e3, state));
        }
        let (jacobi, jacobi_ms, jacobi_state) = &results[0];
        let jacobi = jacobi.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut row = format!("| {} | {} | {jacobi_ms:.1} ms |", preset.name, jacobi.steps);
        for (k, (outcome, ms, state)) in results.iter().enumerate().skip(1) {
            totals_ms[k] += ms;
            row += &match outcome {
                Ok(report) => {
                    settled[k - 1] += 1;
                    let apart_cm = jacobi_state
                        .positions_cm
                        .iter()
                        .zip(&state.positions_cm)
                        .map(|(a, b)| glam::Vec3::from(*a).distance(glam::Vec3::from(*b)))
                        .fold(0.0f32, f32::max);
                    format!(" {}, {ms:.1} ms, {:.2}, {apart_cm:.1e} cm |", report.steps, ms / jacobi_ms)
                }
                Err(tissue::SolveError::NotConverged { steps, .. }) => {
                    format!(" not converged in {steps}, {ms:.1} ms |")
                }
                Err(tissue::SolveError::Unstable { steps, .. }) => format!(" stalled after {steps}, {ms:.1} ms |"),
                Err(error) => format!(" {error} |"),
            };
        }
        totals_ms[0] += jacobi_ms;
        println!("{row}");
        if results.iter().all(|(o, _, _)| o.is_ok()) && *jacobi_ms > slowest_ms {
            slowest_ms = *jacobi_ms;
            let curve = |o: &Result<tissue::SettleReport, tissue::SolveError>| {
                o.as_ref().map(|r| r.residual_history_n.clone()).unwrap_or_default()
            };
            curves = Some((preset.name.clone(), results.iter().map(|(o, _, _)| curve(o)).collect()));
        }
    }
    let mut row = format!("| all {count} | | {:.0} ms |", totals_ms[0]);
    for (k, n) in settled.iter().enumerate() {
        row += &format!(" {n} settled, {:.0} ms, {:.2} | ", totals_ms[k + 1], totals_ms[k + 1] / totals_ms[0]);
    }
    println!("{row}");
    if let Some((name, curves)) = curves {
        println!();
        println!(
            "Largest residual (N) on {name}, the slowest preset that every method settles, at each check (the Jacobi steps: every {} steps, the last at the step after the first within the tolerance; quasi-Newton: every step; two-level: every {} steps and a correction):",
            tissue.params.check_interval_steps, tissue.params.check_interval_steps
        );
        println!();
        let show = |curve: &[f32]| curve.iter().map(|r| format!("{r:.1e}")).collect::<Vec<_>>().join(", ");
        for (label, curve) in ["Jacobi", candidates[0].0, candidates[1].0].iter().zip(&curves) {
            println!("- {label}: {}", show(curve));
        }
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
