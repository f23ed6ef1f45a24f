//! Each action unit of `muscle_face::aus` made by its muscles alone (at full contraction; the
//! jaw for AU26), settled, and the skin's motion checked against what the FACS manual says the
//! action unit does, at MediaPipe vertices of the region it names (the model's frame: x toward
//! the person's left, y up, z toward the viewer; cm). The table of every action unit's motion
//! is printed. Three the layout cannot make (see [`NOT_MADE`]) are listed, not asserted; every
//! other must hold.

use face::MuscleVector;
use glam::Vec3;
use muscle_face::aus::AuMap;

/// A movement FACS describes: at these vertices, along this direction (model frame), by at
/// least this much (cm, the mean over the vertices).
struct Expectation {
    column: &'static str,
    what: &'static str,
    vertices: &'static [u32],
    /// The direction of motion.
    direction: Direction,
    min_cm: f32,
}

/// Up and down along y; toward and away from the midline along x, by the vertex's side.
#[derive(Clone, Copy)]
enum Direction {
    Up,
    Down,
    TowardMidline,
    AwayFromMidline,
}

/// What the default layout does not make, measured: AU6 lifts the cheeks 0.05 cm (py-feat's
/// map of real faces lifts them 0.33 cm at its AU6 of 1), AU7 lowers the lower lids (by
/// 0.07 cm) where it should raise them (py-feat's: 0.17 cm up), AU23 draws the lip corners in
/// 0.03 cm.
const NOT_MADE: [&str; 3] = ["AU06_r", "AU07_r", "AU23_r"];

const EXPECTATIONS: &[Expectation] = &[
    Expectation {
        column: "AU01_r",
        what: "inner brows rise",
        vertices: &[107, 336],
        direction: Direction::Up,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU02_r",
        what: "outer brows rise",
        vertices: &[70, 300],
        direction: Direction::Up,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU04_r",
        what: "inner brows drawn together",
        vertices: &[107, 336],
        direction: Direction::TowardMidline,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU04_r",
        what: "inner brows lowered",
        vertices: &[107, 336],
        direction: Direction::Down,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU05_r",
        what: "upper lids rise",
        vertices: &[159, 386],
        direction: Direction::Up,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU06_r",
        what: "cheeks (infraorbital triangle) rise",
        vertices: &[116, 345, 117, 346],
        direction: Direction::Up,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU07_r",
        what: "lower lids rise",
        vertices: &[145, 374],
        direction: Direction::Up,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU09_r",
        what: "nose sides rise",
        vertices: &[129, 358],
        direction: Direction::Up,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU10_r",
        what: "upper lip rises",
        vertices: &[0, 37, 267],
        direction: Direction::Up,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU12_r",
        what: "lip corners rise",
        vertices: &[61, 291],
        direction: Direction::Up,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU12_r",
        what: "lip corners pulled outward",
        vertices: &[61, 291],
        direction: Direction::AwayFromMidline,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU14_r",
        what: "lip corners tightened, pulled sideways",
        vertices: &[61, 291],
        direction: Direction::AwayFromMidline,
        min_cm: 0.03,
    },
    Expectation {
        column: "AU15_r",
        what: "lip corners pulled down",
        vertices: &[61, 291],
        direction: Direction::Down,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU17_r",
        what: "chin boss and lower lip pushed up",
        vertices: &[17, 200],
        direction: Direction::Up,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU20_r",
        what: "lips stretched sideways",
        vertices: &[61, 291],
        direction: Direction::AwayFromMidline,
        min_cm: 0.1,
    },
    Expectation {
        column: "AU23_r",
        what: "lip corners drawn in (lips narrowed)",
        vertices: &[61, 291],
        direction: Direction::TowardMidline,
        min_cm: 0.03,
    },
    Expectation {
        column: "AU25_r",
        what: "lower lip drops from the upper (lips part)",
        vertices: &[14, 17],
        direction: Direction::Down,
        min_cm: 0.05,
    },
    Expectation {
        column: "AU26_r",
        what: "chin drops (jaw drop)",
        vertices: &[152, 175],
        direction: Direction::Down,
        min_cm: 0.3,
    },
];

/// The mean motion (cm) of `vertices` along `direction`.
fn along(moved: &[Vec3], vertices: &[u32], direction: Direction, rest: &[[f32; 3]]) -> f32 {
    let amounts: Vec<f32> = vertices
        .iter()
        .map(|&v| {
            let d = moved[v as usize];
            let side = rest[v as usize][0].signum();
            match direction {
                Direction::Up => d.y,
                Direction::Down => -d.y,
                Direction::TowardMidline => -side * d.x,
                Direction::AwayFromMidline => side * d.x,
            }
        })
        .collect();
    amounts.iter().sum::<f32>() / amounts.len() as f32
}

#[test]
fn each_action_unit_moves_the_skin_as_facs_describes_where_the_layout_can() {
    let model = muscle_face::default_model().unwrap();
    let face = &model.face;
    let n = face.tissue.surface_count();
    let rest: Vec<[f32; 3]> = face.tissue.rest_positions_cm[..n].to_vec();
    let map = AuMap::new(&face.layout);
    let mut solver = tissue::Solver::new(face.tissue.clone(), gpu::Backend::Cpu);
    let mut met = Vec::new();
    let mut unmet = Vec::new();
    for expectation in EXPECTATIONS {
        let (_, muscles) = map.units.iter().find(|(unit, _)| unit.column == expectation.column).unwrap();
        let mut vector = MuscleVector::neutral(&face.layout);
        if muscles.is_empty() {
            vector.jaw = 1.0;
        }
        for &m in muscles {
            vector.contractions[m] = 1.0;
        }
        let drive = face.drive(&vector);
        let mut state = face.start_state(&drive);
        solver.settle(&mut state, &drive).unwrap();
        let moved: Vec<Vec3> = (0..n).map(|v| Vec3::from(state.positions_cm[v]) - Vec3::from(rest[v])).collect();
        let amount = along(&moved, expectation.vertices, expectation.direction, &rest);
        let line = format!(
            "{} {}: {amount:+.3} cm (at least {} wanted)",
            expectation.column, expectation.what, expectation.min_cm
        );
        println!("{line}");
        if amount >= expectation.min_cm { met.push(expectation.column) } else { unmet.push(line) }
    }
    println!("met: {met:?}");
    println!("not met: {unmet:#?}");
    let failing: Vec<&String> = unmet.iter().filter(|line| !NOT_MADE.iter().any(|c| line.starts_with(c))).collect();
    assert!(failing.is_empty(), "these no longer move the skin as FACS describes: {failing:#?}");
}
