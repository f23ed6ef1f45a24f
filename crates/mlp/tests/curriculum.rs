//! The curriculum: patterns are admitted weakest first (paper §3-4).

use mlp::Curriculum;

/// Strengths of the patterns in each stage.
fn check(strengths: &[f32], stage_count: usize, expected: &[&[f32]]) {
    let curriculum = Curriculum::new(strengths, stage_count);
    let stages: Vec<Vec<f32>> =
        curriculum.stages().map(|stage| stage.iter().map(|&i| strengths[i]).collect()).collect();
    assert_eq!(stages, expected, "strengths {strengths:?}, {stage_count} stages");
    assert_eq!(curriculum.stage_count(), expected.len());
}

#[test]
fn the_first_stage_holds_only_the_weakest_patterns_and_each_stage_adds_stronger_ones() {
    check(&[0.5, 0.0, 1.0, 0.0, 0.5], 3, &[&[0.0, 0.0], &[0.0, 0.0, 0.5, 0.5], &[0.0, 0.0, 0.5, 0.5, 1.0]]);
}

#[test]
fn eleven_strength_steps_in_eleven_stages_add_one_step_per_stage() {
    let strengths: Vec<f32> = (0..=10).rev().map(|k| k as f32 / 10.0).collect();
    let curriculum = Curriculum::new(&strengths, 11);
    for (s, stage) in curriculum.stages().enumerate() {
        let mut in_stage: Vec<f32> = stage.iter().map(|&i| strengths[i]).collect();
        in_stage.sort_by(f32::total_cmp);
        assert_eq!(in_stage, (0..=s).map(|k| k as f32 / 10.0).collect::<Vec<_>>());
    }
}

#[test]
fn eleven_steps_in_four_stages_are_grouped_three_three_three_two() {
    let strengths: Vec<f32> = (0..=10).map(|k| k as f32).collect();
    let sizes: Vec<usize> = Curriculum::new(&strengths, 4).stages().map(<[usize]>::len).collect();
    assert_eq!(sizes, [3, 6, 9, 11]);
}

#[test]
fn patterns_of_equal_strength_enter_in_the_same_stage_in_their_given_order() {
    check(&[2.0, 1.0, 2.0, 1.0], 10, &[&[1.0, 1.0], &[1.0, 1.0, 2.0, 2.0]]);
    let curriculum = Curriculum::new(&[2.0, 1.0, 2.0, 1.0], 10);
    assert_eq!(curriculum.stages().last().unwrap(), [1, 3, 0, 2]);
}

#[test]
fn one_stage_holds_every_pattern_at_once() {
    check(&[0.3, 0.1, 0.2], 1, &[&[0.1, 0.2, 0.3]]);
    check(&[0.3, 0.1, 0.2], 0, &[&[0.1, 0.2, 0.3]]);
}

#[test]
fn no_patterns_give_no_stages() {
    check(&[], 5, &[]);
}
