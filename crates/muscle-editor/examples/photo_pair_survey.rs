//! How near the truth Estimate sets the sliders: every preset at half and at full intensity
//! rendered as a photograph pair (neutral, expression; green markers on the feature points,
//! the model's camera), estimated as the editor's Estimate button does, and printed as a
//! table: the mean slider error against the truth beside the neutral face's, the preset
//! nearest the estimate, and the estimator's feature-point error.
//!
//! ```text
//! cargo run --release -p muscle-editor --example photo_pair_survey
//! ```

use face::MuscleVector;
use muscle_face::synthetic::{Curve, Generator, Keyframe, MarkerStyle, SequenceSpec};

fn mean_difference(a: &MuscleVector, b: &MuscleVector) -> f32 {
    let sum: f32 =
        a.contractions.iter().zip(&b.contractions).map(|(x, y)| (x - y).abs()).sum::<f32>() + (a.jaw - b.jaw).abs();
    sum / (a.contractions.len() + 1) as f32
}

fn scaled(v: &MuscleVector, scale: f32) -> MuscleVector {
    MuscleVector { contractions: v.contractions.iter().map(|c| c * scale).collect(), jaw: v.jaw * scale }
}

fn main() -> anyhow::Result<()> {
    let model = muscle_face::default_model()?;
    let presets = muscle_face::default_presets(&model.face)?;
    let mut generator = Generator::new((*model.face).clone(), model.camera, gpu::Backend::Cpu);
    let markers = MarkerStyle::green(model.features.points.iter().map(|p| p.vertex).collect());
    let neutral = MuscleVector::neutral(&model.face.layout);
    println!("| preset | intensity | slider error | neutral face's | nearest preset | feature error (px) |");
    println!("|---|---|---|---|---|---|");
    let (mut worse, mut recognised, mut cases) = (0, 0, 0);
    for preset in &presets.presets {
        for scale in [0.5, 1.0] {
            let truth = scaled(&preset.muscles, scale);
            let spec = SequenceSpec {
                muscles: Curve::new(vec![
                    Keyframe { frame: 0, value: neutral.clone() },
                    Keyframe { frame: 1, value: truth.clone() },
                ])?,
                ..SequenceSpec::still(&model.face, markers.clone(), 2)
            };
            let mut images = Vec::new();
            for frame in generator.frames(&spec) {
                let frame = frame?;
                images.push(image::RgbImage::from_raw(frame.image.width, frame.image.height, frame.image.rgb).unwrap());
            }
            let estimate = muscle_editor::estimation::estimate_photos(
                &model,
                gpu::Backend::Cpu,
                &images[0],
                &images[1],
                None,
                &mut muscle_face::pipeline::Silent,
            )?;
            let error = mean_difference(&estimate.muscles, &truth);
            let at_rest = mean_difference(&neutral, &truth);
            let nearest = presets
                .presets
                .iter()
                .min_by(|a, b| {
                    let d = |p: &face::Preset| mean_difference(&estimate.muscles, &scaled(&p.muscles, scale));
                    d(a).total_cmp(&d(b))
                })
                .map_or("—", |p| p.name.as_str());
            cases += 1;
            worse += usize::from(error > at_rest);
            recognised += usize::from(nearest == preset.name);
            println!(
                "| {} | {scale} | {error:.3} | {at_rest:.3} | {nearest} | {:.2} |",
                preset.name, estimate.feature_error_px
            );
        }
    }
    println!();
    println!(
        "{worse} of {cases} estimates farther from the truth than the neutral face; the nearest preset is the true one in {recognised} of {cases}"
    );
    Ok(())
}
