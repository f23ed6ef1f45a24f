//! The orbicularis oculi: rings of linear muscles between consecutive vertices around the
//! eye, each ring vertex pulled toward both its neighbours over the skin around it. Vertices
//! anchored to the bone carry no force: a ring anchored at the eye's corners is two arcs (the
//! lids), each drawn toward the line between its anchors, as the palpebral part closes the
//! upper lid and raises the lower one.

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
        // Anchors are ring vertices, so they are known vertices and mirror like them.
        let anchored: Vec<u32> = spec
            .anchored_vertices
            .iter()
            .map(|&a| match spec.vertices.iter().position(|&v| v == a) {
                Some(i) => Ok(vertices[i]),
                None => Err(self.error(
                    e,
                    LayoutProblem::Invalid(format!("anchored vertex {a} is not one of the ring's vertices")),
                )),
            })
            .collect::<Result<_, LayoutError>>()?;
        let k = vertices.len();
        let pulled = k - anchored.len();
        if pulled == 0 {
            return Err(self.error(e, LayoutProblem::Invalid("every ring vertex is anchored".to_string())));
        }
        let per_segment_n = spec.force_n / pulled as f32;
        let mut forces = Vec::new();
        let mut zone_vertices = Vec::new();
        for i in (0..k).filter(|&i| !anchored.contains(&vertices[i])) {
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
