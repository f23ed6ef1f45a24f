//! Feature points (paper §3-1) and the normalisation reference points (§3-5).
//!
//! Selection, deterministic: every muscle (and the jaw) is settled alone at full strength;
//! a vertex's *pattern* is its 2D displacement (px, through the camera) under every action of
//! its region. Per action, in layout order, the vertex of the action's region that moves most
//! is taken, unless it is taken already, lies within [`MIN_SPACING_CM`] of a chosen point
//! (markers need room) or its pattern correlates above [`MAX_CORRELATION`] with a chosen
//! point's (it would tell the network nothing new); then the next one is tried. Left/right
//! muscle pairs get mirrored vertices and midline muscles midline vertices, so the chart is
//! symmetric. Regions short of their count are topped up with the vertex that moves most over
//! all the region's actions among those allowed (the paper's "appended manually"); regions
//! over it drop the point most correlated with another.
//!
//! Regions are areas of the face: a forehead area above a line [`FOREHEAD_BELOW_EYE_CM`] below
//! the inner eye corners, split at the midline, and the mouth area below it.

use crate::{Face, MuscleVector, Region, Side};
use glam::{Vec2, Vec3};
use render::Camera;
use tissue::{SolveError, Solver};

/// Feature points per forehead side (paper: 16 over both).
pub const FOREHEAD_POINTS_PER_SIDE: usize = 8;
/// Feature points in the mouth area (paper: 26).
pub const MOUTH_POINTS: usize = 26;
/// Two points whose displacement patterns have a cosine similarity above this move together.
pub const MAX_CORRELATION: f32 = 0.95;
/// Chosen points are at least this far apart on the rest face seen from the front (x and y,
/// cm): room for a marker in the camera's view. Lip points one above the other differ in
/// depth, so a distance in 3D would let their markers merge in the image.
pub const MIN_SPACING_CM: f32 = 0.7;
/// The forehead area reaches this far below the inner eye corners (cm).
pub const FOREHEAD_BELOW_EYE_CM: f32 = 1.0;

/// One feature point.
#[derive(Clone, Debug, PartialEq)]
pub struct FeaturePoint {
    /// Its label on the placement chart, e.g. `LF3` or `M12`.
    pub name: String,
    /// The mesh vertex (for the default mesh, the MediaPipe landmark).
    pub vertex: u32,
    /// The network whose input it is.
    pub region: Region,
    /// The muscle it was chosen for, `jaw`, or `appended`.
    pub chosen_for: String,
}

/// The points that define the local axes and lengths of §3-5 (Fig. 5), as vertices; each O
/// is the midpoint of its A and B.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferencePoints {
    /// Forehead A: the subject's left inner eye corner.
    pub forehead_a: u32,
    /// Forehead B: the subject's right inner eye corner.
    pub forehead_b: u32,
    /// Forehead E: the hairline on the y axis.
    pub forehead_e: u32,
    /// Mouth A: the subject's left lip corner.
    pub mouth_a: u32,
    /// Mouth B: the subject's right lip corner.
    pub mouth_b: u32,
    /// Mouth E: the top (tip) of the nose, on the y axis: the midline vertex furthest forward.
    pub mouth_e: u32,
    /// Mouth C: where the mouth's x axis meets the face edge, subject's left.
    pub mouth_c: u32,
    /// Mouth D: the same on the subject's right.
    pub mouth_d: u32,
}

impl ReferencePoints {
    /// The eight vertices with their point names (A, B, E of the forehead; A, B, E, C, D of the
    /// mouth), in field order.
    pub fn labelled(&self) -> [(&'static str, u32); 8] {
        [
            ("A", self.forehead_a),
            ("B", self.forehead_b),
            ("E", self.forehead_e),
            ("A", self.mouth_a),
            ("B", self.mouth_b),
            ("E", self.mouth_e),
            ("C", self.mouth_c),
            ("D", self.mouth_d),
        ]
    }
}

/// Feature points and reference points.
#[derive(Clone, Debug, PartialEq)]
pub struct FeaturePoints {
    /// Reference points for normalisation.
    pub reference: ReferencePoints,
    /// Feature points, left forehead, right forehead, then mouth.
    pub points: Vec<FeaturePoint>,
}

/// What the selection saw.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionReport {
    /// Per action (muscle name or `jaw`) the largest 2D displacement of any vertex (px).
    pub peak_displacement_px: Vec<(String, f32)>,
    /// The largest pattern correlation between two chosen points of one region.
    pub largest_correlation: f32,
}

