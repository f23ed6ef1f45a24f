//! CPU twin of `shaders/settle.wgsl`: the same functions in the same order, applied to one
//! simulation of the batch (the kernel's workgroup). Read the two side by side; the kernel's
//! comments explain the method. One simulation runs on the calling thread: the batch is
//! spread over threads a simulation at a time, as the kernel spreads it over workgroups (a
//! lone simulation's steps are too short, about 0.2 ms, to share between threads).

use crate::gpu::SettleUniforms;
use crate::layered::{Element, NodeStatic, Spring, Tissue};
use crate::{Control, StepReport};
use glam::{Vec3, Vec3A, Vec4};

const LAYER_FASCIA: u32 = 1;
const LAYER_SKULL: u32 = 2;
const CONTACT_TOLERANCE_CM: f32 = 1e-4;

/// One simulation's buffers, laid out as the kernel sees its slice of the batch.
#[derive(Clone, Debug)]
pub struct SimulationBuffers {
    /// The two displacement halves (cm); `control.parity` says which is current.
    pub displacements_cm: [Vec<[f32; 4]>; 2],
    /// Displacement per step u (cm).
    pub steps_cm: Vec<[f32; 4]>,
    /// Per node: applied force (N), rest target minus rest position (cm), skull normal.
    pub loads: Vec<[f32; 4]>,
    /// Phase one: each element's energy (N·cm).
    pub element_energies: Vec<f32>,
    /// Phase one: each spring's force on end a (N) and tangent stiffness (N/cm).
    pub spring_forces: Vec<[f32; 4]>,
    /// Phase one: each spring's energy (N·cm).
    pub spring_energies: Vec<f32>,
    /// Phase one: each element corner's volume-preservation force (N), six per element.
    pub element_forces: Vec<[f32; 4]>,
}

struct View<'a> {
    uniforms: &'a SettleUniforms,
    topology: &'a [u32],
    node_static: &'a [NodeStatic],
    loads: &'a [[f32; 4]],
    element_energies: &'a [f32],
    spring_forces: &'a [[f32; 4]],
    spring_energies: &'a [f32],
    element_forces: &'a [[f32; 4]],
}

