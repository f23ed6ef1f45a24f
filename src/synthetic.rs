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

use crate::patterns::Rng;
use face::{Face, MuscleVector};
use glam::{Mat3, Vec3};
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

/// Values that can be keyframed: linear interpolation between two of them.
pub trait Interpolate: Clone {
    /// `self` at `t = 0`, `other` at `t = 1`, linear in between.
    fn lerp(&self, other: &Self, t: f32) -> Self;
}

impl Interpolate for MuscleVector {
    fn lerp(&self, other: &Self, t: f32) -> Self {
        let contractions = self.contractions.iter().zip(&other.contractions).map(|(a, b)| a + (b - a) * t).collect();
        Self { contractions, jaw: self.jaw + (other.jaw - self.jaw) * t }
    }
}

/// A value at a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe<T> {
    /// Frame index, from 0.
    pub frame: usize,
    /// The value there.
    pub value: T,
}

/// A keyframed curve over frame indices: linear between keyframes, held constant before the
/// first and after the last.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve<T> {
    keyframes: Vec<Keyframe<T>>,
}

impl<T: Interpolate> Curve<T> {
    /// The same value at every frame.
    pub fn constant(value: T) -> Self {
        Self { keyframes: vec![Keyframe { frame: 0, value }] }
    }

    /// A curve through `keyframes`, which must be non-empty with strictly increasing frames.
    pub fn new(keyframes: Vec<Keyframe<T>>) -> Result<Self, SynthError> {
        if keyframes.is_empty() {
            return Err(SynthError::Spec("a curve needs at least one keyframe".into()));
        }
        if let Some(pair) = keyframes.windows(2).find(|w| w[1].frame <= w[0].frame) {
            return Err(SynthError::Spec(format!(
                "keyframes must have increasing frames, found {} after {}",
                pair[1].frame, pair[0].frame
            )));
        }
        Ok(Self { keyframes })
    }

    /// The keyframes, in frame order.
    pub fn keyframes(&self) -> &[Keyframe<T>] {
        &self.keyframes
    }

    /// The value at `frame`.
    pub fn at(&self, frame: usize) -> T {
        let after = self.keyframes.partition_point(|k| k.frame <= frame);
        if after == 0 {
            return self.keyframes[0].value.clone();
        }
        let before = &self.keyframes[after - 1];
        match self.keyframes.get(after) {
            None => before.value.clone(),
            Some(next) => {
                let t = (frame - before.frame) as f32 / (next.frame - before.frame) as f32;
                before.value.lerp(&next.value, t)
            }
        }
    }
}

/// Neutral at frame `start`, rising linearly to `peak` over `rise_frames`, held for
/// `hold_frames`, back to neutral over `fall_frames`. Each of the three spans is at least one
/// frame long.
pub fn ramp_keyframes(
    neutral: &MuscleVector,
    peak: &MuscleVector,
    start: usize,
    rise_frames: usize,
    hold_frames: usize,
    fall_frames: usize,
) -> Vec<Keyframe<MuscleVector>> {
    let top = start + rise_frames.max(1);
    let end_of_hold = top + hold_frames;
    let mut keys =
        vec![Keyframe { frame: start, value: neutral.clone() }, Keyframe { frame: top, value: peak.clone() }];
    if end_of_hold > top {
        keys.push(Keyframe { frame: end_of_hold, value: peak.clone() });
    }
    keys.push(Keyframe { frame: end_of_hold + fall_frames.max(1), value: neutral.clone() });
    keys
}

/// Neutral → `peak` → neutral over `frame_count` frames (at least 3): frame 0 and the last
/// frame are neutral; the rise and the fall take 40 % of the frames each and the peak is held
/// in between.
pub fn ramp_there_and_back(neutral: &MuscleVector, peak: &MuscleVector, frame_count: usize) -> Curve<MuscleVector> {
    Curve { keyframes: ramp_segment(neutral, peak, 0, frame_count.max(3)) }
}

