//! The real face mesh, the backends to run on, and image comparisons (shared by the tests and
//! the examples).

// Each test binary uses a different part of this module.
#![allow(dead_code)]

use std::path::PathBuf;

use render::{Camera, RenderedImage, Renderer, Scene};

/// The MediaPipe canonical face mesh: 468 vertices (vertex i is landmark i), cm.
#[derive(Debug)]
pub struct FaceMesh {
    pub positions_cm: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// The OBJ's texture coordinates, [0, 1] with v up.
    pub uv: Vec<[f32; 2]>,
}

pub fn mesh_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/mediapipe-face/canonical_face_model.obj")
}

/// Reads the OBJ's `v`, `vt` and `f` lines. Not through tobj: it renumbers vertices in the
/// order the faces first use them, and vertex i must stay MediaPipe landmark i.
pub fn canonical_face() -> FaceMesh {
    let text = std::fs::read_to_string(mesh_path()).expect("the canonical face mesh is readable");
    let mut positions_cm = Vec::new();
    let mut texcoords = Vec::new();
    let mut corners = Vec::new();
    for line in text.lines() {
        let mut fields = line.split_whitespace();
        let numbers = |fields: std::str::SplitWhitespace<'_>| {
            fields.map(|f| f.parse::<f32>().expect("a number")).collect::<Vec<_>>()
        };
        match fields.next() {
            Some("v") => positions_cm.push(<[f32; 3]>::try_from(&numbers(fields)[..3]).unwrap()),
            Some("vt") => texcoords.push(<[f32; 2]>::try_from(&numbers(fields)[..2]).unwrap()),
            Some("f") => {
                let face: Vec<(u32, u32)> = fields
                    .map(|f| {
                        let mut parts = f.split('/').map(|i| i.parse::<u32>().expect("an index") - 1);
                        let v = parts.next().unwrap();
                        (v, parts.next().unwrap_or(v))
                    })
                    .collect();
                assert_eq!(face.len(), 3, "the mesh is triangulated");
                corners.push(face);
            }
            _ => {}
        }
    }
    let mut uv = vec![[0.0; 2]; positions_cm.len()];
    for &(v, t) in corners.iter().flatten() {
        uv[v as usize] = texcoords[t as usize];
    }
    let triangles = corners.iter().map(|f| [f[0].0, f[1].0, f[2].0]).collect();
    assert_eq!(positions_cm.len(), 468);
    FaceMesh { positions_cm, triangles, uv }
}

/// The CPU backend, and the GPU one when there is an adapter (always in CI).
pub fn backends() -> Vec<(&'static str, gpu::Backend)> {
    let mut backends = vec![("cpu", gpu::Backend::Cpu)];
    if let Some(context) = gpu::GpuContext::for_tests() {
        backends.push(("gpu", gpu::Backend::Gpu(context)));
    }
    backends
}

pub fn render(backend: gpu::Backend, camera: &Camera, scene: &Scene<'_>) -> RenderedImage {
    Renderer::new(backend).render(camera, scene).expect("the scene renders")
}

/// Writes an image as a PNG into `folder` (for a look when a test fails, or from an example).
pub fn save_png(image: &RenderedImage, folder: &std::path::Path, name: &str) -> PathBuf {
    let path = folder.join(format!("{name}.png"));
    image::save_buffer(&path, &image.rgba, image.width, image.height, image::ExtendedColorType::Rgba8)
        .expect("png written");
    path
}

/// Per-channel differences between two images of the same size.
#[derive(Debug)]
pub struct ImageDifference {
    /// Mean |a − b| over all RGB channels of all pixels, in 8-bit levels.
    pub mean_levels: f64,
    /// Largest |a − b| of any channel, in levels.
    pub max_levels: u8,
    /// Fraction of pixels whose three channels all differ by at most `tolerance` levels.
    pub fraction_within: f64,
}

pub fn difference(a: &RenderedImage, b: &RenderedImage, tolerance: u8) -> ImageDifference {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut sum = 0u64;
    let mut max = 0u8;
    let mut within = 0usize;
    for (pa, pb) in a.rgba.chunks_exact(4).zip(b.rgba.chunks_exact(4)) {
        let d = [0, 1, 2].map(|c| pa[c].abs_diff(pb[c]));
        sum += d.iter().map(|&x| x as u64).sum::<u64>();
        max = max.max(d[0].max(d[1]).max(d[2]));
        within += usize::from(d.iter().all(|&x| x <= tolerance));
    }
    let pixels = (a.width * a.height) as usize;
    ImageDifference {
        mean_levels: sum as f64 / (3 * pixels) as f64,
        max_levels: max,
        fraction_within: within as f64 / pixels as f64,
    }
}