fn xyz(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn rest_position(node_static: &[NodeStatic], i: usize) -> Vec3 {
    Vec3::from(node_static[i].rest_position_cm)
}

fn position(node_static: &[NodeStatic], displacements: &[[f32; 4]], i: usize) -> Vec3 {
    rest_position(node_static, i) + xyz(displacements[i])
}

fn spring_tension(s: &Spring, delta_cm: f32) -> f32 {
    let knee_cm = s.strain_threshold * s.rest_length_cm;
    let magnitude = delta_cm.abs();
    let mut tension = s.stiffness_n_per_cm * magnitude;
    if magnitude > knee_cm {
        tension = s.stiffness_n_per_cm * knee_cm + s.stiff_stiffness_n_per_cm * (magnitude - knee_cm);
    }
    wgsl_sign(delta_cm) * tension
}

fn spring_tangent_stiffness(s: &Spring, delta_cm: f32) -> f32 {
    if delta_cm.abs() > s.strain_threshold * s.rest_length_cm {
        s.stiff_stiffness_n_per_cm
    } else {
        s.stiffness_n_per_cm
    }
}

fn spring_energy(s: &Spring, delta_cm: f32) -> f32 {
    let knee_cm = s.strain_threshold * s.rest_length_cm;
    let magnitude = delta_cm.abs();
    if magnitude <= knee_cm {
        return 0.5 * s.stiffness_n_per_cm * magnitude * magnitude;
    }
    let beyond = magnitude - knee_cm;
    0.5 * s.stiffness_n_per_cm * knee_cm * knee_cm
        + s.stiffness_n_per_cm * knee_cm * beyond
        + 0.5 * s.stiff_stiffness_n_per_cm * beyond * beyond
}

/// WGSL's `sign`: 0 at 0.
fn wgsl_sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn spring_force(displacements: &[[f32; 4]], s: &Spring) -> ([f32; 4], f32) {
    // Vec3A: the same arithmetic in SIMD lanes.
    let lanes = |v: [f32; 4]| Vec3A::from_vec4(Vec4::from(v));
    let d = Vec3A::from(s.rest_vector_cm) + (lanes(displacements[s.b as usize]) - lanes(displacements[s.a as usize]));
    let length_cm = d.length();
    let delta_cm = length_cm - s.rest_length_cm;
    let mut force = Vec3A::ZERO;
    if length_cm > 1e-12 {
        force = (spring_tension(s, delta_cm) / length_cm) * d;
    }
    ([force.x, force.y, force.z, spring_tangent_stiffness(s, delta_cm)], spring_energy(s, delta_cm))
}

/// Signed volume of a prism and its gradient with respect to each corner. The side faces are
/// the bilinear patches between outer triangle a (corners 0..2) and inner triangle b (3..5),
/// so the volume does not depend on how the corners are numbered (a split into tetrahedra
/// would, and mirror-image prisms would then differ). With P_i = 2a_i + b_i,
/// Q_i = a_i + 2b_i, S = sum over i of P_i x a_(i+1) + Q_i x b_(i+1) and D = sum of (b_i - a_i):
///   V = D . S / 36,  dV/da_k = ((P_(k+1) - P_(k-1)) x D - S) / 36,
///   dV/db_k = ((Q_(k+1) - Q_(k-1)) x D + S) / 36.
/// Corners are taken relative to corner 0 to keep f32 precision.
pub(crate) fn prism_volume(corners: [Vec3; 6]) -> (f32, [Vec3; 6]) {
    // Vec3A: the same arithmetic in SIMD lanes.
    let c = corners.map(Vec3A::from);
    let a = [Vec3A::ZERO, c[1] - c[0], c[2] - c[0]];
    let b = [c[3] - c[0], c[4] - c[0], c[5] - c[0]];
    let p = [0, 1, 2].map(|i| 2.0 * a[i] + b[i]);
    let q = [0, 1, 2].map(|i| a[i] + 2.0 * b[i]);
    let mut s = Vec3A::ZERO;
    for i in 0..3 {
        s += p[i].cross(a[(i + 1) % 3]) + q[i].cross(b[(i + 1) % 3]);
    }
    let d = (b[0] + b[1] + b[2]) - (a[0] + a[1] + a[2]);
    let mut gradient = [Vec3::ZERO; 6];
    for k in 0..3 {
        let (next, previous) = ((k + 1) % 3, (k + 2) % 3);
        gradient[k] = Vec3::from(((p[next] - p[previous]).cross(d) - s) / 36.0);
        gradient[k + 3] = Vec3::from(((q[next] - q[previous]).cross(d) + s) / 36.0);
    }
    (d.dot(s) / 36.0, gradient)
}

fn element_force(node_static: &[NodeStatic], displacements: &[[f32; 4]], e: &Element, forces: &mut [[f32; 4]]) -> f32 {
    let (volume, gradient) = prism_volume(e.nodes.map(|i| position(node_static, displacements, i as usize)));
    let rest = e.rest_volume_cm3.abs();
    let excess = volume - e.rest_volume_cm3;
    let pressure = e.stiffness_n_per_cm2 * excess / rest;
    for (out, g) in forces.iter_mut().zip(gradient) {
        let f = -pressure * g;
        *out = [f.x, f.y, f.z, 0.0];
    }
    0.5 * e.stiffness_n_per_cm2 * excess * excess / rest
}

fn skull_height(view: &View, displacements: &[[f32; 4]], i: usize, normal: Vec3) -> f32 {
    let skull = i + view.uniforms.surface_count as usize;
    let offset = (rest_position(view.node_static, i) - rest_position(view.node_static, skull))
        + (xyz(displacements[i]) - xyz(displacements[skull]));
    offset.dot(normal) - view.uniforms.skull_gap_cm
}

struct NodeForce {
    force: Vec3,
    stiffness: f32,
    energy: f32,
}

fn node_force(view: &View, displacements: &[[f32; 4]], i: usize, with_energy: bool) -> NodeForce {
    let u = view.uniforms;
    let info = &view.node_static[i];
    let load_base = i * 3;
    let applied = xyz(view.loads[load_base]);
    let target_offset = xyz(view.loads[load_base + 1]);
    let mut force = Vec3::ZERO;
    let mut stiffness = info.static_stiffness_n_per_cm;
    let mut energy = 0.0;

    let spring_begin = view.topology[i];
    let spring_end = view.topology[i + 1];
    for l in spring_begin..spring_end {
        let link = view.topology[(u.spring_links_offset + l) as usize];
        let index = (link >> 1) as usize;
        let tension = view.spring_forces[index];
        if link & 1 == 1 {
            force -= xyz(tension);
        } else {
            force += xyz(tension);
        }
        stiffness += tension[3];
        if with_energy {
            energy += 0.5 * view.spring_energies[index];
        }
    }

    let element_offsets = u.element_links_offset as usize;
    let element_begin = view.topology[element_offsets + i];
    let element_end = view.topology[element_offsets + i + 1];
    let element_links = u.element_links_offset + u.node_count + 1;
    for l in element_begin..element_end {
        let link = view.topology[(element_links + l) as usize];
        let e_index = (link >> 3) as usize;
        force += xyz(view.element_forces[e_index * 6 + (link & 7) as usize]);
        if with_energy {
            energy += view.element_energies[e_index] / 6.0;
        }
    }

    let offset = xyz(displacements[i]) - target_offset;
    force += applied - info.restoration_n_per_cm * offset;
    if with_energy {
        energy += 0.5 * info.restoration_n_per_cm * offset.dot(offset) - applied.dot(xyz(displacements[i]));
    }

    if info.layer == LAYER_FASCIA {
        let normal = xyz(view.loads[load_base + 2]);
        let push = force.dot(normal);
        if skull_height(view, displacements, i, normal) <= CONTACT_TOLERANCE_CM && push < 0.0 {
            force -= push * normal;
        }
    }
    NodeForce { force, stiffness, energy }
}

fn step_coefficients(u: &SettleUniforms, info: &NodeStatic, stiffness_n_per_cm: f32) -> (f32, f32) {
    if u.mode == 1 {
        return (u.relaxation / stiffness_n_per_cm, u.momentum);
    }
    let dt = u.time_step_s;
    (100.0 * dt * dt / info.mass_kg, 1.0 - u.damping_n_s_per_cm * 100.0 * dt / info.mass_kg)
}

fn step_node(view: &View, src: &[[f32; 4]], dst: &mut [f32; 4], step: &mut [f32; 4], i: usize) {
    let info = &view.node_static[i];
    if info.layer == LAYER_SKULL {
        *dst = src[i];
        return;
    }
    let nf = node_force(view, src, i, false);
    let (alpha, beta) = step_coefficients(view.uniforms, info, nf.stiffness);
    let mut u = beta * xyz(*step) + alpha * nf.force;
    let mut x = xyz(src[i]) + u;
    if info.layer == LAYER_FASCIA {
        let normal = xyz(view.loads[i * 3 + 2]);
        let height = skull_height(view, src, i, normal) + u.dot(normal);
        if height < 0.0 {
            x -= height * normal;
            u -= u.dot(normal).min(0.0) * normal;
        }
    }
    *dst = [x.x, x.y, x.z, 0.0];
    *step = [u.x, u.y, u.z, 0.0];
}

struct PhaseOne<'a> {
    spring_forces: &'a mut [[f32; 4]],
    spring_energies: &'a mut [f32],
    element_forces: &'a mut [[f32; 4]],
    element_energies: &'a mut [f32],
}

