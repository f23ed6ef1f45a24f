//! Settles every muscle alone at full strength, the jaw alone and every preset on the CPU
//! backend and prints a table: steps, settle time, the largest skin displacement and the
//! motion of the mouth corner, lips and brow. `cargo run --release -p face --example muscle_table`.

use face::{Face, MuscleVector, Presets};
use glam::Vec3;
use std::time::Instant;
use tissue::{Solver, SurfaceMesh, TissueParams, TissueState};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mesh = SurfaceMesh::load(&root.join("assets/mediapipe-face/canonical_face_model.obj"))?;
    let tissue_path = std::env::var("TISSUE_TOML").map_or(root.join("assets/tissue.toml"), Into::into);
    let params = match std::fs::read_to_string(tissue_path) {
        Ok(text) => TissueParams::from_toml_str("assets/tissue.toml", &text)?,
        Err(_) => TissueParams::default(),
    };
    let face = Face::build(mesh, params, "assets/muscles.toml", face::DEFAULT_LAYOUT_TOML)?;
    let tissue = face.tissue.clone();
    let presets = Presets::from_toml_str("assets/presets.toml", face::DEFAULT_PRESETS_TOML, &face.layout)?;
    let mut solver = Solver::new(tissue.clone(), gpu::Backend::Cpu);
    let mut cases: Vec<(String, MuscleVector)> = (0..face.layout.len())
        .map(|i| (face.layout.muscles[i].name.clone(), MuscleVector::single(&face.layout, i, 1.0)))
        .collect();
    cases.push(("jaw".into(), MuscleVector { jaw: 1.0, ..MuscleVector::neutral(&face.layout) }));
    for p in &presets.presets {
        cases.push((format!("preset {}", p.name), p.muscles.clone()));
    }
    let rest = &tissue.surface.positions_cm;
    let gap =
        |s: &TissueState, a: usize, b: usize| (s.positions_cm[a][1] - s.positions_cm[b][1]) - (rest[a][1] - rest[b][1]);
    let gapx =
        |s: &TissueState, a: usize, b: usize| (s.positions_cm[a][0] - s.positions_cm[b][0]) - (rest[a][0] - rest[b][0]);
    let d = |s: &TissueState, v: usize| Vec3::from(s.positions_cm[v]) - Vec3::from(rest[v]);
    println!(
        "{:<44} {:>5} {:>7} {:>6}  {:>17} {:>17} {:>17} {:>17} {:>17} {:>5} {:>5}",
        "case", "steps", "ms", "max", "corner 291", "lip 13", "lip 14", "lip 17", "brow 334", "eye", "width"
    );
    for (name, vector) in &cases {
        let drive = face.drive(vector);
        let mut state = face.start_state(&drive);
        let start = Instant::now();
        let report = match solver.settle(&mut state, &drive) {
            Ok(r) => r,
            Err(e) => {
                println!("{name:<44} FAILED: {e}");
                continue;
            }
        };
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let max = (0..rest.len()).map(|v| d(&state, v).length()).fold(0.0, f32::max);
        let f = |v: usize| {
            let x = d(&state, v);
            format!("{:+.2} {:+.2} {:+.2}", x.x, x.y, x.z)
        };
        println!(
            "{name:<44} {:>5} {ms:>7.1} {max:>6.2}  {:>17} {:>17} {:>17} {:>17} {:>17} {:+.2} {:+.2}",
            report.steps,
            f(291),
            f(13),
            f(14),
            f(17),
            f(334),
            gap(&state, 386, 374),
            gapx(&state, 291, 61)
        );
    }
    Ok(())
}
