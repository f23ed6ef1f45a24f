//! Renders the face mesh as a camera sees it: smooth-shaded or textured with a photograph,
//! with an optional wireframe and marker discs at chosen vertices, on the GPU (a wgpu render
//! pipeline, `shaders/render_face.wgsl`) or on its CPU twin (a software rasteriser with the
//! same functions under the same names, `src/cpu/render_face.rs`).
//!
//! * [`Camera`]: pinhole intrinsics and a world→camera pose, loaded from a camera file
//!   (`assets/camera/default.toml`) and used to [project](Camera::project) points.
//! * [`Scene`]: vertex positions (cm), triangles, colour or [texture](SceneTexture),
//!   [lighting](Lighting), [wireframe](Wireframe), [markers](Marker), background.
//! * [`Renderer`]: built for a [`gpu::Backend`]; [`Renderer::render`] returns a
//!   [`RenderedImage`] of RGBA bytes.
//!
//! Conventions. World space: cm, y up, the face looks along +z, x < 0 is the subject's right.
//! Camera space: OpenCV's (x right, y down, z forward). Images: pixels, origin at the top-left
//! corner, y down; pixel (i, j) covers [i, i + 1) × [j, j + 1) and rasterisation samples it at
//! its centre (i + 0.5, j + 0.5), so a vertex drawn as a marker lands where
//! [`Camera::project`] says. Colours are bytes used as they are, with no sRGB conversion.
//!
//! Per pixel covered by the mesh the colour is
//! `albedo · (ambient + diffuse · max(n · l, 0))`, with the albedo the base colour or the
//! bilinear texture sample at the perspective-interpolated texture coordinate, `n` the
//! perspective-interpolated area-weighted vertex normal turned towards the camera and `l`
//! the direction to the light; the wireframe is mixed over it by its anti-aliased coverage and
//! markers are blended over that by the exact area of the disc in each pixel.
//!
//! Architecture invariant: this crate does no file I/O (camera files are parsed from `&str`,
//! images are returned as bytes) and knows nothing about muscles or the tissue solver: it
//! takes positions and triangles.

mod camera;
mod cpu;
mod frame;
mod gpu_renderer;
mod renderer;
mod scene;

pub use camera::{Camera, CameraError, DEFAULT_CAMERA_TOML, Intrinsics, MAX_IMAGE_SIDE_PX, Pose};
pub use frame::{GUARD_BAND_PX, NEAR_PLANE_CM};
pub use renderer::{RenderError, Renderer};
pub use scene::{
    DEFAULT_BACKGROUND, DEFAULT_SKIN_COLOUR, Lighting, Marker, RenderedImage, RgbaView, Scene, SceneTexture, Wireframe,
    vertex_normals,
};