fn springs_into(displacements: &[[f32; 4]], springs: &[Spring], forces: &mut [[f32; 4]], energies: &mut [f32]) {
    for ((force, energy), s) in forces.iter_mut().zip(energies.iter_mut()).zip(springs) {
        (*force, *energy) = spring_force(displacements, s);
    }
}

fn elements_into(
    node_static: &[NodeStatic],
    displacements: &[[f32; 4]],
    elements: &[Element],
    forces: &mut [[f32; 4]],
    energies: &mut [f32],
) {
    for ((forces, energy), e) in forces.chunks_exact_mut(6).zip(energies.iter_mut()).zip(elements) {
        *energy = element_force(node_static, displacements, e, forces);
    }
}

fn phase_one(tissue: &Tissue, displacements: &[[f32; 4]], out: PhaseOne) {
    springs_into(displacements, &tissue.springs, out.spring_forces, out.spring_energies);
    elements_into(&tissue.node_static, displacements, &tissue.elements, out.element_forces, out.element_energies);
}

fn nodes_into(view: &View, src: &[[f32; 4]], dst: &mut [[f32; 4]], steps: &mut [[f32; 4]]) {
    for (i, (d, u)) in dst.iter_mut().zip(steps.iter_mut()).enumerate() {
        step_node(view, src, d, u, i);
    }
}

