//! Host structs and constants shared with `shaders/settle.wgsl`. The GPU backend uploads the
//! structs as they are; the CPU twin reads the very same structs and constants. Each has a
//! WGSL twin of the same layout or value, which the tests below hold it to.

use bytemuck::{Pod, Zeroable};

/// Centimetres per metre. Lengths are in cm and forces in N (kg·m/s²), so a force f on a mass
/// m accelerates it by `CM_PER_M · f / m` cm/s²; glTF positions, in metres, are scaled by it.
pub const CM_PER_M: f32 = 100.0;

/// A fascia node this close to the skull surface is in contact (cm): after the projection a
/// node lies on the surface only up to rounding.
pub const CONTACT_TOLERANCE_CM: f32 = 1e-4;

/// [`NodeStatic::layer`] of a fascia node.
pub const LAYER_FASCIA: u32 = Layer::Fascia as u32;

/// [`NodeStatic::layer`] of a skull node.
pub const LAYER_SKULL: u32 = Layer::Skull as u32;

/// [`SettleUniforms::mode`] of a quasi-static settle.
pub const MODE_SETTLE: u32 = Mode::Settle as u32;

/// Which layer a node belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Layer {
    /// Skin surface.
    Epidermal = 0,
    /// Under the dermal-fatty layer; muscles insert here.
    Fascia = 1,
    /// Bone; fixed except where the jaw moves it.
    Skull = 2,
}

/// What a dispatch does: [`SettleUniforms::mode`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Mode {
    /// Integrate the dynamics with the physical masses.
    Dynamics = 0,
    /// Step toward the quasi-static equilibrium.
    Settle = 1,
}

/// Uniforms of the settle kernel. WGSL twin: `Uniforms` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SettleUniforms {
    /// All nodes, 3n.
    pub node_count: u32,
    /// Simulations in the batch.
    pub batch_size: u32,
    /// Where the spring links start in the topology buffer.
    pub spring_links_offset: u32,
    /// Where the element offsets start in the topology buffer.
    pub element_links_offset: u32,
    /// [`Mode`] as u32.
    pub mode: u32,
    /// Time step of the dynamics (s).
    pub time_step_s: f32,
    /// Damping γ (N·s/cm).
    pub damping_n_s_per_cm: f32,
    /// Settle relaxation ω.
    pub relaxation: f32,
    /// Settle momentum β.
    pub momentum: f32,
    /// Minimum height of fascia nodes over the skull (cm).
    pub skull_gap_cm: f32,
    /// Surface vertices n.
    pub surface_count: u32,
    /// Prism elements.
    pub element_count: u32,
    /// Springs.
    pub spring_count: u32,
    /// Settle: a dispatch ends after the step whose starting state had every free node's net
    /// force at or below this (N); 0 takes every step asked for.
    pub force_tolerance_n: f32,
    /// Padding to 64 bytes.
    pub _pad: [u32; 2],
}

/// A biphasic spring between nodes `a` and `b`. WGSL twin: `Spring` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Spring {
    /// First node.
    pub a: u32,
    /// Second node.
    pub b: u32,
    /// Natural length (cm).
    pub rest_length_cm: f32,
    /// Stiffness for strains up to the threshold (N/cm).
    pub stiffness_n_per_cm: f32,
    /// Stiffness beyond the threshold (N/cm).
    pub stiff_stiffness_n_per_cm: f32,
    /// Strain |l - L| / L where the spring stiffens.
    pub strain_threshold: f32,
    /// Position of `b` minus position of `a` at rest (cm).
    pub rest_vector_cm: [f32; 3],
    /// Padding to 48 bytes.
    pub _pad: [u32; 3],
}

/// A prism element: corners 0..2 the outer triangle, 3..5 the inner one beneath them.
/// WGSL twin: `Element` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Element {
    /// Node indices.
    pub nodes: [u32; 6],
    /// Signed rest volume (cm³), the sign fixed by the triangle's winding.
    pub rest_volume_cm3: f32,
    /// Volume preservation stiffness (N/cm²).
    pub stiffness_n_per_cm2: f32,
}

