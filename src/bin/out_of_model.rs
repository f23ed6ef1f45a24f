//! `out_of_model`: the estimator on expressions its own model did not make (see
//! `muscle_face::out_of_model`): the six basic emotions made by py-feat's map from action units
//! to the mesh, ramped over 11 frames, fed as 2D points (all 468, all 468 with the head
//! turning, each with the affine head pose and with the rigid one that the camera's focal
//! length allows, or the 42 feature points only), and the regenerated face scored on all 468
//! points against the truth, beside the
//! *no motion* and *head only* baselines; then the same faces rendered with green markers on
//! the feature points, as marker frames. Prints a table, then the action units
//! (`muscle_face::aus`) the estimate implies at each expression's full frame, given every
//! point, beside the true ones.
//!
//! ```text
//! cargo run --release --bin out_of_model
//! cargo run --release --bin out_of_model -- --write-textured DIR
//! ```
//!
//! With `--write-textured DIR` it writes the textured frames instead, for other tools (e.g.
//! `tools/flow_compare.py`, which runs OpenCV's flow on them): per expression
//! `DIR/EXPRESSION/frames/frame_NNNN.png`, the truth of every vertex in every frame
//! (`truth_tracks.csv`), the neutral frame's alone (`neutral.csv`) and the same ramp with the
//! head turning (`turning_tracks.csv`, `HeadTurn::DEFAULT`), as tracks CSV.

use anyhow::{Context, Result};
use clap::Parser;
use glam::Vec2;
use muscle_face::estimate::EstimateParams;
use muscle_face::out_of_model::{
    EXPRESSIONS, Followed, HeadTurn, OutOfModel, head_only, mean_distance_px, motion_error_ratio,
};
use muscle_face::pipeline::{Estimated, EstimatedFrame, Estimation, Input, ReadOptions, Silent};
use muscle_face::refine::RefineParams;

#[path = "../refine_args.rs"]
mod refine_args;
use refine_args::RefineArgs;

#[derive(Parser, Debug)]
#[command(about = "The estimator on expressions its own model did not make")]
struct Args {
    /// Write the textured frames of every expression, with their truth, into this folder
    /// (created; an earlier one of these replaced only with --force), and stop.
    #[arg(long, value_name = "DIR")]
    write_textured: Option<std::path::PathBuf>,
    /// Replace the --write-textured folder even when it was not written by this tool.
    #[arg(long, requires = "write_textured")]
    force: bool,
    #[command(flatten)]
    refine: RefineArgs,
    /// The frames without markers: each feature point moves as the mean motion of the points
    /// followed within this radius (cm; `estimate --flow-mask-cm`).
    #[arg(long, value_name = "CM", default_value_t = 0.0)]
    flow_mask_cm: f32,
}

/// Writes every expression's textured frames and truth into `out` (see the module
/// documentation).
fn write_textured(
    out: &std::path::Path,
    force: bool,
    model: &muscle_face::estimate::Model,
    test: &OutOfModel,
) -> Result<()> {
    let staging = muscle_face::output::Staging::new(out, &[], force, muscle_face::output::SYNTH_SCHEMA)?;
    let texture = muscle_face::out_of_model::skin_texture(model.camera.width_px(), model.camera.height_px());
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    for expression in EXPRESSIONS {
        let name = expression.name;
        staging.create_dir(&format!("{name}/frames"))?;
        let triangles = &model.face.tissue.surface.triangles;
        let images = muscle_face::out_of_model::textured_frames(test, expression, triangles, &texture, &mut renderer)?;
        for (k, image) in images.iter().enumerate() {
            let png = muscle_face::output::png_bytes(
                image.as_raw(),
                image.width(),
                image.height(),
                image::ExtendedColorType::Rgb8,
                muscle_face::output::PngEffort::Fast,
            )?;
            staging.write(&format!("{name}/frames/frame_{k:04}.png"), &png)?;
        }
        let truth = test.ramp(expression)?;
        staging.write(&format!("{name}/truth_tracks.csv"), muscle_face::out_of_model::tracks_csv(&truth).as_bytes())?;
        staging.write(&format!("{name}/neutral.csv"), muscle_face::out_of_model::tracks_csv(&truth[..1]).as_bytes())?;
        let turning = test.turning_ramp(expression, Some(HeadTurn::DEFAULT))?;
        staging
            .write(&format!("{name}/turning_tracks.csv"), muscle_face::out_of_model::tracks_csv(&turning).as_bytes())?;
    }
    staging.commit()?;
    eprintln!("wrote {} expressions' textured frames and truth to {}", EXPRESSIONS.len(), out.display());
    Ok(())
}

