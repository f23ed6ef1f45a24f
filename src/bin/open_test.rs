//! The open test of §4-2/§4-3 on synthetic marker sequences whose muscle vectors the networks
//! never saw, printed like the paper's Table 2: per expression the marker position error (px)
//! between the captured and the regenerated face, and the muscle-parameter error.
//!
//! Each sequence: the expression blended with another preset and a seeded jitter per muscle,
//! ramped from neutral over 8 frames and held for 4, rendered at 640×480 with green markers on
//! the feature points, a small head sway, a 0.7 px blur and camera noise; then tracked,
//! estimated and regenerated exactly as `estimate` does.
//!
//! `cargo run --release --bin open_test [-- --noise 2 --seed 7]`

use anyhow::Result;
use clap::Parser;
use face::{MuscleVector, PresetGroup};
use glam::Vec2;
use mlp::SplitMix64;
use muscle_face::estimate::{Model, Sequence};
use muscle_face::frames::MarkerTracking;
use muscle_face::synthetic::{
    Blur, Curve, DEFAULT_HEAD_PIVOT_CM, Generator, HeadPose, Keyframe, MarkerStyle, SequenceSpec, head_sway, mix,
};

#[derive(Parser, Debug)]
#[command(about = "Open test on synthetic marker sequences, printed like the paper's Table 2")]
struct Args {
    /// Camera noise σ (0-255 levels).
    #[arg(long, default_value_t = 2.0)]
    noise: f32,
    /// Seed of the blends, the jitter and the noise.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Take the region networks' estimate as it is, as the paper does (no refinement).
    #[arg(long)]
    network_only: bool,
}

/// The paper's Table 2, marker position error (px) on a real person.
const PAPER_TABLE_2: [(&str, f32); 6] =
    [("anger", 9.79), ("disgust", 5.25), ("fear", 6.46), ("happiness", 3.91), ("sadness", 6.91), ("surprise", 6.48)];

const RAMP_FRAMES: usize = 8;
const FRAMES: usize = 12;

fn main() -> Result<()> {
    let args = Args::parse();
    let face = muscle_face::default_face()?;
    let presets = muscle_face::default_presets(&face)?;
    let features = muscle_face::default_feature_points(&face)?;
    let estimator = muscle_face::load_estimator(&face, &features)?;
    let camera = muscle_face::default_camera()?;
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("notice: {notice}"))?;
    let mut generator = Generator::new(face.clone(), camera, backend);
    let model = Model { face: &face, features: &features, estimator: &estimator, camera: &camera };
    let neutral = MuscleVector::neutral(&face.layout);
    let all: Vec<_> = presets.presets.iter().collect();
    let mut rng = SplitMix64::new(args.seed);

    println!(
        "| expression | marker position error (px) | against the true marker positions (px) | muscle-parameter error | paper, Table 2 (px) |"
    );
    println!("|---|---|---|---|---|");
    let mut totals = (0.0, 0.0, 0.0);
    let expressions: Vec<_> = presets.group(PresetGroup::Expression).collect();
    for (k, expression) in expressions.iter().enumerate() {
        let other = all[(rng.unit_f32() * all.len() as f32) as usize % all.len()];
        let mut peak = mix(&[(&expression.muscles, 0.8), (&other.muscles, 0.2)]);
        for c in &mut peak.contractions {
            *c = (*c * (0.85 + 0.3 * rng.unit_f32())).clamp(0.0, 1.0);
        }
        let spec = SequenceSpec {
            frame_count: FRAMES,
            muscles: Curve::new(vec![
                Keyframe { frame: 0, value: neutral.clone() },
                Keyframe { frame: RAMP_FRAMES, value: peak.clone() },
            ])?,
            head: head_sway(
                FRAMES,
                HeadPose { yaw_rad: 0.04, pitch_rad: 0.03, roll_rad: 0.02, translation_cm: [0.3, 0.2, 0.0] },
                0.5,
            ),
            head_pivot_cm: DEFAULT_HEAD_PIVOT_CM,
            blur: Blur::Gaussian { sigma_px: 0.7 },
            noise_sigma_levels: args.noise,
            markers: MarkerStyle::green(features.points.iter().map(|p| p.vertex).collect()),
            seed: args.seed * 100 + k as u64,
            ..SequenceSpec::still(&face, MarkerStyle::green(Vec::new()), FRAMES)
        };
        let solver = tissue::Solver::new(face.tissue.clone(), backend);
        let mut solver = Some(solver);
        let mut tracking = MarkerTracking::new(&face, &features, &camera);
        let mut sequence: Option<Sequence> = None;
        let (mut marker_error, mut true_error, mut frames, mut muscle_error, mut held) = (0.0, 0.0, 0, 0.0, 0);
        for frame in generator.frames(&spec) {
            let frame = frame?;
            let points = tracking.track(frame.image.view())?;
            if sequence.is_none() {
                let started = Sequence::start(model, solver.take().expect("one start"), 0, &points, None)?;
                sequence = Some(if args.network_only { started.network_only() } else { started });
            }
            let sequence = sequence.as_mut().expect("started");
            let result = sequence.frame(frame.truth.frame, &points, frame.truth.frame as f32 / 30.0)?;
            let truth_distances: Vec<f32> = features
                .points
                .iter()
                .filter(|p| frame.truth.visible[p.vertex as usize])
                .filter_map(|p| {
                    Some(
                        Vec2::from(frame.truth.vertices_px[p.vertex as usize]?)
                            .distance(result.regenerated_px[p.vertex as usize]?),
                    )
                })
                .collect();
            marker_error += result.feature_error_px;
            true_error += truth_distances.iter().sum::<f32>() / truth_distances.len().max(1) as f32;
            frames += 1;
            if frame.truth.frame >= RAMP_FRAMES {
                let t = &frame.truth.muscles;
                let sum: f32 =
                    t.contractions.iter().zip(&result.muscles.contractions).map(|(a, b)| (a - b).abs()).sum::<f32>()
                        + (t.jaw - result.muscles.jaw).abs();
                muscle_error += sum / (t.contractions.len() + 1) as f32;
                held += 1;
            }
        }
        let (m, t, mu) = (marker_error / frames as f32, true_error / frames as f32, muscle_error / held.max(1) as f32);
        totals = (totals.0 + m, totals.1 + t, totals.2 + mu);
        let paper =
            PAPER_TABLE_2.iter().find(|(n, _)| *n == expression.name).map_or("—".into(), |(_, v)| format!("{v:.2}"));
        println!("| {} (with {}) | {m:.2} | {t:.2} | {mu:.3} | {paper} |", expression.name, other.name);
    }
    let n = expressions.len() as f32;
    println!("| mean | {:.2} | {:.2} | {:.3} | 6.47 |", totals.0 / n, totals.1 / n, totals.2 / n);
    Ok(())
}