/// A feature point file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: {entry}: {problem}")]
pub struct FeaturePointsError {
    /// File or source name.
    pub source_name: String,
    /// The point or section at fault.
    pub entry: String,
    /// What is wrong.
    pub problem: String,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    reference: ReferencePoints,
    point: Vec<PointFile>,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PointFile {
    name: String,
    vertex: u32,
    region: String,
    chosen_for: String,
}

/// An action of the selection: a muscle alone, or the jaw.
struct Action {
    name: String,
    region: Region,
    side: Side,
    mirror: Option<usize>,
}

impl FeaturePoints {
    /// Points of `region`, in order.
    pub fn region(&self, region: Region) -> impl Iterator<Item = &FeaturePoint> {
        self.points.iter().filter(move |p| p.region == region)
    }

    /// Selects the feature points of `face` as `camera` sees it (see the module docs).
    pub fn select(face: &Face, solver: &mut Solver, camera: &Camera) -> Result<(Self, SelectionReport), SolveError> {
        let layout = &face.layout;
        let tissue = &face.tissue;
        let n = tissue.surface_count();
        let rest: Vec<Vec3> = tissue.surface.positions_cm.iter().map(|&p| Vec3::from(p)).collect();
        let mirror = &layout.mirror_vertex;

        let mut actions: Vec<Action> = layout
            .muscles
            .iter()
            .enumerate()
            .map(|(i, m)| Action {
                name: m.name.clone(),
                region: m.region,
                side: m.side,
                mirror: (layout.mirror_muscle(i) != i).then(|| layout.mirror_muscle(i)),
            })
            .collect();
        actions.push(Action { name: "jaw".into(), region: Region::Mouth, side: Side::Centre, mirror: None });
        let mut vectors: Vec<MuscleVector> = (0..layout.len()).map(|i| MuscleVector::single(layout, i, 1.0)).collect();
        vectors.push(MuscleVector { jaw: 1.0, ..MuscleVector::neutral(layout) });
        let states = face.settle_from_rest(solver, &vectors)?;

        let project = |p: Vec3| camera.project(p.to_array()).map(Vec2::from);
        let rest_px: Vec<Option<Vec2>> = rest.iter().map(|&p| project(p)).collect();
        // displacement[a][v] in px (zero where the vertex is not visible).
        let displacement: Vec<Vec<Vec2>> = states
            .iter()
            .map(|s| {
                s.surface_cm(tissue)
                    .iter()
                    .zip(&rest_px)
                    .map(|(&p, r)| match (r, project(Vec3::from(p))) {
                        (Some(r), Some(q)) => q - *r,
                        _ => Vec2::ZERO,
                    })
                    .collect()
            })
            .collect();

        let reference = reference_points(face);
        let eye_y = 0.5 * (rest[reference.forehead_a as usize].y + rest[reference.forehead_b as usize].y);
        let split_y = eye_y - FOREHEAD_BELOW_EYE_CM;
        let area_of = |v: usize| -> Option<Region> {
            let p = rest[v];
            if p.y < split_y {
                Some(Region::Mouth)
            } else if p.x > 1e-3 {
                Some(Region::LeftForehead)
            } else if p.x < -1e-3 {
                Some(Region::RightForehead)
            } else {
                None
            }
        };
        let midline = |v: usize| rest[v].x.abs() <= 1e-3;

        let mut points: Vec<FeaturePoint> = Vec::new();
        let mut report_correlation = 0.0f32;
        for region in [Region::LeftForehead, Region::Mouth] {
            let region_actions: Vec<usize> = (0..actions.len()).filter(|&a| actions[a].region == region).collect();
            let pattern =
                |v: usize| -> Vec<f32> { region_actions.iter().flat_map(|&a| displacement[a][v].to_array()).collect() };
            let correlation = |u: usize, v: usize| cosine(&pattern(u), &pattern(v));
            let mut chosen: Vec<(usize, String)> = Vec::new();
            let allowed = |v: usize, chosen: &[(usize, String)]| {
                chosen.iter().all(|&(c, _)| {
                    c != v
                        && rest[c].truncate().distance(rest[v].truncate()) >= MIN_SPACING_CM
                        && correlation(c, v) <= MAX_CORRELATION
                })
            };
            let in_region =
                |v: usize| area_of(v) == Some(region) || (region == Region::Mouth && area_of(v) == Some(Region::Mouth));
            for &a in &region_actions {
                let action = &actions[a];
                if action.side == Side::Right && action.mirror.is_some() {
                    continue; // placed with its left twin
                }
                let mut candidates: Vec<usize> = (0..n)
                    .filter(|&v| in_region(v) && (action.side != Side::Centre || midline(v)))
                    .filter(|&v| action.side != Side::Left || rest[v].x > 1e-3)
                    .collect();
                candidates.sort_by(|&u, &v| {
                    displacement[a][v].length().total_cmp(&displacement[a][u].length()).then(u.cmp(&v))
                });
                let pick = candidates.into_iter().find(|&v| {
                    let pair_ok = action.mirror.is_none() || region != Region::Mouth || {
                        let m = mirror[v] as usize;
                        let mut with = chosen.clone();
                        with.push((v, String::new()));
                        allowed(m, &with)
                    };
                    allowed(v, &chosen) && pair_ok
                });
                if let Some(v) = pick {
                    chosen.push((v, action.name.clone()));
                    if region == Region::Mouth
                        && let Some(m) = action.mirror
                    {
                        chosen.push((mirror[v] as usize, actions[m].name.clone()));
                    }
                }
            }
            let target = if region == Region::Mouth { MOUTH_POINTS } else { FOREHEAD_POINTS_PER_SIDE };
            // Top up with the vertex that moves most over all the region's actions.
            let mut order: Vec<usize> = (0..n).filter(|&v| in_region(v)).collect();
            let total = |v: usize| region_actions.iter().map(|&a| displacement[a][v].length_squared()).sum::<f32>();
            order.sort_by(|&u, &v| total(v).total_cmp(&total(u)).then(u.cmp(&v)));
            while chosen.len() < target {
                let room = target - chosen.len();
                let pick = order.iter().copied().find(|&v| {
                    if !allowed(v, &chosen) {
                        return false;
                    }
                    if region != Region::Mouth || midline(v) {
                        return true;
                    }
                    let mut with = chosen.clone();
                    with.push((v, String::new()));
                    room >= 2 && allowed(mirror[v] as usize, &with)
                });
                let Some(v) = pick else { break };
                chosen.push((v, "appended".into()));
                if region == Region::Mouth && !midline(v) {
                    chosen.push((mirror[v] as usize, "appended".into()));
                }
            }
            while chosen.len() > target {
                // Drop the midline point (mouth) or point most correlated with another.
                let worst = (0..chosen.len())
                    .filter(|&i| region != Region::Mouth || midline(chosen[i].0) || chosen.len() - target >= 2)
                    .max_by(|&i, &j| {
                        let score = |i: usize| {
                            (0..chosen.len())
                                .filter(|&k| k != i)
                                .map(|k| correlation(chosen[i].0, chosen[k].0))
                                .fold(f32::MIN, f32::max)
                        };
                        score(i).total_cmp(&score(j)).then(j.cmp(&i))
                    });
                let Some(i) = worst else { break };
                let v = chosen.remove(i).0;
                if region == Region::Mouth && !midline(v) {
                    chosen.retain(|&(c, _)| c != mirror[v] as usize);
                }
            }
            for i in 0..chosen.len() {
                for k in 0..i {
                    report_correlation = report_correlation.max(correlation(chosen[i].0, chosen[k].0));
                }
            }
            // The mouth's points are its own; a forehead's are chosen on the left and
            // mirrored to the right.
            let (prefix, mirrored) = match region {
                Region::Mouth => ("M", Vec::new()),
                _ => {
                    let right = chosen.iter().enumerate().map(|(k, (v, why))| FeaturePoint {
                        name: format!("RF{}", k + 1),
                        vertex: mirror[*v],
                        region: Region::RightForehead,
                        chosen_for: why.strip_suffix("_left").map_or(why.clone(), |b| format!("{b}_right")),
                    });
                    ("LF", right.collect())
                }
            };
            for (k, (v, why)) in chosen.into_iter().enumerate() {
                points.push(FeaturePoint {
                    name: format!("{prefix}{}", k + 1),
                    vertex: v as u32,
                    region,
                    chosen_for: why,
                });
            }
            points.extend(mirrored);
        }
        let peak_displacement_px = actions
            .iter()
            .zip(&displacement)
            .map(|(a, d)| (a.name.clone(), d.iter().map(|x| x.length()).fold(0.0, f32::max)))
            .collect();
        Ok((
            Self { reference, points },
            SelectionReport { peak_displacement_px, largest_correlation: report_correlation },
        ))
    }

