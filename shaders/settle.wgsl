// One workgroup advances one simulation of the batch by `control[b].iterations` damped
// explicit steps (a settle stops after the step that started from a state whose every free
// node's net force was within the tolerance), then reports the residual force, the energy of
// the state it reached and the steps it took.
//
// CPU twin: crates/tissue/src/cpu/settle.rs. The two are written to read side by side: the
// same functions in the same order, the same floating-point operations. The host twins of
// the structs (each named above its struct) and of the constants (all but WORKGROUP_SIZE,
// under the same names) are in crates/tissue/src/host.rs.
//
// The state is the displacement of every node from its rest position (cm), not its
// position: spring vectors are formed as rest vector + difference of displacements, so the
// forces keep their precision in f32 wherever the face sits in space.
//
// A step has two phases. Phase one: every spring's force and tangent stiffness, every
// element's volume-preservation forces on its corners. Phase two, for every node i (Jacobi-style: it reads the previous step's
// half of `state` and writes the other half, so invocations never race and the order in
// which they run does not matter):
//   F_i = g_i + q_i + h_i + f_i        (springs, volume preservation, restoration, applied)
//   s_i : at the skull surface, the inward normal part of F_i is cancelled (Lee et al. 1995)
//   u_i <- beta_i u_i + alpha_i F_i    (u = displacement per step)
//   x_i <- x_i + u_i, then kept outside the skull surface
// For dynamics alpha_i = dt^2 / m_i and beta_i = 1 - gamma dt / m_i (semi-implicit Euler);
// for a quasi-static settle alpha_i = omega / D_i and beta = momentum, where D_i is the
// node's current tangent stiffness (biphasic springs count with the stiffness of the branch
// they are on): momentum-accelerated Jacobi with fictitious masses.

// Host twin: SettleUniforms.
struct Uniforms {
    node_count: u32,
    batch_size: u32,
    spring_links_offset: u32,
    element_links_offset: u32,
    // 0: dynamics with physical masses; MODE_SETTLE: quasi-static settle.
    mode: u32,
    time_step_s: f32,
    damping_n_s_per_cm: f32,
    relaxation: f32,
    momentum: f32,
    skull_gap_cm: f32,
    // Surface vertices: node i + surface_count is the next layer's node under node i.
    surface_count: u32,
    element_count: u32,
    spring_count: u32,
    // Settle: the dispatch ends after the step whose starting state had every free node's
    // net force at or below this (N); 0 takes every step asked for.
    force_tolerance_n: f32,
    _pad0: u32,
    _pad1: u32,
}

