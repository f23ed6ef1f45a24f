//! Synthetic marker sequences with ground truth, for tests and benchmarks.
//!
//! A [`SequenceSpec`] says what happens over the frames: muscle vectors and head poses as
//! keyframed [`Curve`]s (linear between keyframes), the markers, and what the camera does to
//! the image (illumination, blur, sensor noise, all deterministic from a seed). A
//! [`Generator`] turns it into [`SyntheticFrame`]s one at a time, so a long sequence never
//! sits in memory.
//!
//! Per frame `k`:
//!
//! 1. The muscle vector `muscles.at(k)` is settled from rest (in batches of
//!    [`SETTLE_BATCH_FRAMES`] frames; a frame whose vector equals an already settled one
//!    reuses its state). Settling from rest rather than from the previous frame makes frame
//!    `k` the same whatever sequence it is part of.
//! 2. The skin is moved rigidly by the head pose: `p' = R (p − pivot) + pivot + t`, with
//!    `R = R_y(yaw) · R_x(pitch) · R_z(roll)` in world space (y up, the face looking along +z;
//!    see [`HeadPose`]).
//! 3. The face is rendered with a marker disc at each marker vertex (hidden ones are not
//!    drawn), then in image space, in the order light reaches the sensor: the illumination
//!    gain `gain · (1 + gradient · (u − ½))` with `u = (x + ½) / width`, the blur, and
//!    Gaussian noise of σ grey levels per channel, rounded and clamped to bytes.
//!
//! Ground truth per frame ([`GroundTruth`]): the muscle vector, the head pose, every posed
//! skin vertex in cm, its camera projection in px (origin top-left, y down, pixel centres at
//! half integers, as [`render::Camera::project`] gives it) and whether the camera sees it.
//!
//! Noise of frame `k`, row `y` comes from its own generator seeded by `(seed, k, y)`, so
//! frames can be made in any order and rows in parallel with the same pixels.

mod curves;
mod degradation;
mod head;

pub use curves::{Curve, Interpolate, Keyframe, mix, ramp_keyframes, ramp_there_and_back, ramp_tour, ramp_tour_frames};
pub use degradation::{Blur, Illumination};
pub use head::{HeadPose, head_sway};

use crate::output::PngEffort;
use degradation::degrade;
use face::{Face, MuscleVector};
use glam::Vec3;
use rayon::prelude::*;
use render::{Camera, Marker, RenderError, Renderer, Scene};
use std::collections::VecDeque;
use tissue::{SolveError, Solver};

/// Frames settled in one solver batch: large enough to fill a GPU, small enough that the
/// states of one batch (about 34 KB each for the default face) stay small.
pub const SETTLE_BATCH_FRAMES: usize = 32;

/// A green that the default marker detector ([`markers::MarkerColour::GREEN`]) finds: hue
/// about 128°, saturation 0.8, RGB bytes.
pub const MARKER_GREEN: [u8; 3] = [40, 200, 70];

/// Default marker disc radius, px: about 2 mm on the default face at the default camera.
pub const DEFAULT_MARKER_RADIUS_PX: f32 = 3.0;

/// Default centre of head rotation, world cm: on the midline, level with the camera target, at
/// the back of the default mesh, 9.5 cm behind the nose tip (roughly where a head turns).
pub const DEFAULT_HEAD_PIVOT_CM: [f32; 3] = [0.0, -0.57, -2.0];

/// Why a sequence cannot be generated.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// The specification is inconsistent.
    #[error("invalid sequence: {0}")]
    Spec(String),
    /// The tissue solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The render failed.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// The marker discs drawn on the skin.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerStyle {
    /// Mesh vertices that carry a marker (usually the feature points).
    pub vertices: Vec<u32>,
    /// Disc colour, RGB bytes. Default [`MARKER_GREEN`].
    pub colour: [u8; 3],
    /// Disc radius, px. Default [`DEFAULT_MARKER_RADIUS_PX`].
    pub radius_px: f32,
}

impl MarkerStyle {
    /// Green discs of the default radius at `vertices`.
    pub fn green(vertices: Vec<u32>) -> Self {
        Self { vertices, colour: MARKER_GREEN, radius_px: DEFAULT_MARKER_RADIUS_PX }
    }
}

