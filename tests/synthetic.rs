//! The synthetic sequence generator as a specification: what its frames show and what its
//! ground truth says, on the default face through the default camera (CPU backend).

use face::{FeaturePoints, MuscleVector};
use glam::Vec3;
use muscle_face::synthetic::{
    self, Blur, Curve, Generator, HeadPose, Illumination, Keyframe, MarkerStyle, SequenceSpec, SyntheticFrame,
};
use std::sync::{Mutex, MutexGuard, OnceLock};

struct Fixture {
    generator: Generator,
    features: FeaturePoints,
    happiness: MuscleVector,
}

/// One generator for the whole suite: building the face is the slow part.
fn fixture() -> MutexGuard<'static, Fixture> {
    static FIXTURE: OnceLock<Mutex<Fixture>> = OnceLock::new();
    FIXTURE
        .get_or_init(|| {
            let face = muscle_face::default_face().expect("default face");
            let features = muscle_face::default_feature_points(&face).expect("feature points");
            let happiness =
                muscle_face::default_presets(&face).expect("presets").get("happiness").unwrap().muscles.clone();
            let camera = muscle_face::default_camera().expect("camera");
            Mutex::new(Fixture { generator: Generator::new(face, camera, gpu::Backend::Cpu), features, happiness })
        })
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Fixture {
    fn markers(&self) -> MarkerStyle {
        MarkerStyle::green(self.features.points.iter().map(|p| p.vertex).collect())
    }

    fn neutral(&self) -> MuscleVector {
        MuscleVector::neutral(&self.generator.face().layout)
    }

    fn frames(&mut self, spec: &SequenceSpec) -> Vec<SyntheticFrame> {
        self.generator.frames(spec).collect::<Result<_, _>>().expect("the sequence generates")
    }

    /// Marker vertices that are visible, whose skin faces the camera (cosine above 0.5
    /// between the outward normal and the direction to the camera) and whose
    /// disc stands apart, at least two radii and 2 px from every other marker's centre
    /// (touching discs merge into one blob, which no detector can split by colour).
    fn visible_markers(&self, frame: &SyntheticFrame) -> Vec<u32> {
        let triangles = &self.generator.face().tissue.surface.triangles;
        let normals = render::vertex_normals(&frame.truth.vertices_cm, triangles);
        let eye = Vec3::from(self.generator.camera().eye_cm());
        let style = self.markers();
        let at = |v: u32| frame.truth.vertices_px[v as usize].expect("in front of the camera");
        let apart = |v: u32| {
            let [x, y] = at(v);
            style.vertices.iter().filter(|&&w| w != v).all(|&w| {
                let [u, z] = at(w);
                (u - x).hypot(z - y) >= 2.0 * style.radius_px + 2.0
            })
        };
        style
            .vertices
            .iter()
            .copied()
            .filter(|&v| {
                let p = Vec3::from(frame.truth.vertices_cm[v as usize]);
                frame.truth.visible[v as usize]
                    && Vec3::from(normals[v as usize]).dot((eye - p).normalize()) > 0.5
                    && apart(v)
            })
            .collect()
    }
}

/// Per visible separate marker, the distance from its true projection to the nearest detection, px.
fn marker_errors_px(fixture: &Fixture, frame: &SyntheticFrame) -> Vec<(u32, f32)> {
    let mut detector = markers::Detector::new(markers::DetectorParams::default()).unwrap();
    let detections = detector.detect(frame.image.view());
    fixture
        .visible_markers(frame)
        .into_iter()
        .map(|v| {
            let [x, y] = frame.truth.vertices_px[v as usize].expect("in front of the camera");
            let nearest = detections
                .iter()
                .map(|d| ((d.centre_px[0] - x).powi(2) + (d.centre_px[1] - y).powi(2)).sqrt())
                .fold(f32::INFINITY, f32::min);
            (v, nearest)
        })
        .collect()
}

/// Neutral → happiness → neutral over 3 frames, swaying a little, as rendered.
fn smile_spec(fixture: &Fixture, frame_count: usize) -> SequenceSpec {
    let mut spec = SequenceSpec::still(fixture.generator.face(), fixture.markers(), frame_count);
    spec.muscles = synthetic::ramp_there_and_back(&fixture.neutral(), &fixture.happiness, frame_count);
    let amplitude = HeadPose { yaw_rad: 0.06, pitch_rad: 0.04, roll_rad: 0.03, translation_cm: [0.4, 0.3, 0.8] };
    spec.head = synthetic::head_sway(frame_count, amplitude, 1.0);
    spec
}

