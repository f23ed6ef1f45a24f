//! Fitting the face to a person and removing head motion.

use glam::{Mat2, Mat3, Vec2, Vec3};
use muscle_face::fitting::{Affine2, AffineCamera, HeadMotion, POSE_PRIOR_WEIGHT, STABLE_VERTICES, fit_similarity};

fn points() -> Vec<Vec2> {
    (0..12).map(|k| Vec2::new((k * 37 % 11) as f32 * 10.0, (k * 53 % 7) as f32 * 13.0)).collect()
}

#[test]
fn an_affine_fit_recovers_a_known_map() {
    let truth = Affine2 {
        matrix: Mat2::from_cols(Vec2::new(1.2, 0.1), Vec2::new(-0.2, 0.9)),
        translation_px: Vec2::new(30.0, -4.0),
    };
    let from = points();
    let to: Vec<Vec2> = from.iter().map(|&p| truth.apply(p)).collect();
    let fit = Affine2::fit(&from, &to).unwrap();
    assert!(fit.rms_residual_px(&from, &to) < 1e-3);
    let back = fit.inverse().unwrap();
    assert!(back.apply(to[3]).distance(from[3]) < 1e-3);
}

#[test]
fn the_trimmed_fit_ignores_a_point_that_moved_on_its_own() {
    let truth = Affine2 { matrix: Mat2::from_angle(0.1) * 1.1, translation_px: Vec2::new(5.0, 7.0) };
    let from = points();
    let mut to: Vec<Vec2> = from.iter().map(|&p| truth.apply(p)).collect();
    to[4] += Vec2::new(25.0, -30.0);
    let fit = Affine2::fit_trimmed(&from, &to, 0.2).unwrap();
    assert!(fit.apply(from[0]).distance(to[0]) < 1e-2, "the pose follows the other points");
}

#[test]
fn a_similarity_cannot_absorb_a_change_of_proportions_that_an_affine_can() {
    let from = points();
    let to: Vec<Vec2> = from.iter().map(|p| Vec2::new(1.3 * p.x, 0.9 * p.y)).collect();
    let similarity = fit_similarity(&from, &to).unwrap();
    let affine = Affine2::fit(&from, &to).unwrap();
    assert!(similarity.rms_residual_px(&from, &to) > 1.0);
    assert!(affine.rms_residual_px(&from, &to) < 1e-3);
}

#[test]
fn collinear_points_do_not_determine_a_fit() {
    let from: Vec<Vec2> = (0..5).map(|k| Vec2::new(k as f32, 2.0 * k as f32)).collect();
    assert!(Affine2::fit(&from, &from).is_none());
}

/// The default face's rest vertices (cm).
fn face_cm() -> Vec<Vec3> {
    muscle_face::default_face().unwrap().tissue.surface.positions_cm.iter().map(|&p| Vec3::from(p)).collect()
}

/// About the default camera's view: 20 px per cm, image centre (320, 240), y down.
fn front_camera() -> AffineCamera {
    AffineCamera {
        rows_px_per_cm: [Vec3::new(20.0, 0.0, 0.0), Vec3::new(0.0, -20.0, 0.0)],
        translation_px: Vec2::new(320.0, 240.0),
    }
}

#[test]
fn an_affine_camera_fit_recovers_a_known_camera_from_the_face() {
    let truth = AffineCamera {
        rows_px_per_cm: [Vec3::new(19.0, 1.5, -3.0), Vec3::new(0.5, -21.0, 2.0)],
        translation_px: Vec2::new(300.0, 250.0),
    };
    let face = face_cm();
    let from: Vec<Vec3> = STABLE_VERTICES.iter().map(|&v| face[v as usize]).collect();
    let to: Vec<Vec2> = from.iter().map(|&x| truth.apply(x)).collect();
    let fit = AffineCamera::fit(&from, &to, None).unwrap();
    for &x in &face {
        assert!(fit.apply(x).distance(truth.apply(x)) < 0.05, "{x}: {} vs {}", fit.apply(x), truth.apply(x));
    }
}

