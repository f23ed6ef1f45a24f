//! The quasi-Newton settle on the CPU, a measured candidate (not the default): limited-memory
//! BFGS on the tissue's potential energy, its first guess of the inverse stiffness the exact
//! inverse of the rest stiffness (factored once per tissue by [`RestStiffness::new`]), with a
//! backtracking line search on the energy.
//!
//! The idea: the momentum-Jacobi step scales each node by its own stiffness, so the soft,
//! balanced modes of the face (the inner brow where frontalis and corrugator meet, the lips)
//! relax over hundreds of steps, where the rest stiffness knows them all. What was measured
//! (`bench`): under small loads one step cuts the residual a hundredfold, but a preset's forces
//! turn the springs far from their rest directions, where the rest stiffness is no guide, and
//! most presets stall or run out of evaluations. The forces, energy and skull contact are the
//! twin's (`settle.rs`: [`forces_and_energy`], [`project_out_of_skull`]), and the settle ends on
//! the same residual test, so what it settles is an equilibrium of the same model.
//!
//! The same L-BFGS runs from two other first guesses ([`FirstGuess`]): the stiffness at each
//! settle's start, assembled and factored there ([`RestStiffness::tangent`]), and the Jacobi
//! steps' own per-node scale, which factors nothing (the nonlinear counterpart of conjugate
//! gradients with the kernel's preconditioner).

use super::settle::{
    Lanes, NodeSums, forces_and_energy, project_out_of_skull, skull_height, spring_tension_and_tangent,
};
use crate::envelope::{Envelope, NotPositiveDefinite, reverse_cuthill_mckee};
use crate::geometry::prism_volume;
use crate::host::{CONTACT_TOLERANCE_CM, LAYER_SKULL, SettleUniforms};
use crate::layered::Tissue;
use glam::Vec3;

/// Force evaluations a settle may spend before it is not converged.
pub const MAX_EVALUATIONS: u32 = 300;
/// Curvature pairs the memory keeps.
pub const MEMORY: usize = 8;
/// No node moves further in one step (cm): a longer step is shortened before the line search.
pub const MAX_NODE_MOVE_CM: f64 = 0.5;
/// The stiffness along the skull normal that [`RestStiffness::tangent`] gives a fascia node in
/// contact (N/cm): measured on the shipped smile's muscle curves, it let 32 of 72 frames settle
/// where 19 did without it.
pub const CONTACT_STIFFNESS_N_PER_CM: f64 = 1e3;
/// Halvings of a step before the line search gives up.
const MAX_HALVINGS: usize = 12;
/// Armijo's sufficient decrease.
const SUFFICIENT_DECREASE: f64 = 1e-4;
/// Energy rises this small relative to the energy's terms are rounding, not ascent.
const ENERGY_ROUNDING: f64 = 1e-6;

/// The stiffness of the free nodes at rest (springs below their knee along their rest
/// direction, prisms' volume terms, nodal restoration), factored, in a reverse Cuthill–McKee
/// order of the nodes.
#[derive(Clone, Debug)]
pub struct RestStiffness {
    factor: Envelope,
    /// Per free node, its position in the factor's order.
    position: Vec<usize>,
}

impl RestStiffness {
    /// Assembles and factors the rest stiffness of `tissue`'s free nodes (the epidermis and the
    /// fascia, numbered as in the tissue).
    pub fn new(tissue: &Tissue) -> Result<Self, NotPositiveDefinite> {
        let (mut k, position) = Self::assemble(tissue, None);
        k.factor()?;
        Ok(Self { factor: k, position })
    }