#[test]
fn the_feature_point_file_has_markers_to_draw() {
    let fixture = fixture();
    assert!(!fixture.features.points.is_empty(), "assets/feature_points.toml lists no feature points");
}

#[test]
fn curves_are_linear_between_keyframes_and_held_outside_them() {
    let curve = Curve::new(vec![
        Keyframe { frame: 2, value: Illumination { gain: 1.0, left_right_gradient: 0.0 } },
        Keyframe { frame: 6, value: Illumination { gain: 0.6, left_right_gradient: 0.4 } },
    ])
    .unwrap();
    assert_eq!(curve.at(0).gain, 1.0);
    assert!((curve.at(3).gain - 0.9).abs() < 1e-6);
    assert!((curve.at(5).left_right_gradient - 0.3).abs() < 1e-6);
    assert_eq!(curve.at(100).gain, 0.6);
    assert!(Curve::new(vec![curve.keyframes()[1].clone(), curve.keyframes()[0].clone()]).is_err());
}

#[test]
fn a_ramp_starts_and_ends_neutral_and_peaks_at_the_preset() {
    let fixture = fixture();
    let (neutral, peak) = (fixture.neutral(), fixture.happiness.clone());
    let curve = synthetic::ramp_there_and_back(&neutral, &peak, 30);
    assert_eq!(curve.at(0), neutral);
    assert_eq!(curve.at(29), neutral);
    assert_eq!(curve.at(15), peak);
    let tour = synthetic::ramp_tour(&neutral, &[peak.clone(), peak.scaled(0.5)], 11);
    assert_eq!(synthetic::ramp_tour_frames(2, 11), 21);
    assert_eq!(tour.at(10), neutral, "the neutral frame between two ramps");
    assert_eq!(tour.at(20), neutral);
    assert_eq!(tour.at(15), peak.scaled(0.5));
}

#[test]
fn a_mixture_is_the_weighted_sum_clamped_to_full_contraction() {
    let fixture = fixture();
    let happiness = &fixture.happiness;
    let twice = synthetic::mix(&[(happiness, 1.0), (happiness, 1.0)]);
    for (m, h) in twice.contractions.iter().zip(&happiness.contractions) {
        assert!((m - (2.0 * h).min(1.0)).abs() < 1e-6);
    }
    assert_eq!(synthetic::mix(&[(happiness, 0.5)]), happiness.scaled(0.5));
}

#[test]
fn the_generator_is_deterministic_for_a_seed() {
    let mut fixture = fixture();
    let mut spec = smile_spec(&fixture, 3);
    spec.noise_sigma_levels = 3.0;
    spec.blur = Blur::Box { radius_px: 1 };
    let first = fixture.frames(&spec);
    let again = fixture.frames(&spec);
    assert_eq!(first, again, "same seed, same frames and truth");
    spec.seed += 1;
    let reseeded = fixture.frames(&spec);
    for (a, b) in first.iter().zip(&reseeded) {
        assert_eq!(a.truth, b.truth, "the seed changes only the noise");
        assert_ne!(a.image, b.image, "another seed, other noise");
    }
}

#[test]
fn frame_zero_of_a_ramp_is_the_neutral_face() {
    let mut fixture = fixture();
    let mut spec = SequenceSpec::still(fixture.generator.face(), fixture.markers(), 3);
    spec.muscles = synthetic::ramp_there_and_back(&fixture.neutral(), &fixture.happiness, 3);
    let frame = fixture.frames(&spec).remove(0);
    assert_eq!(frame.truth.muscles, fixture.neutral());
    let face = fixture.generator.face();
    let rest = &face.tissue.surface.positions_cm;
    let camera = fixture.generator.camera();
    let worst_px = rest
        .iter()
        .zip(&frame.truth.vertices_px)
        .map(|(&p, truth)| {
            let [x, y] = camera.project(p).unwrap();
            let [tx, ty] = truth.unwrap();
            (x - tx).hypot(y - ty)
        })
        .fold(0.0f32, f32::max);
    println!("frame 0 vs the rest face: largest vertex offset {worst_px:.5} px");
    assert!(worst_px < 0.01, "frame 0 is {worst_px} px off the rest face");
}

#[test]
fn the_true_tracks_of_a_still_neutral_face_do_not_move() {
    let mut fixture = fixture();
    let spec = SequenceSpec::still(fixture.generator.face(), fixture.markers(), 3);
    let frames = fixture.frames(&spec);
    for frame in &frames[1..] {
        assert_eq!(frame.truth.vertices_px, frames[0].truth.vertices_px);
        assert_eq!(frame.image, frames[0].image, "no noise: the same picture");
    }
}