/// Keyframes of one there-and-back ramp over frames `start..start + frame_count`.
fn ramp_segment(
    neutral: &MuscleVector,
    peak: &MuscleVector,
    start: usize,
    frame_count: usize,
) -> Vec<Keyframe<MuscleVector>> {
    let span = frame_count - 1;
    let rise = ((span as f32 * 0.4).round() as usize).max(1);
    let fall = rise.min(span.saturating_sub(rise)).max(1);
    let hold = span.saturating_sub(rise + fall);
    ramp_keyframes(neutral, peak, start, rise, hold, fall)
}

/// One there-and-back ramp per peak, back to back, `frames_each` frames (at least 3) per
/// ramp, the neutral frame between two ramps shared: `1 + peaks.len() · (frames_each − 1)`
/// frames in all, starting and ending neutral.
pub fn ramp_tour(neutral: &MuscleVector, peaks: &[MuscleVector], frames_each: usize) -> Curve<MuscleVector> {
    let frames_each = frames_each.max(3);
    let mut keyframes: Vec<Keyframe<MuscleVector>> = vec![Keyframe { frame: 0, value: neutral.clone() }];
    for (k, peak) in peaks.iter().enumerate() {
        let segment = ramp_segment(neutral, peak, k * (frames_each - 1), frames_each);
        keyframes.extend(segment.into_iter().skip(1));
    }
    Curve { keyframes }
}

/// Frames a [`ramp_tour`] of `peak_count` peaks takes.
pub fn ramp_tour_frames(peak_count: usize, frames_each: usize) -> usize {
    1 + peak_count * (frames_each.max(3) - 1)
}

/// The weighted sum `Σ wᵢ vᵢ` of muscle vectors, each contraction and the jaw clamped to
/// [0, 1]: a mixture of expressions. All vectors must have the same length.
pub fn mix(parts: &[(&MuscleVector, f32)]) -> MuscleVector {
    let len = parts.first().map_or(0, |(v, _)| v.contractions.len());
    let mut out = MuscleVector { contractions: vec![0.0; len], jaw: 0.0 };
    for (vector, weight) in parts {
        assert_eq!(vector.contractions.len(), len, "mixed muscle vectors must have the same length");
        for (o, c) in out.contractions.iter_mut().zip(&vector.contractions) {
            *o += weight * c;
        }
        out.jaw += weight * vector.jaw;
    }
    for c in &mut out.contractions {
        *c = c.clamp(0.0, 1.0);
    }
    out.jaw = out.jaw.clamp(0.0, 1.0);
    out
}

/// A rigid head pose relative to the rest face: rotation `R = R_y(yaw) · R_x(pitch) ·
/// R_z(roll)` about a pivot, then a translation. World space: x towards the subject's left,
/// y up, z out of the face towards the camera; positive yaw turns the nose towards +x (the
/// subject's left, image right), positive pitch tips it down, positive roll turns it
/// counter-clockwise in the image of a camera in front of the face.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeadPose {
    /// Rotation about the world y axis, rad.
    pub yaw_rad: f32,
    /// Rotation about the world x axis, rad.
    pub pitch_rad: f32,
    /// Rotation about the world z axis, rad.
    pub roll_rad: f32,
    /// Translation after the rotation, world cm.
    pub translation_cm: [f32; 3],
}

impl HeadPose {
    /// The rest pose: no rotation, no translation.
    pub const REST: Self = Self { yaw_rad: 0.0, pitch_rad: 0.0, roll_rad: 0.0, translation_cm: [0.0; 3] };

    /// `R = R_y(yaw) · R_x(pitch) · R_z(roll)`.
    pub fn rotation(&self) -> Mat3 {
        Mat3::from_rotation_y(self.yaw_rad)
            * Mat3::from_rotation_x(self.pitch_rad)
            * Mat3::from_rotation_z(self.roll_rad)
    }

    /// `R (p − pivot) + pivot + t` for every point, cm.
    pub fn apply(&self, points_cm: &[[f32; 3]], pivot_cm: [f32; 3]) -> Vec<[f32; 3]> {
        let (rotation, pivot, t) = (self.rotation(), Vec3::from(pivot_cm), Vec3::from(self.translation_cm));
        points_cm.iter().map(|&p| (rotation * (Vec3::from(p) - pivot) + pivot + t).to_array()).collect()
    }
}