/// A head turned by 0.1 rad (yaw) and moved shows no expression once the head motion is
/// removed, at every vertex, fitted on the stable points only (within 0.25 px; the pull toward
/// the neutral pose costs 0.14 px at this turn); a 2D affine map between the two images,
/// which cannot tell the nose tip from the cheek, leaves pixels of false motion.
#[test]
fn a_turned_head_shows_no_expression_once_its_motion_is_removed() {
    let face = face_cm();
    let camera = front_camera();
    let turn = Mat3::from_rotation_y(0.1);
    let moved = |x: Vec3| turn * x + Vec3::new(0.4, -0.2, 0.0);
    let neutral: Vec<Vec2> = face.iter().map(|&x| camera.apply(x)).collect();
    let frame: Vec<Vec2> = face.iter().map(|&x| camera.apply(moved(x))).collect();
    let stable: Vec<usize> = STABLE_VERTICES.iter().map(|&v| v as usize).collect();

    let stable_cm: Vec<Vec3> = stable.iter().map(|&v| face[v]).collect();
    let pick = |image: &[Vec2]| -> Vec<Vec2> { stable.iter().map(|&v| image[v]).collect() };
    let neutral_pose = AffineCamera::fit(&stable_cm, &pick(&neutral), None).unwrap();
    let frame_pose = AffineCamera::fit(&stable_cm, &pick(&frame), Some((&neutral_pose, POSE_PRIOR_WEIGHT))).unwrap();
    let motion = HeadMotion::affine(neutral_pose, frame_pose);
    let worst_px = (0..face.len())
        .map(|v| motion.neutral_image_point(face[v], neutral[v], frame[v]).distance(neutral[v]))
        .fold(0.0f32, f32::max);
    assert!(worst_px < 0.25, "false expression motion up to {worst_px:.3} px");
    let back_px = (0..face.len())
        .map(|v| motion.frame_image_point(face[v], neutral[v]).distance(frame[v]))
        .fold(0.0f32, f32::max);
    assert!(back_px < 0.25, "the neutral face put back into the frame misses by {back_px:.3} px");

    let affine = Affine2::fit(&pick(&frame), &pick(&neutral)).unwrap();
    let affine_worst_px = (0..face.len()).map(|v| affine.apply(frame[v]).distance(neutral[v])).fold(0.0f32, f32::max);
    assert!(affine_worst_px > 1.0, "a 2D map leaves {affine_worst_px:.2} px");
}

/// An expression displacement seen in a turned head comes back as the displacement the
/// neutral view would have shown, within 5 %.
#[test]
fn an_expression_seen_in_a_turned_head_is_carried_into_the_neutral_view() {
    let face = face_cm();
    let camera = front_camera();
    let turn = Mat3::from_rotation_y(0.1);
    let stable_cm: Vec<Vec3> = STABLE_VERTICES.iter().map(|&v| face[v as usize]).collect();
    let neutral_pose =
        AffineCamera::fit(&stable_cm, &stable_cm.iter().map(|&x| camera.apply(x)).collect::<Vec<_>>(), None).unwrap();
    let frame_pose = AffineCamera::fit(
        &stable_cm,
        &stable_cm.iter().map(|&x| camera.apply(turn * x)).collect::<Vec<_>>(),
        Some((&neutral_pose, POSE_PRIOR_WEIGHT)),
    )
    .unwrap();
    let motion = HeadMotion::affine(neutral_pose, frame_pose);
    let corner = face[291];
    let smile_cm = Vec3::new(0.3, 0.4, 0.0);
    let seen = camera.apply(turn * (corner + smile_cm));
    let recovered = motion.neutral_image_point(corner, camera.apply(corner), seen) - camera.apply(corner);
    let expected = camera.apply(corner + smile_cm) - camera.apply(corner);
    assert!(recovered.distance(expected) < 0.05 * expected.length(), "{recovered} vs {expected}");
}

/// The head pose is fitted on the stable vertices, so an expression must not move them: under
/// every preset, every muscle alone at full strength and the jaw fully open, none of them
/// moves more than 3.5 px in the default view (the most is the nose bridge's, vertex 197, under
/// surprise: 3.08 px; the next 2.63 px).
#[test]
fn no_expression_moves_the_stable_vertices_by_more_than_three_and_a_half_pixels() {
    let face = muscle_face::default_face().unwrap();
    let presets = muscle_face::default_presets(&face).unwrap();
    let camera = muscle_face::default_camera().unwrap();
    let layout = &face.layout;
    let mut vectors: Vec<face::MuscleVector> = presets.presets.iter().map(|p| p.muscles.clone()).collect();
    vectors.extend((0..layout.len()).map(|m| face::MuscleVector::single(layout, m, 1.0)));
    vectors.push(face::MuscleVector { jaw: 1.0, ..face::MuscleVector::neutral(layout) });
    let mut solver = tissue::Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let states = face.settle_from_rest(&mut solver, &vectors).unwrap();
    let rest = &face.tissue.rest_positions_cm;
    let project = |p: [f32; 3]| Vec2::from(camera.project(p).unwrap());
    let moved: Vec<String> = STABLE_VERTICES
        .iter()
        .filter_map(|&v| {
            let (worst, moved_px) = states
                .iter()
                .enumerate()
                .map(|(k, s)| (k, project(s.positions_cm[v as usize]).distance(project(rest[v as usize]))))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            (moved_px > 3.5).then(|| format!("vertex {v} moves {moved_px:.2} px under vector {worst}"))
        })
        .collect();
    assert!(moved.is_empty(), "{moved:?}");
}