#[test]
fn head_motion_moves_the_nose_tip_by_the_rigid_transform() {
    let mut fixture = fixture();
    let nose_tip = fixture.features.reference.mouth_e as usize;
    let pose = HeadPose { yaw_rad: 0.12, pitch_rad: -0.06, roll_rad: 0.05, translation_cm: [0.8, -0.5, 1.5] };
    let mut spec = SequenceSpec::still(fixture.generator.face(), fixture.markers(), 2);
    spec.head =
        Curve::new(vec![Keyframe { frame: 0, value: HeadPose::REST }, Keyframe { frame: 1, value: pose }]).unwrap();
    let frames = fixture.frames(&spec);

    // R = R_y(yaw) R_x(pitch) R_z(roll) about the pivot, written out by hand.
    let rest = Vec3::from(fixture.generator.face().tissue.surface.positions_cm[nose_tip]);
    let p = rest - Vec3::from(spec.head_pivot_cm);
    let (sr, cr) = pose.roll_rad.sin_cos();
    let p = Vec3::new(cr * p.x - sr * p.y, sr * p.x + cr * p.y, p.z);
    let (sp, cp) = pose.pitch_rad.sin_cos();
    let p = Vec3::new(p.x, cp * p.y - sp * p.z, sp * p.y + cp * p.z);
    let (sy, cy) = pose.yaw_rad.sin_cos();
    let p = Vec3::new(cy * p.x + sy * p.z, p.y, -sy * p.x + cy * p.z);
    let moved = p + Vec3::from(spec.head_pivot_cm) + Vec3::from(pose.translation_cm);
    let camera = fixture.generator.camera();
    let [ex, ey] = camera.project(moved.to_array()).unwrap();
    let [x0, y0] = frames[0].truth.vertices_px[nose_tip].unwrap();
    let [x1, y1] = frames[1].truth.vertices_px[nose_tip].unwrap();
    let error_px = (x1 - ex).hypot(y1 - ey);
    let shift_px = (x1 - x0).hypot(y1 - y0);
    println!("nose tip moved {shift_px:.2} px, {error_px:.4} px from the rigid transform's projection");
    assert!(shift_px > 20.0, "the pose moves the nose tip visibly ({shift_px} px)");
    assert!(error_px < 0.5, "{error_px} px from the rigid transform's projection");
    // Positive yaw turns the nose to the subject's left, which is image right.
    assert!(x1 > x0);
}

#[test]
fn marker_discs_are_drawn_at_the_true_projections() {
    let mut fixture = fixture();
    let spec = smile_spec(&fixture, 3);
    let frames = fixture.frames(&spec);
    for frame in [&frames[0], &frames[1]] {
        let errors = marker_errors_px(&fixture, frame);
        let worst = errors.iter().map(|&(_, e)| e).fold(0.0f32, f32::max);
        println!(
            "frame {}: {} visible separate markers of {}, worst detection error {worst:.4} px",
            frame.truth.frame,
            errors.len(),
            spec.markers.vertices.len()
        );
        assert!(
            !errors.is_empty() && errors.len() * 3 >= spec.markers.vertices.len() * 2,
            "most markers are separate and face the camera"
        );
        for (vertex, error) in errors {
            assert!(error < 0.3, "frame {}: marker on vertex {vertex} detected {error} px off", frame.truth.frame);
        }
    }
}

#[test]
fn noise_blur_and_lighting_change_pixels_but_keep_markers_detectable() {
    let mut fixture = fixture();
    let clean_spec = smile_spec(&fixture, 3);
    let mut spec = clean_spec.clone();
    spec.noise_sigma_levels = 4.0;
    spec.blur = Blur::Gaussian { sigma_px: 1.0 };
    spec.illumination = Curve::constant(Illumination { gain: 0.8, left_right_gradient: 0.3 });
    let clean = fixture.frames(&clean_spec).remove(1);
    let degraded = fixture.frames(&spec).remove(1);
    assert_eq!(clean.truth.vertices_px, degraded.truth.vertices_px, "the camera changes pixels, not geometry");
    let changed = clean.image.rgb.iter().zip(&degraded.image.rgb).filter(|(a, b)| a != b).count();
    let fraction = changed as f32 / clean.image.rgb.len() as f32;
    let errors = marker_errors_px(&fixture, &degraded);
    assert!(!errors.is_empty(), "markers face the camera");
    let worst = errors.iter().map(|&(_, e)| e).fold(0.0f32, f32::max);
    let mean = errors.iter().map(|&(_, e)| e).sum::<f32>() / errors.len() as f32;
    println!("{:.1} % of the bytes changed; markers: mean error {mean:.3} px, worst {worst:.3} px", 100.0 * fraction);
    assert!(fraction > 0.5, "noise touches most pixels ({fraction})");
    assert!(worst < 1.0, "a marker is {worst} px from the nearest detection");
}

