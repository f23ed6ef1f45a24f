//! Each FACS action unit's preset (`[action_units]` of `assets/presets.toml`: its muscles
//! alone at full contraction, the jaw for AU26 and AU27) settled, and the skin's motion checked
//! against what the FACS manual says the action unit does, at MediaPipe vertices of the region
//! it names (the model's frame: x toward the person's left, y up, z toward the viewer; cm).
//! The table of every action unit's motion is printed. What the layout cannot make (see
//! [`NOT_MADE`]) is listed, not asserted; every other must hold.

use face::{PresetGroup, Presets};
use glam::Vec3;
use muscle_face::aus::AuMap;

/// A movement FACS describes: at these vertices, along this direction (model frame), by at
/// least this much (cm, the mean over the vertices).
struct Expectation {
    preset: &'static str,
    what: &'static str,
    vertices: &'static [u32],
    direction: Direction,
    min_cm: f32,
}

/// Up and down along y; toward and away from the midline along x, by the vertex's side;
/// forward along z, toward the viewer.
#[derive(Clone, Copy)]
enum Direction {
    Up,
    Down,
    TowardMidline,
    AwayFromMidline,
    Forward,
}

/// What the default layout does not make, measured: AU23 draws the lip corners in by 0.03 cm,
/// and AU43 lowers the upper lids by about a quarter of the eye's opening (0.17 of 0.67 cm):
/// the eye does not close.
const NOT_MADE: [(&str, &str); 2] = [("AU23", "lip corners drawn in"), ("AU43", "upper lids close the eye")];

const fn expect(
    preset: &'static str,
    what: &'static str,
    vertices: &'static [u32],
    direction: Direction,
    min_cm: f32,
) -> Expectation {
    Expectation { preset, what, vertices, direction, min_cm }
}

use Direction::{AwayFromMidline, Down, Forward, TowardMidline, Up};

const EXPECTATIONS: &[Expectation] = &[
    expect("AU01", "inner brows rise", &[107, 336], Up, 0.1),
    expect("AU02", "outer brows rise", &[70, 300], Up, 0.1),
    expect("AU04", "inner brows drawn together", &[107, 336], TowardMidline, 0.05),
    expect("AU04", "inner brows lowered", &[107, 336], Down, 0.05),
    expect("AU05", "upper lids rise", &[159, 386], Up, 0.05),
    // The infraorbital triangle: under the lower lid, between the nose and the cheekbone.
    expect("AU06", "infraorbital triangle rises", &[330, 347, 348, 101, 118, 119], Up, 0.2),
    expect("AU06", "skin over the cheekbones rises", &[345, 346, 116, 117], Up, 0.05),
    expect("AU06", "lower lids pushed up", &[145, 374], Up, 0.1),
    expect("AU07", "lower lids rise", &[145, 374], Up, 0.05),
    expect("AU09", "nose sides rise", &[129, 358], Up, 0.05),
    expect("AU09", "infraorbital triangle rises", &[330, 101], Up, 0.05),
    expect("AU10", "upper lip rises", &[0, 37, 267], Up, 0.05),
    expect("AU12", "lip corners rise", &[61, 291], Up, 0.1),
    expect("AU12", "lip corners pulled outward", &[61, 291], AwayFromMidline, 0.1),
    expect("AU14", "lip corners tightened, pulled sideways", &[61, 291], AwayFromMidline, 0.03),
    expect("AU15", "lip corners pulled down", &[61, 291], Down, 0.1),
    expect("AU16", "lower lip pulled down", &[17, 84, 314], Down, 0.1),
    expect("AU17", "chin boss and lower lip pushed up", &[17, 200], Up, 0.05),
    expect("AU18", "lip corners drawn toward the midline", &[61, 291], TowardMidline, 0.05),
    expect("AU20", "lips stretched sideways", &[61, 291], AwayFromMidline, 0.1),
    expect("AU22", "lips pushed forward (funnel)", &[0, 17], Forward, 0.05),
    expect("AU23", "lip corners drawn in", &[61, 291], TowardMidline, 0.05),
    expect("AU24", "lower lip pressed up against the upper", &[14, 17], Up, 0.03),
    expect("AU25", "lower lip drops from the upper (lips part)", &[14, 17], Down, 0.05),
    expect("AU26", "chin drops (jaw drop)", &[152, 175], Down, 0.3),
    expect("AU27", "chin drops far (mouth stretch)", &[152, 175], Down, 1.0),
    expect("AU43", "upper lids close the eye", &[159, 386], Down, 0.5),
];

