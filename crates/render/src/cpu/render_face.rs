//! CPU twin of `shaders/render_face.wgsl`: the same functions under the same names, with the
//! same formulas in the same order, so the two read side by side. What the GPU's fixed
//! function hardware does (rasterisation, interpolation, depth test, blending) lives in
//! [`super::raster`].

// `!(x > 0.0)` as in the shader: a NaN (from a degenerate triangle or marker) takes the same
// branch as zero on both backends.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{Vec2, Vec3, Vec3Swizzles};

use crate::RgbaView;
use crate::frame::{FrameUniforms, GUARD_BAND_PX, MarkerInstance, TriangleCorners};

fn xyz(v: [f32; 4]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// WGSL's `mix`: `a · (1 − t) + b · t` (not glam's `a + (b − a) · t`, which rounds differently).
fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    a * (1.0 - t) + b * t
}

pub(crate) fn to_camera_cm(frame: &FrameUniforms, point_cm: Vec3) -> Vec3 {
    Vec3::new(
        xyz(frame.rotation_row_x).dot(point_cm),
        xyz(frame.rotation_row_y).dot(point_cm),
        xyz(frame.rotation_row_z).dot(point_cm),
    ) + xyz(frame.translation_cm)
}

pub(crate) fn project_to_image_px(frame: &FrameUniforms, camera_cm: Vec3) -> Vec2 {
    Vec2::from(frame.focal_px) * camera_cm.xy() / camera_cm.z + Vec2::from(frame.principal_px)
}

/// What the vertex stage hands the rasteriser for one triangle: its corners in the image and
/// their depths, and the corner attributes to interpolate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriangleSetup {
    /// The corners in the image, px.
    pub image_px: [Vec2; 3],
    /// 1 / z of each corner, 1/cm (the weights of perspective-correct interpolation).
    pub inverse_depth_per_cm: [f32; 3],
}

/// `face_vertex` for the three corners at once; `None` when the triangle is dropped (a corner
/// in front of the near plane or outside the guard band).
pub(crate) fn face_vertex(frame: &FrameUniforms, triangle: &TriangleCorners) -> Option<TriangleSetup> {
    let camera_cm = triangle.position_cm.map(|p| to_camera_cm(frame, Vec3::from(p)));
    let image_px = camera_cm.map(|c| project_to_image_px(frame, c));
    let nearest_cm = camera_cm[0].z.min(camera_cm[1].z.min(camera_cm[2].z));
    let farthest_px = image_px[0].abs().max(image_px[1].abs()).max(image_px[2].abs());
    if !(nearest_cm >= frame.near_cm) || !(farthest_px.max_element() <= GUARD_BAND_PX) {
        return None;
    }
    Some(TriangleSetup { image_px, inverse_depth_per_cm: camera_cm.map(|c| 1.0 / c.z) })
}

fn texel(texture: &RgbaView<'_>, x: i32, y: i32) -> Vec3 {
    let x = x.clamp(0, texture.width as i32 - 1) as usize;
    let y = y.clamp(0, texture.height as i32 - 1) as usize;
    let i = (y * texture.width as usize + x) * 4;
    let rgb = &texture.rgba[i..i + 3];
    Vec3::new(rgb[0] as f32, rgb[1] as f32, rgb[2] as f32) / 255.0
}

pub(crate) fn bilinear_sample(texture: &RgbaView<'_>, texcoord_px: Vec2) -> Vec3 {
    let size = Vec2::new(texture.width as f32, texture.height as f32);
    let p = (texcoord_px - Vec2::splat(0.5)).clamp(Vec2::splat(-1.0), size);
    let base = p.floor();
    let f = p - base;
    let (ix, iy) = (base.x as i32, base.y as i32);
    let top = mix(texel(texture, ix, iy), texel(texture, ix + 1, iy), f.x);
    let bottom = mix(texel(texture, ix, iy + 1), texel(texture, ix + 1, iy + 1), f.x);
    mix(top, bottom, f.y)
}

pub(crate) fn shade(frame: &FrameUniforms, world_cm: Vec3, normal: Vec3) -> f32 {
    let normal_length = normal.length();
    if !(normal_length > 0.0) {
        return frame.ambient;
    }
    let mut n = normal / normal_length;
    if n.dot(xyz(frame.eye_cm) - world_cm) < 0.0 {
        n = -n;
    }
    frame.ambient + frame.diffuse * n.dot(xyz(frame.direction_to_light)).max(0.0)
}

