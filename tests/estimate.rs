//! The main job on sequences whose truth is known: tracks made by the model itself, seen
//! through another camera pose and a head that moves, estimated back into muscles.

use glam::{Mat2, Vec2};
use muscle_face::estimate::{EstimateError, EstimateParams, FrameResult, Model, Sequence};
use muscle_face::fitting::Affine2;
use muscle_face::tracks::IBUG68_TO_MEDIAPIPE;
use std::collections::BTreeMap;

struct Fixture {
    model: Model,
    face: std::sync::Arc<face::Face>,
    features: std::sync::Arc<face::FeaturePoints>,
    camera: render::Camera,
    presets: face::Presets,
}

fn fixture() -> Fixture {
    let model = muscle_face::default_model().unwrap();
    let presets = muscle_face::default_presets(&model.face).unwrap();
    Fixture { face: model.face.clone(), features: model.features.clone(), camera: model.camera, presets, model }
}

/// Every vertex of each settled muscle vector, through the model camera and then `view`.
fn tracks(f: &Fixture, vectors: &[face::MuscleVector], views: &[Affine2]) -> Vec<BTreeMap<u32, [f32; 2]>> {
    let mut solver = tissue::Solver::new(f.face.tissue.clone(), gpu::Backend::Cpu);
    let states = f.face.settle_from_rest(&mut solver, vectors).unwrap();
    states
        .iter()
        .zip(views)
        .map(|(state, view)| {
            state
                .surface_cm(&f.face.tissue)
                .iter()
                .enumerate()
                .map(|(v, &p)| (v as u32, view.apply(Vec2::from(f.camera.project(p).unwrap())).to_array()))
                .collect()
        })
        .collect()
}

fn mean_abs(a: &face::MuscleVector, b: &face::MuscleVector) -> f32 {
    let sum: f32 =
        a.contractions.iter().zip(&b.contractions).map(|(x, y)| (x - y).abs()).sum::<f32>() + (a.jaw - b.jaw).abs();
    sum / (a.contractions.len() + 1) as f32
}

/// An unseen blend of happiness and surprise at the given strengths, and its tracks
/// seen through another person's framing with a head that turns and shifts a little.
fn unseen_blend(f: &Fixture, strengths: &[f32]) -> (Vec<face::MuscleVector>, Vec<BTreeMap<u32, [f32; 2]>>) {
    let happiness = &f.presets.get("happiness").unwrap().muscles;
    let surprise = &f.presets.get("surprise").unwrap().muscles;
    // A blend of two expressions at strengths the training never used.
    let blend = |s: f32| face::MuscleVector {
        contractions: happiness
            .contractions
            .iter()
            .zip(&surprise.contractions)
            .map(|(a, b)| s * (0.55 * a + 0.35 * b))
            .collect(),
        jaw: s * (0.55 * happiness.jaw + 0.35 * surprise.jaw),
    };
    let truth: Vec<face::MuscleVector> = strengths.iter().map(|&s| blend(s)).collect();
    // Another person's framing (scale, roll, offset) and a head that turns and shifts a little.
    let person = Affine2 { matrix: Mat2::from_angle(0.04) * 0.9, translation_px: Vec2::new(25.0, -10.0) };
    let head = |k: usize| Affine2 {
        matrix: Mat2::from_angle(0.02 * k as f32) * (1.0 + 0.01 * k as f32),
        translation_px: Vec2::new(3.0 * k as f32, -2.0 * k as f32),
    };
    let views: Vec<Affine2> = (0..truth.len())
        .map(|k| {
            let h = head(k);
            Affine2 {
                matrix: h.matrix * person.matrix,
                translation_px: h.matrix * person.translation_px + h.translation_px,
            }
        })
        .collect();
    let frames = tracks(f, &truth, &views);
    (truth, frames)
}

