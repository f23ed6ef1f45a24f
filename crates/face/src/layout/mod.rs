//! The muscle layout: which muscles there are, where they attach and insert, and the force
//! each applies at full contraction; parsed and validated from a layout file
//! (`assets/muscles.toml`).
//!
//! Three kinds of muscle, all reduced at load time to a fixed force field over fascia nodes
//! (rest geometry) that a contraction in [0, 1] scales:
//! * **linear** (Waters 1987): from a bone attachment `A` on the skull to an insertion vertex
//!   `I`. The zone of influence is the skin within `zone_radius_cm` of `I` along the surface
//!   (so it never crosses the mouth or an eye) and within `zone_half_angle_deg` of the axis
//!   `A → I` seen from `A`. A fascia node at surface distance `d` and angle `φ` gets the weight
//!   `cos(π/2 · d/R) · cos(π/2 · φ/Ω)` and a force toward `A`; the weights are normalised so
//!   the forces sum in magnitude to `force_n`.
//! * **sphincter** (orbicularis oris): an ellipse in the front view around a centre; inside it
//!   weight 1, falling off as `cos` over `falloff` (a fraction of the elliptic radius). The
//!   direction mixes `toward_centre` (in the front plane, narrowing), `toward_closure`
//!   (upper lip down, lower lip up: pressing the lips together) and `forward` (along the skin
//!   normal: pursing or, negative, rolling in).
//! * **ring** (orbicularis oculi): linear muscles between consecutive ring vertices on the
//!   fascia; each ring vertex is pulled toward both its neighbours, the force spread over the
//!   skin within `zone_radius_cm` of it.
//!
//! Bilateral entries (`sides = "both"`) are written for the subject's left (x > 0) and
//! mirrored to the right by vertex correspondence, so pairs are symmetric by construction.

use crate::jaw::{Jaw, JawSpec};
use crate::topology::{LipChains, Topology, mirror_map};
use glam::Vec3;
use serde::Deserialize;
use tissue::Tissue;

/// Which estimation network a muscle (and its feature points) belongs to (paper §3-2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    /// Forehead and eye, subject's left (x > 0).
    LeftForehead,
    /// Forehead and eye, subject's right (x < 0).
    RightForehead,
    /// Mouth, cheeks, nose and chin; also the jaw.
    Mouth,
}

impl Region {
    /// All regions in file order.
    pub const ALL: [Region; 3] = [Region::LeftForehead, Region::RightForehead, Region::Mouth];

    /// The name used in data files.
    pub fn name(self) -> &'static str {
        match self {
            Region::LeftForehead => "left_forehead",
            Region::RightForehead => "right_forehead",
            Region::Mouth => "mouth",
        }
    }

    /// Parses [`Region::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// Which side of the face a muscle is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Subject's left, x > 0.
    Left,
    /// Subject's right, x < 0.
    Right,
    /// On the midline (or spanning it).
    Centre,
}

/// The geometry of one muscle, kept for charts and checks.
#[derive(Clone, Debug, PartialEq)]
pub enum MuscleKind {
    /// A Waters linear muscle.
    Linear {
        /// Bone attachment (cm).
        origin_cm: [f32; 3],
        /// Insertion vertex.
        insertion_vertex: u32,
    },
    /// A sphincter around a centre.
    Sphincter {
        /// Centre of the ellipse (cm).
        centre_cm: [f32; 3],
    },
    /// A ring of linear muscles between fascia nodes.
    Ring {
        /// The ring's vertices, in order.
        vertices: Vec<u32>,
    },
}

/// One muscle of the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Muscle {
    /// Unique name, e.g. `zygomaticus_major_left`.
    pub name: String,
    /// The network that estimates it.
    pub region: Region,
    /// Its side.
    pub side: Side,
    /// Its geometry.
    pub kind: MuscleKind,
    /// Force at full contraction per fascia node it acts on: (node, force in N).
    pub full_force_n: Vec<(u32, [f32; 3])>,
    /// Surface vertices in its zone of influence (weight > 0).
    pub zone_vertices: Vec<u32>,
}

/// The loaded layout: muscles, the jaw and the mesh facts they were built from.
#[derive(Clone, Debug)]
pub struct MuscleLayout {
    /// Muscles in file order (a bilateral entry gives its left then its right muscle).
    pub muscles: Vec<Muscle>,
    /// The jaw.
    pub jaw: Jaw,
    /// The mouth opening's lip chains.
    pub lips: LipChains,
    /// The lip corners (outer contour): subject's right, then left.
    pub mouth_corners: [u32; 2],
    /// Mirror vertex of each surface vertex.
    pub mirror_vertex: Vec<u32>,
    /// Largest distance between a vertex's mirror image and its mirror vertex (cm).
    pub mesh_asymmetry_cm: f32,
}

