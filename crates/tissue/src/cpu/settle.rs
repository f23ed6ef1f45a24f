//! CPU twin of `shaders/settle.wgsl`: the same functions, applied to one simulation of the
//! batch (the kernel's workgroup). Read the two side by side; the kernel's comments explain
//! the method. Three things differ in form, not in result:
//! - springs and elements are computed four at a time, one per SIMD lane ([`Lanes`]), each
//!   lane with the kernel's operations in the kernel's order;
//! - phase one sums each spring's and element's result into its nodes as it goes
//!   ([`NodeSums`]) where the kernel's phase two gathers them, in the same order;
//! - a chunk's first step takes the sums its last report computed on the same state
//!   ([`NodeSums::reported_half`]) where the kernel computes them again.
//!
//! One simulation runs on the calling thread: the batch is spread over threads a simulation
//! at a time, as the kernel spreads it over workgroups (a lone simulation's step, about
//! 0.07 ms, is too short to share between threads).

use crate::geometry::{LANES, Lanes3, prism_volumes};
use crate::host::{
    CM_PER_M, CONTACT_TOLERANCE_CM, Control, Element, LAYER_FASCIA, LAYER_SKULL, MODE_SETTLE, NodeStatic,
    SettleUniforms, Spring, StepReport,
};
use crate::layered::Tissue;
use glam::{Vec3, Vec4};

/// One simulation's buffers: its slice of the kernel's state and loads, and the per-node
/// sums of phase one.
#[derive(Clone, Debug)]
pub struct SimulationBuffers {
    /// The two displacement halves (cm); `control.parity` says which is current.
    pub displacements_cm: [Vec<[f32; 4]>; 2],
    /// Displacement per step u (cm).
    pub steps_cm: Vec<[f32; 4]>,
    /// Per node: applied force (N), rest target minus rest position (cm), skull normal.
    pub loads: Vec<[f32; 4]>,
    /// Phase one, per node: what its springs and elements contribute.
    pub sums: NodeSums,
}

/// Per node, the sums the kernel's phase two gathers from phase one's per-spring and
/// per-element results. The twin scatters each result into its nodes as it is computed, in
/// spring order and then element order, which is the order of every node's adjacency lists:
/// each sum takes the same terms in the same order as the kernel's gather.
#[derive(Clone, Debug)]
pub struct NodeSums {
    /// Net force of springs and elements in x, y, z (N), and in w the tangent stiffness
    /// D_i: the static part plus each spring's (N/cm). One vector per node, so a spring adds
    /// both to each of its ends at once.
    pub force_and_stiffness: Vec<Vec4>,
    /// Share of the springs' and elements' energy (N·cm); summed only for the report.
    pub energy_n_cm: Vec<f32>,
    /// The displacement half a report computed these sums on, while no step has moved it: the
    /// next chunk's first step takes them as they are rather than computing them again.
    pub reported_half: Option<u32>,
}

impl NodeSums {
    /// Sums for `node_count` nodes.
    pub fn new(node_count: usize) -> Self {
        Self {
            force_and_stiffness: vec![Vec4::ZERO; node_count],
            energy_n_cm: vec![0.0; node_count],
            reported_half: None,
        }
    }
}

/// The tissue's springs and elements in groups of [`LANES`], field by field, for the twin's
/// SIMD lanes. A last group that is not full has lanes that are computed but not used.
#[derive(Clone, Debug)]
pub struct Lanes {
    springs: Vec<SpringGroup>,
    elements: Vec<ElementGroup>,
    /// Every node's rest position, w = 0 (cm).
    rest_positions_cm: Vec<Vec4>,
}

#[derive(Clone, Debug)]
struct ElementGroup {
    nodes: [[u32; 6]; LANES],
    rest_volume_cm3: Vec4,
    stiffness_n_per_cm2: Vec4,
    /// Lanes that hold an element of the tissue.
    used: usize,
}

#[derive(Clone, Debug)]
struct SpringGroup {
    a: [u32; LANES],
    b: [u32; LANES],
    /// Rest vector, position of b minus position of a (cm).
    rest_vector_cm: Lanes3,
    rest_length_cm: Vec4,
    law: SpringLaw,
    /// Lanes that hold a spring of the tissue.
    used: usize,
}

