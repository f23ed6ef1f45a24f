//! Jaw rotation: the mandible's skull nodes turn about the axis through the two
//! temporomandibular joints, and with them the rest targets, skull normals and muscle forces
//! of the tissue over the mandible.
//!
//! Each surface vertex has a jaw weight w in [0, 1] (1 on the mandible, 0 on the upper face)
//! and its three nodes turn by w·θ, θ = opening · `max_angle`. The weights are fixed to 1
//! below the jaw boundary (a front-view polyline from the mouth corner to the ear) by more
//! than `band_cm` and on the lower lip's inner edge, to 0 above it by more than `band_cm` and
//! on the upper lip's inner edge, and harmonic (the mean of their neighbours) in between.
//! Because the mouth is a hole, the lower lip follows the jaw and the upper lip stays.

use crate::spec::{JawSpec, LayoutProblem};
use crate::topology::{LipChains, Topology};
use glam::{Quat, Vec3};
use tissue::{Drive, Tissue};

/// The jaw: its axis, its largest opening and each vertex's share of the rotation.
#[derive(Clone, Debug, PartialEq)]
pub struct Jaw {
    /// A point on the rotation axis: midway between the two joints (cm).
    pub pivot_cm: [f32; 3],
    /// The rotation axis (unit, along +x: positive angles open the mouth).
    pub axis: [f32; 3],
    /// Rotation at opening 1 (rad).
    pub max_angle_rad: f32,
    /// Share of the rotation per surface vertex, in [0, 1].
    pub weights: Vec<f32>,
}

/// Harmonic smoothing iterations of the jaw weights: enough for the weights to settle to
/// 1e-4 on the canonical mesh (about 25 edges across the band).
const SMOOTHING_ITERATIONS: usize = 3000;

impl Jaw {
    pub(crate) fn build(
        spec: &JawSpec,
        tissue: &Tissue,
        topology: &Topology,
        lips: &LipChains,
    ) -> Result<Self, LayoutProblem> {
        let out_of_range =
            |field: &'static str, value: f32, rule: &'static str| LayoutProblem::OutOfRange { field, value, rule };
        if !(spec.max_angle_deg > 0.0 && spec.max_angle_deg <= 40.0) {
            return Err(out_of_range("max_angle_deg", spec.max_angle_deg, "must be in (0, 40] degrees"));
        }
        if !(spec.band_cm > 0.0 && spec.band_cm <= 5.0) {
            return Err(out_of_range("band_cm", spec.band_cm, "must be in (0, 5] cm"));
        }
        if spec.boundary_cm.is_empty() || spec.boundary_cm.windows(2).any(|w| w[1][0] <= w[0][0]) {
            return Err(LayoutProblem::Invalid(
                "jaw boundary_cm must be a non-empty polyline with increasing x".into(),
            ));
        }
        if !spec.pivot_cm.iter().chain(spec.boundary_cm.iter().flatten()).all(|c| c.is_finite()) {
            return Err(LayoutProblem::Invalid("jaw pivot_cm and boundary_cm must be finite".into()));
        }
        let boundary_y = |x: f32| {
            let x = x.abs();
            let b = &spec.boundary_cm;
            if x <= b[0][0] {
                return b[0][1];
            }
            for w in b.windows(2) {
                if x <= w[1][0] {
                    let t = (x - w[0][0]) / (w[1][0] - w[0][0]);
                    return w[0][1] + t * (w[1][1] - w[0][1]);
                }
            }
            b[b.len() - 1][1]
        };
        let n = tissue.surface_count();
        let mut fixed = vec![false; n];
        let mut weights = vec![0.0f32; n];
        for (v, p) in tissue.surface.positions_cm.iter().enumerate() {
            let below_cm = boundary_y(p[0]) - p[1];
            if below_cm >= spec.band_cm {
                (fixed[v], weights[v]) = (true, 1.0);
            } else if below_cm <= -spec.band_cm {
                (fixed[v], weights[v]) = (true, 0.0);
            } else {
                weights[v] = 0.5 + 0.5 * below_cm / spec.band_cm;
            }
        }
        for &v in &lips.lower {
            (fixed[v as usize], weights[v as usize]) = (true, 1.0);
        }
        for &v in &lips.upper {
            (fixed[v as usize], weights[v as usize]) = (true, 0.0);
        }
        let mut next = weights.clone();
        for _ in 0..SMOOTHING_ITERATIONS {
            for v in 0..n {
                let around = &topology.neighbours[v];
                if !fixed[v] && !around.is_empty() {
                    next[v] = around.iter().map(|&(w, _)| weights[w as usize]).sum::<f32>() / around.len() as f32;
                }
            }
            std::mem::swap(&mut weights, &mut next);
        }
        Ok(Self {
            pivot_cm: [0.0, spec.pivot_cm[1], spec.pivot_cm[2]],
            axis: [1.0, 0.0, 0.0],
            max_angle_rad: spec.max_angle_deg.to_radians(),
            weights,
        })
    }

    /// The rotation of surface vertex `v`'s nodes at `opening` in [0, 1].
    pub fn rotation(&self, v: usize, opening: f32) -> Quat {
        Quat::from_axis_angle(Vec3::from(self.axis), self.weights[v] * opening * self.max_angle_rad)
    }

    /// Turns the jaw region of `drive` by `opening` in [0, 1]: the rest targets (so the skull
    /// nodes, which are held at them, and the restoring pull of skin and fascia), the skull
    /// normals and the applied forces of each vertex's three nodes.
    pub fn apply(&self, tissue: &Tissue, opening: f32, drive: &mut Drive) {
        if opening == 0.0 {
            return;
        }
        let pivot = Vec3::from(self.pivot_cm);
        let n = tissue.surface_count();
        for v in 0..n {
            if self.weights[v] <= 0.0 {
                continue;
            }
            let rotation = self.rotation(v, opening);
            for node in [v, n + v, 2 * n + v] {
                let target = Vec3::from(drive.rest_target_cm[node]);
                drive.rest_target_cm[node] = (pivot + rotation * (target - pivot)).to_array();
                drive.skull_normal[node] = (rotation * Vec3::from(drive.skull_normal[node])).to_array();
                drive.applied_force_n[node] = (rotation * Vec3::from(drive.applied_force_n[node])).to_array();
            }
        }
    }
}