    /// Parses and validates a feature point file for a mesh of `vertex_count` vertices.
    pub fn from_toml_str(source_name: &str, text: &str, vertex_count: usize) -> Result<Self, FeaturePointsError> {
        let error = |entry: &str, problem: String| FeaturePointsError {
            source_name: source_name.to_string(),
            entry: entry.to_string(),
            problem,
        };
        let file: File = toml::from_str(text).map_err(|e| error("file", format!("cannot parse: {}", e.message())))?;
        let reference = file.reference;
        for (_, v) in reference.labelled() {
            if v as usize >= vertex_count {
                return Err(error("reference", format!("vertex {v} is not in the mesh ({vertex_count} vertices)")));
            }
        }
        let mut points = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for p in file.point {
            if p.vertex as usize >= vertex_count {
                return Err(error(
                    &p.name,
                    format!("vertex {} is not in the mesh ({vertex_count} vertices)", p.vertex),
                ));
            }
            if !seen.insert(p.vertex) {
                return Err(error(&p.name, format!("vertex {} is used by another point", p.vertex)));
            }
            let region =
                Region::from_name(&p.region).ok_or_else(|| error(&p.name, format!("unknown region {:?}", p.region)))?;
            points.push(FeaturePoint { name: p.name, vertex: p.vertex, region, chosen_for: p.chosen_for });
        }
        Ok(Self { reference, points })
    }

