//! Chooses the feature points of the default face (paper §3-1) and writes
//! `assets/feature_points.toml`: per muscle the vertex that moves most in the default camera's
//! image when the muscle contracts alone, adjusted so the points move independently, plus
//! the normalisation reference points (§3-5). Deterministic: running it again on the same
//! assets writes the same file.
//!
//! `cargo run --release --bin feature_points [-- --output PATH]`

use anyhow::Result;
use clap::Parser;
use face::{FeaturePoints, Region};
use muscle_face::output::write_file;

use std::path::PathBuf;
use tissue::Solver;

#[derive(Parser, Debug)]
#[command(about = "Choose the feature points of the default face")]
struct Args {
    /// Where to write (default: assets/feature_points.toml).
    #[arg(long)]
    output: Option<PathBuf>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("{notice}"))?;
    let face = muscle_face::default_face()?;
    let mut solver = Solver::new(face.tissue.clone(), backend);
    let camera = muscle_face::default_camera()?;
    let (points, report) = FeaturePoints::select(&face, &mut solver, &camera)?;
    let header = format!(
        "Feature points of the default face (paper §3-1) and the normalisation reference points (§3-5).\n\
         Written by `cargo run --release --bin feature_points` from assets/muscles.toml,\n\
         assets/tissue.toml and the default camera; do not edit by hand.\n\
         Per muscle, the vertex whose image moves most when the muscle contracts alone (the next one\n\
         if taken, closer than {} cm to a chosen point in the front view, or moving like one: pattern correlation above\n\
         {}); mirrored pairs; regions topped up with the vertices that move most (`appended`).\n\
         Counts: {} left forehead, {} right forehead, {} mouth. Largest correlation between two\n\
         points of a region: {:.3}.",
        face::feature_points::MIN_SPACING_CM,
        face::feature_points::MAX_CORRELATION,
        points.region(Region::LeftForehead).count(),
        points.region(Region::RightForehead).count(),
        points.region(Region::Mouth).count(),
        report.largest_correlation,
    );
    let output = match args.output {
        Some(path) => path,
        None => muscle_face::assets::writable_dir()?.join(muscle_face::assets::FEATURE_POINTS),
    };
    write_file(&output, points.to_toml_string(&header).as_bytes())?;
    for (name, px) in &report.peak_displacement_px {
        eprintln!("{name:<44} peak {px:6.2} px");
    }
    eprintln!("wrote {}", output.display());
    Ok(())
}