pub(crate) fn distance_to_line_px(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let ab_length = ab.length();
    if !(ab_length > 0.0) {
        return (p - a).length();
    }
    (ab.x * (p.y - a.y) - ab.y * (p.x - a.x)).abs() / ab_length
}

pub(crate) fn wireframe_coverage(
    frame: &FrameUniforms,
    pixel_px: Vec2,
    corner0_px: Vec2,
    corner1_px: Vec2,
    corner2_px: Vec2,
) -> f32 {
    if !(frame.wireframe_half_width_px > 0.0) {
        return 0.0;
    }
    let d = distance_to_line_px(pixel_px, corner0_px, corner1_px).min(
        distance_to_line_px(pixel_px, corner1_px, corner2_px)
            .min(distance_to_line_px(pixel_px, corner2_px, corner0_px)),
    );
    (frame.wireframe_half_width_px + 0.5 - d).clamp(0.0, 1.0)
}

/// The interpolated inputs of one fragment of the face pass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FaceVarying {
    /// The pixel centre, px.
    pub pixel_px: Vec2,
    pub world_cm: Vec3,
    pub normal: Vec3,
    pub texcoord_px: Vec2,
}

/// The fragment colour in [0, 1] (alpha is always 1).
pub(crate) fn face_fragment(
    frame: &FrameUniforms,
    texture: Option<&RgbaView<'_>>,
    corner_px: &[Vec2; 3],
    input: &FaceVarying,
) -> Vec3 {
    let mut albedo = xyz(frame.base_colour);
    if frame.textured != 0
        && let Some(texture) = texture
    {
        albedo = bilinear_sample(texture, input.texcoord_px);
    }
    let lit = (albedo * shade(frame, input.world_cm, input.normal)).clamp(Vec3::ZERO, Vec3::ONE);
    let coverage = wireframe_coverage(frame, input.pixel_px, corner_px[0], corner_px[1], corner_px[2]);
    mix(lit, xyz(frame.wireframe_colour), coverage)
}

/// The depth of the face pass as the marker pass reads it (on the GPU, the R32Uint copy of its bits
/// that `face_fragment` writes beside the colour): near/z per pixel, 0 where nothing was drawn.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DepthView<'a> {
    pub width: usize,
    pub depth: &'a [f32],
}

pub(crate) fn marker_visible(
    frame: &FrameUniforms,
    face_depth: &DepthView<'_>,
    camera_cm: Vec3,
    centre_px: Vec2,
) -> bool {
    if !(camera_cm.z >= frame.near_cm) {
        return false;
    }
    let pixel = centre_px.floor();
    let viewport = Vec2::from(frame.viewport_px);
    if !(pixel.cmpge(Vec2::ZERO).all() && pixel.cmplt(viewport).all()) {
        return false;
    }
    let depth = face_depth.depth[pixel.y as usize * face_depth.width + pixel.x as usize];
    depth <= 0.0 || camera_cm.z <= frame.near_cm / depth + frame.marker_depth_tolerance_cm
}

/// What the marker vertex stage hands the rasteriser: the disc in the image.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MarkerVarying {
    pub centre_px: Vec2,
    pub radius_px: f32,
    pub colour: Vec3,
}

/// `marker_vertex` for the whole quad; `None` when the marker is hidden.
pub(crate) fn marker_vertex(
    frame: &FrameUniforms,
    face_depth: &DepthView<'_>,
    marker: &MarkerInstance,
) -> Option<MarkerVarying> {
    let camera_cm = to_camera_cm(frame, xyz(marker.centre_cm_radius_px));
    let centre_px = project_to_image_px(frame, camera_cm);
    marker_visible(frame, face_depth, camera_cm, centre_px).then(|| MarkerVarying {
        centre_px,
        radius_px: marker.centre_cm_radius_px[3],
        colour: xyz(marker.colour),
    })
}

pub(crate) fn disc_band_primitive(x: f32, h: f32, r: f32) -> f32 {
    0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).clamp(-1.0, 1.0).asin()) - h * x
}

pub(crate) fn disc_area_above(x0: f32, x1: f32, h: f32, r: f32) -> f32 {
    if h >= r {
        return 0.0;
    }
    let s = (r * r - h * h).sqrt();
    disc_band_primitive(x1.clamp(-s, s), h, r) - disc_band_primitive(x0.clamp(-s, s), h, r)
}

