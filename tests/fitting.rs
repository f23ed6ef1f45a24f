//! Fitting the face to a person and removing head motion.

use glam::{Mat2, Vec2};
use muscle_face::fitting::{Affine2, fit_similarity};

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
