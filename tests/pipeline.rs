//! The one estimation driver, as the editor uses it: a whole input into memory.

use muscle_face::estimate::EstimateParams;
use muscle_face::frames::read_frame;
use muscle_face::pipeline::{Estimation, Input, ReadOptions, Silent};

fn open(input: Input, params: &EstimateParams) -> anyhow::Result<Estimation> {
    let model = muscle_face::default_model().unwrap();
    Estimation::open(model, input, &ReadOptions::default(), params, gpu::Backend::Cpu)
}

/// Out of the model: a real person's MediaPipe track.
#[test]
fn the_real_track_estimated_into_memory_keeps_every_frame_with_its_3d_face() {
    let estimated = open(Input::BuiltInTrack, &EstimateParams::default()).unwrap().collect(&mut Silent).unwrap();
    assert_eq!(estimated.frames.len(), 72);
    assert!(estimated.missing.is_empty());
    let mean = estimated.frames.iter().map(|f| f.result.feature_error_px).sum::<f32>() / 72.0;
    assert!(mean < 3.0, "mean feature-point error {mean} px (the README gives 2.4)");
    for frame in &estimated.frames {
        assert_eq!(frame.result.surface_cm.len(), 468);
        assert!(frame.result.surface_cm.iter().flatten().all(|c| c.is_finite()));
        assert_eq!(frame.points.frame, frame.result.frame);
    }
}

/// A neutral photograph and an expression photograph, in memory, as the editor hands them.
#[test]
fn a_photograph_pair_in_memory_is_estimated_like_frames_on_disk() {
    let folder = muscle_face::assets::checkout_dir().join("samples/markers-smile/frames");
    let mut paths: Vec<_> = std::fs::read_dir(&folder).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    let (neutral, smile) = (read_frame(&paths[0], 0).unwrap(), read_frame(&paths[20], 20).unwrap());
    let input = Input::Images { name: "pair".into(), frames: vec![(0, neutral), (1, smile)] };
    let estimated = open(input, &EstimateParams::default()).unwrap().collect(&mut Silent).unwrap();
    assert_eq!(estimated.frames.len(), 2);
    let expression = &estimated.frames[1].result;
    assert!(expression.feature_error_px < 3.0, "{} px", expression.feature_error_px);
    let moved: f32 = expression.muscles.contractions.iter().sum();
    assert!(moved > 0.5, "the smile frame contracts muscles: {:?}", expression.muscles);
}

#[test]
fn parameters_out_of_range_are_refused_by_name() {
    let params = EstimateParams { fps: 0.0, ..EstimateParams::default() };
    let error = open(Input::BuiltInTrack, &params).unwrap_err();
    assert_eq!(error.to_string(), "estimation parameter fps must be above 0");
    let params = EstimateParams { frames_per_batch: 0, ..EstimateParams::default() };
    let error = open(Input::BuiltInTrack, &params).unwrap_err();
    assert!(error.to_string().contains("frames_per_batch"), "{error}");
}

#[test]
fn a_frame_is_unreliable_when_it_follows_under_three_quarters_of_the_neutral_points_or_misses_far_more_than_the_rest() {
    // (frame, points followed, regenerated feature points' miss in px)
    let rows =
        [(0, 468, 0.5), (1, 468, 0.6), (2, 350, 0.6), (3, 468, 3.0), (4, 468, 0.7), (5, 352, 0.5), (6, 468, 1.5)];
    let unreliable = muscle_face::pipeline::unreliable_frames(&rows, 468);
    assert_eq!(unreliable.iter().map(|u| u.0).collect::<Vec<_>>(), [2, 3], "{unreliable:?}");
    assert!(unreliable[0].1.contains("350 of the neutral frame's 468 points followed"), "{}", unreliable[0].1);
    assert!(unreliable[1].1.contains("3.00 px") && unreliable[1].1.contains("median 0.60 px"), "{}", unreliable[1].1);
    assert!(muscle_face::pipeline::unreliable_frames(&[], 468).is_empty());
}

/// A contraction at its bound is where a face may move further than the model's muscles
/// reach, so the report counts those frames per muscle and for the jaw.
#[test]
fn frames_at_full_contraction_are_counted_per_muscle_and_for_the_jaw_most_first() {
    use muscle_face::pipeline::folder::{FULL_CONTRACTION, frames_at_full_contraction};
    let face = muscle_face::default_face().unwrap();
    let name = |m: usize| face.layout.muscles[m].name.clone();
    let mut a = face::MuscleVector::neutral(&face.layout);
    a.contractions[3] = 1.0;
    a.jaw = FULL_CONTRACTION;
    let mut b = a.clone();
    b.contractions[3] = 0.98;
    b.contractions[5] = 1.0;
    b.jaw = 1.0;
    let mut c = b.clone();
    c.contractions[3] = 0.0;
    let full = frames_at_full_contraction(&face, [&a, &b, &c]);
    assert_eq!(full, vec![("jaw".to_string(), 3), (name(5), 2), (name(3), 1)]);
    assert!(frames_at_full_contraction(&face, [&face::MuscleVector::neutral(&face.layout)]).is_empty());
}