    /// The stiffness of the free nodes at `displacements` (every node), made positive
    /// semi-definite, factored: each spring's tangent along it and, where it pulls, its tension
    /// over its length across it; each prism's outer products of its volume gradients there (the
    /// curvature of the volume left out); the nodal restoration; and for a fascia node in
    /// contact with the skull, [`CONTACT_STIFFNESS_N_PER_CM`] along the skull normal, so that
    /// a step slides it on the skull rather than into it. At rest it is [`Self::new`]'s.
    pub fn tangent(
        tissue: &Tissue,
        uniforms: &SettleUniforms,
        loads: &[[f32; 4]],
        displacements: &[[f32; 4]],
    ) -> Result<Self, NotPositiveDefinite> {
        let (mut k, position) = Self::assemble(tissue, Some(displacements));
        let n = tissue.surface_count();
        for i in n..2 * n {
            let normal = Vec3::new(loads[i * 3 + 2][0], loads[i * 3 + 2][1], loads[i * 3 + 2][2]);
            if skull_height(uniforms, &tissue.node_static, displacements, i, normal) <= CONTACT_TOLERANCE_CM {
                let normal = normal.to_array();
                for a in 0..3 {
                    for b in 0..=a {
                        let value = CONTACT_STIFFNESS_N_PER_CM * (normal[a] * normal[b]) as f64;
                        k.add(3 * position[i] + a, 3 * position[i] + b, value);
                    }
                }
            }
        }
        k.factor()?;
        Ok(Self { factor: k, position })
    }

    /// The rest stiffness, not factored, and each free node's position in its order.
    pub(crate) fn assemble_rest(tissue: &Tissue) -> (Envelope, Vec<usize>) {
        Self::assemble(tissue, None)
    }

    /// The stiffness at `displacements` ([`Self::tangent`]; at rest when `None`), not
    /// factored, and each free node's position in its order.
    fn assemble(tissue: &Tissue, displacements: Option<&[[f32; 4]]>) -> (Envelope, Vec<usize>) {
        let position_of = |node: usize| {
            let rest = Vec3::from(tissue.rest_positions_cm[node]);
            displacements.map_or(rest, |d| rest + Vec3::new(d[node][0], d[node][1], d[node][2]))
        };
        let free = 2 * tissue.surface_count();
        let is_free = |i: usize| i < free;
        let mut neighbours = vec![Vec::new(); free];
        let mut link = |a: usize, b: usize| {
            if is_free(a) && is_free(b) && a != b {
                neighbours[a].push(b);
                neighbours[b].push(a);
            }
        };
        for s in &tissue.springs {
            link(s.a as usize, s.b as usize);
        }
        for e in &tissue.elements {
            for (k, &a) in e.nodes.iter().enumerate() {
                for &b in &e.nodes[k + 1..] {
                    link(a as usize, b as usize);
                }
            }
        }
        let order = reverse_cuthill_mckee(&neighbours);
        let mut position = vec![0; free];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        let mut first = vec![0; 3 * free];
        for (node, ns) in neighbours.iter().enumerate() {
            let lowest = ns.iter().map(|&w| position[w]).fold(position[node], usize::min);
            for axis in 0..3 {
                first[3 * position[node] + axis] = 3 * lowest;
            }
        }
        let mut k = Envelope::zeros(first);
        let dof = |node: usize, axis: usize| 3 * position[node] + axis;
        // A block c · v vᵀ between two nodes' three coordinates.
        let add_outer = |k: &mut Envelope, a: usize, b: usize, c: f64, u: Vec3, v: Vec3| {
            if !(is_free(a) && is_free(b)) {
                return;
            }
            let (u, v) = (u.to_array(), v.to_array());
            for (i, &ui) in u.iter().enumerate() {
                for (j, &vj) in v.iter().enumerate() {
                    let (r, s) = (dof(a, i), dof(b, j));
                    // Off-diagonal blocks are added once per ordered pair; each call
                    // adds its entries to both (r, s) and (s, r).
                    if a != b || i >= j {
                        k.add(r, s, c * ui as f64 * vj as f64);
                    }
                }
            }
        };
        for s in &tissue.springs {
            let (a, b) = (s.a as usize, s.b as usize);
            let d = position_of(b) - position_of(a);
            let length_cm = d.length();
            let n = d / length_cm;
            let (tension_n, tangent_n_per_cm) = spring_tension_and_tangent(s, length_cm - s.rest_length_cm);
            let across = (tension_n / length_cm).max(0.0) as f64;
            let along = tangent_n_per_cm as f64 - across;
            add_outer(&mut k, a, a, along, n, n);
            add_outer(&mut k, b, b, along, n, n);
            add_outer(&mut k, a, b, -along, n, n);
            if across > 0.0 {
                for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                    add_outer(&mut k, a, a, across, axis, axis);
                    add_outer(&mut k, b, b, across, axis, axis);
                    add_outer(&mut k, a, b, -across, axis, axis);
                }
            }
        }
        for e in &tissue.elements {
            let corners = e.nodes.map(|node| position_of(node as usize));
            let (_, gradient) = prism_volume(corners);
            let c = e.stiffness_n_per_cm2 as f64 / e.rest_volume_cm3.abs() as f64;
            for (p, &a) in e.nodes.iter().enumerate() {
                for (q, &b) in e.nodes.iter().enumerate() {
                    if p < q || (a == b && p == q) {
                        add_outer(&mut k, a as usize, b as usize, c, gradient[p], gradient[q]);
                    }
                }
            }
        }
        for (node, info) in tissue.node_static.iter().enumerate().take(free) {
            debug_assert_ne!(info.layer, LAYER_SKULL);
            for axis in 0..3 {
                k.add(dof(node, axis), dof(node, axis), info.restoration_n_per_cm as f64);
            }
        }
        (k, position)
    }

    /// The displacement (cm, per free node) that the rest stiffness answers `forces` (N, per
    /// free node) with: K⁻¹ f.
    fn apply_inverse(&self, forces: &[f64], out: &mut [f64], scratch: &mut [f64]) {
        for (node, &p) in self.position.iter().enumerate() {
            scratch[3 * p..3 * p + 3].copy_from_slice(&forces[3 * node..3 * node + 3]);
        }
        self.factor.solve(scratch);
        for (node, &p) in self.position.iter().enumerate() {
            out[3 * node..3 * node + 3].copy_from_slice(&scratch[3 * p..3 * p + 3]);
        }
    }
}