/// Per-node constants. WGSL twin: `NodeStatic` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct NodeStatic {
    /// Rest position (cm).
    pub rest_position_cm: [f32; 3],
    /// Nodal mass (kg).
    pub mass_kg: f32,
    /// The constant part of the node's tangent stiffness D_i: volume preservation at rest and
    /// restoration (N/cm). The springs' part is added per step.
    pub static_stiffness_n_per_cm: f32,
    /// Restoration stiffness toward the rest target (N/cm).
    pub restoration_n_per_cm: f32,
    /// [`Layer`] as u32.
    pub layer: u32,
    /// Padding to 32 bytes.
    pub _pad: u32,
}

/// Per-simulation control of one dispatch. WGSL twin: `Control` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Control {
    /// Steps to take in this dispatch (0 = frozen).
    pub iterations: u32,
    /// Which position half holds the current state.
    pub parity: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

/// What a dispatch reports per simulation. WGSL twin: `Report` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StepReport {
    /// Largest net force on a free node (N).
    pub max_residual_n: f32,
    /// Total energy (N·cm): springs, volume, restoration, kinetic, minus the applied work.
    pub energy_n_cm: f32,
    /// Largest displacement in the last step (cm).
    pub max_step_cm: f32,
    /// 1 when a value was NaN or infinite.
    pub non_finite: u32,
    /// Steps the dispatch took: its iterations, or fewer when a settle met the tolerance.
    pub steps_taken: u32,
}

#[cfg(test)]
mod tests {
    use std::mem::{offset_of, size_of};

    use super::*;
    use crate::gpu::SETTLE_WGSL;

    fn kernel() -> naga::Module {
        naga::front::wgsl::parse_str(SETTLE_WGSL).expect("settle.wgsl parses")
    }