    /// The feature point file text, with `header` as leading comment lines.
    pub fn to_toml_string(&self, header: &str) -> String {
        let file = File {
            reference: self.reference,
            point: self
                .points
                .iter()
                .map(|p| PointFile {
                    name: p.name.clone(),
                    vertex: p.vertex,
                    region: p.region.name().into(),
                    chosen_for: p.chosen_for.clone(),
                })
                .collect(),
        };
        let body = toml::to_string(&file).expect("plain data serialises");
        let comments: String = header.lines().map(|l| format!("# {l}\n").replace("# \n", "#\n")).collect();
        format!("{comments}\n{body}")
    }
}

/// The reference points of §3-5 found on the mesh: eye corners from the eye openings, lip
/// corners from the mouth opening, E on the midline, C and D on the outer edge at mouth height.
pub fn reference_points(face: &Face) -> ReferencePoints {
    let tissue = &face.tissue;
    let rest: Vec<Vec3> = tissue.surface.positions_cm.iter().map(|&p| Vec3::from(p)).collect();
    let topology = crate::topology::Topology::new(&tissue.surface);
    let mouth_loop = topology.loop_containing(face.layout.lips.upper[0]).map(|l| l.to_vec()).unwrap_or_default();
    let outer = topology.boundary_loops.iter().max_by_key(|l| l.len()).cloned().unwrap_or_default();
    let eyes: Vec<&Vec<u32>> = topology.boundary_loops.iter().filter(|l| **l != outer && **l != mouth_loop).collect();
    let inner_corner = |left: bool| -> u32 {
        eyes.iter()
            .filter(|l| (l.iter().map(|&v| rest[v as usize].x).sum::<f32>() > 0.0) == left)
            .flat_map(|l| l.iter().copied())
            .min_by(|&a, &b| rest[a as usize].x.abs().total_cmp(&rest[b as usize].x.abs()).then(a.cmp(&b)))
            .unwrap_or(0)
    };
    let midline = |v: &u32| rest[*v as usize].x.abs() <= 1e-3;
    let forehead_e = outer
        .iter()
        .copied()
        .filter(midline)
        .max_by(|&a, &b| rest[a as usize].y.total_cmp(&rest[b as usize].y))
        .unwrap_or(0);
    let [mouth_b, mouth_a] = face.layout.mouth_corners;
    let mouth_e = (0..rest.len() as u32)
        .filter(midline)
        .max_by(|&a, &b| rest[a as usize].z.total_cmp(&rest[b as usize].z))
        .unwrap_or(0);
    let mouth_y = 0.5 * (rest[mouth_a as usize].y + rest[mouth_b as usize].y);
    let edge = |left: bool| -> u32 {
        outer
            .iter()
            .copied()
            .filter(|&v| (rest[v as usize].x > 0.0) == left && rest[v as usize].x.abs() > 1e-3)
            .min_by(|&a, &b| {
                (rest[a as usize].y - mouth_y).abs().total_cmp(&(rest[b as usize].y - mouth_y).abs()).then(a.cmp(&b))
            })
            .unwrap_or(0)
    };
    ReferencePoints {
        forehead_a: inner_corner(true),
        forehead_b: inner_corner(false),
        forehead_e,
        mouth_a,
        mouth_b,
        mouth_e,
        mouth_c: edge(true),
        mouth_d: edge(false),
    }
}

fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    if na * nb <= 1e-12 { 0.0 } else { dot / (na * nb) }
}