impl Interpolate for HeadPose {
    fn lerp(&self, other: &Self, t: f32) -> Self {
        let l = |a: f32, b: f32| a + (b - a) * t;
        Self {
            yaw_rad: l(self.yaw_rad, other.yaw_rad),
            pitch_rad: l(self.pitch_rad, other.pitch_rad),
            roll_rad: l(self.roll_rad, other.roll_rad),
            translation_cm: [0, 1, 2].map(|i| l(self.translation_cm[i], other.translation_cm[i])),
        }
    }
}

/// A gentle sway over `frame_count` frames, one keyframe per frame: each component of
/// `amplitude` times a sine of `cycles` periods over the sequence, each with its own phase,
/// starting from the rest pose at frame 0 (all sines start at 0).
pub fn head_sway(frame_count: usize, amplitude: HeadPose, cycles: f32) -> Curve<HeadPose> {
    let span = frame_count.saturating_sub(1).max(1) as f32;
    let keyframes = (0..frame_count.max(1))
        .map(|k| {
            let phase = std::f32::consts::TAU * cycles * k as f32 / span;
            // Different frequencies so the motion is not a straight line in pose space.
            let s = |multiple: f32| (phase * multiple).sin();
            let value = HeadPose {
                yaw_rad: amplitude.yaw_rad * s(1.0),
                pitch_rad: amplitude.pitch_rad * s(1.5),
                roll_rad: amplitude.roll_rad * s(0.5),
                translation_cm: [
                    amplitude.translation_cm[0] * s(0.75),
                    amplitude.translation_cm[1] * s(1.25),
                    amplitude.translation_cm[2] * s(0.5),
                ],
            };
            Keyframe { frame: k, value }
        })
        .collect();
    Curve { keyframes }
}

/// Scene illumination as the camera records it: each pixel scaled by
/// `gain · (1 + left_right_gradient · (u − ½))`, `u = (x + ½) / width` from the left edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Illumination {
    /// Global gain, unitless (1 = as rendered).
    pub gain: f32,
    /// Relative change of the gain from the left edge to the right edge, unitless (0.4: the
    /// right edge 40 % brighter than the left, the centre unchanged).
    pub left_right_gradient: f32,
}

impl Default for Illumination {
    /// As rendered: gain 1, no gradient.
    fn default() -> Self {
        Self { gain: 1.0, left_right_gradient: 0.0 }
    }
}

impl Interpolate for Illumination {
    fn lerp(&self, other: &Self, t: f32) -> Self {
        Self {
            gain: self.gain + (other.gain - self.gain) * t,
            left_right_gradient: self.left_right_gradient + (other.left_right_gradient - self.left_right_gradient) * t,
        }
    }
}

/// Optical blur, applied separably with the edge pixels repeated outside the image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Blur {
    /// Sharp.
    #[default]
    None,
    /// The mean over a (2r + 1) × (2r + 1) square.
    Box {
        /// Half-width r, px.
        radius_px: u32,
    },
    /// A Gaussian of standard deviation σ, truncated at ⌈3σ⌉.
    Gaussian {
        /// σ, px.
        sigma_px: f32,
    },
}

impl Blur {
    /// The normalised 1D kernel, centre in the middle; `None` when the blur does nothing.
    fn kernel(&self) -> Option<Vec<f32>> {
        let weights: Vec<f32> = match *self {
            Blur::None | Blur::Box { radius_px: 0 } => return None,
            Blur::Gaussian { sigma_px } if sigma_px <= 0.0 => return None,
            Blur::Box { radius_px } => vec![1.0; 2 * radius_px as usize + 1],
            Blur::Gaussian { sigma_px } => {
                let radius = (3.0 * sigma_px).ceil() as i32;
                (-radius..=radius).map(|i| (-0.5 * (i as f32 / sigma_px).powi(2)).exp()).collect()
            }
        };
        let sum: f32 = weights.iter().sum();
        Some(weights.into_iter().map(|w| w / sum).collect())
    }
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

