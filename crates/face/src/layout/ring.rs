//! The orbicularis oculi: rings of linear muscles between consecutive vertices around the
//! eye, each ring vertex pulled toward both its neighbours over the skin around it.

use super::context::Context;
use super::{Muscle, MuscleKind, Side};
use crate::spec::{LayoutError, LayoutProblem, RingSpec};

impl Context<'_> {
    /// The ring of `spec` called `name` on `side`; `mirrored` builds the mirror image of the
    /// entry (written for the subject's left) on the right.
    pub(super) fn ring(
        &self,
        spec: &RingSpec,
        name: String,
        side: Side,
        mirrored: bool,
    ) -> Result<Muscle, LayoutError> {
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
            full_force_n: self.collect_forces(forces),
            zone_vertices,
        })
    }
}
