//! Action-unit intensities from muscle vectors: OpenFace's columns, the FACS muscles behind
//! each, and how well the estimator's vectors tell the action units of faces it did not make.

use face::MuscleVector;
use muscle_face::aus::{ACTION_UNITS, AuMap, MAX_INTENSITY};
use muscle_face::estimate::EstimateParams;
use muscle_face::out_of_model::{EXPRESSIONS, OutOfModel};
use muscle_face::pipeline::{Estimation, Input, ReadOptions, Silent};
use muscle_face::refine::RefineParams;

fn model() -> muscle_face::estimate::Model {
    muscle_face::default_model().unwrap()
}

fn intensity(map: &AuMap, muscles: &MuscleVector, column: &str) -> f32 {
    let i = map.units.iter().position(|(unit, _)| unit.column == column).unwrap();
    map.intensities(muscles)[i]
}

#[test]
fn the_default_layout_makes_every_openface_intensity_column_but_the_blink() {
    let model = model();
    let map = AuMap::new(&model.face.layout);
    assert!(map.missing.is_empty(), "{:?}", map.missing);
    let columns: Vec<&str> = map.units.iter().map(|(unit, _)| unit.column).collect();
    assert_eq!(
        columns,
        [
            "AU01_r", "AU02_r", "AU04_r", "AU05_r", "AU06_r", "AU07_r", "AU09_r", "AU10_r", "AU12_r", "AU14_r",
            "AU15_r", "AU17_r", "AU20_r", "AU23_r", "AU25_r", "AU26_r"
        ]
    );
    // Paired muscles count both sides; the jaw drop has no muscle.
    for (unit, muscles) in &map.units {
        let expected = if unit.muscles.is_empty() { 0 } else { unit.muscles.len() * 2 };
        let expected = if unit.column == "AU23_r" { 1 } else { expected };
        assert_eq!(muscles.len(), expected, "{}", unit.column);
    }
    assert_eq!(ACTION_UNITS.len(), columns.len());
}

#[test]
fn an_action_units_intensity_is_five_times_its_muscles_mean_contraction() {
    let model = model();
    let layout = &model.face.layout;
    let map = AuMap::new(layout);
    let mut smile = MuscleVector::neutral(layout);
    smile.contractions[layout.index_of("zygomaticus_major_left").unwrap()] = 0.8;
    smile.contractions[layout.index_of("zygomaticus_major_right").unwrap()] = 0.4;
    smile.jaw = 0.3;
    assert!((intensity(&map, &smile, "AU12_r") - 3.0).abs() < 1e-5);
    assert!((intensity(&map, &smile, "AU26_r") - 1.5).abs() < 1e-5);
    assert_eq!(intensity(&map, &smile, "AU06_r"), 0.0);
    let full = MuscleVector { contractions: vec![1.0; layout.len()], jaw: 1.0 };
    assert!(map.intensities(&full).iter().all(|&v| v == MAX_INTENSITY));
    let row = map.csv_row(3, 0.1, Some(&smile));
    assert!(row.starts_with("3,0.100,1,0.00,"), "{row}");
    assert_eq!(row.trim_end().split(',').count(), 3 + map.units.len());
}

#[test]
fn the_happiness_preset_is_a_cheek_raiser_and_a_lip_corner_puller() {
    let model = model();
    let presets = muscle_face::default_presets(&model.face).unwrap();
    let map = AuMap::new(&model.face.layout);
    let happiness = &presets.presets.iter().find(|p| p.name == "happiness").unwrap().muscles;
    assert!(intensity(&map, happiness, "AU12_r") >= 4.0);
    assert!(intensity(&map, happiness, "AU06_r") >= 3.0);
    assert_eq!(intensity(&map, happiness, "AU04_r"), 0.0);
}

/// On py-feat's faces (not the model's), the action units the estimate implies at the full
/// frame of each expression, printed beside the true ones; the test holds only that a smile
/// given every point reads as a lip corner puller (AU12 at 3 or more) more than as anything
/// else of the mouth but the upper lip raiser, and, fitted to the feature points alone, more
/// than as anything else of the mouth. Fitting all 468 points takes part of the smile's upper
/// lip and cheek motion for AU10 (4.0 against AU12 3.4).
#[test]
fn on_faces_the_model_did_not_make_the_estimated_action_units_are_printed_and_a_smile_pulls_the_lip_corners() {
    let model = model();
    let test = OutOfModel::of_model(&model).unwrap();
    let map = AuMap::new(&model.face.layout);
    for expression in EXPRESSIONS {
        let truth = test.ramp(expression).unwrap();
        let frames = muscle_face::out_of_model::as_points(&truth, |_| true);
        let input = Input::Points { name: expression.name.into(), frames };
        let estimation = Estimation::open(
            model.clone(),
            input,
            &ReadOptions::default(),
            &EstimateParams::default(),
            gpu::Backend::Cpu,
        )
        .unwrap();
        let estimated = estimation.collect(&mut Silent).unwrap();
        let peak = &estimated.frames.last().unwrap().result.muscles;
        let intensities = map.intensities(peak);
        let mut listed: Vec<(&str, f32)> = map
            .units
            .iter()
            .zip(&intensities)
            .map(|((unit, _), &v)| (unit.column, v))
            .filter(|(_, v)| *v >= 0.5)
            .collect();
        listed.sort_by(|a, b| b.1.total_cmp(&a.1));
        let true_aus: Vec<&str> = expression.aus.iter().map(|(au, _)| *au).collect();
        println!("{:10} true {:?}; estimated {:?}", expression.name, true_aus, listed);
        if expression.name == "happiness" {
            let mouth = ["AU14_r", "AU15_r", "AU17_r", "AU20_r", "AU23_r", "AU25_r", "AU26_r"];
            let au12 = intensity(&map, peak, "AU12_r");
            assert!(au12 >= 3.0, "AU12 {au12}: {listed:?}");
            for other in mouth {
                assert!(au12 > intensity(&map, peak, other), "AU12 {au12} against {other}: {listed:?}");
            }
            let feature_points_only = EstimateParams {
                refinement: Some(RefineParams { other_points_weight: 0.0, ..RefineParams::default() }),
                ..EstimateParams::default()
            };
            let frames = muscle_face::out_of_model::as_points(&truth, |_| true);
            let input = Input::Points { name: "happiness".into(), frames };
            let estimation = Estimation::open(
                model.clone(),
                input,
                &ReadOptions::default(),
                &feature_points_only,
                gpu::Backend::Cpu,
            )
            .unwrap();
            let estimated = estimation.collect(&mut Silent).unwrap();
            let peak = &estimated.frames.last().unwrap().result.muscles;
            let au12 = intensity(&map, peak, "AU12_r");
            for other in ["AU10_r"].iter().chain(&mouth) {
                let value = intensity(&map, peak, other);
                assert!(au12 > value, "fitting the feature points alone, AU12 {au12} against {other} {value}");
            }
        }
    }
}