impl Lanes {
    /// Groups the tissue's springs and elements in order.
    pub fn new(tissue: &Tissue) -> Self {
        let pad = Spring {
            a: 0,
            b: 0,
            rest_length_cm: 1.0,
            stiffness_n_per_cm: 0.0,
            stiff_stiffness_n_per_cm: 0.0,
            strain_threshold: 1.0,
            rest_vector_cm: [1.0, 0.0, 0.0],
            _pad: [0; 3],
        };
        let springs = tissue
            .springs
            .chunks(LANES)
            .map(|chunk| {
                let lane = |l: usize| chunk.get(l).unwrap_or(&pad);
                let lanes = |f: &dyn Fn(&Spring) -> f32| Vec4::from_array(std::array::from_fn(|l| f(lane(l))));
                SpringGroup {
                    a: std::array::from_fn(|l| lane(l).a),
                    b: std::array::from_fn(|l| lane(l).b),
                    rest_vector_cm: Lanes3 {
                        x: lanes(&|s| s.rest_vector_cm[0]),
                        y: lanes(&|s| s.rest_vector_cm[1]),
                        z: lanes(&|s| s.rest_vector_cm[2]),
                    },
                    rest_length_cm: lanes(&|s| s.rest_length_cm),
                    law: SpringLaw {
                        stiffness_n_per_cm: lanes(&|s| s.stiffness_n_per_cm),
                        stiff_stiffness_n_per_cm: lanes(&|s| s.stiff_stiffness_n_per_cm),
                        knee_cm: lanes(&|s| s.strain_threshold * s.rest_length_cm),
                    },
                    used: chunk.len(),
                }
            })
            .collect();
        let pad = Element { nodes: [0; 6], rest_volume_cm3: 1.0, stiffness_n_per_cm2: 0.0 };
        let elements = tissue
            .elements
            .chunks(LANES)
            .map(|chunk| {
                let lane = |l: usize| chunk.get(l).unwrap_or(&pad);
                ElementGroup {
                    nodes: std::array::from_fn(|l| lane(l).nodes),
                    rest_volume_cm3: Vec4::from_array(std::array::from_fn(|l| lane(l).rest_volume_cm3)),
                    stiffness_n_per_cm2: Vec4::from_array(std::array::from_fn(|l| lane(l).stiffness_n_per_cm2)),
                    used: chunk.len(),
                }
            })
            .collect();
        let rest_positions_cm = tissue.node_static.iter().map(|n| Vec3::from(n.rest_position_cm).extend(0.0)).collect();
        Self { springs, elements, rest_positions_cm }
    }
}

struct View<'a> {
    uniforms: &'a SettleUniforms,
    node_static: &'a [NodeStatic],
    loads: &'a [[f32; 4]],
    sums: &'a NodeSums,
}