/// What the estimator is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Given {
    AllPoints,
    /// Every point, the camera's focal length given: a rigid head pose in perspective.
    AllPointsFocal,
    /// Every point, the head turning (`HeadTurn::DEFAULT`).
    AllPointsTurning,
    /// As `AllPointsTurning`, the camera's focal length given: a rigid head pose in perspective.
    AllPointsTurningFocal,
    /// As `AllPointsTurningFocal`, the focal length estimated from the sequence
    /// (`fitting::estimate_focal_px`, as `estimate --focal-px auto` does).
    AllPointsTurningEstimatedFocal,
    FeaturePoints,
}

/// The mean over `frames` of the regenerated face's, *no motion*'s and *head only*'s distance
/// from the `truth` (px, all vertices).
fn scores(frames: &[EstimatedFrame], truth: &[Vec<Option<Vec2>>]) -> Result<[f32; 3]> {
    let mut sums = [0.0f32; 3];
    for frame in frames {
        let k = frame.points.frame;
        let each = [
            mean_distance_px(&frame.result.regenerated_px, &truth[k]),
            mean_distance_px(&truth[0], &truth[k]),
            mean_distance_px(&head_only(&truth[0], &truth[k]), &truth[k]),
        ];
        for (sum, score) in sums.iter_mut().zip(each) {
            *sum += score.context("no vertex in common")?;
        }
    }
    Ok(sums.map(|s| s / frames.len().max(1) as f32))
}

