//! The out-of-model test's parts: py-feat's AU-to-mesh map read in the right axis order, its
//! faces placed on the model's, and the estimator on one of its expressions beating the
//! baselines when it is given every point.

use glam::Vec2;
use muscle_face::au_mesh::{AuMesh, VERTICES};
use muscle_face::estimate::EstimateParams;
use muscle_face::out_of_model::{EXPRESSIONS, HeadTurn, OutOfModel, RAMP_FRAMES, head_only, mean_distance_px};
use muscle_face::pipeline::{Estimation, Input, ReadOptions, Silent};
use muscle_face::refine::RefineParams;
use muscle_face::tracks::FramePoints;
use std::collections::BTreeMap;
use std::sync::OnceLock;

fn setup() -> &'static (muscle_face::estimate::Model, OutOfModel) {
    static SETUP: OnceLock<(muscle_face::estimate::Model, OutOfModel)> = OnceLock::new();
    SETUP.get_or_init(|| {
        let model = muscle_face::default_model().unwrap();
        let test = OutOfModel::of_model(&model).unwrap();
        (model, test)
    })
}

#[test]
fn the_map_takes_twenty_action_units_and_the_head_pose_to_478_vertices() {
    let map = AuMesh::load_default().unwrap();
    assert_eq!(map.inputs.len(), 23);
    assert_eq!(map.action_units().count(), 20);
    assert_eq!(&map.inputs[20..], ["Pitch", "Yaw", "Roll"]);
    assert_eq!(map.mesh(&[]).unwrap().len(), VERTICES);
    let unknown = map.mesh(&[("AU99", 1.0)]).unwrap_err().to_string();
    assert!(unknown.contains("AU99 is not an input"), "{unknown}");
}

#[test]
fn a_lip_corner_puller_lifts_the_mouth_corners_outward_and_a_jaw_drop_lowers_the_chin() {
    // Read in the wrong axis order, these would move any which way.
    let (_, test) = setup();
    let neutral = test.face_px(&[]).unwrap();
    let smile = test.face_px(&[("AU12", 1.0)]).unwrap();
    let moved = |v: usize, face: &[Option<Vec2>]| face[v].unwrap() - neutral[v].unwrap();
    // MediaPipe 61 and 291 are the mouth corners (the person's right, then left: image left,
    // then right); image y grows downward.
    let (right, left) = (moved(61, &smile), moved(291, &smile));
    assert!(right.y < -1.0 && left.y < -1.0, "the corners rise: {right} {left}");
    assert!(right.x < 0.0 && left.x > 0.0, "and move outward: {right} {left}");
    let drop = test.face_px(&[("AU26", 1.0)]).unwrap();
    assert!(moved(152, &drop).y > 2.0, "the chin drops: {}", moved(152, &drop));
}

#[test]
fn the_placed_neutral_face_is_near_the_models_but_its_own() {
    let (_, test) = setup();
    println!("shape difference {:.3} cm", test.shape_difference_cm);
    assert!((0.1..1.0).contains(&test.shape_difference_cm), "{}", test.shape_difference_cm);
}

/// Happiness given every point, estimated with `params`: the regenerated face's mean error
/// over the ramp, and no motion's and head only's (px).
fn happiness_given_every_point(params: &EstimateParams) -> (f32, f32, f32) {
    happiness_given_every_point_turning(params, None)
}

