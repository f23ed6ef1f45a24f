//! The frames of a muscle curves CSV (`estimate`'s muscles.csv) settled in order, each from the
//! last ([`face::WarmStart`]), by the Jacobi steps and by the tangent quasi-Newton candidate
//! (`tissue::SettleMethod::TangentQuasiNewton`), both from the same start, on the CPU backend:
//! per frame the steps (force evaluations for the candidate), the time and how far apart the
//! two equilibria lie; then a table of medians, means and maxima.
//!
//! `cargo run --release -p muscle-face --example sequence_settles -- MUSCLES.csv [--every N]
//! [--residuals FRAME]` (`--every N`: print every N-th frame's line, default 1;
//! `--residuals FRAME`: print each method's residual at each check of that frame's settle).

use anyhow::{Context, Result, bail};
use std::time::Instant;
use tissue::{SettleMethod, Solver};

struct Column {
    steps: Vec<u32>,
    ms: Vec<f64>,
    failed: Vec<usize>,
}

impl Column {
    fn new() -> Self {
        Self { steps: Vec::new(), ms: Vec::new(), failed: Vec::new() }
    }

    fn summary(&self, name: &str) -> String {
        let median = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let steps: Vec<f64> = self.steps.iter().map(|&s| s as f64).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
        format!(
            "| {name} | {} | {:.0} / {:.1} / {:.0} | {:.1} / {:.1} / {:.1} | {:.0} |",
            self.steps.len(),
            median(&steps),
            mean(&steps),
            max(&steps),
            median(&self.ms),
            mean(&self.ms),
            max(&self.ms),
            self.ms.iter().sum::<f64>(),
        ) + &match self.failed.as_slice() {
            [] => String::new(),
            failed => format!(" failed on {} frames, the first {:?}", failed.len(), &failed[..failed.len().min(5)]),
        }
    }
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else { bail!("usage: sequence_settles MUSCLES.csv [--every N]") };
    let every: usize = match args.iter().position(|a| a == "--every") {
        Some(i) => args.get(i + 1).context("--every needs a number")?.parse().context("--every")?,
        None => 1,
    };
    let residuals_of: Option<usize> = match args.iter().position(|a| a == "--residuals") {
        Some(i) => Some(args.get(i + 1).context("--residuals needs a frame")?.parse().context("--residuals")?),
        None => None,
    };
    let curve = |name: &str, history: &[f32]| {
        let values: Vec<String> = history.iter().map(|r| format!("{r:.1e}")).collect();
        println!("  {name} residuals (N): {}", values.join(", "));
    };
    let face = std::sync::Arc::new(muscle_face::default_face()?);
    let names: Vec<String> = face.layout.muscles.iter().map(|m| m.name.clone()).collect();
    let rows = muscle_face::tracks::read_muscle_csv(path.as_ref(), &names)?;
    let mut jacobi = Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let mut candidates = Vec::new();
    for (name, method) in [
        ("tangent quasi-Newton", SettleMethod::TangentQuasiNewton),
        ("Jacobi-scaled quasi-Newton", SettleMethod::JacobiQuasiNewton),
    ] {
        candidates.push((
            name,
            Solver::new(face.tissue.clone(), gpu::Backend::Cpu).with_method(method)?,
            Column::new(),
        ));
    }
    let mut warm = face::WarmStart::at_rest(&face);
    let mut by_jacobi = Column::new();
    for (frame, vector) in rows.iter().filter_map(|(frame, v)| v.as_ref().map(|v| (*frame, v))) {
        let drive = face.drive(vector);
        let start = warm.start(&face, vector, &drive);
        let mut a = start.clone();
        let clock = Instant::now();
        let report = jacobi.settle(&mut a, &drive).with_context(|| format!("frame {frame}: the Jacobi steps"))?;
        by_jacobi.ms.push(clock.elapsed().as_secs_f64() * 1e3);
        by_jacobi.steps.push(report.steps);
        let mut line =
            format!("frame {frame}: Jacobi {} steps, {:.1} ms", report.steps, by_jacobi.ms.last().expect("pushed"));
        let show = residuals_of == Some(frame);
        if show {
            let interval = face.tissue.params.check_interval_steps;
            curve(&format!("Jacobi steps (a check every {interval} steps)"), &report.residual_history_n);
        }
        for (name, solver, column) in &mut candidates {
            let mut b = start.clone();
            let clock = Instant::now();
            let outcome = solver.settle(&mut b, &drive);
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            line += &match outcome {
                Ok(r) => {
                    if show {
                        curve(&format!("{name} (one an accepted step)"), &r.residual_history_n);
                    }
                    column.ms.push(ms);
                    column.steps.push(r.steps);
                    format!(" | {name} {} evaluations, {ms:.1} ms, {:.1e} apart", r.steps, b.max_relative_distance(&a))
                }
                Err(e) => {
                    column.failed.push(frame);
                    format!(" | {name} failed after {ms:.1} ms: {e}")
                }
            };
        }
        if by_jacobi.steps.len().is_multiple_of(every) {
            println!("{line}");
        }
        warm.settled(vector.clone(), &drive, a);
    }
    println!();
    println!("| method | frames settled | steps: median / mean / max | ms: median / mean / max | ms in all |");
    println!("|---|---|---|---|---|");
    println!("{}", by_jacobi.summary("Jacobi steps"));
    for (name, _, column) in &candidates {
        println!("{}", column.summary(&format!("{name} (evaluations)")));
    }
    Ok(())
}