/// How a quasi-Newton settle ended.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Force evaluations made (one per step and one per line-search retry).
    pub evaluations: u32,
    /// Largest net force on a free node after each step, the start first (N).
    pub residual_history_n: Vec<f32>,
    /// Potential energy after each step, the start first (N·cm).
    pub energy_history_n_cm: Vec<f32>,
    /// Why it failed, if it did.
    pub failure: Option<Failure>,
}

/// Why a quasi-Newton settle failed.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// No step lowers the energy, or a value is not finite: what was seen.
    Unstable(String),
    /// The evaluations ran out before the residual reached the tolerance.
    OutOfEvaluations,
}

fn max_residual(forces: &[Vec3], free: usize) -> f32 {
    forces[..free].iter().map(|f| f.length()).fold(0.0, f32::max)
}

/// The first guess of the inverse stiffness that the memory's curvature pairs correct.
#[derive(Clone, Copy, Debug)]
pub enum FirstGuess<'a> {
    /// A factored stiffness's exact inverse.
    Factored(&'a RestStiffness),
    /// Each node's Jacobi scale at the last point, the kernel's per-node stiffness (springs',
    /// prisms' and restoration's), its inverse scaled by the last curvature pair's
    /// `s·y / y·D⁻¹y` (by the relaxation before the first pair).
    JacobiScale,
}