/// [`happiness_given_every_point`], the head turning by `turn`.
fn happiness_given_every_point_turning(params: &EstimateParams, turn: Option<HeadTurn>) -> (f32, f32, f32) {
    let (model, test) = setup();
    let happiness = EXPRESSIONS.iter().find(|e| e.name == "happiness").unwrap();
    let truth = test.turning_ramp(happiness, turn).unwrap();
    assert_eq!(truth.len(), RAMP_FRAMES);
    let frames = muscle_face::out_of_model::as_points(&truth, |_| true);
    let input = Input::Points { name: "happiness".into(), frames };
    let estimation =
        Estimation::open(model.clone(), input, &ReadOptions::default(), params, gpu::Backend::Cpu).unwrap();
    let estimated = estimation.collect(&mut Silent).unwrap();
    assert_eq!(estimated.frames.len(), RAMP_FRAMES);
    let mean = |score: &dyn Fn(usize, &[Option<Vec2>]) -> f32| {
        estimated.frames.iter().map(|f| score(f.points.frame, &f.result.regenerated_px)).sum::<f32>()
            / RAMP_FRAMES as f32
    };
    let regenerated = mean(&|k, r| mean_distance_px(r, &truth[k]).unwrap());
    let no_motion = mean(&|k, _| mean_distance_px(&truth[0], &truth[k]).unwrap());
    let head = mean(&|k, _| mean_distance_px(&head_only(&truth[0], &truth[k]), &truth[k]).unwrap());
    (regenerated, no_motion, head)
}

#[test]
fn given_every_point_the_regenerated_happiness_beats_no_motion_and_head_only() {
    let (regenerated, no_motion, head) = happiness_given_every_point(&EstimateParams::default());
    println!("regenerated {regenerated:.2} px, no motion {no_motion:.2}, head only {head:.2}");
    assert!(regenerated < no_motion && regenerated < head, "{regenerated} against {no_motion} and {head}");
}

#[test]
fn a_second_refine_and_settle_round_regenerates_happiness_nearer_the_truth() {
    let (one, ..) = happiness_given_every_point(&EstimateParams::default());
    let two_rounds = EstimateParams {
        refinement: Some(RefineParams { passes: 2, ..RefineParams::default() }),
        ..EstimateParams::default()
    };
    let (two, ..) = happiness_given_every_point(&two_rounds);
    println!("one round {one:.3} px, two {two:.3} px");
    assert!(two < 0.95 * one, "{two} against {one}");
}

#[test]
fn given_every_point_fitting_them_all_beats_fitting_the_feature_points_alone() {
    let (dense, ..) = happiness_given_every_point(&EstimateParams::default());
    let sparse_params = EstimateParams {
        refinement: Some(RefineParams { other_points_weight: 0.0, ..RefineParams::default() }),
        ..EstimateParams::default()
    };
    let (sparse, ..) = happiness_given_every_point(&sparse_params);
    println!("every point fitted {dense:.2} px, the feature points alone {sparse:.2} px");
    assert!(dense < 0.95 * sparse, "{dense} against {sparse}");
}

#[test]
fn with_the_focal_length_given_a_turning_heads_smile_is_regenerated_nearer_the_truth() {
    // The rigid pose in perspective against the affine camera: measured 1.50 against 2.34 px.
    let (model, _) = setup();
    let turn = Some(HeadTurn::DEFAULT);
    let (affine, no_motion, _) = happiness_given_every_point_turning(&EstimateParams::default(), turn);
    let focal = EstimateParams {
        focal_px: Some(model.camera.intrinsics.focal_px[0]),
        principal_px: Some(model.camera.intrinsics.principal_px),
        ..EstimateParams::default()
    };
    let (rigid, ..) = happiness_given_every_point_turning(&focal, turn);
    println!("head turning: rigid pose {rigid:.2} px, affine {affine:.2} px, no motion {no_motion:.2} px");
    assert!(rigid < 0.8 * affine, "{rigid} against {affine}");
}

