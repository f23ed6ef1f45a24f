//! Host structs shared with `shaders/render_face.wgsl`, and the per-frame values both backends
//! compute from a camera and a scene. Both backends read the very same numbers from here.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use crate::{Camera, Scene};

/// Near clipping distance, cm. A triangle with a corner closer to the camera than this is
/// dropped whole on both backends (faces are never that close to a camera).
pub const NEAR_PLANE_CM: f32 = 1.0;

/// A triangle with a corner projecting farther than this from the image origin is dropped on
/// both backends, px. Keeps the CPU rasteriser's fixed-point edge functions within range.
pub const GUARD_BAND_PX: f32 = 1_048_576.0;

/// Per-frame constants. Matches `struct Frame` in `shaders/render_face.wgsl` (176 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct FrameUniforms {
    /// Rows of the world→camera rotation (xyz; w unused).
    pub rotation_row_x: [f32; 4],
    pub rotation_row_y: [f32; 4],
    pub rotation_row_z: [f32; 4],
    /// World→camera translation, cm (xyz; w unused).
    pub translation_cm: [f32; 4],
    /// Camera centre in world space, cm (xyz; w unused).
    pub eye_cm: [f32; 4],
    /// Unit direction towards the light, world space (xyz; w unused).
    pub direction_to_light: [f32; 4],
    /// Base colour in [0, 1] (rgb; a unused).
    pub base_colour: [f32; 4],
    /// Wireframe colour in [0, 1] (rgb; a unused).
    pub wireframe_colour: [f32; 4],
    pub focal_px: [f32; 2],
    pub principal_px: [f32; 2],
    /// Image width and height, px.
    pub viewport_px: [f32; 2],
    pub near_cm: f32,
    pub marker_depth_tolerance_cm: f32,
    pub ambient: f32,
    pub diffuse: f32,
    /// Half the wireframe line width, px; 0 without a wireframe.
    pub wireframe_half_width_px: f32,
    /// 1 when the texture replaces the base colour.
    pub textured: u32,
}

/// The three corners of one triangle, one instance of the face pipeline. Matches
/// `struct TriangleCorners` in `shaders/render_face.wgsl` (vertex attributes 0–8, 96 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct TriangleCorners {
    pub position_cm: [[f32; 3]; 3],
    pub normal: [[f32; 3]; 3],
    pub texcoord_px: [[f32; 2]; 3],
}

/// One marker disc, one instance of the marker pipeline. Matches `struct MarkerInstance` in
/// `shaders/render_face.wgsl` (vertex attributes 0–1, 32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct MarkerInstance {
    /// Vertex position, world cm (xyz), and disc radius, px (w).
    pub centre_cm_radius_px: [f32; 4],
    /// Disc colour in [0, 1] (rgb; a unused).
    pub colour: [f32; 4],
}

fn unit_colour(rgb: [u8; 3]) -> [f32; 4] {
    [rgb[0] as f32 / 255.0, rgb[1] as f32 / 255.0, rgb[2] as f32 / 255.0, 1.0]
}

fn padded(v: [f32; 3]) -> [f32; 4] {
    [v[0], v[1], v[2], 0.0]
}

impl FrameUniforms {
    pub fn new(camera: &Camera, scene: &Scene<'_>) -> Self {
        let [row_x, row_y, row_z] = camera.pose.rotation_world_to_camera;
        let (half_width_px, wireframe_colour) = match &scene.wireframe {
            Some(w) => (0.5 * w.width_px, unit_colour(w.colour)),
            None => (0.0, [0.0; 4]),
        };
        Self {
            rotation_row_x: padded(row_x),
            rotation_row_y: padded(row_y),
            rotation_row_z: padded(row_z),
            translation_cm: padded(camera.pose.translation_cm),
            eye_cm: padded(camera.eye_cm()),
            direction_to_light: padded(Vec3::from(scene.lighting.direction_to_light).normalize_or_zero().to_array()),
            base_colour: unit_colour(scene.base_colour),
            wireframe_colour,
            focal_px: camera.intrinsics.focal_px,
            principal_px: camera.intrinsics.principal_px,
            viewport_px: [camera.width_px() as f32, camera.height_px() as f32],
            near_cm: NEAR_PLANE_CM,
            marker_depth_tolerance_cm: scene.marker_depth_tolerance_cm,
            ambient: scene.lighting.ambient,
            diffuse: scene.lighting.diffuse,
            wireframe_half_width_px: half_width_px,
            textured: u32::from(scene.texture.is_some()),
        }
    }
}

