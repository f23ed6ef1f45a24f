//! Prints a table of solver timings on the default face: node and spring counts, one settle
//! from rest to tolerance, and a batch of 143 settles (the size of a region's training set),
//! on each backend that is available; then every preset settled from rest on the CPU backend.
//!
//! `cargo run --release --bin bench [-- --repeats N]`

use anyhow::Result;
use clap::Parser;
use std::time::{Duration, Instant};
use tissue::{Drive, Solver, Tissue, TissueState};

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
    println!();
    println!("Presets settled from rest on the CPU backend ({} repeats each):", args.repeats);
    println!();
    println!("| preset | steps | median | fastest |");
    println!("|---|---|---|---|");
    let mut solver = Solver::new(tissue.clone(), gpu::Backend::Cpu);
    for preset in &muscle_face::default_presets(&face)?.presets {
        let drive = face.drive(&preset.muscles);
        let mut samples = Vec::new();
        let mut steps = 0;
        for _ in 0..args.repeats {
            let mut state = face.start_state(&drive);
            let start = Instant::now();
            steps = solver.settle(&mut state, &drive)?.steps;
            samples.push(start.elapsed());
        }
        let fastest = *samples.iter().min().expect("repeats ≥ 1");
        println!(
            "| {} | {steps} | {:.1} ms | {:.1} ms |",
            preset.name,
            median(samples).as_secs_f64() * 1e3,
            fastest.as_secs_f64() * 1e3
        );
    }
    Ok(())
}