pub(crate) fn disc_box_area(x0: f32, x1: f32, y0: f32, y1: f32, r: f32) -> f32 {
    let upper = disc_area_above(x0, x1, y0.max(0.0), r) - disc_area_above(x0, x1, y1.max(0.0), r);
    let lower = disc_area_above(x0, x1, (-y1).max(0.0), r) - disc_area_above(x0, x1, (-y0).max(0.0), r);
    upper + lower
}

pub(crate) fn disc_pixel_coverage(offset_px: Vec2, radius_px: f32) -> f32 {
    let r2 = radius_px * radius_px;
    let nearest = (offset_px.abs() - Vec2::splat(0.5)).max(Vec2::ZERO);
    if !(radius_px > 0.0) || nearest.dot(nearest) >= r2 {
        return 0.0;
    }
    let farthest = offset_px.abs() + Vec2::splat(0.5);
    if farthest.dot(farthest) <= r2 {
        return 1.0;
    }
    let area = disc_box_area(offset_px.x - 0.5, offset_px.x + 0.5, offset_px.y - 0.5, offset_px.y + 0.5, radius_px);
    area.clamp(0.0, 1.0)
}

/// The fragment colour and its alpha (the covered fraction), blended over the face.
pub(crate) fn marker_fragment(input: &MarkerVarying, pixel_px: Vec2) -> (Vec3, f32) {
    (input.colour, disc_pixel_coverage(pixel_px - input.centre_px, input.radius_px))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coverage by supersampling a pixel on an n × n grid of sub-pixel centres.
    fn supersampled_coverage(offset_px: Vec2, radius_px: f32, n: usize) -> f32 {
        let mut inside = 0;
        for a in 0..n {
            for b in 0..n {
                let p = offset_px + Vec2::new((a as f32 + 0.5) / n as f32 - 0.5, (b as f32 + 0.5) / n as f32 - 0.5);
                inside += usize::from(p.length() <= radius_px);
            }
        }
        inside as f32 / (n * n) as f32
    }

    #[test]
    fn disc_coverage_is_the_area_of_the_disc_inside_the_pixel() {
        // Reference: a 400 × 400 supersampling of the pixel (error about 1/400 near an edge).
        for &radius_px in &[0.3f32, 0.8, 2.5, 6.0] {
            for i in 0..30 {
                let offset = Vec2::new(-radius_px - 1.0 + i as f32 * 0.137, 0.31 * i as f32 - 4.0);
                let exact = disc_pixel_coverage(offset, radius_px);
                let sampled = supersampled_coverage(offset, radius_px, 400);
                assert!((exact - sampled).abs() < 4e-3, "r {radius_px} offset {offset}: {exact} vs {sampled}");
            }
        }
    }

    #[test]
    fn disc_coverage_over_all_pixels_sums_to_the_disc_area() {
        for &(centre, radius_px) in
            &[(Vec2::new(0.3, 0.1), 3.7f32), (Vec2::new(0.5, 0.5), 0.4), (Vec2::new(0.0, 0.77), 9.0)]
        {
            let mut total = 0.0f64;
            for y in -12..12 {
                for x in -12..12 {
                    let pixel_centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    total += disc_pixel_coverage(pixel_centre - centre, radius_px) as f64;
                }
            }
            let area = std::f64::consts::PI * (radius_px as f64).powi(2);
            assert!((total - area).abs() < 1e-3 * area.max(1.0), "r {radius_px}: {total} vs {area}");
        }
    }

    #[test]
    fn bilinear_sampling_at_a_texel_centre_returns_that_texel() {
        let rgba: Vec<u8> = (0..4 * 3 * 2).map(|i| (i * 10) as u8).collect();
        let texture = RgbaView { width: 3, height: 2, rgba: &rgba };
        assert_eq!(bilinear_sample(&texture, Vec2::new(1.5, 1.5)), texel(&texture, 1, 1));
        let halfway = bilinear_sample(&texture, Vec2::new(1.0, 0.5));
        assert!((halfway - (texel(&texture, 0, 0) + texel(&texture, 1, 0)) / 2.0).abs().max_element() < 1e-6);
        // Outside the image the edge texels repeat.
        assert_eq!(bilinear_sample(&texture, Vec2::new(-7.0, 40.0)), texel(&texture, 0, 1));
    }
}