/// Corner data of every triangle: positions, area-weighted vertex normals and texture
/// coordinates (zero without a texture).
pub(crate) fn triangle_corners(scene: &Scene<'_>, out: &mut Vec<TriangleCorners>) {
    let normals = crate::vertex_normals(scene.positions_cm, scene.triangles);
    let texcoords = scene.texture.map(|t| t.texcoords_px);
    out.clear();
    out.extend(scene.triangles.iter().map(|tri| {
        let corner = |k: usize| tri[k] as usize;
        TriangleCorners {
            position_cm: [0, 1, 2].map(|k| scene.positions_cm[corner(k)]),
            normal: [0, 1, 2].map(|k| normals[corner(k)]),
            texcoord_px: [0, 1, 2].map(|k| texcoords.map_or([0.0; 2], |t| t[corner(k)])),
        }
    }));
}

/// The markers as instances.
pub(crate) fn marker_instances(scene: &Scene<'_>, out: &mut Vec<MarkerInstance>) {
    out.clear();
    out.extend(scene.markers.iter().map(|m| {
        let [x, y, z] = scene.positions_cm[m.vertex as usize];
        MarkerInstance { centre_cm_radius_px: [x, y, z, m.radius_px], colour: unit_colour(m.colour) }
    }));
}

#[cfg(test)]
mod tests {
    use std::mem::offset_of;

    use super::*;

    /// Size and (member name, offset) list of a WGSL struct, as naga lays it out.
    fn wgsl_struct_layout(name: &str) -> (u32, Vec<(String, u32)>) {
        let module =
            naga::front::wgsl::parse_str(crate::gpu_renderer::RENDER_FACE_WGSL).expect("render_face.wgsl parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).expect("struct exists");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("{name} is not a struct") };
        let members = members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect();
        (layouter[handle].size, members)
    }

    #[test]
    fn frame_uniforms_have_the_layout_of_the_wgsl_frame() {
        let host = [
            ("rotation_row_x", offset_of!(FrameUniforms, rotation_row_x)),
            ("rotation_row_y", offset_of!(FrameUniforms, rotation_row_y)),
            ("rotation_row_z", offset_of!(FrameUniforms, rotation_row_z)),
            ("translation_cm", offset_of!(FrameUniforms, translation_cm)),
            ("eye_cm", offset_of!(FrameUniforms, eye_cm)),
            ("direction_to_light", offset_of!(FrameUniforms, direction_to_light)),
            ("base_colour", offset_of!(FrameUniforms, base_colour)),
            ("wireframe_colour", offset_of!(FrameUniforms, wireframe_colour)),
            ("focal_px", offset_of!(FrameUniforms, focal_px)),
            ("principal_px", offset_of!(FrameUniforms, principal_px)),
            ("viewport_px", offset_of!(FrameUniforms, viewport_px)),
            ("near_cm", offset_of!(FrameUniforms, near_cm)),
            ("marker_depth_tolerance_cm", offset_of!(FrameUniforms, marker_depth_tolerance_cm)),
            ("ambient", offset_of!(FrameUniforms, ambient)),
            ("diffuse", offset_of!(FrameUniforms, diffuse)),
            ("wireframe_half_width_px", offset_of!(FrameUniforms, wireframe_half_width_px)),
            ("textured", offset_of!(FrameUniforms, textured)),
        ]
        .map(|(name, offset)| (name.to_string(), offset as u32));
        let (size, members) = wgsl_struct_layout("Frame");
        assert_eq!(size as usize, size_of::<FrameUniforms>());
        assert_eq!(members, host.to_vec());
    }

    #[test]
    fn the_guard_band_is_the_same_in_the_shader() {
        let line = crate::gpu_renderer::RENDER_FACE_WGSL
            .lines()
            .find(|l| l.starts_with("const GUARD_BAND_PX"))
            .expect("declared");
        let value: f32 = line.trim_end_matches(';').rsplit(' ').next().unwrap().parse().unwrap();
        assert_eq!(value, GUARD_BAND_PX);
    }
}