fn xyz(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn rest_position(node_static: &[NodeStatic], i: usize) -> Vec3 {
    Vec3::from(node_static[i].rest_position_cm)
}

/// Biphasic springs' laws, one spring per lane: stiffness below and beyond the knee.
#[derive(Clone, Copy, Debug)]
struct SpringLaw {
    stiffness_n_per_cm: Vec4,
    stiff_stiffness_n_per_cm: Vec4,
    /// The strain threshold times the rest length (cm).
    knee_cm: Vec4,
}

fn spring_tension(s: &SpringLaw, delta_cm: Vec4) -> Vec4 {
    let knee_cm = s.knee_cm;
    let magnitude = delta_cm.abs();
    let below = s.stiffness_n_per_cm * magnitude;
    let beyond = s.stiffness_n_per_cm * knee_cm + s.stiff_stiffness_n_per_cm * (magnitude - knee_cm);
    wgsl_sign(delta_cm) * Vec4::select(magnitude.cmpgt(knee_cm), beyond, below)
}

fn spring_tangent_stiffness(s: &SpringLaw, delta_cm: Vec4) -> Vec4 {
    Vec4::select(delta_cm.abs().cmpgt(s.knee_cm), s.stiff_stiffness_n_per_cm, s.stiffness_n_per_cm)
}

/// One spring's tension (N) and tangent stiffness (N/cm) at `delta_cm` beyond its rest length,
/// by the lanes' law: for the CPU candidates that assemble a stiffness spring by spring.
pub(crate) fn spring_tension_and_tangent(s: &Spring, delta_cm: f32) -> (f32, f32) {
    let law = SpringLaw {
        stiffness_n_per_cm: Vec4::splat(s.stiffness_n_per_cm),
        stiff_stiffness_n_per_cm: Vec4::splat(s.stiff_stiffness_n_per_cm),
        knee_cm: Vec4::splat(s.strain_threshold * s.rest_length_cm),
    };
    let delta_cm = Vec4::splat(delta_cm);
    (spring_tension(&law, delta_cm).x, spring_tangent_stiffness(&law, delta_cm).x)
}

fn spring_energy(s: &SpringLaw, delta_cm: Vec4) -> Vec4 {
    let knee_cm = s.knee_cm;
    let magnitude = delta_cm.abs();
    let half = Vec4::splat(0.5);
    let below = half * s.stiffness_n_per_cm * magnitude * magnitude;
    let beyond = magnitude - knee_cm;
    let above = half * s.stiffness_n_per_cm * knee_cm * knee_cm
        + s.stiffness_n_per_cm * knee_cm * beyond
        + half * s.stiff_stiffness_n_per_cm * beyond * beyond;
    Vec4::select(magnitude.cmple(knee_cm), below, above)
}

/// WGSL's `sign`: 0 at 0.
fn wgsl_sign(x: Vec4) -> Vec4 {
    Vec4::select(x.cmpgt(Vec4::ZERO), Vec4::ONE, Vec4::select(x.cmplt(Vec4::ZERO), Vec4::NEG_ONE, Vec4::ZERO))
}

/// What phase one computes for a group of springs, one per lane: each spring's force on its
/// end a (x, y, z; N) with its tangent stiffness (w; N/cm), and its energy (N·cm). The
/// kernel's `spring_force` on one spring; each lane takes the same operations in the same
/// order.
struct GroupForces {
    force_and_stiffness: [Vec4; LANES],
    energy_n_cm: [f32; LANES],
}

fn spring_force(displacements: &[[f32; 4]], g: &SpringGroup) -> GroupForces {
    // Per spring (a column) b's displacement minus a's.
    let columns: [Vec4; LANES] = std::array::from_fn(|l| {
        Vec4::from(displacements[g.b[l] as usize]) - Vec4::from(displacements[g.a[l] as usize])
    });
    let d = g.rest_vector_cm + Lanes3::from_columns(columns);
    let length_cm = Vec4::from_array(d.dot(d).to_array().map(f32::sqrt));
    let delta_cm = length_cm - g.rest_length_cm;
    let scale =
        Vec4::select(length_cm.cmpgt(Vec4::splat(1e-12)), spring_tension(&g.law, delta_cm) / length_cm, Vec4::ZERO);
    let tangent = spring_tangent_stiffness(&g.law, delta_cm);
    GroupForces {
        force_and_stiffness: d.scale(scale).columns(tangent),
        energy_n_cm: spring_energy(&g.law, delta_cm).to_array(),
    }
}

/// Per corner, each lane's element's volume-preservation force on it (N, w = 0); and each
/// lane's energy (N·cm). Inlined, like [`node_force`], into the step's loops: as calls they
/// cost about a sixth of the step.
#[inline(always)]
fn element_force(
    rest_positions_cm: &[Vec4],
    displacements: &[[f32; 4]],
    g: &ElementGroup,
) -> ([[Vec4; LANES]; 6], Vec4) {
    let position = |node: u32| rest_positions_cm[node as usize] + Vec4::from(displacements[node as usize]);
    let corners: [Lanes3; 6] =
        std::array::from_fn(|k| Lanes3::from_columns(std::array::from_fn(|l| position(g.nodes[l][k]))));
    let (volume, gradient) = prism_volumes(corners);
    let rest = g.rest_volume_cm3.abs();
    let excess = volume - g.rest_volume_cm3;
    let pressure = g.stiffness_n_per_cm2 * excess / rest;
    (
        gradient.map(|gradient| gradient.scale(-pressure).columns(Vec4::ZERO)),
        Vec4::splat(0.5) * g.stiffness_n_per_cm2 * excess * excess / rest,
    )
}

pub(crate) fn skull_height(
    uniforms: &SettleUniforms,
    node_static: &[NodeStatic],
    displacements: &[[f32; 4]],
    i: usize,
    normal: Vec3,
) -> f32 {
    let skull = i + uniforms.surface_count as usize;
    let offset = (rest_position(node_static, i) - rest_position(node_static, skull))
        + (xyz(displacements[i]) - xyz(displacements[skull]));
    offset.dot(normal) - uniforms.skull_gap_cm
}

struct NodeForce {
    force: Vec3,
    stiffness: f32,
    energy: f32,
}

#[inline(always)]
fn node_force(view: &View, displacements: &[[f32; 4]], i: usize, with_energy: bool) -> NodeForce {
    let info = &view.node_static[i];
    let load_base = i * 3;
    let applied = xyz(view.loads[load_base]);
    let target_offset = xyz(view.loads[load_base + 1]);
    let sum = view.sums.force_and_stiffness[i];
    let mut force = sum.truncate();
    let stiffness = sum.w;
    let mut energy = if with_energy { view.sums.energy_n_cm[i] } else { 0.0 };

    let offset = xyz(displacements[i]) - target_offset;
    force += applied - info.restoration_n_per_cm * offset;
    if with_energy {
        energy += 0.5 * info.restoration_n_per_cm * offset.dot(offset) - applied.dot(xyz(displacements[i]));
    }

    if info.layer == LAYER_FASCIA {
        let normal = xyz(view.loads[load_base + 2]);
        let push = force.dot(normal);
        if skull_height(view.uniforms, view.node_static, displacements, i, normal) <= CONTACT_TOLERANCE_CM && push < 0.0
        {
            force -= push * normal;
        }
    }
    NodeForce { force, stiffness, energy }
}

fn step_coefficients(u: &SettleUniforms, info: &NodeStatic, stiffness_n_per_cm: f32) -> (f32, f32) {
    if u.mode == MODE_SETTLE {
        return (u.relaxation / stiffness_n_per_cm, u.momentum);
    }
    let dt = u.time_step_s;
    (CM_PER_M * dt * dt / info.mass_kg, 1.0 - u.damping_n_s_per_cm * CM_PER_M * dt / info.mass_kg)
}

/// Steps node i and says whether its net force at the start of the step was within the
/// settle's tolerance.
#[inline(always)]
fn step_node(view: &View, src: &[[f32; 4]], dst: &mut [f32; 4], step: &mut [f32; 4], i: usize) -> bool {
    let info = &view.node_static[i];
    if info.layer == LAYER_SKULL {
        *dst = src[i];
        return true;
    }
    let nf = node_force(view, src, i, false);
    let (alpha, beta) = step_coefficients(view.uniforms, info, nf.stiffness);
    let mut u = beta * xyz(*step) + alpha * nf.force;
    let mut x = xyz(src[i]) + u;
    if info.layer == LAYER_FASCIA {
        let normal = xyz(view.loads[i * 3 + 2]);
        let height = skull_height(view.uniforms, view.node_static, src, i, normal) + u.dot(normal);
        if height < 0.0 {
            x -= height * normal;
            u -= u.dot(normal).min(0.0) * normal;
        }
    }
    *dst = [x.x, x.y, x.z, 0.0];
    *step = [u.x, u.y, u.z, 0.0];
    // NaN is not within.
    let tolerance = view.uniforms.force_tolerance_n;
    nf.force.length_squared() <= tolerance * tolerance
}

/// Phase one: every spring's and element's forces, summed into their nodes; with
/// `WITH_ENERGY` their energies too (only the report needs them).
fn phase_one<const WITH_ENERGY: bool>(tissue: &Tissue, lanes: &Lanes, displacements: &[[f32; 4]], sums: &mut NodeSums) {
    for (sum, info) in sums.force_and_stiffness.iter_mut().zip(&tissue.node_static) {
        *sum = Vec4::new(0.0, 0.0, 0.0, info.static_stiffness_n_per_cm);
    }
    // End b takes the force with the opposite sign and the stiffness with the same.
    let end_b = Vec4::new(-1.0, -1.0, -1.0, 1.0);
    if WITH_ENERGY {
        sums.energy_n_cm.fill(0.0);
    }
    for g in &lanes.springs {
        let forces = spring_force(displacements, g);
        for l in 0..g.used {
            let (a, b) = (g.a[l] as usize, g.b[l] as usize);
            sums.force_and_stiffness[a] += forces.force_and_stiffness[l];
            sums.force_and_stiffness[b] += end_b * forces.force_and_stiffness[l];
            if WITH_ENERGY {
                sums.energy_n_cm[a] += 0.5 * forces.energy_n_cm[l];
                sums.energy_n_cm[b] += 0.5 * forces.energy_n_cm[l];
            }
        }
    }
    for g in &lanes.elements {
        let (forces, energy) = element_force(&lanes.rest_positions_cm, displacements, g);
        let energy = energy.to_array();
        for l in 0..g.used {
            for (&node, corner) in g.nodes[l].iter().zip(&forces) {
                sums.force_and_stiffness[node as usize] += corner[l];
                if WITH_ENERGY {
                    sums.energy_n_cm[node as usize] += energy[l] / 6.0;
                }
            }
        }
    }
}

/// Steps every node; whether each one's net force at the start of the step was within the
/// settle's tolerance.
fn nodes_into(view: &View, src: &[[f32; 4]], dst: &mut [[f32; 4]], steps: &mut [[f32; 4]]) -> bool {
    let mut within = true;
    for (i, (d, u)) in dst.iter_mut().zip(steps.iter_mut()).enumerate() {
        within &= step_node(view, src, d, u, i);
    }
    within
}

/// The net force on every node at `displacements` (zero on skull nodes), as the report and
/// the steps compute it, and the potential energy of the whole simulation (N·cm, summed in
/// f64). The quasi-Newton settle's one evaluation per step. Returns whether every force and
/// energy was finite.
pub fn forces_and_energy(
    tissue: &Tissue,
    lanes: &Lanes,
    uniforms: &SettleUniforms,
    loads: &[[f32; 4]],
    displacements: &[[f32; 4]],
    sums: &mut NodeSums,
    forces: &mut [Vec3],
) -> (f64, bool) {
    phase_one::<true>(tissue, lanes, displacements, sums);
    sums.reported_half = None;
    let view = View { uniforms, node_static: &tissue.node_static, loads, sums };
    let mut energy = 0.0f64;
    let mut finite = true;
    for (i, force) in forces.iter_mut().enumerate() {
        let nf = node_force(&view, displacements, i, true);
        *force = if tissue.node_static[i].layer == LAYER_SKULL { Vec3::ZERO } else { nf.force };
        finite &= force.is_finite() && nf.energy.is_finite();
        energy += nf.energy as f64;
    }
    (energy, finite)
}

/// Moves every fascia node that lies inside the skull (less than the skull gap above it) back
/// onto it along the skull normal, as a step's projection does.
pub fn project_out_of_skull(
    tissue: &Tissue,
    uniforms: &SettleUniforms,
    loads: &[[f32; 4]],
    displacements: &mut [[f32; 4]],
) {
    let n = uniforms.surface_count as usize;
    for i in n..2 * n {
        let normal = xyz(loads[i * 3 + 2]);
        let height = skull_height(uniforms, &tissue.node_static, displacements, i, normal);
        if height < 0.0 {
            let x = xyz(displacements[i]) - height * normal;
            displacements[i] = [x.x, x.y, x.z, 0.0];
        }
    }
}

/// Runs one simulation as the kernel's workgroup does: `control.iterations` steps, then the
/// report on the state reached. Updates `control` as the kernel does.
pub fn settle(
    tissue: &Tissue,
    lanes: &Lanes,
    uniforms: &SettleUniforms,
    buffers: &mut SimulationBuffers,
    control: &mut Control,
) -> StepReport {
    let node_count = uniforms.node_count as usize;
    let SimulationBuffers { displacements_cm: [half0, half1], steps_cm, loads, sums } = buffers;
    // A settle ends after the step that started from a state within the tolerance.
    let stops_early = uniforms.mode == MODE_SETTLE && uniforms.force_tolerance_n > 0.0;
    let mut taken = control.iterations;
    for it in 0..control.iterations {
        let src_index = (control.parity + it) % 2;
        let (src, dst) = if src_index == 0 { (&*half0, &mut *half1) } else { (&*half1, &mut *half0) };
        if sums.reported_half != Some(src_index) {
            phase_one::<false>(tissue, lanes, src, sums);
        }
        sums.reported_half = None;
        let view = View { uniforms, node_static: &tissue.node_static, loads, sums };
        let within = nodes_into(&view, src, dst, steps_cm);
        if stops_early && within {
            taken = it + 1;
            break;
        }
    }
    let half = (control.parity + taken) % 2;
    let displacements = if half == 0 { &*half0 } else { &*half1 };
    phase_one::<true>(tissue, lanes, displacements, sums);
    sums.reported_half = Some(half);
    let view = View { uniforms, node_static: &tissue.node_static, loads, sums };

    let mut report =
        StepReport { max_residual_n: 0.0, energy_n_cm: 0.0, max_step_cm: 0.0, non_finite: 0, steps_taken: taken };
    #[allow(clippy::needless_range_loop)] // i indexes several arrays, as in the kernel
    for i in 0..node_count {
        let info = &view.node_static[i];
        // A skull node has energy (its share of what it anchors) but no residual or step.
        let nf = node_force(&view, displacements, i, true);
        let (mut residual, mut u, mut kinetic_mass) = (0.0, Vec3::ZERO, 0.0);
        if info.layer != LAYER_SKULL {
            residual = nf.force.length();
            u = xyz(steps_cm[i]);
            kinetic_mass = info.mass_kg / (CM_PER_M * uniforms.time_step_s * uniforms.time_step_s);
            if uniforms.mode == MODE_SETTLE {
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