/// Everything about a synthetic sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceSpec {
    /// Number of frames.
    pub frame_count: usize,
    /// Muscle vector per frame.
    pub muscles: Curve<MuscleVector>,
    /// Head pose per frame.
    pub head: Curve<HeadPose>,
    /// Centre of head rotation, world cm. Default [`DEFAULT_HEAD_PIVOT_CM`].
    pub head_pivot_cm: [f32; 3],
    /// Illumination per frame.
    pub illumination: Curve<Illumination>,
    /// Blur.
    pub blur: Blur,
    /// Sensor noise: standard deviation of the Gaussian added to each channel, in grey levels
    /// of 0–255.
    pub noise_sigma_levels: f32,
    /// The markers.
    pub markers: MarkerStyle,
    /// Seed of the noise.
    pub seed: u64,
}

impl SequenceSpec {
    /// `frame_count` frames of the neutral face, still, with `markers`, as rendered (no
    /// illumination change, blur or noise), seed 0.
    pub fn still(face: &Face, markers: MarkerStyle, frame_count: usize) -> Self {
        Self {
            frame_count,
            muscles: Curve::constant(MuscleVector::neutral(&face.layout)),
            head: Curve::constant(HeadPose::REST),
            head_pivot_cm: DEFAULT_HEAD_PIVOT_CM,
            illumination: Curve::constant(Illumination::default()),
            blur: Blur::None,
            noise_sigma_levels: 0.0,
            markers,
            seed: 0,
        }
    }

    fn validate(&self, face: &Face) -> Result<(), SynthError> {
        let muscle_count = face.layout.len();
        if let Some(k) = self.muscles.keyframes().iter().find(|k| k.value.contractions.len() != muscle_count) {
            return Err(SynthError::Spec(format!(
                "the muscle keyframe at frame {} has {} contractions, the face has {muscle_count} muscles",
                k.frame,
                k.value.contractions.len()
            )));
        }
        let vertex_count = face.tissue.surface_count();
        if let Some(v) = self.markers.vertices.iter().find(|&&v| v as usize >= vertex_count) {
            return Err(SynthError::Spec(format!("marker vertex {v} is past the face's {vertex_count} vertices")));
        }
        if !(self.noise_sigma_levels.is_finite() && self.noise_sigma_levels >= 0.0) {
            return Err(SynthError::Spec(format!("noise σ {} is not a non-negative number", self.noise_sigma_levels)));
        }
        if let Blur::Gaussian { sigma_px } = self.blur
            && !sigma_px.is_finite()
        {
            return Err(SynthError::Spec(format!("blur σ {sigma_px} px is not finite")));
        }
        Ok(())
    }
}

/// What a frame really shows.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    /// Frame index, from 0.
    pub frame: usize,
    /// The muscle vector the face was settled for.
    pub muscles: MuscleVector,
    /// The head pose.
    pub head: HeadPose,
    /// The illumination.
    pub illumination: Illumination,
    /// Every skin vertex after the head pose, world cm.
    pub vertices_cm: Vec<[f32; 3]>,
    /// Every skin vertex's camera projection, px (origin top-left, y down); `None` behind the
    /// camera. Hidden vertices project too.
    pub vertices_px: Vec<Option<[f32; 2]>>,
    /// Per skin vertex, whether the camera sees it: no triangle of the skin crosses its line
    /// of sight more than the scene's marker depth tolerance in front of it (see
    /// [`visible_from`]). Markers are drawn on exactly such vertices, up to the difference
    /// between depth along the optical axis and distance along the line of sight.
    pub visible: Vec<bool>,
}

