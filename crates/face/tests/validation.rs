//! Layout and preset files are validated on load; each error names the file and the muscle
//! (or preset) at fault.

mod common;
use common::{face, read};
use face::{LayoutProblem, LayoutSpec, MuscleLayout, Presets};

const ZYGOMATICUS: &str = "name = \"zygomaticus_major\"";

/// The shipped layout with the zygomaticus major entry edited by `edit`.
fn layout_with(edit: impl Fn(&str) -> String) -> Result<MuscleLayout, face::LayoutError> {
    let text = read("assets/muscles.toml");
    let start = text.find(ZYGOMATICUS).expect("zygomaticus major entry");
    let end = start + text[start..].find("\n[[").expect("next entry");
    let edited = format!("{}{}{}", &text[..start], edit(&text[start..end]), &text[end..]);
    MuscleLayout::from_toml_str("test-muscles.toml", &edited, &face().tissue)
}

fn check(edit: impl Fn(&str) -> String, muscle: &str, expected: impl Fn(&LayoutProblem) -> bool) {
    let error = layout_with(edit).expect_err("the edited layout must be rejected");
    let message = error.to_string();
    assert!(message.contains("test-muscles.toml") && message.contains(muscle), "message: {message}");
    assert!(expected(&error.problem), "problem: {:?}", error.problem);
}

#[test]
fn the_shipped_layout_has_the_papers_counts() {
    let layout = &face().layout;
    assert_eq!(layout.region_muscles(face::Region::LeftForehead).len(), 6);
    assert_eq!(layout.region_muscles(face::Region::RightForehead).len(), 6);
    assert_eq!(layout.region_muscles(face::Region::Mouth).len(), 27);
}

#[test]
fn an_unknown_vertex_is_an_error_naming_the_muscle() {
    check(
        |e| e.replace("insertion_vertex = 291", "insertion_vertex = 9999"),
        "zygomaticus_major_left",
        |p| matches!(p, LayoutProblem::UnknownVertex { vertex: 9999, .. }),
    );
}

#[test]
fn an_attachment_in_front_of_the_skin_is_an_error_naming_the_muscle() {
    check(
        |e| e.replace("origin_vertex = 352", "origin_cm = [6.0, -0.5, 4.0]"),
        "zygomaticus_major_left",
        |p| matches!(p, LayoutProblem::OutsideSkull { .. }),
    );
}

#[test]
fn a_duplicate_name_is_an_error_naming_the_muscle() {
    check(
        |e| e.replace(ZYGOMATICUS, "name = \"zygomaticus_minor\""),
        "zygomaticus_minor_left",
        |p| *p == LayoutProblem::Duplicate,
    );
}

#[test]
fn a_value_out_of_range_is_an_error_naming_the_muscle() {
    check(
        |e| e.replace("force_n = 14.0", "force_n = -1.0"),
        "zygomaticus_major_left",
        |p| matches!(p, LayoutProblem::OutOfRange { field: "force_n", .. }),
    );
}

/// The spec a Muscle Editor shows and saves: the shipped layout written back to TOML and read
/// again is the same spec, and builds the same layout.
#[test]
fn the_shipped_layout_spec_survives_a_round_trip_through_toml() {
    let spec = LayoutSpec::from_toml_str("assets/muscles.toml", &read("assets/muscles.toml")).expect("spec");
    let text = spec.to_toml_string().expect("serialises");
    let again = LayoutSpec::from_toml_str("saved.toml", &text).expect("the saved spec parses");
    assert_eq!(again, spec);
    assert_eq!(again.openings.len(), 3);
    assert_eq!((again.linear.len(), again.sphincter.len(), again.ring.len()), (16, 3, 2));
    let layout = MuscleLayout::from_spec("saved.toml", &again, &face().tissue).expect("layout");
    assert!(layout == face().layout, "the layout built from the saved spec differs");
}

#[test]
fn a_malformed_openings_table_is_an_error_naming_it() {
    let text = read("assets/muscles.toml");
    let start = text.find("[openings]").expect("openings");
    let end = text.find("[mouth]").expect("mouth");
    let edited = format!("{}[openings]\nmouth = [\"x\", 2]\n{}", &text[..start], &text[end..]);
    let error = LayoutSpec::from_toml_str("test-muscles.toml", &edited).expect_err("rejected");
    assert_eq!((error.source_name.as_str(), error.entry.as_str()), ("test-muscles.toml", "openings"));
    assert!(matches!(error.problem, LayoutProblem::Parse(_)), "{error}");
}