#[test]
fn a_weighted_affine_fit_follows_the_heavy_points() {
    let from = points();
    let shifted = |p: Vec2| p + Vec2::new(5.0, 0.0);
    // Half the points moved by (5, 0), half not: the weights decide which half the fit follows.
    let to: Vec<Vec2> = from.iter().enumerate().map(|(i, &p)| if i % 2 == 0 { shifted(p) } else { p }).collect();
    let weights: Vec<f32> = (0..from.len()).map(|i| if i % 2 == 0 { 1000.0 } else { 1.0 }).collect();
    let fit = Affine2::fit_weighted(&from, &to, Some(&weights)).unwrap();
    assert!(fit.apply(Vec2::new(50.0, 50.0)).distance(Vec2::new(55.0, 50.0)) < 0.1);
    assert_eq!(Affine2::fit_weighted(&from, &to, None), Affine2::fit(&from, &to));
}

/// A flat grid of `columns × rows` vertices, its unit squares each cut into two triangles,
/// vertex `row * columns + column` at (column, row, 0); with `opening`, the squares of column
/// `opening.0` from row `opening.1` on are left out: an opening a square wide.
fn grid(columns: u32, rows: u32, opening: Option<(u32, u32)>) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let positions = (0..rows).flat_map(|r| (0..columns).map(move |c| [c as f32, r as f32, 0.0])).collect();
    let mut triangles = Vec::new();
    for r in 0..rows - 1 {
        for c in 0..columns - 1 {
            let v = |dc: u32, dr: u32| (r + dr) * columns + c + dc;
            if opening.is_some_and(|(column, row)| c == column && r >= row) {
                continue;
            }
            triangles.push([v(0, 0), v(1, 0), v(1, 1)]);
            triangles.push([v(0, 0), v(1, 1), v(0, 1)]);
        }
    }
    (positions, triangles)
}

#[test]
fn the_biharmonic_spread_keeps_known_values_and_is_smooth_between_them() {
    use muscle_face::fitting::biharmonic_on_mesh;
    let (positions, triangles) = grid(9, 9, None);
    // Known on the outline: a linear field, 0–4 across. The inside takes it nearly: the energy
    // counts the outline's own Laplacian rows too, which bend it a little.
    let linear = |v: u32| Vec2::new(0.5 * (v % 9) as f32 + 1.0, -0.25 * (v / 9) as f32);
    let outline: std::collections::BTreeMap<u32, Vec2> =
        (0..81).filter(|v| v % 9 == 0 || v % 9 == 8 || v / 9 == 0 || v / 9 == 8).map(|v| (v, linear(v))).collect();
    let field = biharmonic_on_mesh(&positions, &triangles, &outline);
    for (&v, &value) in &outline {
        assert_eq!(field[v as usize], Some(value), "vertex {v} is known");
    }
    let worst = (0..81u32).map(|v| field[v as usize].unwrap().distance(linear(v))).fold(0.0, f32::max);
    assert!(worst < 0.3, "{worst}: a linear field on a flat grid stays nearly linear");
    // One bump in the middle: taken there, fading toward the outline held at zero.
    let mut bump: std::collections::BTreeMap<u32, Vec2> = outline.keys().map(|&v| (v, Vec2::ZERO)).collect();
    bump.insert(40, Vec2::new(4.0, 0.0));
    let field = biharmonic_on_mesh(&positions, &triangles, &bump);
    let x = |column: u32| field[(4 * 9 + column) as usize].unwrap().x;
    assert_eq!(x(4), 4.0);
    assert!(x(4) > x(3) && x(3) > x(2) && x(2) > x(1) && x(1) > 0.0, "{} {} {}", x(3), x(2), x(1));
}

