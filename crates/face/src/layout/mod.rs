//! The muscle layout: which muscles there are, where they attach and insert, and the force
//! each applies at full contraction; built and validated from a [`LayoutSpec`] (the layout
//! file, `assets/muscles.toml`).
//!
//! Three kinds of muscle, all reduced at load time to a fixed force field over fascia nodes
//! (rest geometry) that a contraction in [0, 1] scales:
//! * **linear** (Waters 1987; `linear.rs`): from a bone attachment `A` on the skull to an
//!   insertion vertex `I`. The zone of influence is the skin within `zone_radius_cm` of `I`
//!   along the surface (so it never crosses the mouth or an eye) and within
//!   `zone_half_angle_deg` of the axis `A → I` seen from `A`. A fascia node at surface
//!   distance `d` and angle `φ` gets the weight `cos(π/2 · d/R) · cos(π/2 · φ/Ω)` and a force
//!   toward `A`; the weights are normalised so the forces sum in magnitude to `force_n`.
//! * **sphincter** (orbicularis oris and its parts; `sphincter.rs`): an ellipse in the front
//!   view around a centre; inside it weight 1, falling off as `cos` over `falloff` (a
//!   fraction of the elliptic radius). The direction mixes `toward_centre` (in the front
//!   plane, narrowing), `toward_closure` (upper lip down, lower lip up: pressing the lips
//!   together) and `forward` (along the skin normal: pursing or, negative, rolling in).
//! * **ring** (orbicularis oculi; `ring.rs`): linear muscles between consecutive ring
//!   vertices on the fascia; each ring vertex is pulled toward both its neighbours, the force
//!   spread over the skin within `zone_radius_cm` of it.
//!
//! What they share (the tissue, its topology and mirror map, the range checks, the sum of a
//! weighted force field) is in `context.rs`; the file's schema is [`crate::spec`].
//!
//! Bilateral entries (`sides = "both"`) are written for the subject's left (x > 0) and
//! mirrored to the right by vertex correspondence, so pairs are symmetric by construction.

mod context;
mod linear;
mod ring;
mod sphincter;

use crate::jaw::Jaw;
use crate::spec::{LayoutError, LayoutProblem, LayoutSpec, Sides};
use crate::topology::{LipChains, Topology, mirror_map};
use context::Context;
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
#[derive(Clone, Debug, PartialEq)]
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

/// Largest force one muscle may apply (N); well above what any face needs.
pub const MAX_MUSCLE_FORCE_N: f32 = 50.0;

/// The name of a muscle's twin on the other side (`x_left` ↔ `x_right`); `None` for a name
/// without a side.
pub fn mirror_name(name: &str) -> Option<String> {
    if let Some(base) = name.strip_suffix("_left") {
        Some(format!("{base}_right"))
    } else {
        name.strip_suffix("_right").map(|base| format!("{base}_left"))
    }
}
/// An attachment may lie at most this far outside the skull surface (cm): rounding.
pub const SKULL_TOLERANCE_CM: f32 = 0.05;

/// The muscles of one entry: a central entry's one muscle, or a bilateral entry's left muscle
/// and then its mirror image, named `_left` and `_right`. `build` gets the name, the side and
/// whether to mirror.
fn sided(
    sides: Sides,
    name: &str,
    mut build: impl FnMut(String, Side, bool) -> Result<Muscle, LayoutError>,
) -> Result<Vec<Muscle>, LayoutError> {
    Ok(match sides {
        Sides::Centre => vec![build(name.to_string(), Side::Centre, false)?],
        Sides::Both => {
            vec![build(format!("{name}_left"), Side::Left, false)?, build(format!("{name}_right"), Side::Right, true)?]
        }
    })
}

impl MuscleLayout {
    /// Parses and validates a layout file for `tissue`: [`LayoutSpec::from_toml_str`], then
    /// [`MuscleLayout::from_spec`].
    pub fn from_toml_str(source_name: &str, text: &str, tissue: &Tissue) -> Result<Self, LayoutError> {
        Self::from_spec(source_name, &LayoutSpec::from_toml_str(source_name, text)?, tissue)
    }

    /// Validates `spec` against `tissue` and builds its muscles and jaw. `source_name`
    /// (usually the file name) is quoted in every error with the muscle at fault.
    pub fn from_spec(source_name: &str, spec: &LayoutSpec, tissue: &Tissue) -> Result<Self, LayoutError> {
        let topology = Topology::new(&tissue.surface);
        let (mirror, mesh_asymmetry_cm) = mirror_map(&tissue.surface);
        let mut context = Context { source_name, tissue, topology, mirror, lip_side: Vec::new() };
        let upper = context.vertex("mouth", "upper_inner_vertex", spec.mouth.upper_inner_vertex)?;
        let lower = context.vertex("mouth", "lower_inner_vertex", spec.mouth.lower_inner_vertex)?;
        let lips = LipChains::find(&context.topology, &tissue.surface, upper, lower).ok_or_else(|| {
            context.error(
                "mouth",
                LayoutProblem::Invalid(format!("vertices {upper} and {lower} are not on the two lips of one opening")),
            )
        })?;
        context.lip_side = sphincter::lip_side(&context.topology, &lips);

        let corner = context.vertex("mouth", "corner_vertex", spec.mouth.corner_vertex)?;
        let mouth_corners = [context.mirror[corner as usize], corner];
        let jaw =
            Jaw::build(&spec.jaw, tissue, &context.topology, &lips).map_err(|problem| context.error("jaw", problem))?;

        let mut muscles = Vec::new();
        for entry in &spec.linear {
            muscles.extend(sided(entry.sides, &entry.name, |name, side, mirrored| {
                context.linear(entry, name, side, mirrored)
            })?);
        }
        for entry in &spec.sphincter {
            muscles.push(context.sphincter(entry)?);
        }
        for entry in &spec.ring {
            muscles.extend(sided(entry.sides, &entry.name, |name, side, mirrored| {
                context.ring(entry, name, side, mirrored)
            })?);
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
        mirror_name(&self.muscles[index].name).and_then(|other| self.index_of(&other)).unwrap_or(index)
    }

    /// Indices of the muscles of `region`, in layout order.
    pub fn region_muscles(&self, region: Region) -> Vec<usize> {
        (0..self.muscles.len()).filter(|&i| self.muscles[i].region == region).collect()
    }
}