/// Per vertex, whether the segment from `eye_cm` to it is free of triangles (other than the
/// vertex's own) except within `tolerance_cm` of the vertex: a ray cast per vertex against
/// every triangle (Möller–Trumbore), in parallel over the vertices.
pub fn visible_from(
    eye_cm: [f32; 3],
    positions_cm: &[[f32; 3]],
    triangles: &[[u32; 3]],
    tolerance_cm: f32,
) -> Vec<bool> {
    let eye = Vec3::from(eye_cm);
    let corners: Vec<[Vec3; 3]> = triangles.iter().map(|t| t.map(|v| Vec3::from(positions_cm[v as usize]))).collect();
    (0..positions_cm.len() as u32)
        .into_par_iter()
        .map(|v| {
            let ray = Vec3::from(positions_cm[v as usize]) - eye;
            let length = ray.length();
            if length <= tolerance_cm {
                return true;
            }
            let t_max = 1.0 - tolerance_cm / length;
            !triangles.iter().zip(&corners).any(|(tri, &[a, b, c])| {
                if tri.contains(&v) {
                    return false;
                }
                let (e1, e2) = (b - a, c - a);
                let h = ray.cross(e2);
                let det = e1.dot(h);
                if det.abs() < 1e-12 {
                    return false;
                }
                let s = eye - a;
                let u = s.dot(h) / det;
                if !(0.0..=1.0).contains(&u) {
                    return false;
                }
                let q = s.cross(e1);
                let w = ray.dot(q) / det;
                if w < 0.0 || u + w > 1.0 {
                    return false;
                }
                let t = e2.dot(q) / det;
                t > 0.0 && t < t_max
            })
        })
        .collect()
}

/// An 8-bit RGB image, rows from the top, no padding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width · height · 3` bytes.
    pub rgb: Vec<u8>,
}

impl RgbImage {
    /// A view for the marker detector.
    pub fn view(&self) -> markers::RgbView<'_> {
        markers::RgbView::new(self.width as usize, self.height as usize, &self.rgb)
            .expect("an RgbImage holds width · height · 3 bytes")
    }

    /// The RGB bytes of pixel (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The image as PNG bytes, small (these frames are kept as samples).
    pub fn encode_png(&self) -> Result<Vec<u8>, image::ImageError> {
        crate::output::png_bytes(&self.rgb, self.width, self.height, image::ExtendedColorType::Rgb8, PngEffort::Small)
    }
}

/// One generated frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntheticFrame {
    /// The camera image.
    pub image: RgbImage,
    /// What it shows.
    pub truth: GroundTruth,
}

/// Makes synthetic frames of one face through one camera; keeps its solver and renderer
/// between sequences.
#[derive(Debug)]
pub struct Generator {
    face: Face,
    camera: Camera,
    solver: Solver,
    renderer: Renderer,
}

impl Generator {
    /// A generator solving and rendering on `backend`.
    pub fn new(face: Face, camera: Camera, backend: gpu::Backend) -> Self {
        let solver = Solver::new(face.tissue.clone(), backend);
        Self { face, camera, solver, renderer: Renderer::new(backend) }
    }

