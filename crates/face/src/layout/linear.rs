//! Waters linear muscles: from a bone attachment on the skull to an insertion vertex, acting
//! on the skin within a geodesic radius of the insertion and an angle about the axis.

use super::context::Context;
use super::{Muscle, MuscleKind, SKULL_TOLERANCE_CM, Side};
use crate::spec::{LayoutError, LayoutProblem, LinearSpec, Sides};
use glam::Vec3;

fn mirror_point(p: [f32; 3]) -> [f32; 3] {
    [-p[0], p[1], p[2]]
}

impl Context<'_> {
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

    /// The linear muscle of `spec` called `name` on `side`; `mirrored` builds the mirror image
    /// of the entry (written for the subject's left) on the right.
    pub(super) fn linear(
        &self,
        spec: &LinearSpec,
        name: String,
        side: Side,
        mirrored: bool,
    ) -> Result<Muscle, LayoutError> {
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
        let (full_force_n, zone_vertices) =
            self.spread(e, &weighted, spec.force_n, "the zone of influence holds no fascia node")?;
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
}
