//! Writes a synthetic marker sequence with its ground truth: the default face through the
//! default camera, green markers on the feature points, an expression ramp (or a tour of
//! every preset), optional head motion, illumination change, blur and noise.
//!
//! `cargo run --release --bin synth -- --out DIR [--preset NAME | --all-presets] [--frames N]
//! [--noise S] [--blur R] [--head-motion] [--seed N]`
//!
//! Output: `DIR/frames/frame_0000.png …` (frame 0 neutral), `DIR/truth_muscles.csv`
//! (`frame,<muscle names…>,jaw`) and `DIR/truth_tracks.csv` (`frame,index,x,y`, every mesh
//! vertex, px, origin top-left). The folder is written whole, through a staging folder, and
//! replaces an existing one only if that is empty or an earlier `synth` sequence (or with
//! `--force`); see `muscle_face::output`.

use anyhow::{Context, Result, bail};
use clap::Parser;
use face::{MuscleVector, PresetGroup};
use muscle_face::output::{SYNTH_SCHEMA, Staging};
use muscle_face::synthetic::{
    self, Blur, Curve, Generator, HeadPose, Illumination, Keyframe, MarkerStyle, SequenceSpec,
};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(about = "Write a synthetic marker sequence of the default face with its ground truth")]
struct Args {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Replace the output folder even if it holds files that are not an earlier sequence.
    #[arg(long)]
    force: bool,
    /// The expression to ramp to and back (a preset of assets/presets.toml).
    #[arg(long, default_value = "happiness", conflicts_with = "all_presets")]
    preset: String,
    /// Mix a second preset into the first at --mix-weight.
    #[arg(long, value_name = "NAME", conflicts_with = "all_presets")]
    mix: Option<String>,
    /// Weight of --mix (the first preset has weight 1).
    #[arg(long, default_value_t = 0.5)]
    mix_weight: f32,
    /// Ramp to every expression and mouth shape and back in turn, --frames frames per preset
    /// (the single action units are left out).
    #[arg(long)]
    all_presets: bool,
    /// Frames of the ramp (per preset with --all-presets).
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Sensor noise σ, grey levels of 0–255.
    #[arg(long, default_value_t = 0.0)]
    noise: f32,
    /// Blur: Gaussian σ in px (a box of half-width R px with --box-blur).
    #[arg(long, default_value_t = 0.0)]
    blur: f32,
    /// Use a box blur instead of a Gaussian.
    #[arg(long)]
    box_blur: bool,
    /// A gentle head sway: ±0.08 rad yaw, ±0.05 rad pitch, ±0.03 rad roll, ±0.5 cm sideways,
    /// ±0.3 cm up and down, ±1 cm towards the camera.
    #[arg(long)]
    head_motion: bool,
    /// Illumination gain at the last frame (1 at frame 0, linear in between).
    #[arg(long, default_value_t = 1.0)]
    gain: f32,
    /// Left-to-right illumination gradient at the last frame (0 at frame 0).
    #[arg(long, default_value_t = 0.0)]
    gradient: f32,
    /// Marker disc radius, px.
    #[arg(long, default_value_t = synthetic::DEFAULT_MARKER_RADIUS_PX)]
    marker_radius: f32,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("{notice}"))?;
    let face = muscle_face::default_face()?;
    let presets = muscle_face::default_presets(&face)?;
    let features = muscle_face::default_feature_points(&face)?;
    if features.points.is_empty() {
        bail!("assets/feature_points.toml lists no feature points; run the feature_points binary first");
    }
    let camera = muscle_face::default_camera()?;
    let neutral = MuscleVector::neutral(&face.layout);
    let preset = |name: &str| -> Result<MuscleVector> {
        Ok(presets
            .get(name)
            .with_context(|| {
                let names: Vec<&str> = presets.presets.iter().map(|p| p.name.as_str()).collect();
                format!("no preset {name:?}; presets: {}", names.join(", "))
            })?
            .muscles
            .clone())
    };
    let (muscles, frame_count) = if args.all_presets {
        let peaks: Vec<MuscleVector> =
            presets.presets.iter().filter(|p| p.group != PresetGroup::ActionUnit).map(|p| p.muscles.clone()).collect();
        (synthetic::ramp_tour(&neutral, &peaks, args.frames), synthetic::ramp_tour_frames(peaks.len(), args.frames))
    } else {
        let first = preset(&args.preset)?;
        let peak = match &args.mix {
            Some(name) => synthetic::mix(&[(&first, 1.0), (&preset(name)?, args.mix_weight)]),
            None => first,
        };
        (synthetic::ramp_there_and_back(&neutral, &peak, args.frames), args.frames.max(3))
    };
    let head = if args.head_motion {
        let amplitude = HeadPose { yaw_rad: 0.08, pitch_rad: 0.05, roll_rad: 0.03, translation_cm: [0.5, 0.3, 1.0] };
        synthetic::head_sway(frame_count, amplitude, 1.0)
    } else {
        Curve::constant(HeadPose::REST)
    };
    let illumination = Curve::new(vec![
        Keyframe { frame: 0, value: Illumination::default() },
        Keyframe {
            frame: frame_count.saturating_sub(1).max(1),
            value: Illumination { gain: args.gain, left_right_gradient: args.gradient },
        },
    ])?;
    let blur = match (args.blur, args.box_blur) {
        (r, _) if r <= 0.0 => Blur::None,
        (r, true) => Blur::Box { radius_px: r.round() as u32 },
        (sigma_px, false) => Blur::Gaussian { sigma_px },
    };
    let mut markers = MarkerStyle::green(features.points.iter().map(|p| p.vertex).collect());
    markers.radius_px = args.marker_radius;
    let spec = SequenceSpec {
        frame_count,
        muscles,
        head,
        head_pivot_cm: synthetic::DEFAULT_HEAD_PIVOT_CM,
        illumination,
        blur,
        noise_sigma_levels: args.noise,
        markers,
        seed: args.seed,
    };

    let staging = Staging::new(&args.out, &[], args.force, SYNTH_SCHEMA)?;
    staging.create_dir("frames")?;
    let mut muscles_csv = staging.create("truth_muscles.csv")?;
    let mut tracks_csv = staging.create("truth_tracks.csv")?;
    muscles_csv.write_all(muscle_face::tracks::muscle_csv_header(&face).as_bytes())?;
    tracks_csv.write_all(muscle_face::tracks::TRACKS_CSV_HEADER.as_bytes())?;
    let mut generator = Generator::new(face, camera, backend);
    let started = std::time::Instant::now();
    generator.generate(&spec, |frame| -> Result<()> {
        let k = frame.truth.frame;
        staging.write(&format!("frames/frame_{k:04}.png"), &frame.image.encode_png()?)?;
        muscles_csv.write_all(muscle_face::tracks::muscle_csv_row(k, &frame.truth.muscles).as_bytes())?;
        tracks_csv.write_all(
            muscle_face::tracks::tracks_csv_rows(k, (0u32..).zip(frame.truth.vertices_px.iter().copied())).as_bytes(),
        )?;
        if k % 50 == 49 {
            eprintln!("{} / {frame_count} frames", k + 1);
        }
        Ok(())
    })?;
    muscles_csv.finish()?;
    tracks_csv.finish()?;
    staging.commit()?;
    eprintln!(
        "wrote {frame_count} frames and the ground truth to {} in {:.1} s",
        args.out.display(),
        started.elapsed().as_secs_f32()
    );
    Ok(())
}