    /// The face.
    pub fn face(&self) -> &Face {
        &self.face
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The frames of `spec`, made one at a time as the iterator is advanced (settled a batch
    /// ahead). After an error the iterator ends.
    pub fn frames<'a>(&'a mut self, spec: &'a SequenceSpec) -> Frames<'a> {
        let invalid = spec.validate(&self.face).err();
        Frames { generator: self, spec, next_frame: 0, settled: VecDeque::new(), last_settled: None, failed: invalid }
    }

    /// Calls `each_frame` with every frame of `spec` in order, stopping at the first error.
    pub fn generate<E: From<SynthError>>(
        &mut self,
        spec: &SequenceSpec,
        mut each_frame: impl FnMut(SyntheticFrame) -> Result<(), E>,
    ) -> Result<(), E> {
        for frame in self.frames(spec) {
            each_frame(frame?)?;
        }
        Ok(())
    }

    /// Poses, renders and degrades one settled frame.
    fn make_frame(
        &mut self,
        spec: &SequenceSpec,
        frame: usize,
        surface_cm: &[[f32; 3]],
    ) -> Result<SyntheticFrame, SynthError> {
        let head = spec.head.at(frame);
        let illumination = spec.illumination.at(frame);
        let vertices_cm = head.apply(surface_cm, spec.head_pivot_cm);
        let vertices_px = self.camera.project_points(&vertices_cm);
        let markers: Vec<Marker> = spec
            .markers
            .vertices
            .iter()
            .map(|&vertex| Marker { vertex, colour: spec.markers.colour, radius_px: spec.markers.radius_px })
            .collect();
        let mut scene = Scene::new(&vertices_cm, &self.face.tissue.surface.triangles);
        scene.markers = &markers;
        let rendered = self.renderer.render(&self.camera, &scene)?;
        let image = degrade(&rendered, spec, frame, illumination);
        let visible = visible_from(
            self.camera.eye_cm(),
            &vertices_cm,
            &self.face.tissue.surface.triangles,
            scene.marker_depth_tolerance_cm,
        );
        let truth = GroundTruth {
            frame,
            muscles: spec.muscles.at(frame),
            head,
            illumination,
            vertices_cm,
            vertices_px,
            visible,
        };
        Ok(SyntheticFrame { image, truth })
    }
}

/// The frames of a sequence; see [`Generator::frames`].
#[derive(Debug)]
pub struct Frames<'a> {
    generator: &'a mut Generator,
    spec: &'a SequenceSpec,
    next_frame: usize,
    /// Skin positions of the frames settled ahead, from `next_frame` on.
    settled: VecDeque<std::sync::Arc<Vec<[f32; 3]>>>,
    /// The last settled vector and its skin, so that held expressions are settled once.
    last_settled: Option<(MuscleVector, std::sync::Arc<Vec<[f32; 3]>>)>,
    failed: Option<SynthError>,
}

impl Frames<'_> {
    /// Settles the next batch of frames, each distinct muscle vector once.
    fn settle_ahead(&mut self) -> Result<(), SynthError> {
        let face = &self.generator.face;
        let end = (self.next_frame + SETTLE_BATCH_FRAMES).min(self.spec.frame_count);
        let vectors: Vec<MuscleVector> = (self.next_frame..end).map(|k| self.spec.muscles.at(k)).collect();
        let mut distinct: Vec<MuscleVector> = Vec::new();
        // Per frame: `Ok(i)` the i-th distinct vector to settle, `Err(())` the last settled one.
        let mut sources: Vec<Result<usize, ()>> = Vec::with_capacity(vectors.len());
        for vector in &vectors {
            if self.last_settled.as_ref().is_some_and(|(v, _)| v == vector) {
                sources.push(Err(()));
            } else if let Some(i) = distinct.iter().position(|d| d == vector) {
                sources.push(Ok(i));
            } else {
                distinct.push(vector.clone());
                sources.push(Ok(distinct.len() - 1));
            }
        }
        let states = face.settle_from_rest(&mut self.generator.solver, &distinct)?;
        let surfaces: Vec<std::sync::Arc<Vec<[f32; 3]>>> =
            states.iter().map(|s| std::sync::Arc::new(s.surface_cm(&face.tissue).to_vec())).collect();
        for source in sources {
            let surface = match source {
                Ok(i) => surfaces[i].clone(),
                Err(()) => self.last_settled.as_ref().expect("checked above").1.clone(),
            };
            self.settled.push_back(surface);
        }
        if let (Some(vector), Some(surface)) = (vectors.last(), self.settled.back()) {
            self.last_settled = Some((vector.clone(), surface.clone()));
        }
        Ok(())
    }
}

impl Iterator for Frames<'_> {
    type Item = Result<SyntheticFrame, SynthError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(error) = self.failed.take() {
            self.next_frame = self.spec.frame_count;
            return Some(Err(error));
        }
        if self.next_frame >= self.spec.frame_count {
            return None;
        }
        if self.settled.is_empty()
            && let Err(error) = self.settle_ahead()
        {
            self.next_frame = self.spec.frame_count;
            return Some(Err(error));
        }
        let surface = self.settled.pop_front().expect("settled ahead");
        let frame = self.next_frame;
        self.next_frame += 1;
        let result = self.generator.make_frame(self.spec, frame, &surface);
        if result.is_err() {
            self.next_frame = self.spec.frame_count;
        }
        Some(result)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.spec.frame_count - self.next_frame.min(self.spec.frame_count);
        (left, Some(left))
    }
}