/// Runs one simulation as the kernel's workgroup does: `control.iterations` steps, then the
/// report on the state reached. Updates `control` as the kernel does.
pub fn settle(
    tissue: &Tissue,
    uniforms: &SettleUniforms,
    buffers: &mut SimulationBuffers,
    control: &mut Control,
) -> StepReport {
    let node_count = uniforms.node_count as usize;
    let SimulationBuffers {
        displacements_cm: [half0, half1],
        steps_cm,
        loads,
        element_energies,
        spring_forces,
        spring_energies,
        element_forces,
    } = buffers;
    for it in 0..control.iterations {
        let src_index = (control.parity + it) % 2;
        let (src, dst) = if src_index == 0 { (&*half0, &mut *half1) } else { (&*half1, &mut *half0) };
        phase_one(tissue, src, PhaseOne { spring_forces, spring_energies, element_forces, element_energies });
        let view = View {
            uniforms,
            topology: &tissue.topology,
            node_static: &tissue.node_static,
            loads,
            element_energies,
            spring_forces,
            spring_energies,
            element_forces,
        };
        nodes_into(&view, src, dst, steps_cm);
    }
    let half = (control.parity + control.iterations) % 2;
    let displacements = if half == 0 { &*half0 } else { &*half1 };
    phase_one(tissue, displacements, PhaseOne { spring_forces, spring_energies, element_forces, element_energies });
    let view = View {
        uniforms,
        topology: &tissue.topology,
        node_static: &tissue.node_static,
        loads,
        element_energies,
        spring_forces,
        spring_energies,
        element_forces,
    };

    let mut report = StepReport { max_residual_n: 0.0, energy_n_cm: 0.0, max_step_cm: 0.0, non_finite: 0 };
    #[allow(clippy::needless_range_loop)] // i indexes several arrays, as in the kernel
    for i in 0..node_count {
        let info = &view.node_static[i];
        // A skull node has energy (its share of what it anchors) but no residual or step.
        let nf = node_force(&view, displacements, i, true);
        let (mut residual, mut u, mut kinetic_mass) = (0.0, Vec3::ZERO, 0.0);
        if info.layer != LAYER_SKULL {
            residual = nf.force.length();
            u = xyz(steps_cm[i]);
            kinetic_mass = info.mass_kg / (100.0 * uniforms.time_step_s * uniforms.time_step_s);
            if uniforms.mode == 1 {
                kinetic_mass = nf.stiffness / uniforms.relaxation;
            }
        }
        let step = u.length();
        let e = nf.energy + 0.5 * kinetic_mass * u.dot(u);
        if !(residual.is_finite() && e.is_finite() && step.is_finite()) {
            report.non_finite = 1;
        } else {
            report.max_residual_n = report.max_residual_n.max(residual);
            report.max_step_cm = report.max_step_cm.max(step);
            report.energy_n_cm += e;
        }
    }
    control.parity = half;
    control.iterations = 0;
    report
}

#[cfg(test)]
mod tests {
    use super::prism_volume;
    use glam::Vec3;

    fn sheared_prism() -> [Vec3; 6] {
        [
            Vec3::new(0.1, 0.0, 0.3),
            Vec3::new(1.2, 0.1, 0.2),
            Vec3::new(0.2, 0.9, 0.5),
            Vec3::new(0.3, -0.1, -0.4),
            Vec3::new(1.0, 0.3, -0.6),
            Vec3::new(0.1, 1.1, -0.2),
        ]
    }

    #[test]
    fn a_right_prism_has_area_times_height() {
        let h = 0.7;
        let top = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let corners = [top[0], top[1], top[2], top[0] - h * Vec3::Z, top[1] - h * Vec3::Z, top[2] - h * Vec3::Z];
        assert!((prism_volume(corners).0 + 0.5 * h).abs() < 1e-6, "inner triangle below a +z winding: V = -A h");
    }

    #[test]
    fn the_volume_does_not_depend_on_which_corner_comes_first_and_flips_sign_with_the_winding() {
        let c = sheared_prism();
        let v = prism_volume(c).0;
        let rotated = [c[1], c[2], c[0], c[4], c[5], c[3]];
        let mirrored_winding = [c[0], c[2], c[1], c[3], c[5], c[4]];
        assert!((prism_volume(rotated).0 - v).abs() < 1e-6);
        assert!((prism_volume(mirrored_winding).0 + v).abs() < 1e-6);
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let c = sheared_prism();
        let (_, gradient) = prism_volume(c);
        let h = 1e-3;
        for k in 0..6 {
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                let (mut plus, mut minus) = (c, c);
                plus[k] += h * axis;
                minus[k] -= h * axis;
                let numeric = (prism_volume(plus).0 - prism_volume(minus).0) / (2.0 * h);
                assert!((numeric - gradient[k].dot(axis)).abs() < 1e-3, "corner {k}: {numeric} vs {}", gradient[k]);
            }
        }
    }
}