#[test]
fn frames_without_markers_followed_by_flow_regenerate_a_smile_nearer_the_truth_than_no_motion() {
    // Measured: the points followed 0.42 px from the truth, the regenerated face 1.91 px
    // against no motion's 2.28 (given every point exactly: 0.89).
    let (model, test) = setup();
    let happiness = EXPRESSIONS.iter().find(|e| e.name == "happiness").unwrap();
    let truth = test.ramp(happiness).unwrap();
    let texture = muscle_face::out_of_model::skin_texture(model.camera.width_px(), model.camera.height_px());
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    let images = muscle_face::out_of_model::textured_frames(
        test,
        happiness,
        &model.face.tissue.surface.triangles,
        &texture,
        &mut renderer,
    )
    .unwrap();
    let neutral = muscle_face::out_of_model::as_points(&truth[..1], |_| true).remove(0).points_px;
    let read = ReadOptions { flow_neutral_points: Some(neutral), ..ReadOptions::default() };
    let input = Input::Images { name: "happiness, textured".into(), frames: images.into_iter().enumerate().collect() };
    let estimation =
        Estimation::open(model.clone(), input, &read, &EstimateParams::default(), gpu::Backend::Cpu).unwrap();
    let estimated = estimation.collect(&mut Silent).unwrap();
    assert_eq!(estimated.frames.len(), RAMP_FRAMES);
    let tracked = muscle_face::out_of_model::followed(estimated.frames.iter().map(|f| &f.points), &truth);
    let (followed, count) = (tracked.mean_px, tracked.points);
    let mean = |score: &dyn Fn(usize, &[Option<Vec2>]) -> f32| {
        estimated.frames.iter().map(|f| score(f.points.frame, &f.result.regenerated_px)).sum::<f32>()
            / RAMP_FRAMES as f32
    };
    let regenerated = mean(&|k, r| mean_distance_px(r, &truth[k]).unwrap());
    let no_motion = mean(&|k, _| mean_distance_px(&truth[0], &truth[k]).unwrap());
    println!(
        "followed {followed:.2} px ({count} point-frames), regenerated {regenerated:.2} px, no motion {no_motion:.2} px"
    );
    assert!(followed < 0.6, "{followed}");
    assert!(count > RAMP_FRAMES * 468 * 8 / 10, "{count} point-frames followed");
    assert!(regenerated < 0.85 * no_motion, "{regenerated} against {no_motion}");
}

/// The happiness ramp's textured frames as rendered, and with what a real video does to the
/// flow: a change of light (frame 3), blur (4), a hand over the lower left of the face (5), a
/// jump of the whole picture (6) and a frame without the face (7); the truth, moved with the
/// jump, and the box the hand covers (px).
struct TroubledFrames {
    clean: Vec<image::RgbImage>,
    troubled: Vec<image::RgbImage>,
    truth: Vec<Vec<Option<Vec2>>>,
    troubled_truth: Vec<Vec<Option<Vec2>>>,
    hand: (Vec2, Vec2),
}