#[test]
fn truth_csv_rows_follow_the_formats() {
    let fixture = fixture();
    let face = fixture.generator.face();
    let header = muscle_face::tracks::muscle_csv_header(face);
    assert!(header.starts_with("frame,") && header.ends_with(",jaw\n"));
    assert_eq!(header.split(',').count(), face.layout.len() + 2);
    let row = muscle_face::tracks::muscle_csv_row(7, &fixture.happiness);
    assert_eq!(row.split(',').count(), face.layout.len() + 2);
    assert!(row.starts_with("7,"));
    assert_eq!(muscle_face::tracks::TRACKS_CSV_HEADER, "frame,index,x,y\n");
    let rows = muscle_face::tracks::tracks_csv_rows(3, [(0, Some([1.5, 2.25])), (1, None), (2, Some([10.0, 20.0]))]);
    assert_eq!(rows, "3,0,1.5000,2.2500\n3,2,10.0000,20.0000\n", "a point behind the camera is a missing row");
}

#[test]
fn flow_training_patterns_follow_the_models_faces_and_give_every_feature_point_a_motion() {
    // Measured: 74 % of the vertices followed, 1.18 px from their projections (happiness), and
    // 88 %, 0.46 px (open jaw); the flow loses feature points on the lip and eye contours
    // whose windows see the openings change (20 and 7 of the 42 on the earlier tissue), and those
    // move with their followed neighbours, a few of them with the other lip's (12–16 px off):
    // the feature points' median error is 1.86 px on happiness and 0.16 px on the open jaw
    // (0.66 and 0.26 px on the earlier, stiffer tissue, whose happiness moved them 4.85 px
    // instead of 5.32).
    let face = muscle_face::default_face().unwrap();
    let features = muscle_face::default_feature_points(&face).unwrap();
    let camera = muscle_face::default_camera().unwrap();
    let presets = muscle_face::default_presets(&face).unwrap();
    let mut jaw = MuscleVector::neutral(&face.layout);
    jaw.jaw = 0.6;
    let happiness = presets.get("happiness").unwrap().muscles.clone();
    let actions: Vec<muscle_face::patterns::Action> = [("happiness", happiness), ("open jaw", jaw)]
        .into_iter()
        .map(|(name, muscles)| muscle_face::patterns::Action { name: name.into(), strength: 1.0, muscles })
        .collect();
    let mut solver = tissue::Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let surfaces = muscle_face::patterns::simulate_surfaces(&face, &mut solver, &actions).unwrap();
    let vertices: Vec<u32> = features.points.iter().map(|p| p.vertex).collect();
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    let inputs = muscle_face::patterns::FlowInputs::default();
    let followed =
        muscle_face::patterns::followed_by_flow(&face, &camera, &mut renderer, &surfaces, &vertices, inputs).unwrap();
    let rest_px = muscle_face::fitting::rest_face_px(&face, &camera);
    for ((action, surface), points) in actions.iter().zip(&surfaces).zip(&followed) {
        let exact = |v: usize| glam::Vec2::from(camera.project(surface[v]).unwrap());
        let others: Vec<f32> = (0..surface.len())
            .filter(|v| !vertices.contains(&(*v as u32)))
            .filter_map(|v| Some(points[v]?.distance(exact(v))))
            .collect();
        let share = others.len() as f32 / (surface.len() - vertices.len()) as f32;
        let error = others.iter().sum::<f32>() / others.len() as f32;
        let motion = vertices.iter().map(|&v| exact(v as usize).distance(rest_px[v as usize].unwrap())).sum::<f32>()
            / vertices.len() as f32;
        println!(
            "{}: {:.0} % of the vertices followed, {error:.2} px from their projections; the feature points moved {motion:.2} px",
            action.name,
            100.0 * share
        );
        assert!(motion > 2.5, "{}: the face hardly moved ({motion} px)", action.name);
        assert!(share > 0.7 && error < 0.3 * motion, "{}: {share} followed, {error} px off", action.name);
        let mut feature_errors: Vec<f32> = vertices
            .iter()
            .map(|&v| {
                let seen =
                    points[v as usize].unwrap_or_else(|| panic!("{}: feature point {v} has no motion", action.name));
                seen.distance(exact(v as usize))
            })
            .collect();
        feature_errors.sort_by(f32::total_cmp);
        let median = feature_errors[feature_errors.len() / 2];
        println!("{}: the feature points' median error {median:.2} px", action.name);
        assert!(median < 2.5, "{}: the feature points' median error {median} px", action.name);
    }
}