/// Settles one simulation from the displacements in `displacements` (every node; the skull's
/// are held) until the largest net force on a free node is at most `tolerance_n`, or
/// `max_evaluations` force evaluations are spent.
#[allow(clippy::too_many_arguments)]
pub fn settle(
    tissue: &Tissue,
    lanes: &Lanes,
    guess: FirstGuess,
    uniforms: &SettleUniforms,
    loads: &[[f32; 4]],
    displacements: &mut [[f32; 4]],
    sums: &mut NodeSums,
    tolerance_n: f32,
    max_evaluations: u32,
) -> Outcome {
    let free = 2 * tissue.surface_count();
    let m = 3 * free;
    let mut forces = vec![Vec3::ZERO; tissue.node_count()];
    project_out_of_skull(tissue, uniforms, loads, displacements);
    let (mut energy, finite) = forces_and_energy(tissue, lanes, uniforms, loads, displacements, sums, &mut forces);
    // The Jacobi scale per free node at the last point, kept only when it is the first guess.
    let mut scale = vec![0.0f64; if matches!(guess, FirstGuess::JacobiScale) { free } else { 0 }];
    let read_scale = |sums: &NodeSums, scale: &mut [f64]| {
        scale.iter_mut().zip(&sums.force_and_stiffness).for_each(|(s, sum)| *s = sum.w as f64);
    };
    read_scale(sums, &mut scale);
    let mut gamma = uniforms.relaxation as f64;
    let mut outcome = Outcome {
        evaluations: 1,
        residual_history_n: vec![max_residual(&forces, free)],
        energy_history_n_cm: vec![energy as f32],
        failure: None,
    };
    if !finite {
        outcome.failure = Some(Failure::Unstable("a force or the energy at the start is NaN or infinite".into()));
        return outcome;
    }
    let flat = |forces: &[Vec3]| -> Vec<f64> {
        forces[..free].iter().flat_map(|f| f.to_array().map(|c| -(c as f64))).collect()
    };
    // Gradient of the energy: minus the net force.
    let mut gradient = flat(&forces);
    let mut memory: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::with_capacity(MEMORY);
    let mut direction = vec![0.0; m];
    let mut scratch = vec![0.0; m];
    let mut trial = displacements.to_vec();
    let mut trial_forces = forces.clone();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    while *outcome.residual_history_n.last().expect("the start is recorded") > tolerance_n {
        if outcome.evaluations >= max_evaluations {
            outcome.failure = Some(Failure::OutOfEvaluations);
            return outcome;
        }
        // Two-loop recursion: direction = -H gradient, H₀ = K⁻¹.
        let mut q = gradient.clone();
        let mut alphas = Vec::with_capacity(memory.len());
        for (s, y, rho) in memory.iter().rev() {
            let a = rho * dot(s, &q);
            q.iter_mut().zip(y).for_each(|(q, y)| *q -= a * y);
            alphas.push(a);
        }
        let apply_guess = |q: &[f64], direction: &mut [f64], scratch: &mut [f64]| match guess {
            FirstGuess::Factored(rest) => rest.apply_inverse(q, direction, scratch),
            FirstGuess::JacobiScale => {
                for (k, (d, q)) in direction.iter_mut().zip(q).enumerate() {
                    *d = gamma * q / scale[k / 3];
                }
            }
        };
        apply_guess(&q, &mut direction, &mut scratch);
        for ((s, y, rho), a) in memory.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &direction);
            direction.iter_mut().zip(s).for_each(|(d, s)| *d += (a - b) * s);
        }
        direction.iter_mut().for_each(|d| *d = -*d);
        let mut slope = dot(&gradient, &direction);
        if slope >= 0.0 {
            // The memory lost positive definiteness in rounding: start it again.
            memory.clear();
            apply_guess(&gradient, &mut direction, &mut scratch);
            direction.iter_mut().for_each(|d| *d = -*d);
            slope = dot(&gradient, &direction);
        }
        let longest = direction.chunks(3).map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()).fold(0.0, f64::max);
        let mut step = (MAX_NODE_MOVE_CM / longest.max(1e-30)).min(1.0);
        let mut accepted = None;
        for _ in 0..=MAX_HALVINGS {
            trial.copy_from_slice(displacements);
            for (node, t) in trial.iter_mut().enumerate().take(free) {
                for axis in 0..3 {
                    t[axis] += (step * direction[3 * node + axis]) as f32;
                }
            }
            project_out_of_skull(tissue, uniforms, loads, &mut trial);
            let (trial_energy, finite) =
                forces_and_energy(tissue, lanes, uniforms, loads, &trial, sums, &mut trial_forces);
            outcome.evaluations += 1;
            if !finite {
                step *= 0.5;
                continue;
            }
            let rounding = ENERGY_ROUNDING * energy.abs().max(trial_energy.abs());
            if trial_energy <= energy + SUFFICIENT_DECREASE * step * slope + rounding {
                accepted = Some(trial_energy);
                break;
            }
            step *= 0.5;
        }
        let Some(trial_energy) = accepted else {
            outcome.failure = Some(Failure::Unstable(format!(
                "no step along the quasi-Newton direction lowers the energy {energy:e} N·cm"
            )));
            return outcome;
        };
        let new_gradient = flat(&trial_forces);
        let s: Vec<f64> = (0..m).map(|k| (trial[k / 3][k % 3] - displacements[k / 3][k % 3]) as f64).collect();
        let y: Vec<f64> = new_gradient.iter().zip(&gradient).map(|(a, b)| a - b).collect();
        let curvature = dot(&s, &y);
        read_scale(sums, &mut scale);
        if curvature > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if !scale.is_empty() {
                let scaled = y.iter().enumerate().map(|(k, y)| y * y / scale[k / 3]).sum::<f64>();
                gamma = curvature / scaled.max(1e-30);
            }
            if memory.len() == MEMORY {
                memory.remove(0);
            }
            memory.push((s, y, 1.0 / curvature));
        }
        displacements.copy_from_slice(&trial);
        std::mem::swap(&mut forces, &mut trial_forces);
        gradient = new_gradient;
        energy = trial_energy;
        outcome.residual_history_n.push(max_residual(&forces, free));
        outcome.energy_history_n_cm.push(energy as f32);
    }
    outcome
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::MODE_SETTLE;
    use crate::layered::Tissue;
    use crate::mesh::SurfaceMesh;
    use crate::params::TissueParams;

    fn patch() -> Tissue {
        // A small curved patch: a 4 × 4 grid of vertices on a cylinder.
        let mut positions = Vec::new();
        for row in 0..4 {
            for col in 0..4 {
                let angle = 0.3 * col as f32;
                positions.push([3.0 * angle.sin(), row as f32, 3.0 * angle.cos()]);
            }
        }
        let mut triangles = Vec::new();
        for row in 0..3u32 {
            for col in 0..3u32 {
                let a = row * 4 + col;
                triangles.push(vec![a, a + 1, a + 5]);
                triangles.push(vec![a, a + 5, a + 4]);
            }
        }
        let surface = SurfaceMesh::from_parts("patch", positions, triangles, None).unwrap();
        Tissue::build(surface, TissueParams::default()).unwrap()
    }

    fn settle_uniforms(tissue: &Tissue) -> SettleUniforms {
        SettleUniforms {
            node_count: tissue.node_count() as u32,
            batch_size: 1,
            spring_links_offset: 0,
            element_links_offset: 0,
            mode: MODE_SETTLE,
            time_step_s: 1e-4,
            damping_n_s_per_cm: 0.0,
            relaxation: 1.0,
            momentum: 0.0,
            skull_gap_cm: 0.0,
            surface_count: tissue.surface_count() as u32,
            element_count: tissue.elements.len() as u32,
            spring_count: tissue.springs.len() as u32,
            force_tolerance_n: 0.0,
            _pad: [0; 2],
        }
    }

    /// The largest difference (N/cm) between `k`'s columns for a few nodes and the forces'
    /// derivative at `at`, by finite differences, over the rows of `rows`.
    fn distance_from_derivative(
        tissue: &Tissue,
        (k, position): &(Envelope, Vec<usize>),
        at: &[[f32; 4]],
        rows: std::ops::Range<usize>,
    ) -> f64 {
        let lanes = Lanes::new(tissue);
        let n = tissue.node_count();
        let free = 2 * tissue.surface_count();
        let uniforms = settle_uniforms(tissue);
        let mut loads = Vec::new();
        for i in 0..n {
            let normal = tissue.normals[i % tissue.surface_count()];
            loads.extend([[0.0; 4], [0.0; 4], [normal[0], normal[1], normal[2], 0.0]]);
        }
        let mut sums = NodeSums::new(n);
        let (mut base, mut forces) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
        forces_and_energy(tissue, &lanes, &uniforms, &loads, at, &mut sums, &mut base);
        let h = 1e-3f32;
        let mut worst = 0.0f64;
        for node in [0, 5, free / 2 + 6, free - 1] {
            for axis in 0..3 {
                let mut displacements = at.to_vec();
                displacements[node][axis] += h;
                forces_and_energy(tissue, &lanes, &uniforms, &loads, &displacements, &mut sums, &mut forces);
                let mut e = vec![0.0; 3 * free];
                e[3 * position[node] + axis] = 1.0;
                let column = k.multiply(&e);
                for other in rows.clone() {
                    let p = position[other];
                    for a in 0..3 {
                        let numeric = -((forces[other][a] - base[other][a]) as f64) / h as f64;
                        worst = worst.max((numeric - column[3 * p + a]).abs());
                    }
                }
            }
        }
        worst
    }

    #[test]
    fn the_rest_stiffness_is_the_derivative_of_the_forces_at_rest() {
        let tissue = patch();
        let at_rest = vec![[0.0f32; 4]; tissue.node_count()];
        let rest = RestStiffness::assemble(&tissue, None);
        let worst = distance_from_derivative(&tissue, &rest, &at_rest, 0..2 * tissue.surface_count());
        assert!(worst < 1e-2, "the rest stiffness is {worst} N/cm from the forces' derivative");
        // The stiffness at a start that has not moved is the rest stiffness.
        let tangent = RestStiffness::assemble(&tissue, Some(&at_rest));
        assert_eq!(tangent.0.multiply(&vec![1.0; tangent.0.size()]), rest.0.multiply(&vec![1.0; rest.0.size()]));
    }

    #[test]
    fn the_stiffness_of_a_stretched_patch_is_the_derivative_of_its_forces() {
        // Every node 5 % further from the patch's centre: every spring pulls, so the tension
        // across it is kept whole. Without the prisms (whose volume curvature the stiffness
        // leaves out) it is the forces' exact derivative on the skin, away from the skull.
        let mut tissue = patch();
        tissue.elements.iter_mut().for_each(|e| e.stiffness_n_per_cm2 = 0.0);
        let n = tissue.node_count();
        let centre = tissue.rest_positions_cm.iter().map(|&p| Vec3::from(p)).sum::<Vec3>() / n as f32;
        let stretched: Vec<[f32; 4]> = tissue
            .rest_positions_cm
            .iter()
            .map(|&p| ((Vec3::from(p) - centre) * 0.05).extend(0.0).to_array())
            .collect();
        let tangent = RestStiffness::assemble(&tissue, Some(&stretched));
        let worst = distance_from_derivative(&tissue, &tangent, &stretched, 0..tissue.surface_count());
        assert!(worst < 1e-2, "the stretched patch's stiffness is {worst} N/cm from the forces' derivative");
        // The rest stiffness misses the tension across the springs.
        let rest = RestStiffness::assemble(&tissue, None);
        let rest_worst = distance_from_derivative(&tissue, &rest, &stretched, 0..tissue.surface_count());
        assert!(rest_worst > 10.0 * worst.max(1e-4), "the rest stiffness is {rest_worst} N/cm from it");
    }
}