// Host twin: Spring.
struct Spring {
    a: u32,
    b: u32,
    rest_length_cm: f32,
    stiffness_n_per_cm: f32,
    stiff_stiffness_n_per_cm: f32,
    strain_threshold: f32,
    // Position of b minus position of a at rest.
    rest_vector_x_cm: f32,
    rest_vector_y_cm: f32,
    rest_vector_z_cm: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Host twin: Element. Corners 0..2 form the outer triangle, 3..5 the inner one.
struct Element {
    n0: u32, n1: u32, n2: u32, n3: u32, n4: u32, n5: u32,
    rest_volume_cm3: f32,
    stiffness_n_per_cm2: f32,
}

// Host twin: NodeStatic.
struct NodeStatic {
    rest_x_cm: f32,
    rest_y_cm: f32,
    rest_z_cm: f32,
    mass_kg: f32,
    // The part of D_i that does not change: volume preservation and restoration (N/cm).
    static_stiffness_n_per_cm: f32,
    restoration_n_per_cm: f32,
    // 0 epidermal, 1 fascia, 2 skull (never moved by the solver).
    layer: u32,
    _pad0: u32,
}

// Host twin: Control.
struct Control {
    iterations: u32,
    // Which half of `state` holds the current displacements of this simulation.
    parity: u32,
    _pad0: u32,
    _pad1: u32,
}

// Host twin: StepReport.
struct Report {
    max_residual_n: f32,
    energy_n_cm: f32,
    max_step_cm: f32,
    non_finite: u32,
    steps_taken: u32,
}

@group(0) @binding(0) var<uniform> uniforms: Uniforms;
@group(0) @binding(1) var<storage, read> springs: array<Spring>;
// [spring offsets (N+1) | spring links | element offsets (N+1) | element links]
// A spring link is spring index * 2 + (1 if the node is end b); an element link is
// element index * 8 + corner.
@group(0) @binding(2) var<storage, read> topology: array<u32>;
@group(0) @binding(3) var<storage, read> elements: array<Element>;
@group(0) @binding(4) var<storage, read> node_static: array<NodeStatic>;
// Per simulation and node, three vec4: applied force (N), rest target minus rest position
// (cm), outward skull normal.
@group(0) @binding(5) var<storage, read> loads: array<vec4<f32>>;
// [displacements half 0 (B*N) | displacements half 1 (B*N) | steps u (B*N)], cm.
@group(0) @binding(6) var<storage, read_write> state: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> control: array<Control>;
@group(0) @binding(8) var<storage, read_write> reports: array<Report>;
// Phase one's results, per simulation: each element's energy (N cm); each spring's force on
// its end a (N) with its tangent stiffness (N/cm), and its energy (N cm); each element
// corner's volume-preservation force (N).
@group(0) @binding(9) var<storage, read_write> element_energies: array<f32>;
@group(0) @binding(10) var<storage, read_write> spring_forces: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> spring_energies: array<f32>;
@group(0) @binding(12) var<storage, read_write> element_forces: array<vec4<f32>>;

const WORKGROUP_SIZE: u32 = 256u;
// Lengths are in cm and forces in N: a (cm/s^2) = CM_PER_M F (N) / m (kg).
const CM_PER_M: f32 = 100.0;
const MODE_SETTLE: u32 = 1u;
const LAYER_FASCIA: u32 = 1u;
const LAYER_SKULL: u32 = 2u;
// A fascia node this close to the skull surface is in contact (cm): after the projection a
// node lies on the surface only up to rounding.
const CONTACT_TOLERANCE_CM: f32 = 1e-4;

var<workgroup> shared_iterations: u32;
// Set by any invocation one of whose nodes' net force exceeds the tolerance in a step.
var<workgroup> outside_tolerance: atomic<u32>;
var<workgroup> shared_stop: u32;
var<workgroup> reduce_max: array<f32, WORKGROUP_SIZE>;
var<workgroup> reduce_sum: array<f32, WORKGROUP_SIZE>;
var<workgroup> reduce_step: array<f32, WORKGROUP_SIZE>;
var<workgroup> reduce_bad: array<u32, WORKGROUP_SIZE>;

fn displacement(half: u32, b: u32, i: u32) -> vec3<f32> {
    return state[(half * uniforms.batch_size + b) * uniforms.node_count + i].xyz;
}

fn rest_position(i: u32) -> vec3<f32> {
    let info = node_static[i];
    return vec3<f32>(info.rest_x_cm, info.rest_y_cm, info.rest_z_cm);
}

fn position(half: u32, b: u32, i: u32) -> vec3<f32> {
    return rest_position(i) + displacement(half, b, i);
}

// Biphasic spring tension (N, positive when stretched) for an extension `delta_cm`.
fn spring_tension(s: Spring, delta_cm: f32) -> f32 {
    let knee_cm = s.strain_threshold * s.rest_length_cm;
    let magnitude = abs(delta_cm);
    var tension = s.stiffness_n_per_cm * magnitude;
    if (magnitude > knee_cm) {
        tension = s.stiffness_n_per_cm * knee_cm + s.stiff_stiffness_n_per_cm * (magnitude - knee_cm);
    }
    return sign(delta_cm) * tension;
}

// The slope of the branch the spring is on (N/cm).
fn spring_tangent_stiffness(s: Spring, delta_cm: f32) -> f32 {
    return select(s.stiffness_n_per_cm, s.stiff_stiffness_n_per_cm, abs(delta_cm) > s.strain_threshold * s.rest_length_cm);
}

// Energy (N cm) stored in a biphasic spring at extension `delta_cm`.
fn spring_energy(s: Spring, delta_cm: f32) -> f32 {
    let knee_cm = s.strain_threshold * s.rest_length_cm;
    let magnitude = abs(delta_cm);
    if (magnitude <= knee_cm) {
        return 0.5 * s.stiffness_n_per_cm * magnitude * magnitude;
    }
    let beyond = magnitude - knee_cm;
    return 0.5 * s.stiffness_n_per_cm * knee_cm * knee_cm + s.stiffness_n_per_cm * knee_cm * beyond
        + 0.5 * s.stiff_stiffness_n_per_cm * beyond * beyond;
}

// Phase one: the spring's force on its end a (N), tangent stiffness (N/cm) and energy (N cm).
fn spring_force(half: u32, b: u32, s_index: u32) {
    let s = springs[s_index];
    let rest_vector = vec3<f32>(s.rest_vector_x_cm, s.rest_vector_y_cm, s.rest_vector_z_cm);
    let d = rest_vector + (displacement(half, b, s.b) - displacement(half, b, s.a));
    let length_cm = length(d);
    let delta_cm = length_cm - s.rest_length_cm;
    var force = vec3<f32>(0.0);
    if (length_cm > 1e-12) {
        force = (spring_tension(s, delta_cm) / length_cm) * d;
    }
    let index = b * uniforms.spring_count + s_index;
    spring_forces[index] = vec4<f32>(force, spring_tangent_stiffness(s, delta_cm));
    spring_energies[index] = spring_energy(s, delta_cm);
}

fn element_node(e: Element, corner: u32) -> u32 {
    switch corner {
        case 0u: { return e.n0; }
        case 1u: { return e.n1; }
        case 2u: { return e.n2; }
        case 3u: { return e.n3; }
        case 4u: { return e.n4; }
        default: { return e.n5; }
    }
}

// Signed volume of a prism and its gradient with respect to each corner. The side faces are
// the bilinear patches between outer triangle a (corners 0..2) and inner triangle b (3..5),
// so the volume does not depend on how the corners are numbered (a split into tetrahedra
// would, and mirror-image prisms would then differ). With P_i = 2a_i + b_i,
// Q_i = a_i + 2b_i, S = sum over i of P_i x a_(i+1) + Q_i x b_(i+1) and D = sum of (b_i - a_i):
//   V = D . S / 36,  dV/da_k = ((P_(k+1) - P_(k-1)) x D - S) / 36,
//   dV/db_k = ((Q_(k+1) - Q_(k-1)) x D + S) / 36.
// Corners are taken relative to corner 0 to keep f32 precision.
struct PrismVolume {
    volume: f32,
    gradient: array<vec3<f32>, 6>,
}

fn prism_volume(corners_in: array<vec3<f32>, 6>) -> PrismVolume {
    var corners = corners_in;
    var a = array<vec3<f32>, 3>(vec3<f32>(0.0), corners[1] - corners[0], corners[2] - corners[0]);
    var b = array<vec3<f32>, 3>(corners[3] - corners[0], corners[4] - corners[0], corners[5] - corners[0]);
    var p = array<vec3<f32>, 3>(2.0 * a[0] + b[0], 2.0 * a[1] + b[1], 2.0 * a[2] + b[2]);
    var q = array<vec3<f32>, 3>(a[0] + 2.0 * b[0], a[1] + 2.0 * b[1], a[2] + 2.0 * b[2]);
    var s = vec3<f32>(0.0);
    for (var i = 0u; i < 3u; i++) {
        s += cross(p[i], a[(i + 1u) % 3u]) + cross(q[i], b[(i + 1u) % 3u]);
    }
    let d = (b[0] + b[1] + b[2]) - (a[0] + a[1] + a[2]);
    var result: PrismVolume;
    for (var k = 0u; k < 3u; k++) {
        let next = (k + 1u) % 3u;
        let previous = (k + 2u) % 3u;
        result.gradient[k] = (cross(p[next] - p[previous], d) - s) / 36.0;
        result.gradient[k + 3u] = (cross(q[next] - q[previous], d) + s) / 36.0;
    }
    result.volume = dot(d, s) / 36.0;
    return result;
}

// Phase one: the element's volume V (outer triangle 0,1,2 over inner triangle 3,4,5); its energy
// k/2 (V - V0)^2 / |V0| (N cm); and the force -k (V - V0) / |V0| dV/dx on each corner (N).
fn element_force(half: u32, b: u32, e_index: u32) {
    let e = elements[e_index];
    var p: array<vec3<f32>, 6>;
    for (var k = 0u; k < 6u; k++) {
        p[k] = position(half, b, element_node(e, k));
    }
    let prism = prism_volume(p);
    let volume = prism.volume;
    let gradient = prism.gradient;
    let rest = abs(e.rest_volume_cm3);
    let excess = volume - e.rest_volume_cm3;
    let pressure = e.stiffness_n_per_cm2 * excess / rest;
    element_energies[b * uniforms.element_count + e_index] = 0.5 * e.stiffness_n_per_cm2 * excess * excess / rest;
    for (var k = 0u; k < 6u; k++) {
        element_forces[(b * uniforms.element_count + e_index) * 6u + k] = vec4<f32>(-pressure * gradient[k], 0.0);
    }
}

// Height of fascia node i over the skull plane under it (cm), minus the required gap.
fn skull_height(half: u32, b: u32, i: u32, normal: vec3<f32>) -> f32 {
    let skull = i + uniforms.surface_count;
    let offset = (rest_position(i) - rest_position(skull)) + (displacement(half, b, i) - displacement(half, b, skull));
    return dot(offset, normal) - uniforms.skull_gap_cm;
}

struct NodeForce {
    // Net force after the skull constraint (N).
    force: vec3<f32>,
    // Current tangent stiffness D_i (N/cm).
    stiffness: f32,
    // This node's share of the system's energy (N cm): half of each spring, a sixth of each
    // element, its restoration spring, minus the work of the applied force. Only computed
    // when asked for.
    energy: f32,
}

fn node_force(half: u32, b: u32, i: u32, with_energy: bool) -> NodeForce {
    let info = node_static[i];
    let load_base = (b * uniforms.node_count + i) * 3u;
    let applied = loads[load_base].xyz;
    let target_offset = loads[load_base + 1u].xyz;
    var force = vec3<f32>(0.0);
    var stiffness = info.static_stiffness_n_per_cm;
    var energy = 0.0;

    // g: springs, each evaluated once per step in phase one.
    let spring_begin = topology[i];
    let spring_end = topology[i + 1u];
    for (var l = spring_begin; l < spring_end; l++) {
        let link = topology[uniforms.spring_links_offset + l];
        let index = b * uniforms.spring_count + (link >> 1u);
        let tension = spring_forces[index];
        if ((link & 1u) == 1u) {
            force -= tension.xyz;
        } else {
            force += tension.xyz;
        }
        stiffness += tension.w;
        if (with_energy) {
            energy += 0.5 * spring_energies[index];
        }
    }

    // q: volume preservation, per element corner from phase one.
    let element_begin = topology[uniforms.element_links_offset + i];
    let element_end = topology[uniforms.element_links_offset + i + 1u];
    let element_links = uniforms.element_links_offset + uniforms.node_count + 1u;
    for (var l = element_begin; l < element_end; l++) {
        let link = topology[element_links + l];
        let e_index = b * uniforms.element_count + (link >> 3u);
        force += element_forces[e_index * 6u + (link & 7u)].xyz;
        if (with_energy) {
            energy += element_energies[e_index] / 6.0;
        }
    }

    // h: nodal restoration toward the rest target; f: applied force.
    let offset = displacement(half, b, i) - target_offset;
    force += applied - info.restoration_n_per_cm * offset;
    if (with_energy) {
        energy += 0.5 * info.restoration_n_per_cm * dot(offset, offset) - dot(applied, displacement(half, b, i));
    }

    // s: skull penetration. A fascia node on or below the skull surface cannot be pushed
    // further in: the inward normal part of its force is cancelled.
    if (info.layer == LAYER_FASCIA) {
        let normal = loads[load_base + 2u].xyz;
        let push = dot(force, normal);
        if (skull_height(half, b, i, normal) <= CONTACT_TOLERANCE_CM && push < 0.0) {
            force -= push * normal;
        }
    }
    var result: NodeForce;
    result.force = force;
    result.stiffness = stiffness;
    result.energy = energy;
    return result;
}

// alpha (cm/N) and beta of the update u <- beta u + alpha F for a node.
fn step_coefficients(info: NodeStatic, stiffness_n_per_cm: f32) -> vec2<f32> {
    if (uniforms.mode == MODE_SETTLE) {
        return vec2<f32>(uniforms.relaxation / stiffness_n_per_cm, uniforms.momentum);
    }
    let dt = uniforms.time_step_s;
    return vec2<f32>(CM_PER_M * dt * dt / info.mass_kg, 1.0 - uniforms.damping_n_s_per_cm * CM_PER_M * dt / info.mass_kg);
}

// Steps node i and says whether its net force at the start of the step was within the
// settle's tolerance.
fn step_node(src: u32, dst: u32, b: u32, i: u32) -> bool {
    let info = node_static[i];
    let here = (src * uniforms.batch_size + b) * uniforms.node_count + i;
    let there = (dst * uniforms.batch_size + b) * uniforms.node_count + i;
    if (info.layer == LAYER_SKULL) {
        state[there] = state[here];
        return true;
    }
    let step_index = (2u * uniforms.batch_size + b) * uniforms.node_count + i;
    let nf = node_force(src, b, i, false);
    let coefficients = step_coefficients(info, nf.stiffness);
    var u = coefficients.y * state[step_index].xyz + coefficients.x * nf.force;
    var x = state[here].xyz + u;
    if (info.layer == LAYER_FASCIA) {
        let normal = loads[(b * uniforms.node_count + i) * 3u + 2u].xyz;
        let height = skull_height(src, b, i, normal) + dot(u, normal);
        if (height < 0.0) {
            x -= height * normal;
            u -= min(dot(u, normal), 0.0) * normal;
        }
    }
    state[there] = vec4<f32>(x, 0.0);
    state[step_index] = vec4<f32>(u, 0.0);
    // NaN is not within.
    let tolerance = uniforms.force_tolerance_n;
    return dot(nf.force, nf.force) <= tolerance * tolerance;
}

fn phase_one(half: u32, b: u32, lane: u32) {
    for (var s = lane; s < uniforms.spring_count; s += WORKGROUP_SIZE) {
        spring_force(half, b, s);
    }
    for (var e = lane; e < uniforms.element_count; e += WORKGROUP_SIZE) {
        element_force(half, b, e);
    }
    storageBarrier();
}

@compute @workgroup_size(256)
fn settle(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let b = group.x;
    if (lane == 0u) {
        shared_iterations = control[b].iterations;
    }
    let iterations = workgroupUniformLoad(&shared_iterations);
    let start_parity = control[b].parity;
    // A settle ends after the step that started from a state within the tolerance.
    let stops_early = uniforms.mode == MODE_SETTLE && uniforms.force_tolerance_n > 0.0;
    var taken = iterations;
    for (var it = 0u; it < iterations; it++) {
        let src = (start_parity + it) % 2u;
        phase_one(src, b, lane);
        var within = true;
        for (var i = lane; i < uniforms.node_count; i += WORKGROUP_SIZE) {
            within = step_node(src, 1u - src, b, i) && within;
        }
        if (stops_early) {
            if (!within) {
                atomicStore(&outside_tolerance, 1u);
            }
            workgroupBarrier();
            if (lane == 0u) {
                shared_stop = 1u - atomicLoad(&outside_tolerance);
                atomicStore(&outside_tolerance, 0u);
            }
            let stop = workgroupUniformLoad(&shared_stop);
            storageBarrier();
            if (stop == 1u) {
                taken = it + 1u;
                break;
            }
        } else {
            storageBarrier();
        }
    }
    let half = (start_parity + taken) % 2u;
    phase_one(half, b, lane);

    // Report on the state reached: max residual over free nodes, total energy.
    var max_residual = 0.0;
    var energy = 0.0;
    var max_step = 0.0;
    var bad = 0u;
    for (var i = lane; i < uniforms.node_count; i += WORKGROUP_SIZE) {
        let info = node_static[i];
        // A skull node does not move, but its share of the springs and prisms it anchors is
        // energy too: without it the sum is not the potential the steps descend, and a warm
        // start can seem to climb. It has no residual and no step.
        let nf = node_force(half, b, i, true);
        var residual = 0.0;
        var u = vec3<f32>(0.0);
        var kinetic_mass = 0.0;
        if (info.layer != LAYER_SKULL) {
            residual = length(nf.force);
            u = state[(2u * uniforms.batch_size + b) * uniforms.node_count + i].xyz;
            kinetic_mass = info.mass_kg / (CM_PER_M * uniforms.time_step_s * uniforms.time_step_s);
            if (uniforms.mode == MODE_SETTLE) {
                kinetic_mass = nf.stiffness / uniforms.relaxation;
            }
        }
        let step = length(u);
        let e = nf.energy + 0.5 * kinetic_mass * dot(u, u);
        // NaN fails every comparison; infinity is caught by the bound.
        if (!(residual < 3.0e38) || !(abs(e) < 3.0e38) || !(step < 3.0e38)) {
            bad = 1u;
        } else {
            max_residual = max(max_residual, residual);
            max_step = max(max_step, step);
            energy += e;
        }
    }
    reduce_max[lane] = max_residual;
    reduce_sum[lane] = energy;
    reduce_step[lane] = max_step;
    reduce_bad[lane] = bad;
    workgroupBarrier();
    for (var width = WORKGROUP_SIZE / 2u; width > 0u; width /= 2u) {
        if (lane < width) {
            reduce_max[lane] = max(reduce_max[lane], reduce_max[lane + width]);
            reduce_sum[lane] = reduce_sum[lane] + reduce_sum[lane + width];
            reduce_step[lane] = max(reduce_step[lane], reduce_step[lane + width]);
            reduce_bad[lane] = max(reduce_bad[lane], reduce_bad[lane + width]);
        }
        workgroupBarrier();
    }
    if (lane == 0u) {
        reports[b] = Report(reduce_max[0], reduce_sum[0], reduce_step[0], reduce_bad[0], taken);
        control[b].parity = half;
        control[b].iterations = 0u;
    }
}