fn troubled_frames(test: &OutOfModel, model: &muscle_face::estimate::Model) -> TroubledFrames {
    let happiness = EXPRESSIONS.iter().find(|e| e.name == "happiness").unwrap();
    let truth = test.ramp(happiness).unwrap();
    let mut troubled_truth = truth.clone();
    let texture = muscle_face::out_of_model::skin_texture(model.camera.width_px(), model.camera.height_px());
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    let triangles = &model.face.tissue.surface.triangles;
    let clean =
        muscle_face::out_of_model::textured_frames(test, happiness, triangles, &texture, &mut renderer).unwrap();
    let mut frames = clean.clone();
    for p in frames[3].pixels_mut() {
        p.0 = p.0.map(|c| (0.6 * c as f32 + 30.0) as u8);
    }
    frames[4] = image::imageops::blur(&frames[4], 1.0);
    let seen: Vec<Vec2> = truth[5].iter().flatten().copied().collect();
    let (low, high) = seen.iter().fold((Vec2::MAX, Vec2::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    let hand = (Vec2::new(low.x, (low.y + high.y) / 2.0), Vec2::new((low.x + high.x) / 2.0, high.y));
    let palm = muscle_face::out_of_model::skin_texture(frames[5].width() + 97, frames[5].height() + 31);
    for (x, y, p) in frames[5].enumerate_pixels_mut() {
        if (hand.0.x..hand.1.x).contains(&(x as f32)) && (hand.0.y..hand.1.y).contains(&(y as f32)) {
            let q = palm.get_pixel(x + 97, y + 31).0;
            p.0 = [q[0], q[1], q[2]];
        }
    }
    let jump = Vec2::new(18.0, 9.0);
    let before = frames[6].clone();
    for (x, y, p) in frames[6].enumerate_pixels_mut() {
        let (sx, sy) = (x as i64 - jump.x as i64, y as i64 - jump.y as i64);
        if sx >= 0 && sy >= 0 {
            *p = *before.get_pixel(sx as u32, sy as u32);
        }
    }
    troubled_truth[6].iter_mut().flatten().for_each(|p| *p += jump);
    frames[7].pixels_mut().for_each(|p| p.0 = [128, 128, 128]);
    TroubledFrames { clean, troubled: frames, truth, troubled_truth, hand }
}

/// The sequence estimated from the neutral frame's true points, followed by flow.
fn estimated_by_flow(frames: &[image::RgbImage], truth: &[Vec<Option<Vec2>>]) -> muscle_face::pipeline::Estimated {
    let (model, _) = setup();
    let neutral = muscle_face::out_of_model::as_points(&truth[..1], |_| true).remove(0).points_px;
    let read = ReadOptions { flow_neutral_points: Some(neutral), ..ReadOptions::default() };
    let frames = frames.iter().cloned().enumerate().collect();
    let input = Input::Images { name: "happiness, textured".into(), frames };
    let estimation =
        Estimation::open(model.clone(), input, &read, &EstimateParams::default(), gpu::Backend::Cpu).unwrap();
    estimation.collect(&mut Silent).unwrap()
}

/// Each frame's points as the estimation's flow tracking follows them from the neutral
/// frame's true points.
fn followed_by_flow(frames: &[image::RgbImage], truth: &[Vec<Option<Vec2>>]) -> Vec<BTreeMap<u32, [f32; 2]>> {
    let neutral = muscle_face::out_of_model::as_points(&truth[..1], |_| true).remove(0).points_px;
    let mut tracking = muscle_face::frames::FlowTracking::new(&neutral);
    frames.iter().map(|f| tracking.track(&muscle_face::frames::WorkingFrame::new(f.clone())).unwrap()).collect()
}

#[test]
fn flow_through_light_blur_a_hand_a_jump_and_a_frame_without_the_face_flags_what_it_cannot_follow() {
    let (model, test) = setup();
    let TroubledFrames { clean, troubled, truth, troubled_truth, hand } = troubled_frames(test, model);
    // The points: every frame's followed about as well as without the trouble, those under
    // the hand and in the frame without the face left out. Points whose window (13 px square)
    // sees the hand's edge may go either way; the coarse levels' larger windows see it from
    // further.
    let (clean_points, troubled_points) =
        (followed_by_flow(&clean, &truth), followed_by_flow(&troubled, &troubled_truth));
    let near_hand = |p: Vec2, margin: f32| {
        (hand.0.x - margin..hand.1.x + margin).contains(&p.x) && (hand.0.y - margin..hand.1.y + margin).contains(&p.y)
    };
    let mut failures = Vec::new();
    for k in 0..troubled.len() {
        let hand_on = k == 5;
        // (vertex, true position in the troubled frame, in the clean one)
        let seen: Vec<(u32, Vec2, Vec2)> = (0u32..)
            .zip(troubled_truth[k].iter().zip(&truth[k]))
            .filter_map(|(v, (p, q))| Some((v, (*p)?, (*q)?)))
            .collect();
        if k == 7 {
            assert!(troubled_points[k].is_empty(), "no point is followed on the frame without the face");
            continue;
        }
        let open: Vec<&(u32, Vec2, Vec2)> = seen.iter().filter(|(_, p, _)| !hand_on || !near_hand(*p, 8.0)).collect();
        let covered: Vec<u32> = seen.iter().filter(|(_, p, _)| hand_on && near_hand(*p, -4.0)).map(|s| s.0).collect();
        let score = |points: &BTreeMap<u32, [f32; 2]>, troubled: bool| {
            let distances: Vec<f32> = open
                .iter()
                .filter_map(|(v, p, q)| Some(Vec2::from(*points.get(v)?).distance(if troubled { *p } else { *q })))
                .collect();
            (distances.iter().sum::<f32>() / distances.len().max(1) as f32, open.len() - distances.len())
        };
        let (error_px, left_out) = score(&troubled_points[k], true);
        let (clean_error_px, clean_left_out) = score(&clean_points[k], false);
        let covered_kept = covered.iter().filter(|v| troubled_points[k].contains_key(v)).count();
        println!(
            "frame {k}: {error_px:.2} px from the truth, {left_out} of {} left out (without the trouble {clean_error_px:.2} px, {clean_left_out}); {covered_kept} of {} under the hand kept",
            open.len(),
            covered.len()
        );
        if error_px > clean_error_px + 0.25
            || left_out > clean_left_out + open.len() / 10
            || covered_kept * 20 > covered.len()
        {
            failures.push(k);
        }
    }
    assert!(failures.is_empty(), "frames {failures:?}: followed too far, too many left out or kept under the hand");

    // The frames: the one without the face is missing, the one with the hand is reported
    // (missing, when the hand leaves too few feature points, or unreliable), and every other
    // one is estimated and trusted.
    let estimated = estimated_by_flow(&troubled, &troubled_truth);
    let rows: Vec<(usize, usize, f32)> = estimated
        .frames
        .iter()
        .map(|f| (f.points.frame, f.points.points_px.len(), f.result.feature_error_px))
        .collect();
    let unreliable = muscle_face::pipeline::unreliable_frames(&rows, truth[0].iter().flatten().count());
    println!("missing: {:?}; unreliable: {unreliable:?}", estimated.missing);
    let missing: Vec<usize> = estimated.missing.iter().flat_map(|m| m.0..=m.1).collect();
    let reported: Vec<usize> = missing.iter().copied().chain(unreliable.iter().map(|u| u.0)).collect();
    assert!(missing.contains(&7), "{missing:?}");
    assert!(reported.iter().all(|k| [5, 7].contains(k)) && reported.contains(&5), "{reported:?}");
    assert_eq!(estimated.frames.len() + missing.len(), troubled.len());
}

#[test]
fn points_in_memory_of_a_vertex_the_face_lacks_are_refused_naming_the_frame() {
    let (model, _) = setup();
    let frames = vec![FramePoints { frame: 0, points_px: [(9999, [1.0, 2.0])].into(), missing_reason: None }];
    let input = Input::Points { name: "bad points".into(), frames };
    let error =
        Estimation::open(model.clone(), input, &ReadOptions::default(), &EstimateParams::default(), gpu::Backend::Cpu)
            .unwrap_err()
            .to_string();
    assert!(error.contains("bad points: frame 0: point 9999"), "{error}");
}

#[test]
fn given_only_the_feature_points_the_regenerated_neutral_face_takes_the_persons_shape_between_them() {
    // Off the 42 points the person's shape is spread from them along the surface
    // (`estimate::spread_shape_offsets`); with the model's shape kept there instead, this face
    // was 4.1 px from the truth at its neutral frame, with a thin-plate spline over the image
    // 2.21 px.
    let (model, test) = setup();
    let truth = test.face_px(&[]).unwrap();
    let vertices: Vec<u32> = model.features.points.iter().map(|p| p.vertex).collect();
    let points: std::collections::BTreeMap<u32, [f32; 2]> =
        vertices.iter().map(|&v| (v, truth[v as usize].unwrap().to_array())).collect();
    let frames = vec![FramePoints { frame: 0, points_px: points, missing_reason: None }];
    let input = Input::Points { name: "neutral, 42 points".into(), frames };
    let estimation =
        Estimation::open(model.clone(), input, &ReadOptions::default(), &EstimateParams::default(), gpu::Backend::Cpu)
            .unwrap();
    let neutral = estimation.collect(&mut Silent).unwrap();
    let error = mean_distance_px(&neutral.frames[0].result.regenerated_px, &truth).unwrap();
    println!("the neutral face, all 468 points: {error:.2} px");
    assert!(error < 2.5, "{error}");
}

#[test]
fn the_head_turn_is_rigid_still_at_the_neutral_frame_and_turns_the_nose_sideways() {
    let (_, test) = setup();
    let face = test.face_cm(&[]).unwrap();
    let turn = muscle_face::out_of_model::HeadTurn::DEFAULT;
    let at = |f: &[[f32; 3]], v: usize| glam::Vec3::from(f[v]);
    let still = turn.apply(&face, 0.0);
    assert!((0..face.len()).all(|v| at(&still, v).distance(at(&face, v)) < 1e-5), "still at the neutral frame");
    let turned = turn.apply(&face, 0.25);
    for (a, b) in [(1, 152), (33, 263), (10, 61)] {
        let (before, after) = (at(&face, a).distance(at(&face, b)), at(&turned, a).distance(at(&turned, b)));
        assert!((before - after).abs() < 1e-4, "rigid: {a}–{b} {before} {after}");
    }
    // A quarter into the ramp the yaw is at its largest (12°): the nose tip, about 13 cm in
    // front of the pivot, swings 2.7 cm sideways, and the shift (1.5 cm × sin 45°) adds 1.1.
    let swing = turned[1][0] - face[1][0];
    assert!((3.0..4.2).contains(&swing.abs()), "{swing}");
}

#[test]
fn the_motion_error_ratio_is_0_for_the_true_motion_1_for_none_and_blind_to_the_neutral_shape() {
    use muscle_face::out_of_model::motion_error_ratio;
    let truth: Vec<Vec<Option<Vec2>>> =
        (0..5).map(|k| (0..4).map(|v| Some(Vec2::new(v as f32, k as f32 * 0.5 * v as f32))).collect()).collect();
    assert_eq!(motion_error_ratio(&truth, &truth), Some(0.0));
    let still: Vec<Vec<Option<Vec2>>> = vec![truth[0].clone(); truth.len()];
    assert!((motion_error_ratio(&still, &truth).unwrap() - 1.0).abs() < 1e-6);
    let shifted: Vec<Vec<Option<Vec2>>> =
        truth.iter().map(|f| f.iter().map(|p| p.map(|p| p + Vec2::new(3.0, -2.0))).collect()).collect();
    assert!(motion_error_ratio(&shifted, &truth).unwrap() < 1e-6);
    assert_eq!(motion_error_ratio(&still, &still), None, "no motion to compare");
}

/// The frames of `ramp` as points by vertex (px).
fn by_vertex(ramp: &[Vec<Option<Vec2>>]) -> Vec<BTreeMap<u32, Vec2>> {
    ramp.iter().map(|frame| frame.iter().enumerate().filter_map(|(v, p)| Some((v as u32, (*p)?))).collect()).collect()
}

#[test]
fn a_turning_head_tells_the_cameras_focal_length_and_a_still_one_does_not() {
    let (model, test) = setup();
    let camera = &model.camera;
    let (width, height) = (camera.intrinsics.width_px as f32, camera.intrinsics.height_px as f32);
    let diagonal = width.hypot(height);
    let principal = Vec2::from(camera.intrinsics.principal_px);
    let truth = camera.intrinsics.focal_px[0];
    let rest = &model.face.tissue.rest_positions_cm;
    let estimate = |ramp: &[Vec<Option<Vec2>>]| {
        muscle_face::fitting::estimate_focal_px(rest, &by_vertex(ramp), 0, principal, diagonal, camera.pose.rotation())
    };
    for expression in [&EXPRESSIONS[0], &EXPRESSIONS[2]] {
        let turning = estimate(&test.turning_ramp(expression, Some(HeadTurn::DEFAULT)).unwrap());
        let focal = turning.focal_px.unwrap_or_else(|| panic!("{}: not told, {:?}", expression.name, turning.curve));
        eprintln!("{}: {focal} px (truth {truth}), {:?}", expression.name, turning.curve);
        assert!((focal / truth - 1.0).abs() < 0.2, "{}: {focal} px against {truth}", expression.name);
    }
    // So `estimate --tracks`, which looks for the focal length by default, takes every still
    // ramp with the affine camera, as the table's frontal rows do.
    for expression in EXPRESSIONS.iter() {
        let still = estimate(&test.ramp(expression).unwrap());
        assert_eq!(
            still.focal_px, None,
            "{}: a still head told {:?}: {:?}",
            expression.name, still.focal_px, still.curve
        );
    }
}