/// Surface vertices over a linear muscle's course: within 0.6 cm (front view) of the segment
/// from its origin to its insertion. py-feat's regions cover a muscle's belly as well as its
/// insertion (zygomaticus minor's lies on the cheek only).
fn course_vertices(muscle: &face::Muscle) -> Vec<u32> {
    let face::MuscleKind::Linear { origin_cm, insertion_vertex } = &muscle.kind else { return Vec::new() };
    let rest = &face().tissue.surface.positions_cm;
    let a = glam::Vec2::new(origin_cm[0], origin_cm[1]);
    let b = glam::Vec2::new(rest[*insertion_vertex as usize][0], rest[*insertion_vertex as usize][1]);
    (0..rest.len() as u32)
        .filter(|&v| {
            let p = glam::Vec2::new(rest[v as usize][0], rest[v as usize][1]);
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            p.distance(a + t * (b - a)) < 0.6 && face().tissue.normals[v as usize][2] > 0.2
        })
        .collect()
}

/// Each muscle acts where py-feat's geodesic muscle map (assets/pyfeat-muscle-map) puts
/// it: its zone of influence or its course shares vertices with the py-feat region.
#[test]
fn the_py_feat_region_of_each_muscle_overlaps_its_zone_of_influence() {
    let map: serde_json::Value =
        serde_json::from_str(&read("assets/pyfeat-muscle-map/muscle_to_mesh_map.json")).expect("py-feat muscle map");
    let pairs = [
        ("frontalis_inner", "frontalis_inner"),
        ("frontalis_outer", "frontalis_outer"),
        ("corrugator", "corrugator"),
        ("levator_palpebrae", "levator_palpebrae"),
        ("orbicularis_oculi_orbital", "orb_oculi_orbital"),
        ("orbicularis_oculi_palpebral", "orb_oculi_palpebral"),
        ("levator_labii_superioris_alaeque_nasi", "llsan"),
        ("levator_labii_superioris", "levator_labii"),
        ("zygomaticus_minor", "zygomaticus_minor"),
        ("zygomaticus_major", "zygomaticus_major"),
        ("levator_anguli_oris", "levator_anguli_oris"),
        ("buccinator", "buccinator"),
        ("risorius", "risorius"),
        ("depressor_anguli_oris", "depressor_anguli_oris"),
        ("depressor_labii_inferioris", "depressor_labii"),
    ];
    let region = |key: &str| -> Vec<u32> {
        map["muscles"][key]["mp478_vertices"]
            .as_array()
            .unwrap_or_else(|| panic!("{key}"))
            .iter()
            .map(|v| v.as_u64().expect("index") as u32)
            .collect()
    };
    let layout = &face().layout;
    let mut checked = 0;
    for (ours, theirs) in pairs {
        for (side, suffix) in [("left", "L"), ("right", "R")] {
            let muscle = &layout.muscles[common::muscle(&format!("{ours}_{side}"))];
            let reference = region(&format!("{theirs}_{suffix}"));
            let course = course_vertices(muscle);
            let shared = muscle.zone_vertices.iter().chain(&course).filter(|v| reference.contains(v)).count();
            assert!(
                shared > 0,
                "{}: zone {:?} and course {course:?} miss the py-feat region {theirs}_{suffix}",
                muscle.name,
                muscle.zone_vertices
            );
            checked += 1;
        }
    }
    for ours in ["mentalis_left", "mentalis_right"] {
        let muscle = &layout.muscles[common::muscle(ours)];
        assert!(
            muscle.zone_vertices.iter().any(|v| region("mentalis").contains(v)),
            "{ours} misses the py-feat mentalis"
        );
    }
    for ours in ["orbicularis_oris", "orbicularis_oris_compressor", "orbicularis_oris_tightener"] {
        let muscle = &layout.muscles[common::muscle(ours)];
        assert!(
            muscle.zone_vertices.iter().any(|v| region("orbicularis_oris").contains(v)),
            "{ours} misses the py-feat orbicularis oris"
        );
    }
    assert_eq!(checked, 30);
}

#[test]
fn a_preset_with_an_unknown_muscle_is_an_error_naming_preset_and_muscle() {
    let error = Presets::from_toml_str("p.toml", "[expressions.joy]\nzygomaticus_mayor = 1.0\n", &face().layout)
        .expect_err("unknown muscle");
    let message = error.to_string();
    assert!(
        message.contains("p.toml") && message.contains("joy") && message.contains("zygomaticus_mayor"),
        "{message}"
    );
}

#[test]
fn a_preset_value_outside_0_1_is_an_error_naming_preset_and_muscle() {
    let error = Presets::from_toml_str("p.toml", "[speech.a]\njaw = 1.5\n", &face().layout).expect_err("out of range");
    let message = error.to_string();
    assert!(message.contains("p.toml") && message.contains("preset a") && message.contains("jaw"), "{message}");
}

#[test]
fn an_anchored_vertex_off_the_ring_is_an_error_naming_the_muscle() {
    let text = read("assets/muscles.toml");
    let edited = text.replace("anchored_vertices = [463, 359]", "anchored_vertices = [463, 1]");
    assert_ne!(edited, text, "the palpebral ring's anchors are in the shipped layout");
    let error = MuscleLayout::from_toml_str("test-muscles.toml", &edited, &face().tissue).expect_err("rejected");
    let message = error.to_string();
    assert!(message.contains("orbicularis_oculi_palpebral") && message.contains("anchored vertex 1"), "{message}");
}