/// What is wrong with a layout entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutProblem {
    /// Not valid TOML or not the layout's schema.
    #[error("cannot parse: {0}")]
    Parse(String),
    /// A vertex index past the mesh.
    #[error("{field}: vertex {vertex} is not in the mesh ({vertex_count} vertices)")]
    UnknownVertex {
        /// The field.
        field: &'static str,
        /// The index given.
        vertex: u32,
        /// Vertices in the mesh.
        vertex_count: usize,
    },
    /// An attachment that is not on or inside the skull.
    #[error(
        "the attachment {point_cm:?} lies {distance_cm:.2} cm outside the skull surface (in front of skull node {skull_vertex})"
    )]
    OutsideSkull {
        /// The attachment (cm).
        point_cm: [f32; 3],
        /// How far outside (cm).
        distance_cm: f32,
        /// The nearest skull node's surface vertex.
        skull_vertex: u32,
    },
    /// Two muscles of the same name.
    #[error("the name is used twice")]
    Duplicate,
    /// A number outside its range.
    #[error("{field} = {value} is out of range: {rule}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The value.
        value: f32,
        /// The rule.
        rule: &'static str,
    },
    /// Something else that makes the entry unusable.
    #[error("{0}")]
    Invalid(String),
}

/// A layout that cannot be used: names the source, the entry and the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: {entry}: {problem}")]
pub struct LayoutError {
    /// File or source name.
    pub source_name: String,
    /// The muscle (or section) at fault.
    pub entry: String,
    /// What is wrong.
    pub problem: LayoutProblem,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LayoutFile {
    #[allow(dead_code)] // read by `cut_openings` before the tissue is built
    openings: toml::Table,
    mouth: MouthSpec,
    jaw: JawSpec,
    #[serde(default)]
    linear: Vec<LinearSpec>,
    #[serde(default)]
    sphincter: Vec<SphincterSpec>,
    #[serde(default)]
    ring: Vec<RingSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MouthSpec {
    upper_inner_vertex: u32,
    lower_inner_vertex: u32,
    corner_vertex: u32,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Sides {
    Both,
    Centre,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct LinearSpec {
    name: String,
    sides: Sides,
    region: String,
    origin_vertex: Option<u32>,
    origin_cm: Option<[f32; 3]>,
    #[serde(default)]
    origin_depth_cm: f32,
    insertion_vertex: u32,
    zone_radius_cm: f32,
    zone_half_angle_deg: f32,
    force_n: f32,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct SphincterSpec {
    name: String,
    region: String,
    centre_vertices: Vec<u32>,
    semi_axes_cm: [f32; 2],
    falloff: f32,
    #[serde(default)]
    toward_centre: f32,
    #[serde(default)]
    toward_closure: f32,
    #[serde(default)]
    forward: f32,
    force_n: f32,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct RingSpec {
    name: String,
    sides: Sides,
    region: String,
    vertices: Vec<u32>,
    zone_radius_cm: f32,
    force_n: f32,
}

/// Largest force one muscle may apply (N); well above what any face needs.
pub const MAX_MUSCLE_FORCE_N: f32 = 50.0;
/// An attachment may lie at most this far outside the skull surface (cm): rounding.
pub const SKULL_TOLERANCE_CM: f32 = 0.05;

struct Context<'a> {
    source_name: &'a str,
    tissue: &'a Tissue,
    topology: Topology,
    mirror: Vec<u32>,
    lip_side: Vec<f32>,
}

impl Context<'_> {
    fn error(&self, entry: &str, problem: LayoutProblem) -> LayoutError {
        LayoutError { source_name: self.source_name.to_string(), entry: entry.to_string(), problem }
    }

    fn vertex(&self, entry: &str, field: &'static str, vertex: u32) -> Result<u32, LayoutError> {
        let vertex_count = self.tissue.surface_count();
        if (vertex as usize) < vertex_count {
            Ok(vertex)
        } else {
            Err(self.error(entry, LayoutProblem::UnknownVertex { field, vertex, vertex_count }))
        }
    }

    fn range(
        &self,
        entry: &str,
        field: &'static str,
        value: f32,
        ok: bool,
        rule: &'static str,
    ) -> Result<(), LayoutError> {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(self.error(entry, LayoutProblem::OutOfRange { field, value, rule }))
        }
    }

    /// Every muscle kind's `force_n`: in (0, [`MAX_MUSCLE_FORCE_N`]].
    fn force(&self, entry: &str, force_n: f32) -> Result<(), LayoutError> {
        self.range(entry, "force_n", force_n, force_n > 0.0 && force_n <= MAX_MUSCLE_FORCE_N, "must be in (0, 50] N")
    }

    fn region(&self, entry: &str, region: &str, side: Side) -> Result<Region, LayoutError> {
        match (region, side) {
            ("mouth", _) => Ok(Region::Mouth),
            ("forehead", Side::Left) => Ok(Region::LeftForehead),
            ("forehead", Side::Right) => Ok(Region::RightForehead),
            ("forehead", Side::Centre) => Err(self.error(
                entry,
                LayoutProblem::Invalid(
                    "a forehead muscle must be bilateral: the forehead networks are per side".into(),
                ),
            )),
            (other, _) => {
                Err(self.error(entry, LayoutProblem::Invalid(format!("unknown region {other:?} (forehead or mouth)"))))
            }
        }
    }

    fn fascia(&self, v: u32) -> Vec3 {
        Vec3::from(self.tissue.rest_positions_cm[self.tissue.fascia(v as usize)])
    }

    fn normal(&self, v: u32) -> Vec3 {
        Vec3::from(self.tissue.normals[v as usize])
    }

    /// Signed distance of `p` outside the skull: along the normal of the nearest skull node.
    fn outside_skull_cm(&self, p: Vec3) -> (f32, u32) {
        let n = self.tissue.surface_count();
        let (v, _) = (0..n)
            .map(|v| (v as u32, Vec3::from(self.tissue.rest_positions_cm[self.tissue.skull(v)]).distance_squared(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .expect("a mesh has vertices");
        let skull = Vec3::from(self.tissue.rest_positions_cm[self.tissue.skull(v as usize)]);
        ((p - skull).dot(self.normal(v)), v)
    }

    fn zone(&self, centre: u32, radius_cm: f32) -> Vec<(u32, f32)> {
        let distance = self.topology.geodesic_from(&[centre], radius_cm);
        distance
            .iter()
            .enumerate()
            .filter(|(_, d)| d.is_finite())
            .map(|(v, &d)| (v as u32, (std::f32::consts::FRAC_PI_2 * d / radius_cm).cos().max(0.0)))
            .filter(|&(_, w)| w > 0.0)
            .collect()
    }
}

fn mirror_point(p: [f32; 3]) -> [f32; 3] {
    [-p[0], p[1], p[2]]
}

/// Sums per-node forces into a sparse, sorted list, dropping zeros.
fn collect_forces(tissue: &Tissue, per_vertex: impl IntoIterator<Item = (u32, Vec3)>) -> Vec<(u32, [f32; 3])> {
    let mut dense = vec![Vec3::ZERO; tissue.surface_count()];
    for (v, f) in per_vertex {
        dense[v as usize] += f;
    }
    dense
        .iter()
        .enumerate()
        .filter(|(_, f)| f.length_squared() > 0.0)
        .map(|(v, f)| (tissue.fascia(v) as u32, f.to_array()))
        .collect()
}

impl MuscleLayout {
    /// Parses and validates a layout for `tissue`. `source_name` (usually the file name) is
    /// quoted in every error with the muscle at fault.
    pub fn from_toml_str(source_name: &str, text: &str, tissue: &Tissue) -> Result<Self, LayoutError> {
        let file: LayoutFile = toml::from_str(text).map_err(|e| LayoutError {
            source_name: source_name.to_string(),
            entry: "file".into(),
            problem: LayoutProblem::Parse(e.message().to_string()),
        })?;
        let topology = Topology::new(&tissue.surface);
        let (mirror, mesh_asymmetry_cm) = mirror_map(&tissue.surface);
        let mut context = Context { source_name, tissue, topology, mirror, lip_side: Vec::new() };
        let upper = context.vertex("mouth", "upper_inner_vertex", file.mouth.upper_inner_vertex)?;
        let lower = context.vertex("mouth", "lower_inner_vertex", file.mouth.lower_inner_vertex)?;
        let lips = LipChains::find(&context.topology, &tissue.surface, upper, lower).ok_or_else(|| {
            context.error(
                "mouth",
                LayoutProblem::Invalid(format!("vertices {upper} and {lower} are not on the two lips of one opening")),
            )
        })?;
        // Which lip a vertex belongs to: +1 nearer the upper lip's inner edge, −1 the lower's.
        let to_upper = context.topology.geodesic_from(&lips.upper, f32::INFINITY);
        let to_lower = context.topology.geodesic_from(&lips.lower, f32::INFINITY);
        context.lip_side = to_upper.iter().zip(&to_lower).map(|(u, l)| if u <= l { 1.0 } else { -1.0 }).collect();

        let corner = context.vertex("mouth", "corner_vertex", file.mouth.corner_vertex)?;
        let mouth_corners = [context.mirror[corner as usize], corner];
        let jaw =
            Jaw::build(&file.jaw, tissue, &context.topology, &lips).map_err(|problem| context.error("jaw", problem))?;

        let mut muscles = Vec::new();
        for spec in &file.linear {
            match spec.sides {
                Sides::Centre => muscles.push(context.linear(spec, spec.name.clone(), Side::Centre, false)?),
                Sides::Both => {
                    muscles.push(context.linear(spec, format!("{}_left", spec.name), Side::Left, false)?);
                    muscles.push(context.linear(spec, format!("{}_right", spec.name), Side::Right, true)?);
                }
            }
        }
        for spec in &file.sphincter {
            muscles.push(context.sphincter(spec)?);
        }
        for spec in &file.ring {
            match spec.sides {
                Sides::Centre => muscles.push(context.ring(spec, spec.name.clone(), Side::Centre, false)?),
                Sides::Both => {
                    muscles.push(context.ring(spec, format!("{}_left", spec.name), Side::Left, false)?);
                    muscles.push(context.ring(spec, format!("{}_right", spec.name), Side::Right, true)?);
                }
            }
        }
        let mut names = std::collections::HashSet::new();
        for m in &muscles {
            if m.name.is_empty() {
                return Err(context.error("(unnamed muscle)", LayoutProblem::Invalid("a muscle needs a name".into())));
            }
            if m.name == "jaw" || !names.insert(m.name.as_str()) {
                return Err(context.error(&m.name, LayoutProblem::Duplicate));
            }
        }
        let Context { mirror, .. } = context;
        Ok(Self { muscles, jaw, lips, mouth_corners, mirror_vertex: mirror, mesh_asymmetry_cm })
    }

    /// Number of muscles.
    pub fn len(&self) -> usize {
        self.muscles.len()
    }

    /// Whether there are no muscles.
    pub fn is_empty(&self) -> bool {
        self.muscles.is_empty()
    }

    /// Index of the muscle called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.muscles.iter().position(|m| m.name == name)
    }

    /// The muscle on the other side: `x_left` ↔ `x_right`; a central muscle is its own mirror.
    pub fn mirror_muscle(&self, index: usize) -> usize {
        let name = &self.muscles[index].name;
        let other = if let Some(base) = name.strip_suffix("_left") {
            format!("{base}_right")
        } else if let Some(base) = name.strip_suffix("_right") {
            format!("{base}_left")
        } else {
            return index;
        };
        self.index_of(&other).unwrap_or(index)
    }

    /// Indices of the muscles of `region`, in layout order.
    pub fn region_muscles(&self, region: Region) -> Vec<usize> {
        (0..self.muscles.len()).filter(|&i| self.muscles[i].region == region).collect()
    }
}

impl Context<'_> {
    fn linear(&self, spec: &LinearSpec, name: String, side: Side, mirrored: bool) -> Result<Muscle, LayoutError> {
        let e = name.as_str();
        let insertion = self.vertex(e, "insertion_vertex", spec.insertion_vertex)?;
        self.range(
            e,
            "zone_radius_cm",
            spec.zone_radius_cm,
            spec.zone_radius_cm > 0.0 && spec.zone_radius_cm <= 6.0,
            "must be in (0, 6] cm",
        )?;
        self.range(
            e,
            "zone_half_angle_deg",
            spec.zone_half_angle_deg,
            spec.zone_half_angle_deg > 0.0 && spec.zone_half_angle_deg <= 90.0,
            "must be in (0, 90] degrees",
        )?;
        self.force(e, spec.force_n)?;
        self.range(
            e,
            "origin_depth_cm",
            spec.origin_depth_cm,
            (0.0..=5.0).contains(&spec.origin_depth_cm),
            "must be in [0, 5] cm",
        )?;
        let origin_authored = match (spec.origin_vertex, spec.origin_cm) {
            (Some(v), None) => {
                let v = self.vertex(e, "origin_vertex", v)?;
                let skull = Vec3::from(self.tissue.rest_positions_cm[self.tissue.skull(v as usize)]);
                skull - spec.origin_depth_cm * self.normal(v)
            }
            (None, Some(p)) => {
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(self.error(e, LayoutProblem::Invalid(format!("origin_cm {p:?} is not finite"))));
                }
                Vec3::from(p) - spec.origin_depth_cm * Vec3::Z
            }
            _ => {
                return Err(
                    self.error(e, LayoutProblem::Invalid("give exactly one of origin_vertex and origin_cm".into()))
                );
            }
        };
        if spec.sides == Sides::Both && self.tissue.surface.positions_cm[insertion as usize][0] <= 0.0 {
            return Err(self.error(
                e,
                LayoutProblem::Invalid(
                    "a bilateral muscle is written for the subject's left (insertion at x > 0)".into(),
                ),
            ));
        }
        let (origin, insertion) = if mirrored {
            // Mirror the vertex-based origin by correspondence so pairs match exactly.
            let origin = match spec.origin_vertex {
                Some(v) => {
                    let m = self.mirror[v as usize];
                    Vec3::from(self.tissue.rest_positions_cm[self.tissue.skull(m as usize)])
                        - spec.origin_depth_cm * self.normal(m)
                }
                None => Vec3::from(mirror_point(origin_authored.to_array())),
            };
            (origin, self.mirror[insertion as usize])
        } else {
            (origin_authored, insertion)
        };
        let (outside_cm, skull_vertex) = self.outside_skull_cm(origin);
        if outside_cm > SKULL_TOLERANCE_CM {
            return Err(self.error(
                e,
                LayoutProblem::OutsideSkull { point_cm: origin.to_array(), distance_cm: outside_cm, skull_vertex },
            ));
        }
        let axis = (self.fascia(insertion) - origin).normalize_or_zero();
        let half_angle = spec.zone_half_angle_deg.to_radians();
        let weighted: Vec<(u32, f32, Vec3)> = self
            .zone(insertion, spec.zone_radius_cm)
            .into_iter()
            .filter_map(|(v, radial)| {
                let to_node = self.fascia(v) - origin;
                let angle = axis.angle_between(to_node.normalize_or_zero());
                let angular =
                    if angle < half_angle { (std::f32::consts::FRAC_PI_2 * angle / half_angle).cos() } else { 0.0 };
                let w = radial * angular;
                {
                    // The skull carries a pull into it: only the part along or out of the
                    // skin moves the fascia (a deep origin would otherwise press the fascia
                    // onto the skull plane, where the constraint takes the force anyway).
                    let toward = (-to_node).normalize_or_zero();
                    let normal = self.normal(v);
                    let direction = toward - toward.dot(normal).min(0.0) * normal;
                    (w > 1e-4).then_some((v, w, direction))
                }
            })
            .collect();
        let total: f32 = weighted.iter().map(|(_, w, _)| w).sum();
        if total <= 0.0 {
            return Err(self.error(e, LayoutProblem::Invalid("the zone of influence holds no fascia node".into())));
        }
        let zone_vertices = weighted.iter().map(|(v, _, _)| *v).collect();
        let full_force_n =
            collect_forces(self.tissue, weighted.iter().map(|&(v, w, d)| (v, spec.force_n * w / total * d)));
        let region = self.region(e, &spec.region, side)?;
        Ok(Muscle {
            name,
            region,
            side,
            kind: MuscleKind::Linear { origin_cm: origin.to_array(), insertion_vertex: insertion },
            full_force_n,
            zone_vertices,
        })
    }

    fn sphincter(&self, spec: &SphincterSpec) -> Result<Muscle, LayoutError> {
        let e = spec.name.as_str();
        if spec.centre_vertices.is_empty() {
            return Err(self.error(e, LayoutProblem::Invalid("centre_vertices is empty".into())));
        }
        for &v in &spec.centre_vertices {
            self.vertex(e, "centre_vertices", v)?;
        }
        for (field, value) in [("semi_axes_cm", spec.semi_axes_cm[0]), ("semi_axes_cm", spec.semi_axes_cm[1])] {
            self.range(e, field, value, value > 0.0 && value <= 10.0, "must be in (0, 10] cm")?;
        }
        self.range(e, "falloff", spec.falloff, spec.falloff > 0.0 && spec.falloff <= 2.0, "must be in (0, 2]")?;
        for (field, value) in
            [("toward_centre", spec.toward_centre), ("toward_closure", spec.toward_closure), ("forward", spec.forward)]
        {
            self.range(e, field, value, (-2.0..=2.0).contains(&value), "must be in [-2, 2]")?;
        }
        self.force(e, spec.force_n)?;
        let centre =
            spec.centre_vertices.iter().map(|&v| self.fascia(v)).sum::<Vec3>() / spec.centre_vertices.len() as f32;
        let [a, b] = spec.semi_axes_cm;
        let weighted: Vec<(u32, f32, Vec3)> = (0..self.tissue.surface_count() as u32)
            .filter_map(|v| {
                let p = self.fascia(v);
                let d = p - centre;
                // Only the front of the face: not the cheeks' far side.
                if self.normal(v).z <= 0.2 {
                    return None;
                }
                let r = ((d.x / a).powi(2) + (d.y / b).powi(2)).sqrt();
                let w = if r <= 1.0 {
                    1.0
                } else if r < 1.0 + spec.falloff {
                    (std::f32::consts::FRAC_PI_2 * (r - 1.0) / spec.falloff).cos()
                } else {
                    0.0
                };
                if w <= 1e-4 {
                    return None;
                }
                let inward = Vec3::new(-d.x, -d.y, 0.0).normalize_or_zero();
                let closure = Vec3::new(0.0, -self.lip_side[v as usize], 0.0);
                let direction =
                    spec.toward_centre * inward + spec.toward_closure * closure + spec.forward * self.normal(v);
                Some((v, w, direction))
            })
            .collect();
        let total: f32 = weighted.iter().map(|(_, w, _)| w).sum();
        if total <= 0.0 {
            return Err(self.error(e, LayoutProblem::Invalid("the ellipse holds no fascia node".into())));
        }
        let zone_vertices = weighted.iter().map(|(v, _, _)| *v).collect();
        let full_force_n =
            collect_forces(self.tissue, weighted.iter().map(|&(v, w, d)| (v, spec.force_n * w / total * d)));
        Ok(Muscle {
            name: spec.name.clone(),
            region: self.region(e, &spec.region, Side::Centre)?,
            side: Side::Centre,
            kind: MuscleKind::Sphincter { centre_cm: centre.to_array() },
            full_force_n,
            zone_vertices,
        })
    }

    fn ring(&self, spec: &RingSpec, name: String, side: Side, mirrored: bool) -> Result<Muscle, LayoutError> {
        let e = name.as_str();
        if spec.vertices.len() < 3 {
            return Err(self.error(
                e,
                LayoutProblem::Invalid(format!("a ring needs at least 3 vertices, got {}", spec.vertices.len())),
            ));
        }
        let mut vertices = Vec::with_capacity(spec.vertices.len());
        for &v in &spec.vertices {
            let v = self.vertex(e, "vertices", v)?;
            vertices.push(if mirrored { self.mirror[v as usize] } else { v });
        }
        self.range(
            e,
            "zone_radius_cm",
            spec.zone_radius_cm,
            spec.zone_radius_cm > 0.0 && spec.zone_radius_cm <= 3.0,
            "must be in (0, 3] cm",
        )?;
        self.force(e, spec.force_n)?;
        let k = vertices.len();
        let per_segment_n = spec.force_n / k as f32;
        let mut forces = Vec::new();
        let mut zone_vertices = Vec::new();
        for i in 0..k {
            let here = self.fascia(vertices[i]);
            let pull = (self.fascia(vertices[(i + 1) % k]) - here).normalize_or_zero()
                + (self.fascia(vertices[(i + k - 1) % k]) - here).normalize_or_zero();
            let zone = self.zone(vertices[i], spec.zone_radius_cm);
            let total: f32 = zone.iter().map(|(_, w)| w).sum();
            for (v, w) in zone {
                forces.push((v, per_segment_n * w / total * pull));
                zone_vertices.push(v);
            }
        }
        zone_vertices.sort_unstable();
        zone_vertices.dedup();
        Ok(Muscle {
            name: name.clone(),
            region: self.region(e, &spec.region, side)?,
            side,
            kind: MuscleKind::Ring { vertices },
            full_force_n: collect_forces(self.tissue, forces),
            zone_vertices,
        })
    }
}
