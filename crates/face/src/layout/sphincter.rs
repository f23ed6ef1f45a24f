//! The orbicularis oris and its parts (compressor, tightener): sphincters, each an ellipse in
//! the front view around a centre whose pull mixes narrowing, pressing the lips together and
//! pursing or rolling them in.

use super::context::Context;
use super::{Muscle, MuscleKind, Side};
use crate::spec::{LayoutError, LayoutProblem, SphincterSpec};
use crate::topology::{LipChains, Topology};
use glam::Vec3;

/// Which lip each surface vertex belongs to: +1 nearer the upper lip's inner edge, −1 the
/// lower's (the direction `toward_closure` pulls it: down on the upper lip, up on the lower).
pub(super) fn lip_side(topology: &Topology, lips: &LipChains) -> Vec<f32> {
    let to_upper = topology.geodesic_from(&lips.upper, f32::INFINITY);
    let to_lower = topology.geodesic_from(&lips.lower, f32::INFINITY);
    to_upper.iter().zip(&to_lower).map(|(u, l)| if u <= l { 1.0 } else { -1.0 }).collect()
}

impl Context<'_> {
    /// The sphincter of `spec`, on the midline.
    pub(super) fn sphincter(&self, spec: &SphincterSpec) -> Result<Muscle, LayoutError> {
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
        let (full_force_n, zone_vertices) =
            self.spread(e, &weighted, spec.force_n, "the ellipse holds no fascia node")?;
        Ok(Muscle {
            name: spec.name.clone(),
            region: self.region(e, &spec.region, Side::Centre)?,
            side: Side::Centre,
            kind: MuscleKind::Sphincter { centre_cm: centre.to_array() },
            full_force_n,
            zone_vertices,
        })
    }
}