#[test]
fn the_biharmonic_spread_goes_around_an_opening_not_across_it_and_leaves_an_island_unknown() {
    use muscle_face::fitting::biharmonic_on_mesh;
    // A 9 × 9 grid with an opening up the middle from row 2, between columns 4 and 5: the two
    // sides meet only below it. Known: 0 on the left edge, 10 on the right.
    let (positions, triangles) = grid(9, 9, Some((4, 2)));
    let known: std::collections::BTreeMap<u32, Vec2> =
        (0..9).flat_map(|r| [(r * 9, Vec2::ZERO), (r * 9 + 8, Vec2::new(10.0, 0.0))]).collect();
    let field = biharmonic_on_mesh(&positions, &triangles, &known);
    let (left, right) = (field[8 * 9 + 4].unwrap().x, field[8 * 9 + 5].unwrap().x);
    let (open_left, open_right) = {
        let (positions, triangles) = grid(9, 9, None);
        let field = biharmonic_on_mesh(&positions, &triangles, &known);
        (field[8 * 9 + 4].unwrap().x, field[8 * 9 + 5].unwrap().x)
    };
    // Joined, neighbouring columns differ by about a column's share of 10; across the opening,
    // each of its edges holds to its own side.
    println!(
        "top row, columns 4 and 5: {open_left:.2} and {open_right:.2} joined, {left:.2} and {right:.2} with the opening"
    );
    assert!((open_right - open_left) < 2.0, "{open_left} {open_right}");
    assert!(right - left > 2.0 * (open_right - open_left), "the opening's two edges: {left} and {right}");
    // A vertex no known vertex reaches (an island) is left unknown.
    let mut island = triangles.clone();
    island.retain(|t| t.iter().all(|&v| v != 80));
    let field =
        biharmonic_on_mesh(&positions, &island, &known.iter().filter(|e| *e.0 != 80).map(|(&v, &o)| (v, o)).collect());
    assert_eq!(field[80], None);
    assert!(field[79].is_some());
}

/// The default camera's pinhole: 600 px focal length, image centre (320, 240).
fn pinhole() -> muscle_face::fitting::Pinhole {
    muscle_face::fitting::Pinhole { focal_px: 600.0, principal_px: Vec2::new(320.0, 240.0) }
}

/// The default camera's view of the face as a rigid pose: turned to face it, 40 cm away.
fn front_pose() -> muscle_face::fitting::RigidPose {
    let camera = muscle_face::default_model().unwrap().camera;
    muscle_face::fitting::RigidPose {
        rotation: camera.pose.rotation(),
        translation_cm: Vec3::from(camera.pose.translation_cm),
    }
}

/// Through a known pinhole, the rigid fit on the stable vertices alone recovers a head
/// turned by 12° yaw, 7° pitch and 5° roll and moved by 2 cm, from the frontal pose: every
/// vertex of the face lands within 0.01 px of where the true pose puts it.
#[test]
fn a_rigid_pose_fit_recovers_a_turned_head_through_a_pinhole() {
    use muscle_face::fitting::RigidPose;
    let face = face_cm();
    let front = front_pose();
    let turn = glam::Quat::from_euler(glam::EulerRot::YXZ, 12f32.to_radians(), 7f32.to_radians(), 5f32.to_radians());
    let truth = RigidPose {
        rotation: Mat3::from_quat(turn) * front.rotation,
        translation_cm: front.translation_cm + Vec3::new(1.5, -1.0, 1.0),
    };
    let from: Vec<Vec3> = STABLE_VERTICES.iter().map(|&v| face[v as usize]).collect();
    let to: Vec<Vec2> = from.iter().map(|&x| truth.apply(&pinhole(), x).unwrap()).collect();
    let fit = RigidPose::fit(&pinhole(), &from, &to, &front, None).unwrap();
    let worst_px = face
        .iter()
        .map(|&x| fit.apply(&pinhole(), x).unwrap().distance(truth.apply(&pinhole(), x).unwrap()))
        .fold(0.0f32, f32::max);
    assert!(worst_px < 0.01, "off by up to {worst_px:.4} px");
}

