//! What each muscle does to the default face (CPU backend, shipped assets), stated the way
//! an anatomy text states it. Vertices are MediaPipe landmarks: 291 the subject's left mouth
//! corner, 13/14 the upper/lower inner lip, 0/17 the upper/lower outer lip, 334/296 the left
//! brow (outer/middle), 66 its mirror on the right, 386/374 the left upper/lower eyelid.
//! Thresholds are about half of what the shipped layout gives (printed on failure), so they
//! catch a muscle that stops working or works the wrong way, not small retuning; the eye's is
//! smaller, because the palpebral ring narrows the opening by only about 0.04 cm.

mod common;
use common::{moved, position, rest, state};

#[test]
fn zygomaticus_major_lifts_the_mouth_corner_up_and_outward() {
    let d = moved(state("zygomaticus_major_left"), 291);
    assert!(d.y > 0.2 && d.x > 0.15, "mouth corner moved {d:?} cm");
}

#[test]
fn depressor_anguli_oris_pulls_the_mouth_corner_down() {
    let d = moved(state("depressor_anguli_oris_left"), 291);
    assert!(d.y < -0.3, "mouth corner moved {d:?} cm");
}

#[test]
fn frontalis_lifts_the_brow() {
    let s = state("frontalis_left");
    for v in [334, 296] {
        let d = moved(s, v);
        assert!(d.y > 0.15, "brow vertex {v} moved {d:?} cm");
    }
}

#[test]
fn corrugator_draws_the_inner_brows_together_and_down() {
    let s = state("corrugator_left");
    let d = moved(s, 296);
    assert!(d.x < -0.2 && d.y < -0.1, "left brow moved {d:?} cm (toward the midline is -x)");
    let r = state("corrugator_right");
    let gap_rest = rest(296).x - rest(66).x;
    let gap = position(s, 296).x - position(r, 66).x; // each side's own pull
    assert!(gap < gap_rest - 0.4, "brows {gap_rest:.2} cm apart at rest, {gap:.2} cm with both corrugators");
}

/// Both rings of orbicularis oculi narrow the eye: the orbital ring (AU6, the squint of a
/// smile) by at least 1.5 mm, measured 2.8 mm; the palpebral ring (the lids alone) a little.
#[test]
fn orbicularis_oculi_narrows_the_eye_opening() {
    let rest_gap = rest(386).y - rest(374).y;
    for (name, narrowing_cm) in [("orbicularis_oculi_orbital_left", 0.15), ("orbicularis_oculi_palpebral_left", 0.02)] {
        let s = state(name);
        let gap = position(s, 386).y - position(s, 374).y;
        assert!(
            gap < rest_gap - narrowing_cm,
            "{name}: left eye opening {rest_gap:.3} cm at rest, {gap:.3} cm contracted"
        );
    }
}

#[test]
fn orbicularis_oris_purses_the_lips() {
    let s = state("orbicularis_oris");
    let rest_width = rest(291).x - rest(61).x;
    let width = position(s, 291).x - position(s, 61).x;
    assert!(width < rest_width - 0.1, "lip width {rest_width:.2} cm at rest, {width:.2} cm pursed");
    for v in [0, 17] {
        let d = moved(s, v);
        assert!(d.z > 0.05, "lip vertex {v} moved {d:?} cm: pursed lips come forward");
    }
}

#[test]
fn mentalis_raises_the_lower_lip() {
    let s = state("mentalis");
    for v in [17, 14] {
        let d = moved(s, v);
        assert!(d.y > 0.1, "lower lip vertex {v} moved {d:?} cm");
    }
}

#[test]
fn the_compressor_presses_the_lower_lip_up_against_the_upper() {
    let s = state("orbicularis_oris_compressor");
    let (upper, lower) = (moved(s, 13), moved(s, 14));
    assert!(lower.y > 0.1, "lower inner lip moved {lower:?} cm");
    assert!(upper.y < 0.0, "upper inner lip moved {upper:?} cm");
}

#[test]
fn jaw_rotation_parts_the_lips() {
    let s = state("jaw");
    let rest_gap = rest(13).y - rest(14).y;
    let gap = position(s, 13).y - position(s, 14).y;
    assert!(gap >= rest_gap + 1.5, "lip gap {rest_gap:.2} cm at rest, {gap:.2} cm with the jaw open");
    let upper = moved(s, 13);
    assert!(upper.length() < 0.3, "the upper lip stays: moved {upper:?} cm");
    let chin = moved(s, 152);
    assert!(chin.y < -1.0 && chin.length() > 1.5, "the chin swings down and back: moved {chin:?} cm");
}
