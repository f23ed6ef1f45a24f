//! The CPU backend: a software rasteriser running the twins of the shader's functions.
//!
//! It resolves visibility first (every triangle writes depth and its index where it wins the
//! `greater` depth test, in draw order, so ties go to the earlier triangle as on a GPU) and then
//! runs `face_fragment` once per covered pixel, which gives the same image as shading every
//! fragment that passes the test. Both passes split the image into row bands, one per thread.

mod raster;
pub(crate) mod render_face;

use glam::{Vec2, Vec3};

use crate::frame::{self, FrameUniforms, MarkerInstance, TriangleCorners};
use crate::{Camera, RenderedImage, Scene};
use raster::{EdgeSetup, blend_over, perspective_weights, to_unorm8};
use render_face::{DepthView, FaceVarying, TriangleSetup};

/// Marks a pixel no triangle covers.
const NO_TRIANGLE: u32 = u32::MAX;

/// Rows per band below which a second thread does not pay for itself.
const MIN_ROWS_PER_BAND: usize = 64;

#[derive(Clone, Copy, Debug)]
struct RasterTriangle {
    edges: EdgeSetup,
    vertex: TriangleSetup,
    /// `near · (1/z of setup corner k) / area`: depth is Σ e_k · this.
    depth_per_edge: [f32; 3],
    /// 1/z of the setup corners, 1/cm.
    inverse_depth_per_cm: [f32; 3],
    /// The corner attributes in setup order.
    position_cm: [Vec3; 3],
    normal: [Vec3; 3],
    texcoord_px: [Vec2; 3],
}

impl RasterTriangle {
    fn new(frame: &FrameUniforms, corners: &TriangleCorners, width: usize, height: usize) -> Option<Self> {
        let vertex = render_face::face_vertex(frame, corners)?;
        let edges = EdgeSetup::new(&vertex.image_px, width, height)?;
        let order = edges.order;
        let inverse_depth_per_cm = order.map(|k| vertex.inverse_depth_per_cm[k]);
        let unit = edges.barycentric([1, 1, 1]);
        Some(Self {
            edges,
            vertex,
            depth_per_edge: [0, 1, 2].map(|k| frame.near_cm * inverse_depth_per_cm[k] * unit[k]),
            inverse_depth_per_cm,
            position_cm: order.map(|k| Vec3::from(corners.position_cm[k])),
            normal: order.map(|k| Vec3::from(corners.normal[k])),
            texcoord_px: order.map(|k| Vec2::from(corners.texcoord_px[k])),
        })
    }

    /// The fragment's interpolated inputs at pixel (i, j).
    fn varying_at(&self, i: i64, j: i64) -> FaceVarying {
        let barycentric = self.edges.barycentric(self.edges.edges_at(i, j));
        let w = perspective_weights(barycentric, self.inverse_depth_per_cm);
        FaceVarying {
            pixel_px: Vec2::new(i as f32 + 0.5, j as f32 + 0.5),
            world_cm: self.position_cm[0] * w[0] + self.position_cm[1] * w[1] + self.position_cm[2] * w[2],
            normal: self.normal[0] * w[0] + self.normal[1] * w[1] + self.normal[2] * w[2],
            texcoord_px: self.texcoord_px[0] * w[0] + self.texcoord_px[1] * w[1] + self.texcoord_px[2] * w[2],
        }
    }
}

/// Buffers kept between frames.
#[derive(Debug, Default)]
pub(crate) struct CpuRenderer {
    depth: Vec<f32>,
    triangle_ids: Vec<u32>,
    corners: Vec<TriangleCorners>,
    triangles: Vec<Option<RasterTriangle>>,
    markers: Vec<MarkerInstance>,
}