    /// The image as PNG bytes (best compression, adaptive filters).
    pub fn encode_png(&self) -> Result<Vec<u8>, image::ImageError> {
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        let mut bytes = Vec::new();
        let encoder = PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive);
        image::ImageEncoder::write_image(encoder, &self.rgb, self.width, self.height, image::ExtendedColorType::Rgb8)?;
        Ok(bytes)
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

/// Illumination, blur and noise on a rendered frame; see the module docs.
fn degrade(
    rendered: &render::RenderedImage,
    spec: &SequenceSpec,
    frame: usize,
    illumination: Illumination,
) -> RgbImage {
    let (width, height) = (rendered.width as usize, rendered.height as usize);
    let mut pixels: Vec<f32> = rendered
        .rgba
        .chunks_exact(4)
        .enumerate()
        .flat_map(|(i, p)| {
            let u = ((i % width) as f32 + 0.5) / width as f32;
            let gain = illumination.gain * (1.0 + illumination.left_right_gradient * (u - 0.5));
            [p[0], p[1], p[2]].map(|c| c as f32 * gain)
        })
        .collect();
    if let Some(kernel) = spec.blur.kernel() {
        pixels = convolve_rows(&pixels, width, &kernel);
        pixels = convolve_columns(&pixels, width, height, &kernel);
    }
    let sigma = spec.noise_sigma_levels;
    let rgb = pixels
        .par_chunks(width * 3)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let mut rng = Rng::new(noise_seed(spec.seed, frame, y));
            let mut spare: Option<f32> = None;
            row.iter()
                .map(move |&value| {
                    let noise = if sigma > 0.0 { sigma * standard_normal(&mut rng, &mut spare) } else { 0.0 };
                    (value + noise).round().clamp(0.0, 255.0) as u8
                })
                .collect::<Vec<u8>>()
        })
        .collect();
    RgbImage { width: rendered.width, height: rendered.height, rgb }
}

/// A seed per (sequence seed, frame, row), mixed so that neighbouring rows and frames get
/// unrelated streams.
fn noise_seed(seed: u64, frame: usize, row: usize) -> u64 {
    let mut z =
        seed ^ (frame as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (row as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal by Box–Muller, both values of each pair used.
fn standard_normal(rng: &mut Rng, spare: &mut Option<f32>) -> f32 {
    if let Some(z) = spare.take() {
        return z;
    }
    let radius = (-2.0 * (1.0 - rng.unit()).ln()).sqrt();
    let (sin, cos) = (std::f32::consts::TAU * rng.unit()).sin_cos();
    *spare = Some(radius * sin);
    radius * cos
}

/// Each row of an interleaved RGB image convolved with `kernel`, edges repeated.
fn convolve_rows(pixels: &[f32], width: usize, kernel: &[f32]) -> Vec<f32> {
    let radius = (kernel.len() / 2) as isize;
    pixels
        .par_chunks(width * 3)
        .flat_map_iter(|row| {
            (0..width * 3).map(move |i| {
                let (x, channel) = ((i / 3) as isize, i % 3);
                kernel
                    .iter()
                    .enumerate()
                    .map(|(k, w)| {
                        let xs = (x + k as isize - radius).clamp(0, width as isize - 1) as usize;
                        w * row[xs * 3 + channel]
                    })
                    .sum::<f32>()
            })
        })
        .collect()
}

/// Each column of an interleaved RGB image convolved with `kernel`, edges repeated.
fn convolve_columns(pixels: &[f32], width: usize, height: usize, kernel: &[f32]) -> Vec<f32> {
    let radius = (kernel.len() / 2) as isize;
    let stride = width * 3;
    (0..height)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..stride).map(move |i| {
                kernel
                    .iter()
                    .enumerate()
                    .map(|(k, w)| {
                        let ys = (y as isize + k as isize - radius).clamp(0, height as isize - 1) as usize;
                        w * pixels[ys * stride + i]
                    })
                    .sum::<f32>()
            })
        })
        .collect()
}