/// `frames` estimated from the first, refined or as the networks give it.
fn run(f: &Fixture, frames: &[BTreeMap<u32, [f32; 2]>], refine: bool) -> Vec<FrameResult> {
    let solver = tissue::Solver::new(f.face.tissue.clone(), gpu::Backend::Cpu);
    let params =
        if refine { EstimateParams::default() } else { EstimateParams { refinement: None, ..Default::default() } };
    let mut sequence = Sequence::start(f.model.clone(), solver, 0, &frames[0], &params).unwrap();
    assert!(
        sequence.fit().affine_residual_px < 0.05,
        "an affine view of the model fits exactly: {:?}",
        sequence.fit().affine_residual_px
    );
    frames.iter().enumerate().map(|(k, points)| sequence.frame(k, points, k as f32 / 30.0).unwrap()).collect()
}

/// Per frame the feature-point error (px) and the muscle error of estimating `frames`.
fn estimate(
    f: &Fixture,
    frames: &[BTreeMap<u32, [f32; 2]>],
    truth: &[face::MuscleVector],
    refine: bool,
) -> Vec<(f32, f32)> {
    run(f, frames, refine)
        .iter()
        .zip(truth)
        .enumerate()
        .map(|(k, (result, truth))| {
            let muscle_error = mean_abs(&result.muscles, truth);
            eprintln!(
                "refine {refine}, frame {k}: feature-point error {:.3} px, muscle error {muscle_error:.4}",
                result.feature_error_px
            );
            (result.feature_error_px, muscle_error)
        })
        .collect()
}

#[test]
fn an_unseen_blend_seen_through_another_camera_with_head_motion_is_regenerated_within_a_pixel() {
    let f = fixture();
    let (truth, frames) = unseen_blend(&f, &[0.0, 0.45, 0.85]);
    for (k, (feature_error_px, muscle_error)) in estimate(&f, &frames, &truth, true).into_iter().enumerate() {
        assert!(feature_error_px < 1.0, "frame {k}: {feature_error_px:.3} px");
        assert!(muscle_error < 0.1, "frame {k}: muscle error {muscle_error}");
    }
}

/// The paper's regeneration takes the networks' estimate as it is; refining it against the
/// measured points brings every expressive frame closer, and the mean error down by more
/// than a fifth (measured: 0.26 px against 0.38 px).
#[test]
fn refining_the_networks_estimate_against_the_points_brings_the_regenerated_face_closer() {
    let f = fixture();
    let (truth, frames) = unseen_blend(&f, &[0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9]);
    let refined = estimate(&f, &frames, &truth, true);
    let network = estimate(&f, &frames, &truth, false);
    for k in 1..frames.len() {
        assert!(
            refined[k].0 < network[k].0,
            "frame {k}: refined {:.3} px, networks alone {:.3} px",
            refined[k].0,
            network[k].0
        );
    }
    let mean = |errors: &[(f32, f32)]| errors[1..].iter().map(|e| e.0).sum::<f32>() / (errors.len() - 1) as f32;
    assert!(
        mean(&refined) < 0.8 * mean(&network),
        "refined {:.3} px, networks alone {:.3} px",
        mean(&refined),
        mean(&network)
    );
}

/// A face further from the camera is the same face: the same track at 0.6 times the size
/// gives the same muscle curves and errors 0.6 times as large. Nothing in the pipeline may
/// count in pixels where it should count in the face's own size.
#[test]
fn a_face_further_from_the_camera_gives_the_same_muscles_and_proportionally_smaller_errors() {
    let f = fixture();
    let (_, near) = unseen_blend(&f, &[0.0, 0.45, 0.85]);
    let centre = Vec2::new(320.0, 240.0);
    let far: Vec<BTreeMap<u32, [f32; 2]>> = near
        .iter()
        .map(|points| points.iter().map(|(&v, &p)| (v, (centre + 0.6 * (Vec2::from(p) - centre)).to_array())).collect())
        .collect();
    for (k, (n, r)) in run(&f, &near, true).iter().zip(run(&f, &far, true)).enumerate() {
        let difference = mean_abs(&n.muscles, &r.muscles);
        assert!(difference < 0.005, "frame {k}: the muscles differ by {difference} on average");
        let expected_px = 0.6 * n.feature_error_px;
        assert!(
            (r.feature_error_px - expected_px).abs() < 0.05 + 0.05 * expected_px,
            "frame {k}: {:.3} px far, {:.3} px near",
            r.feature_error_px,
            n.feature_error_px
        );
    }
}