fn main() -> Result<()> {
    let args = Args::parse();
    let model = muscle_face::default_model()?;
    let test = OutOfModel::of_model(&model)?;
    if let Some(out) = &args.write_textured {
        return write_textured(out, args.force, &model, &test);
    }
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("notice: {notice}"))?;
    let feature_vertices: Vec<u32> = model.features.points.iter().map(|p| p.vertex).collect();
    let defaults =
        EstimateParams { refinement: args.refine.params(RefineParams::default()), ..EstimateParams::default() };
    println!(
        "py-feat's AU-to-mesh faces, {} frames a ramp, the model's camera; the neutral face is {:.2} cm from the model's on average",
        muscle_face::out_of_model::RAMP_FRAMES,
        test.shape_difference_cm
    );
    println!();
    println!(
        "| expression | input | regenerated, mean px | no motion | head only | ratio to no motion / head only | regenerated at the neutral frame | motion error / true motion |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let au_map = muscle_face::aus::AuMap::new(&model.face.layout);
    let mut peaks = Vec::new();
    let focal_params = EstimateParams {
        focal_px: Some(model.camera.intrinsics.focal_px[0]),
        principal_px: Some(model.camera.intrinsics.principal_px),
        ..defaults.clone()
    };
    let blocks = [
        Given::AllPoints,
        Given::AllPointsFocal,
        Given::AllPointsTurning,
        Given::AllPointsTurningFocal,
        Given::AllPointsTurningEstimatedFocal,
        Given::FeaturePoints,
    ];
    for given in blocks {
        let label = match given {
            Given::AllPoints => "all 468 points",
            Given::AllPointsFocal => "all 468, --focal-px",
            Given::AllPointsTurning => "all 468, head turning",
            Given::AllPointsTurningFocal => "all 468, head turning, --focal-px",
            Given::AllPointsTurningEstimatedFocal => "all 468, head turning, --focal-px auto",
            Given::FeaturePoints => "42 feature points",
        };
        let turn = matches!(
            given,
            Given::AllPointsTurning | Given::AllPointsTurningFocal | Given::AllPointsTurningEstimatedFocal
        )
        .then_some(HeadTurn::DEFAULT);
        let params = if matches!(given, Given::AllPointsFocal | Given::AllPointsTurningFocal) {
            focal_params.clone()
        } else {
            defaults.clone()
        };
        let (mut totals, mut neutral_total, mut motion_total) = ([0.0f32; 3], 0.0f32, 0.0f32);
        for expression in EXPRESSIONS {
            let truth = test.turning_ramp(expression, turn)?;
            let frames = muscle_face::out_of_model::as_points(&truth, |v| {
                given != Given::FeaturePoints || feature_vertices.contains(&v)
            });
            let mut params = params.clone();
            let mut label = label.to_string();
            if given == Given::AllPointsTurningEstimatedFocal {
                let intrinsics = &model.camera.intrinsics;
                let size = [intrinsics.width_px as f32, intrinsics.height_px as f32];
                let found = muscle_face::pipeline::estimate_focal(
                    &model,
                    &frames,
                    0,
                    Some(intrinsics.principal_px),
                    Some(size),
                )?;
                let focal = found.estimate.focal_px.context("the turning head did not tell the focal length")?;
                label = format!("{label} ({focal:.0} px; true {:.0})", intrinsics.focal_px[0]);
                params = EstimateParams { focal_px: Some(focal), ..focal_params.clone() };
            }
            let input = Input::Points { name: format!("{} ({label})", expression.name), frames };
            let estimation = Estimation::open(model.clone(), input, &ReadOptions::default(), &params, backend)?;
            let Estimated { frames, missing } = estimation.collect(&mut Silent)?;
            if !missing.is_empty() {
                anyhow::bail!("{}: frames not estimated: {missing:?}", expression.name);
            }
            if given == Given::AllPoints
                && let Some(last) = frames.last()
            {
                peaks.push((expression, last.result.muscles.clone()));
            }
            let means = scores(&frames, &truth)?;
            let at_neutral =
                mean_distance_px(&frames[0].result.regenerated_px, &truth[0]).context("no vertex in common")?;
            neutral_total += at_neutral / EXPRESSIONS.len() as f32;
            let regenerated: Vec<Vec<Option<Vec2>>> = frames.iter().map(|f| f.result.regenerated_px.clone()).collect();
            let motion = motion_error_ratio(&regenerated, &truth).context("no motion to compare")?;
            motion_total += motion / EXPRESSIONS.len() as f32;
            for (total, mean) in totals.iter_mut().zip(means) {
                *total += mean / EXPRESSIONS.len() as f32;
            }
            println!(
                "| {} | {label} | {:.2} | {:.2} | {:.2} | {:.2} / {:.2} | {at_neutral:.2} | {motion:.2} |",
                expression.name,
                means[0],
                means[1],
                means[2],
                means[0] / means[1],
                means[0] / means[2]
            );
        }
        println!(
            "| **mean** | {label} | **{:.2}** | {:.2} | {:.2} | **{:.2} / {:.2}** | {neutral_total:.2} | {motion_total:.2} |",
            totals[0],
            totals[1],
            totals[2],
            totals[0] / totals[1],
            totals[0] / totals[2]
        );
    }
    println!();
    println!("Marker frames: the same ramps rendered with green markers at the 42 feature points (no blur, no noise):");
    println!();
    println!("| expression | result | regenerated, mean px (all 468) | no motion | head only |");
    println!("|---|---|---|---|---|");
    let mut renderer = render::Renderer::new(backend);
    for expression in EXPRESSIONS {
        let truth = test.ramp(expression)?;
        let images = muscle_face::out_of_model::marker_frames(
            &test,
            expression,
            &model.face.tissue.surface.triangles,
            &feature_vertices,
            &mut renderer,
        )?;
        let frames = images.into_iter().enumerate().collect();
        let input = Input::Images { name: format!("{} (marker frames)", expression.name), frames };
        let outcome = Estimation::open(model.clone(), input, &ReadOptions::default(), &defaults, backend)
            .and_then(|estimation| estimation.collect(&mut Silent));
        match outcome {
            Err(error) => {
                let message = format!("{error:#}").replace('|', "/");
                println!("| {} | refused: {message} | — | — | — |", expression.name);
            }
            Ok(Estimated { frames, missing }) => {
                let [regenerated, no_motion, head] = scores(&frames, &truth)?;
                let result = format!("{} frames estimated, {} runs missing", frames.len(), missing.len());
                println!("| {} | {result} | {regenerated:.2} | {no_motion:.2} | {head:.2} |", expression.name);
            }
        }
    }
    println!();
    println!(
        "Frames without markers: the same ramps rendered with a skin texture stuck to the skin, the neutral frame's points given (all 468, or the 42 feature points alone) and followed by optical flow (`ReadOptions::flow_neutral_points`):"
    );
    println!();
    println!(
        "| expression | neutral frame | points followed, mean px from the truth | points left out | regenerated, mean px (all 468) | no motion | head only | ratio to no motion |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let texture = muscle_face::out_of_model::skin_texture(model.camera.width_px(), model.camera.height_px());
    // Each expression's frames, rendered once for both neutral inputs.
    let textured = EXPRESSIONS
        .iter()
        .map(|expression| {
            let triangles = &model.face.tissue.surface.triangles;
            muscle_face::out_of_model::textured_frames(&test, expression, triangles, &texture, &mut renderer)
        })
        .collect::<Result<Vec<_>>>()?;
    for (label, feature_points_only) in [("all 468", false), ("42 feature points", true)] {
        let given = |v: u32| !feature_points_only || feature_vertices.contains(&v);
        let mut flow_totals = [0.0f32; 3];
        for (expression, images) in EXPRESSIONS.iter().zip(&textured) {
            let truth = test.ramp(expression)?;
            let neutral = muscle_face::out_of_model::as_points(&truth[..1], given).remove(0).points_px;
            let read = ReadOptions {
                flow_neutral_points: Some(neutral),
                flow_mask_radius_cm: args.flow_mask_cm,
                ..ReadOptions::default()
            };
            let frames = images.iter().cloned().enumerate().collect();
            let input = Input::Images { name: format!("{} (textured frames)", expression.name), frames };
            let estimation = Estimation::open(model.clone(), input, &read, &defaults, backend)?;
            let Estimated { frames, .. } = estimation.collect(&mut Silent)?;
            // Scored on the points given at the neutral frame.
            let given_truth: Vec<Vec<Option<Vec2>>> =
                truth.iter().map(|frame| (0u32..).zip(frame).map(|(v, p)| p.filter(|_| given(v))).collect()).collect();
            let Followed { mean_px: followed, left_out, .. } =
                muscle_face::out_of_model::followed(frames.iter().map(|f| &f.points), &given_truth);
            let [regenerated, no_motion, head] = scores(&frames, &truth)?;
            for (total, value) in flow_totals.iter_mut().zip([followed, regenerated, no_motion]) {
                *total += value / EXPRESSIONS.len() as f32;
            }
            println!(
                "| {} | {label} | {followed:.2} | {left_out} | {regenerated:.2} | {no_motion:.2} | {head:.2} | {:.2} |",
                expression.name,
                regenerated / no_motion
            );
        }
        let [followed, regenerated, no_motion] = flow_totals;
        println!(
            "| **mean** | {label} | {followed:.2} | | **{regenerated:.2}** | {no_motion:.2} | | **{:.2}** |",
            regenerated / no_motion
        );
    }
    println!();
    println!(
        "Action units at the full frame, given every point (intensity 0–5; listed from 1; the truth is each at 1 on py-feat's scale):"
    );
    println!();
    println!("| expression | true | estimated | true ones estimated at 1 or more |");
    println!("|---|---|---|---|");
    let (mut found, mut asked) = (0, 0);
    for (expression, muscles) in &peaks {
        let intensities = au_map.intensities(muscles);
        let mut listed: Vec<(&str, f32)> = au_map
            .units
            .iter()
            .zip(&intensities)
            .map(|((unit, _), &v)| (unit.column.trim_end_matches("_r"), v))
            .filter(|(_, v)| *v >= 1.0)
            .collect();
        listed.sort_by(|a, b| b.1.total_cmp(&a.1));
        // Only the action units the output has a column for can be found.
        let true_aus: Vec<&str> = expression
            .aus
            .iter()
            .map(|(au, _)| *au)
            .filter(|au| au_map.units.iter().any(|(unit, _)| unit.column.trim_end_matches("_r") == *au))
            .collect();
        let hits = true_aus.iter().filter(|au| listed.iter().any(|(l, _)| l == *au)).count();
        (found, asked) = (found + hits, asked + true_aus.len());
        let estimated: Vec<String> = listed.iter().map(|(au, v)| format!("{au} {v:.1}")).collect();
        println!(
            "| {} | {} | {} | {hits} of {} |",
            expression.name,
            true_aus.join(" "),
            estimated.join(", "),
            true_aus.len()
        );
    }
    println!();
    println!("{found} of {asked} true action units estimated at 1 or more");
    Ok(())
}
