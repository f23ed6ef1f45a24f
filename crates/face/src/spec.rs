//! The layout file (`assets/muscles.toml`) as written: [`LayoutSpec`], its openings, mouth,
//! jaw and muscle entries, parsed once and serialisable back to TOML; and what can be wrong
//! with an entry ([`LayoutError`], [`LayoutProblem`]).
//!
//! A spec is only the file's content: its vertices and values are checked against a mesh
//! when the openings are cut ([`crate::cut_openings`]) and the layout is built
//! ([`crate::MuscleLayout::from_spec`]).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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

impl LayoutError {
    /// `problem` with `entry` of the layout named `source_name`.
    pub fn new(source_name: &str, entry: &str, problem: LayoutProblem) -> Self {
        Self { source_name: source_name.to_string(), entry: entry.to_string(), problem }
    }
}

/// The whole layout file.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LayoutSpec {
    /// Each opening's contour (`[openings]`): its name and its vertices in order around it.
    pub openings: BTreeMap<String, Vec<u32>>,
    /// The mouth opening's lips and corner.
    pub mouth: MouthSpec,
    /// The jaw.
    pub jaw: JawSpec,
    /// Linear muscles, in file order.
    #[serde(default)]
    pub linear: Vec<LinearSpec>,
    /// Sphincters, in file order.
    #[serde(default)]
    pub sphincter: Vec<SphincterSpec>,
    /// Rings, in file order.
    #[serde(default)]
    pub ring: Vec<RingSpec>,
}

/// `[mouth]`: where the mouth opening is split into the two lips.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MouthSpec {
    /// The upper lip's inner centre.
    pub upper_inner_vertex: u32,
    /// The lower lip's inner centre.
    pub lower_inner_vertex: u32,
    /// The subject's left lip corner (outer contour); the right one is its mirror vertex.
    pub corner_vertex: u32,
}

/// `[jaw]`: the jaw's axis, largest opening and the border of the skin it carries.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JawSpec {
    /// The left temporomandibular joint (cm); the axis runs through it along x.
    pub pivot_cm: [f32; 3],
    /// Rotation at opening 1 (degrees).
    pub max_angle_deg: f32,
    /// Front view (x, y in cm) of the border between the maxilla's and the mandible's skin,
    /// with increasing x.
    pub boundary_cm: Vec<[f32; 2]>,
    /// Half-width of the band across the border where the jaw weights blend (cm).
    pub band_cm: f32,
}

/// Whether an entry is one central muscle or a pair.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Sides {
    /// Written for the subject's left and mirrored to the right (`_left`, `_right`).
    Both,
    /// One muscle on the midline.
    Centre,
}

/// `[[linear]]`: a Waters linear muscle (or a pair).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinearSpec {
    /// The name (a pair's muscles get `_left` and `_right`).
    pub name: String,
    /// Central or a pair.
    pub sides: Sides,
    /// `forehead` or `mouth`.
    pub region: String,
    /// The skull node under this vertex is the origin (or give `origin_cm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_vertex: Option<u32>,
    /// The origin (cm; or give `origin_vertex`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_cm: Option<[f32; 3]>,
    /// How much deeper the origin lies (cm).
    #[serde(default)]
    pub origin_depth_cm: f32,
    /// The insertion vertex.
    pub insertion_vertex: u32,
    /// Reach of the zone of influence along the surface (cm).
    pub zone_radius_cm: f32,
    /// Half-angle of the zone of influence about the origin → insertion axis (degrees).
    pub zone_half_angle_deg: f32,
    /// Total force at full contraction (N).
    pub force_n: f32,
}

/// `[[sphincter]]`: an ellipse around a centre (the orbicularis oris and its parts).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SphincterSpec {
    /// The name.
    pub name: String,
    /// `forehead` or `mouth`.
    pub region: String,
    /// The centre is the mean of these vertices' fascia nodes.
    pub centre_vertices: Vec<u32>,
    /// The ellipse's semi-axes in the front view, x then y (cm).
    pub semi_axes_cm: [f32; 2],
    /// Fall-off outside the ellipse, a fraction of its elliptic radius.
    pub falloff: f32,
    /// Share of the pull toward the centre in the front plane (narrowing).
    #[serde(default)]
    pub toward_centre: f32,
    /// Share of the pull that presses the lips together.
    #[serde(default)]
    pub toward_closure: f32,
    /// Share of the push along the skin normal (negative: rolling in).
    #[serde(default)]
    pub forward: f32,
    /// Total force at full contraction (N).
    pub force_n: f32,
}

/// `[[ring]]`: linear muscles between consecutive ring vertices (the orbicularis oculi).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RingSpec {
    /// The name (a pair's muscles get `_left` and `_right`).
    pub name: String,
    /// Central or a pair.
    pub sides: Sides,
    /// `forehead` or `mouth`.
    pub region: String,
    /// The ring's vertices, in order.
    pub vertices: Vec<u32>,
    /// Ring vertices bound to the bone (the palpebral ligaments at the eye's corners): they
    /// carry no force, so the ring becomes arcs between them, each pulled toward its chord.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub anchored_vertices: Vec<u32>,
    /// Reach of each ring vertex's force over the skin (cm).
    pub zone_radius_cm: f32,
    /// Total force at full contraction (N).
    pub force_n: f32,
}

impl LayoutSpec {
    /// Parses a layout file. `source_name` (usually the file name) is quoted in the error.
    pub fn from_toml_str(source_name: &str, text: &str) -> Result<Self, LayoutError> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let (entry, e) = parse_failure(text, e);
            LayoutError::new(source_name, entry, LayoutProblem::Parse(e.message().to_string()))
        })
    }

    /// The spec as a layout file.
    pub fn to_toml_string(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }
}

/// The entry a parse failure names: the TOML syntax and then the `[openings]` table are
/// looked at first, so that a malformed openings table is named as such; anything else is
/// the file's.
fn parse_failure(text: &str, error: toml::de::Error) -> (&'static str, toml::de::Error) {
    let table = match toml::from_str::<toml::Table>(text) {
        Ok(table) => table,
        Err(syntax) => return ("file", syntax),
    };
    match table.get("openings").map(|o| BTreeMap::<String, Vec<u32>>::deserialize(o.clone())) {
        Some(Err(openings)) => ("openings", openings),
        _ => ("file", error),
    }
}