/// A feature point the input does not measure on the neutral frame moves with the measured
/// vertices within `EstimateParams::interpolation_radius_cm` of it, so OpenFace's 68 landmarks, which hold
/// only 11 of the 42 feature points, are enough. Points with no measured vertex in reach are
/// uncovered; more than a tenth of them and the neutral frame is refused with the counts.
#[test]
fn unmeasured_feature_points_are_interpolated_or_the_neutral_frame_is_refused_with_counts() {
    let f = fixture();
    let dense = tracks(&f, &[face::MuscleVector::neutral(&f.face.layout)], &[Affine2::IDENTITY]).remove(0);
    let start = |points: &BTreeMap<u32, [f32; 2]>| {
        let solver = tissue::Solver::new(f.face.tissue.clone(), gpu::Backend::Cpu);
        Sequence::start(f.model.clone(), solver, 0, points, &EstimateParams::default())
    };

    let openface: BTreeMap<u32, [f32; 2]> = IBUG68_TO_MEDIAPIPE.iter().map(|&v| (v, dense[&v])).collect();
    let sequence = start(&openface).expect("68 landmarks cover the feature points");
    let fit = sequence.fit();
    assert_eq!(fit.missing_feature_points.len(), 31);
    assert_eq!(fit.interpolated_feature_points.len(), 31);

    // Only the face below the nose: the forehead's points are out of reach.
    let rest = &f.face.tissue.surface.positions_cm;
    let lower: BTreeMap<u32, [f32; 2]> =
        dense.iter().filter(|&(&v, _)| rest[v as usize][1] < rest[1][1] - 1.0).map(|(&v, &p)| (v, p)).collect();
    let in_reach = |v: u32| {
        lower.keys().any(|&u| {
            glam::Vec3::from(rest[u as usize]).distance(glam::Vec3::from(rest[v as usize]))
                <= EstimateParams::default().interpolation_radius_cm
        })
    };
    let mut needed: Vec<u32> = f.features.points.iter().map(|p| p.vertex).collect();
    needed.sort_unstable();
    needed.dedup();
    let uncovered: Vec<u32> = needed.iter().copied().filter(|&v| !lower.contains_key(&v) && !in_reach(v)).collect();
    assert!(uncovered.len() >= 8, "the forehead is out of reach: {uncovered:?}");
    let error = start(&lower).unwrap_err();
    assert!(
        matches!(error, EstimateError::TooFewPoints { found, needed: 42, missing, example, .. }
            if missing == uncovered.len() && found == 42 - missing && uncovered.contains(&example)),
        "{error}"
    );
}

#[test]
fn the_shipped_networks_are_wired_to_the_shipped_layout_and_feature_points() {
    let f = fixture();
    assert_eq!(f.model.estimator.networks.len(), 3);
    let inputs: Vec<usize> = f.model.estimator.networks.iter().map(|n| n.network.input_count()).collect();
    assert_eq!(inputs, vec![16, 16, 52], "the paper's input sizes");
    // A network trained for another region is refused.
    let forehead = f.model.estimator.networks[0].network.clone();
    let error =
        muscle_face::networks::RegionNetwork::wire(&f.face, &f.features, face::Region::Mouth, forehead, "x.json")
            .unwrap_err();
    assert!(error.to_string().contains("x.json"), "{error}");
}
