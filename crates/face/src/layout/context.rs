//! What every muscle kind is built with: the tissue, its topology and mirror map, and the
//! checks and sums they share.

use super::{MAX_MUSCLE_FORCE_N, Region, Side};
use crate::spec::{LayoutError, LayoutProblem};
use crate::topology::Topology;
use glam::Vec3;
use tissue::Tissue;

/// Force per fascia node: (node, force in N), sorted by node.
pub(super) type NodeForces = Vec<(u32, [f32; 3])>;

pub(super) struct Context<'a> {
    pub(super) source_name: &'a str,
    pub(super) tissue: &'a Tissue,
    pub(super) topology: Topology,
    /// Mirror vertex of each surface vertex.
    pub(super) mirror: Vec<u32>,
    /// Which lip each surface vertex belongs to (see [`super::sphincter::lip_side`]).
    pub(super) lip_side: Vec<f32>,
}

impl Context<'_> {
    pub(super) fn error(&self, entry: &str, problem: LayoutProblem) -> LayoutError {
        LayoutError::new(self.source_name, entry, problem)
    }

    pub(super) fn vertex(&self, entry: &str, field: &'static str, vertex: u32) -> Result<u32, LayoutError> {
        let vertex_count = self.tissue.surface_count();
        if (vertex as usize) < vertex_count {
            Ok(vertex)
        } else {
            Err(self.error(entry, LayoutProblem::UnknownVertex { field, vertex, vertex_count }))
        }
    }

    pub(super) fn range(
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
    pub(super) fn force(&self, entry: &str, force_n: f32) -> Result<(), LayoutError> {
        self.range(entry, "force_n", force_n, force_n > 0.0 && force_n <= MAX_MUSCLE_FORCE_N, "must be in (0, 50] N")
    }

    pub(super) fn region(&self, entry: &str, region: &str, side: Side) -> Result<Region, LayoutError> {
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

    pub(super) fn fascia(&self, v: u32) -> Vec3 {
        Vec3::from(self.tissue.rest_positions_cm[self.tissue.fascia(v as usize)])
    }

    pub(super) fn normal(&self, v: u32) -> Vec3 {
        Vec3::from(self.tissue.normals[v as usize])
    }

    /// The surface vertices within `radius_cm` of `centre` along the surface, each with the
    /// weight `cos(π/2 · d/R)`.
    pub(super) fn zone(&self, centre: u32, radius_cm: f32) -> Vec<(u32, f32)> {
        let distance = self.topology.geodesic_from(&[centre], radius_cm);
        distance
            .iter()
            .enumerate()
            .filter(|(_, d)| d.is_finite())
            .map(|(v, &d)| (v as u32, (std::f32::consts::FRAC_PI_2 * d / radius_cm).cos().max(0.0)))
            .filter(|&(_, w)| w > 0.0)
            .collect()
    }

    /// Sums per-node forces into a sparse, sorted list, dropping zeros.
    pub(super) fn collect_forces(&self, per_vertex: impl IntoIterator<Item = (u32, Vec3)>) -> NodeForces {
        let mut dense = vec![Vec3::ZERO; self.tissue.surface_count()];
        for (v, f) in per_vertex {
            dense[v as usize] += f;
        }
        dense
            .iter()
            .enumerate()
            .filter(|(_, f)| f.length_squared() > 0.0)
            .map(|(v, f)| (self.tissue.fascia(v) as u32, f.to_array()))
            .collect()
    }

    /// A force field of `force_n` in all, shared out by weight over `weighted` (vertex,
    /// weight, direction): the field and its zone's vertices. `empty` is the error when no
    /// vertex has a weight.
    pub(super) fn spread(
        &self,
        entry: &str,
        weighted: &[(u32, f32, Vec3)],
        force_n: f32,
        empty: &str,
    ) -> Result<(NodeForces, Vec<u32>), LayoutError> {
        let total: f32 = weighted.iter().map(|(_, w, _)| w).sum();
        if total <= 0.0 {
            return Err(self.error(entry, LayoutProblem::Invalid(empty.into())));
        }
        let zone_vertices = weighted.iter().map(|(v, _, _)| *v).collect();
        let full_force_n = self.collect_forces(weighted.iter().map(|&(v, w, d)| (v, force_n * w / total * d)));
        Ok((full_force_n, zone_vertices))
    }
}