/// The mean motion (cm) of `vertices` along `direction`.
fn along(moved: &[Vec3], vertices: &[u32], direction: Direction, rest: &[[f32; 3]]) -> f32 {
    let amounts: Vec<f32> = vertices
        .iter()
        .map(|&v| {
            let d = moved[v as usize];
            let side = rest[v as usize][0].signum();
            match direction {
                Up => d.y,
                Down => -d.y,
                TowardMidline => -side * d.x,
                AwayFromMidline => side * d.x,
                Forward => d.z,
            }
        })
        .collect();
    amounts.iter().sum::<f32>() / amounts.len() as f32
}

fn presets(face: &face::Face) -> Presets {
    muscle_face::default_presets(face).unwrap()
}

#[test]
fn there_is_a_preset_for_each_main_action_unit() {
    let face = muscle_face::default_face().unwrap();
    let names: Vec<String> = presets(&face).group(PresetGroup::ActionUnit).map(|p| p.name.clone()).collect();
    let wanted = [1, 2, 4, 5, 6, 7, 9, 10, 12, 14, 15, 16, 17, 18, 20, 22, 23, 24, 25, 26, 27, 43];
    let wanted: Vec<String> = wanted.iter().map(|n| format!("AU{n:02}")).collect();
    assert_eq!(names, wanted);
    for name in &wanted {
        assert!(EXPECTATIONS.iter().any(|e| e.preset == name), "{name} has no check");
        assert!(muscle_face::aus::facs_name(name).is_some(), "{name} has no FACS name");
    }
    assert_eq!(muscle_face::aus::facs_name("AU06_r"), Some("cheek raiser"));
    assert_eq!(muscle_face::aus::facs_name("AU43"), Some("eyes closed"));
}

#[test]
fn the_action_unit_presets_contract_the_muscles_aus_csv_reads_them_from() {
    let face = muscle_face::default_face().unwrap();
    let presets = presets(&face);
    let map = AuMap::new(&face.layout);
    for (unit, muscles) in &map.units {
        let name = &unit.column[..4];
        let preset = presets.get(name).unwrap_or_else(|| panic!("no preset {name}"));
        let contracted: Vec<usize> = (0..face.layout.len()).filter(|&m| preset.muscles.contractions[m] > 0.0).collect();
        assert_eq!(&contracted, muscles, "{name}: the preset's muscles are not aus.csv's");
        if muscles.is_empty() {
            assert!(preset.muscles.jaw > 0.0, "{name} is the jaw's");
        }
    }
}

#[test]
fn each_action_unit_moves_the_skin_as_facs_describes_where_the_layout_can() {
    let face = muscle_face::default_face().unwrap();
    let presets = presets(&face);
    let n = face.tissue.surface_count();
    let rest: Vec<[f32; 3]> = face.tissue.rest_positions_cm[..n].to_vec();
    let mut solver = tissue::Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let mut met = Vec::new();
    let mut unmet = Vec::new();
    for expectation in EXPECTATIONS {
        let preset = presets.get(expectation.preset).unwrap();
        let drive = face.drive(&preset.muscles);
        let mut state = face.start_state(&drive);
        solver.settle(&mut state, &drive).unwrap();
        let moved: Vec<Vec3> = (0..n).map(|v| Vec3::from(state.positions_cm[v]) - Vec3::from(rest[v])).collect();
        let amount = along(&moved, expectation.vertices, expectation.direction, &rest);
        let line = format!(
            "{} {}: {amount:+.3} cm (at least {} wanted)",
            expectation.preset, expectation.what, expectation.min_cm
        );
        println!("{line}");
        if amount >= expectation.min_cm { met.push(expectation.preset) } else { unmet.push((expectation, line)) }
    }
    println!("met: {met:?}");
    println!("not met: {:#?}", unmet.iter().map(|(_, line)| line).collect::<Vec<_>>());
    let failing: Vec<&String> =
        unmet.iter().filter(|(e, _)| !NOT_MADE.contains(&(e.preset, e.what))).map(|(_, line)| line).collect();
    assert!(failing.is_empty(), "these no longer move the skin as FACS describes: {failing:#?}");
    for not_made in NOT_MADE {
        assert!(
            unmet.iter().any(|(e, _)| (e.preset, e.what) == not_made),
            "{not_made:?} is made now: take it off NOT_MADE (and the README's table)"
        );
    }
}