/// Through the pinhole, a head turned by 12° yaw, 7° pitch and 5° roll and moved shows no
/// expression once its rigid motion is removed, at every vertex (within 0.05 px), and the
/// neutral face put back into the frame lands on it; the pull toward the neutral pose costs
/// under 0.5 px at this turn (0.37 measured); an affine camera fitted to the same stable
/// points leaves more than a pixel of false motion somewhere.
#[test]
fn through_a_pinhole_a_turned_head_shows_no_expression_once_its_rigid_motion_is_removed() {
    use muscle_face::fitting::RigidPose;
    let (face, pinhole, front) = (face_cm(), pinhole(), front_pose());
    let turn = glam::Quat::from_euler(glam::EulerRot::YXZ, 12f32.to_radians(), 7f32.to_radians(), 5f32.to_radians());
    let turned = RigidPose {
        rotation: Mat3::from_quat(turn) * front.rotation,
        translation_cm: front.translation_cm + Vec3::new(1.5, 0.0, 0.0),
    };
    let neutral: Vec<Vec2> = face.iter().map(|&x| front.apply(&pinhole, x).unwrap()).collect();
    let frame: Vec<Vec2> = face.iter().map(|&x| turned.apply(&pinhole, x).unwrap()).collect();
    let stable_cm: Vec<Vec3> = STABLE_VERTICES.iter().map(|&v| face[v as usize]).collect();
    let pick = |image: &[Vec2]| -> Vec<Vec2> { STABLE_VERTICES.iter().map(|&v| image[v as usize]).collect() };
    let worst = |f: &dyn Fn(usize) -> f32| (0..face.len()).map(f).fold(0.0f32, f32::max);
    let false_motion_px = |prior: Option<(&RigidPose, f64)>| {
        let fitted = RigidPose::fit(&pinhole, &stable_cm, &pick(&frame), &front, prior).unwrap();
        let motion = HeadMotion::Perspective { pinhole, neutral: front, frame: fitted };
        let false_px = worst(&|v| motion.neutral_image_point(face[v], neutral[v], frame[v]).distance(neutral[v]));
        let back_px = worst(&|v| motion.frame_image_point(face[v], neutral[v]).distance(frame[v]));
        (false_px, back_px)
    };
    let (false_px, back_px) = false_motion_px(None);
    println!("rigid: false motion {false_px:.3} px, put back {back_px:.3} px");
    assert!(false_px < 0.05 && back_px < 0.05, "{false_px} {back_px}");
    let (pulled_px, _) = false_motion_px(Some((&front, POSE_PRIOR_WEIGHT)));
    println!("rigid, pulled toward the neutral pose: false motion {pulled_px:.3} px");
    assert!(pulled_px < 0.5, "{pulled_px}");

    let neutral_camera = AffineCamera::fit(&stable_cm, &pick(&neutral), None).unwrap();
    let frame_camera =
        AffineCamera::fit(&stable_cm, &pick(&frame), Some((&neutral_camera, POSE_PRIOR_WEIGHT))).unwrap();
    let affine = HeadMotion::affine(neutral_camera, frame_camera);
    let affine_px = worst(&|v| affine.neutral_image_point(face[v], neutral[v], frame[v]).distance(neutral[v]));
    println!("affine: false motion {affine_px:.2} px");
    assert!(affine_px > 1.0, "{affine_px}");
}

/// A person whose face is not the model's: the rigid motion is removed from the person's own
/// neutral points (each on its pixel's ray at the model's depth), so an expression seen in a
/// turned head comes back as the displacement the neutral view shows, within 5 %.
#[test]
fn through_a_pinhole_an_expression_seen_in_a_turned_head_is_carried_into_the_neutral_view() {
    use muscle_face::fitting::RigidPose;
    let (face, pinhole, front) = (face_cm(), pinhole(), front_pose());
    let turned =
        RigidPose { rotation: Mat3::from_rotation_y(0.2) * front.rotation, translation_cm: front.translation_cm };
    let motion = HeadMotion::Perspective { pinhole, neutral: front, frame: turned };
    let corner = face[291];
    let person = corner + Vec3::new(0.3, -0.2, 0.0);
    let smile_cm = Vec3::new(0.3, 0.4, 0.0);
    let seen = turned.apply(&pinhole, person + smile_cm).unwrap();
    let neutral = front.apply(&pinhole, person).unwrap();
    let recovered = motion.neutral_image_point(corner, neutral, seen) - neutral;
    let expected = front.apply(&pinhole, person + smile_cm).unwrap() - neutral;
    assert!(recovered.distance(expected) < 0.05 * expected.length(), "{recovered} vs {expected}");
}