    /// Size and (member name, offset) list of a WGSL struct, as naga lays it out.
    fn wgsl_struct_layout(name: &str) -> (usize, Vec<(String, usize)>) {
        let module = kernel();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).expect("struct exists");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("{name} is not a struct") };
        let members = members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize)).collect();
        (layouter[handle].size as usize, members)
    }

    /// Each host field as the WGSL members it is laid out as: its offset, and for an array of
    /// 4-byte scalars one member per element, 4 bytes apart.
    fn host_members(fields: &[(&[&str], usize)]) -> Vec<(String, usize)> {
        fields
            .iter()
            .flat_map(|&(names, offset)| {
                names.iter().enumerate().map(move |(k, name)| (name.to_string(), offset + 4 * k))
            })
            .collect()
    }

    fn assert_layout<T>(wgsl_name: &str, fields: &[(&[&str], usize)]) {
        let (size, members) = wgsl_struct_layout(wgsl_name);
        assert_eq!(size, size_of::<T>(), "size of {wgsl_name}");
        assert_eq!(members, host_members(fields), "members of {wgsl_name}");
    }

    #[test]
    fn settle_uniforms_have_the_layout_of_the_wgsl_uniforms() {
        assert_layout::<SettleUniforms>(
            "Uniforms",
            &[
                (&["node_count"], offset_of!(SettleUniforms, node_count)),
                (&["batch_size"], offset_of!(SettleUniforms, batch_size)),
                (&["spring_links_offset"], offset_of!(SettleUniforms, spring_links_offset)),
                (&["element_links_offset"], offset_of!(SettleUniforms, element_links_offset)),
                (&["mode"], offset_of!(SettleUniforms, mode)),
                (&["time_step_s"], offset_of!(SettleUniforms, time_step_s)),
                (&["damping_n_s_per_cm"], offset_of!(SettleUniforms, damping_n_s_per_cm)),
                (&["relaxation"], offset_of!(SettleUniforms, relaxation)),
                (&["momentum"], offset_of!(SettleUniforms, momentum)),
                (&["skull_gap_cm"], offset_of!(SettleUniforms, skull_gap_cm)),
                (&["surface_count"], offset_of!(SettleUniforms, surface_count)),
                (&["element_count"], offset_of!(SettleUniforms, element_count)),
                (&["spring_count"], offset_of!(SettleUniforms, spring_count)),
                (&["force_tolerance_n"], offset_of!(SettleUniforms, force_tolerance_n)),
                (&["_pad0", "_pad1"], offset_of!(SettleUniforms, _pad)),
            ],
        );
    }

    #[test]
    fn springs_have_the_layout_of_the_wgsl_spring() {
        assert_layout::<Spring>(
            "Spring",
            &[
                (&["a"], offset_of!(Spring, a)),
                (&["b"], offset_of!(Spring, b)),
                (&["rest_length_cm"], offset_of!(Spring, rest_length_cm)),
                (&["stiffness_n_per_cm"], offset_of!(Spring, stiffness_n_per_cm)),
                (&["stiff_stiffness_n_per_cm"], offset_of!(Spring, stiff_stiffness_n_per_cm)),
                (&["strain_threshold"], offset_of!(Spring, strain_threshold)),
                (&["rest_vector_x_cm", "rest_vector_y_cm", "rest_vector_z_cm"], offset_of!(Spring, rest_vector_cm)),
                (&["_pad0", "_pad1", "_pad2"], offset_of!(Spring, _pad)),
            ],
        );
    }

    #[test]
    fn elements_have_the_layout_of_the_wgsl_element() {
        assert_layout::<Element>(
            "Element",
            &[
                (&["n0", "n1", "n2", "n3", "n4", "n5"], offset_of!(Element, nodes)),
                (&["rest_volume_cm3"], offset_of!(Element, rest_volume_cm3)),
                (&["stiffness_n_per_cm2"], offset_of!(Element, stiffness_n_per_cm2)),
            ],
        );
    }

    #[test]
    fn node_statics_have_the_layout_of_the_wgsl_node_static() {
        assert_layout::<NodeStatic>(
            "NodeStatic",
            &[
                (&["rest_x_cm", "rest_y_cm", "rest_z_cm"], offset_of!(NodeStatic, rest_position_cm)),
                (&["mass_kg"], offset_of!(NodeStatic, mass_kg)),
                (&["static_stiffness_n_per_cm"], offset_of!(NodeStatic, static_stiffness_n_per_cm)),
                (&["restoration_n_per_cm"], offset_of!(NodeStatic, restoration_n_per_cm)),
                (&["layer"], offset_of!(NodeStatic, layer)),
                (&["_pad0"], offset_of!(NodeStatic, _pad)),
            ],
        );
    }

    #[test]
    fn controls_have_the_layout_of_the_wgsl_control() {
        assert_layout::<Control>(
            "Control",
            &[
                (&["iterations"], offset_of!(Control, iterations)),
                (&["parity"], offset_of!(Control, parity)),
                (&["_pad0", "_pad1"], offset_of!(Control, _pad)),
            ],
        );
    }

    #[test]
    fn step_reports_have_the_layout_of_the_wgsl_report() {
        assert_layout::<StepReport>(
            "Report",
            &[
                (&["max_residual_n"], offset_of!(StepReport, max_residual_n)),
                (&["energy_n_cm"], offset_of!(StepReport, energy_n_cm)),
                (&["max_step_cm"], offset_of!(StepReport, max_step_cm)),
                (&["non_finite"], offset_of!(StepReport, non_finite)),
                (&["steps_taken"], offset_of!(StepReport, steps_taken)),
            ],
        );
    }

    /// The value the kernel's `const name` is initialised with.
    fn wgsl_const(name: &str) -> naga::Literal {
        let module = kernel();
        let (_, constant) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("settle.wgsl declares const {name}"));
        match module.global_expressions[constant.init] {
            naga::Expression::Literal(literal) => literal,
            ref other => panic!("const {name} is initialised with {other:?}, not a literal"),
        }
    }

    #[test]
    fn the_constants_are_the_same_in_the_kernel() {
        assert_eq!(wgsl_const("CM_PER_M"), naga::Literal::F32(CM_PER_M));
        assert_eq!(wgsl_const("CONTACT_TOLERANCE_CM"), naga::Literal::F32(CONTACT_TOLERANCE_CM));
        assert_eq!(wgsl_const("LAYER_FASCIA"), naga::Literal::U32(LAYER_FASCIA));
        assert_eq!(wgsl_const("LAYER_SKULL"), naga::Literal::U32(LAYER_SKULL));
        assert_eq!(wgsl_const("MODE_SETTLE"), naga::Literal::U32(MODE_SETTLE));
    }
}