impl CpuRenderer {
    pub fn render(&mut self, camera: &Camera, scene: &Scene<'_>, image: &mut RenderedImage) {
        let (width, height) = (camera.width_px() as usize, camera.height_px() as usize);
        let frame = FrameUniforms::new(camera, scene);
        frame::triangle_corners(scene, &mut self.corners);
        frame::marker_instances(scene, &mut self.markers);

        self.triangles.clear();
        self.triangles.extend(self.corners.iter().map(|corners| RasterTriangle::new(&frame, corners, width, height)));

        self.depth.clear();
        self.depth.resize(width * height, 0.0);
        self.triangle_ids.clear();
        self.triangle_ids.resize(width * height, NO_TRIANGLE);
        image.width = width as u32;
        image.height = height as u32;
        image.rgba.resize(width * height * 4, 0);

        let bands = band_count(height);
        let rows_per_band = height.div_ceil(bands);
        let last_band = height.div_ceil(rows_per_band).saturating_sub(1);
        let texture = scene.texture.map(|t| t.image);
        let triangles = &self.triangles;
        let background = [scene.background[0], scene.background[1], scene.background[2], 255];
        let work = self
            .depth
            .chunks_mut(rows_per_band * width)
            .zip(self.triangle_ids.chunks_mut(rows_per_band * width))
            .zip(image.rgba.chunks_mut(rows_per_band * width * 4))
            .enumerate();
        std::thread::scope(|threads| {
            for (band, ((depth, ids), rgba)) in work {
                let first_row = band * rows_per_band;
                let frame = &frame;
                let texture = texture.as_ref();
                let mut job = move || {
                    resolve_visibility(triangles, first_row, width, depth, ids);
                    shade_band(frame, texture, triangles, first_row, width, ids, background, rgba);
                };
                // The calling thread takes the last band rather than wait idle.
                if band == last_band {
                    job();
                } else {
                    threads.spawn(job);
                }
            }
        });

        let face_depth = DepthView { width, depth: &self.depth };
        for marker in &self.markers {
            if let Some(disc) = render_face::marker_vertex(&frame, &face_depth, marker) {
                draw_marker(&disc, width, height, &mut image.rgba);
            }
        }
    }
}

fn band_count(height: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.min(height / MIN_ROWS_PER_BAND).max(1)
}

/// Depth test and write of every triangle, in order, over the rows of one band.
fn resolve_visibility(
    triangles: &[Option<RasterTriangle>],
    first_row: usize,
    width: usize,
    depth: &mut [f32],
    ids: &mut [u32],
) {
    let rows = first_row as i64..(first_row + depth.len() / width) as i64;
    for (t, triangle) in triangles.iter().enumerate() {
        let Some(triangle) = triangle else { continue };
        let k = triangle.depth_per_edge;
        triangle.edges.for_each_pixel(rows.clone(), |i, j, e| {
            let d = e[0] as f32 * k[0] + e[1] as f32 * k[1] + e[2] as f32 * k[2];
            let index = (j as usize - first_row) * width + i as usize;
            if d > depth[index] {
                depth[index] = d;
                ids[index] = t as u32;
            }
        });
    }
}

/// `face_fragment` for every covered pixel of one band; the background elsewhere.
#[allow(clippy::too_many_arguments)]
fn shade_band(
    frame: &FrameUniforms,
    texture: Option<&crate::RgbaView<'_>>,
    triangles: &[Option<RasterTriangle>],
    first_row: usize,
    width: usize,
    ids: &[u32],
    background: [u8; 4],
    rgba: &mut [u8],
) {
    let pixels: &mut [[u8; 4]] = bytemuck::cast_slice_mut(rgba);
    for (row, (ids, pixels)) in ids.chunks_exact(width).zip(pixels.chunks_exact_mut(width)).enumerate() {
        let j = (first_row + row) as i64;
        for (i, (&id, pixel)) in ids.iter().zip(pixels.iter_mut()).enumerate() {
            if id == NO_TRIANGLE {
                *pixel = background;
                continue;
            }
            let Some(triangle) = &triangles[id as usize] else {
                continue;
            };
            let input = triangle.varying_at(i as i64, j);
            let colour = render_face::face_fragment(frame, texture, &triangle.vertex.image_px, &input);
            *pixel = [to_unorm8(colour.x), to_unorm8(colour.y), to_unorm8(colour.z), 255];
        }
    }
}

/// Rasterises a marker's quad (every pixel within radius + 1 px of the centre on each axis)
/// and blends `marker_fragment` over the image.
fn draw_marker(disc: &render_face::MarkerVarying, width: usize, height: usize, rgba: &mut [u8]) {
    let extent = disc.radius_px + 1.0;
    let first = (disc.centre_px - Vec2::splat(extent)).floor().max(Vec2::ZERO);
    let last = (disc.centre_px + Vec2::splat(extent)).ceil().min(Vec2::new(width as f32 - 1.0, height as f32 - 1.0));
    for j in first.y as usize..=last.y as usize {
        for i in first.x as usize..=last.x as usize {
            let (colour, alpha) = render_face::marker_fragment(disc, Vec2::new(i as f32 + 0.5, j as f32 + 0.5));
            if alpha > 0.0 {
                let index = (j * width + i) * 4;
                blend_over(&mut rgba[index..index + 4], colour.to_array(), alpha);
            }
        }
    }
}
