//! The main job: 2D points per frame in, muscle curves and a regenerated face out.
//!
//! Per frame: remove the head motion (an affine camera fitted on points that expressions move
//! little), take every point's displacement from the neutral frame, normalise it in the §3-5
//! axes of the neutral frame, run the three region networks, refine their estimate against
//! the measured displacements (see [`crate::refine`]), settle the tissue for the resulting
//! muscle vector (warm-started from the last frame of the batch before, carried by the jaw),
//! project the regenerated skin through the model camera and the neutral fit, put the head
//! motion back, and measure the distance to what was seen at the feature points.

use crate::fitting::{
    Affine2, AffineCamera, HeadMotion, POSE_PRIOR_WEIGHT, Pinhole, RigidPose, STABLE_VERTICES, fit_similarity,
};
use crate::networks::Estimator;
use crate::normalise::{AxesError, FaceAxes};
use crate::refine::{RefineParams, Refinement};
use face::{Face, FeaturePoints, LinearResponse, MuscleVector};
use glam::{Vec2, Vec3};
use render::Camera;
use std::collections::BTreeMap;
use std::sync::Arc;
use tissue::{Drive, SolveError, Solver, TissueState};

/// Everything estimation is tuned by, with the values it was measured with
/// ([`EstimateParams::default`]). The CLI, the open test and the editor all estimate through
/// one of these.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateParams {
    /// The input frame that shows the neutral face.
    pub neutral_frame: usize,
    /// Frames per second of the input: each frame's time, for the smoothing filter and the
    /// report.
    pub fps: f32,
    /// Smooth the muscle curves with a One-Euro filter.
    pub smoothing: Option<OneEuroParams>,
    /// Refine the networks' estimate against the measured points (see [`crate::refine`]);
    /// `None` takes it as it is, as the paper does (faster, about twice the error).
    pub refinement: Option<RefineParams>,
    /// Frames estimated together: their tissue settles run as one batch over the threads.
    /// Results depend a little on it (see [`Sequence::frames`]).
    pub frames_per_batch: usize,
    /// At most this fraction of the feature points may be uncovered on a frame: neither
    /// measured nor with a measured vertex within `interpolation_radius_cm` (two markers
    /// merged into one, a point outside the image). An uncovered point counts as not moving,
    /// which costs accuracy in its region. Marker tracking allows as many markers missing.
    pub max_missing_feature_fraction: f32,
    /// A feature point that a frame does not measure (sparse landmarks such as OpenFace's 68,
    /// a hidden marker) moves as the inverse-square-distance mean of the nearest
    /// `interpolation_neighbours` measured vertices within this distance on the rest face
    /// (cm): far enough to reach the upper forehead from the brows.
    pub interpolation_radius_cm: f32,
    /// See `interpolation_radius_cm`.
    pub interpolation_neighbours: usize,
    /// Fewer stable points than this and the head pose is fitted on every point.
    pub min_stable_points: usize,
    /// The head pose is fitted to the rest face moved this share of the way to the last
    /// regenerated face. Fitted to the rest face, what an expression still moves of the points
    /// the fit uses (with markers only: every point) is taken for head motion; fitted to the
    /// whole regenerated face, pose and expression feed each other and can settle on a wrong
    /// pair over a long sequence. Measured on the open test and a 2,005-frame marker sequence
    /// (mean error, px): share 0 gives 1.00 and 1.05, 0.7 gives 0.88 and 0.93, 0.9 gives 0.82
    /// and 1.13, and 1 gives 0.82 and 2.03.
    pub pose_shape_share: f32,
    /// Weight of the neutral frame's pose in a frame's pose fit, relative to the data's (see
    /// [`POSE_PRIOR_WEIGHT`]).
    pub pose_prior_weight: f64,
    /// The input camera's focal length (px): given, the head pose is a rigid rotation and
    /// translation seen through that pinhole ([`RigidPose`]); `None`, an affine camera
    /// ([`AffineCamera`]), which cannot tell a turning head's perspective from expression.
    pub focal_px: Option<f32>,
    /// The input camera's principal point (px); read with `focal_px` only, and needed with it
    /// ([`Sequence::start`] refuses a focal length without it;
    /// [`crate::pipeline::Estimation::open`] puts it at the image's centre when the image size
    /// is known).
    pub principal_px: Option<[f32; 2]>,
}

impl Default for EstimateParams {
    fn default() -> Self {
        Self {
            neutral_frame: 0,
            fps: 30.0,
            smoothing: None,
            refinement: Some(RefineParams::default()),
            frames_per_batch: 16,
            max_missing_feature_fraction: 0.1,
            interpolation_radius_cm: 3.0,
            interpolation_neighbours: 4,
            min_stable_points: crate::fitting::MIN_STABLE_POINTS,
            pose_shape_share: 0.7,
            pose_prior_weight: POSE_PRIOR_WEIGHT,
            focal_px: None,
            principal_px: None,
        }
    }
}

impl EstimateParams {
    /// Fails naming the first parameter out of its range.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let check = |ok: bool, name: &'static str, range: &'static str| {
            if ok { Ok(()) } else { Err(ParamsError { name, range }) }
        };
        check(self.fps.is_finite() && self.fps > 0.0, "fps", "above 0")?;
        check(self.frames_per_batch >= 1, "frames_per_batch", "at least 1")?;
        check(
            (0.0..1.0).contains(&self.max_missing_feature_fraction),
            "max_missing_feature_fraction",
            "from 0 to below 1",
        )?;
        check(
            self.interpolation_radius_cm.is_finite() && self.interpolation_radius_cm >= 0.0,
            "interpolation_radius_cm",
            "0 or above",
        )?;
        check(self.interpolation_neighbours >= 1, "interpolation_neighbours", "at least 1")?;
        check(self.min_stable_points >= 4, "min_stable_points", "at least 4 (a pose has 8 unknowns)")?;
        check((0.0..=1.0).contains(&self.pose_shape_share), "pose_shape_share", "from 0 to 1")?;
        check(self.pose_prior_weight.is_finite() && self.pose_prior_weight > 0.0, "pose_prior_weight", "above 0")?;
        check(self.focal_px.is_none_or(|f| f.is_finite() && f > 0.0), "focal_px", "finite and above 0")?;
        check(self.principal_px.is_none_or(|c| c.iter().all(|c| c.is_finite())), "principal_px", "finite")?;
        if let Some(smoothing) = &self.smoothing {
            let positive = |v: f32| v.is_finite() && v > 0.0;
            check(
                positive(smoothing.min_cutoff_hz) && positive(smoothing.derivative_cutoff_hz),
                "smoothing cut-offs",
                "above 0",
            )?;
            check(smoothing.beta.is_finite() && smoothing.beta >= 0.0, "smoothing beta", "0 or above")?;
        }
        if let Some(refinement) = &self.refinement {
            check(
                refinement.prior_weight.is_finite() && refinement.prior_weight > 0.0,
                "refinement prior_weight",
                "above 0",
            )?;
            check((0.0..=1.0).contains(&refinement.secant_retention), "refinement secant_retention", "from 0 to 1")?;
            check(refinement.passes >= 1, "refinement passes", "1 or above")?;
            check(
                refinement.other_points_weight.is_finite() && refinement.other_points_weight >= 0.0,
                "refinement other_points_weight",
                "0 or above",
            )?;
        }
        Ok(())
    }

    /// How many of `needed` feature points a frame may leave uncovered (see
    /// `max_missing_feature_fraction`).
    pub fn max_uncovered(&self, needed: usize) -> usize {
        (self.max_missing_feature_fraction * needed as f32).floor() as usize
    }
}

/// A parameter of [`EstimateParams`] out of its range.
#[derive(Debug, thiserror::Error)]
#[error("estimation parameter {name} must be {range}")]
pub struct ParamsError {
    /// The parameter.
    pub name: &'static str,
    /// Its range, in words.
    pub range: &'static str,
}

/// How the model was fitted to the person on the neutral frame.
#[derive(Clone, Debug)]
pub struct NeutralFit {
    /// Model image (default camera, px) → input image (px): pose, scale and proportions.
    pub model_to_image: Affine2,
    /// Per vertex, the person's own shape (px), added to every regenerated frame so the
    /// regenerated neutral face is the person's: at a tracked vertex what the affine fit
    /// leaves, elsewhere spread from those along the surface (see [`spread_shape_offsets`]).
    pub shape_offsets_px: BTreeMap<u32, Vec2>,
    /// RMS residual of a similarity fit (pose and scale only), px.
    pub similarity_residual_px: f32,
    /// RMS residual of the affine fit (pose, scale and face proportions), px.
    pub affine_residual_px: f32,
    /// Points used.
    pub points: usize,
    /// Feature points not found on the neutral frame (vertices).
    pub missing_feature_points: Vec<u32>,
    /// Of those, the ones interpolated from measured neighbours (see [`EstimateParams::interpolation_radius_cm`]).
    pub interpolated_feature_points: Vec<u32>,
}

/// The person's shape at every vertex of the face's surface from its `measured` offsets (what
/// the neutral frame's affine fit leaves at the tracked vertices, px of the image): the
/// measured ones as they are, the others spread from them along the surface
/// ([`crate::fitting::biharmonic_on_mesh`] over the rest face with its openings cut), so a
/// vertex between markers follows them instead of keeping the model's shape, and the upper
/// lip follows the upper lip's markers, not the lower's. With every vertex measured (a dense
/// landmark track) nothing is spread.
///
/// Spread over the surface rather than over the image (a thin-plate spline through the
/// offsets), the neutral face given MediaPipe's 42 feature points of a real person came
/// nearer to the other 426 of MediaPipe's landmarks: 1.18 px against 1.55 on the shipped real
/// track and 2.06 against 2.35 on a 472-frame sequence of another person; with each vertex's
/// Laplacian weighted by its area (the textbook biharmonic), 1.27 and 2.14.
pub fn spread_shape_offsets(face: &Face, measured: &BTreeMap<u32, Vec2>) -> BTreeMap<u32, Vec2> {
    let surface = &face.tissue.surface;
    let count = face.tissue.surface_count();
    let spread = crate::fitting::biharmonic_on_mesh(&surface.positions_cm[..count], &surface.triangles, measured);
    spread.into_iter().enumerate().filter_map(|(v, offset)| Some((v as u32, offset?))).collect()
}

/// Why a sequence cannot be estimated.
#[derive(Debug, thiserror::Error)]
pub enum EstimateError {
    /// The neutral frame lacks points the networks or the normalisation need.
    #[error(
        "frame {frame}: {found} of the {needed} feature points the networks need were found ({missing} missing, e.g. vertex {example})"
    )]
    TooFewPoints {
        /// Frame.
        frame: usize,
        /// Found.
        found: usize,
        /// Needed.
        needed: usize,
        /// Missing count.
        missing: usize,
        /// One missing vertex.
        example: u32,
    },
    /// A focal length without a principal point.
    #[error("a focal length was given without the principal point (give the image size, or the principal point)")]
    NoPrincipalPoint,
    /// The neutral points do not determine a fit.
    #[error("frame {frame}: the points are degenerate (collinear or coincident); cannot fit the face")]
    Degenerate {
        /// Frame.
        frame: usize,
    },
    /// Axes of §3-5.
    #[error("neutral frame {frame}: the normalisation axes cannot be formed")]
    Axes {
        /// Frame.
        frame: usize,
        /// Cause.
        source: AxesError,
    },
    /// The solver failed.
    #[error("frame {frame}: the tissue solve failed")]
    Solve {
        /// Frame.
        frame: usize,
        /// Cause.
        source: SolveError,
    },
}

/// The per-frame result.
#[derive(Clone, Debug)]
pub struct FrameResult {
    /// Frame number.
    pub frame: usize,
    /// The estimated muscle vector.
    pub muscles: MuscleVector,
    /// Every vertex of the regenerated face in the input image (px), None when behind the camera.
    pub regenerated_px: Vec<Option<Vec2>>,
    /// The regenerated skin surface in the model's space (cm), vertex by vertex.
    pub surface_cm: Vec<[f32; 3]>,
    /// Mean distance between measured and regenerated feature points (px).
    pub feature_error_px: f32,
    /// Feature points measured in this frame.
    pub feature_points_seen: usize,
    /// Head motion of this frame relative to the neutral frame.
    pub head_motion: HeadMotion,
    /// Solver steps taken.
    pub solver_steps: u32,
}

/// What estimation runs on: the face, its feature points, the networks and the model camera.
/// Cheap to clone and owned, so a worker thread can hold one.
#[derive(Clone, Debug)]
pub struct Model {
    /// The face.
    pub face: Arc<Face>,
    /// Its feature points.
    pub features: Arc<FeaturePoints>,
    /// The region networks.
    pub estimator: Arc<Estimator>,
    /// The camera the networks were trained through.
    pub camera: Camera,
}

/// Runs the estimation over a sequence, one frame at a time.
#[derive(Debug)]
pub struct Sequence {
    model: Model,
    params: EstimateParams,
    solver: Solver,
    neutral_px: BTreeMap<u32, Vec2>,
    model_neutral_px: Vec<Option<Vec2>>,
    axes: FaceAxes,
    fit: NeutralFit,
    neutral_pose: HeadPose,
    /// The shape the head pose is fitted to before the expression moves it (cm, every
    /// vertex): the model's rest face for an affine pose; for a rigid pose the person's, each
    /// vertex on its neutral pixel's ray at the model's depth.
    pose_rest_cm: Vec<[f32; 3]>,
    neighbours: BTreeMap<u32, Vec<(u32, f32)>>,
    /// The same for the stable vertices the head pose is fitted on.
    stable_neighbours: BTreeMap<u32, Vec<(u32, f32)>>,
    /// The last settled state, its muscle vector and its feature displacements (neutral
    /// image, px, in the refinement's vertex order).
    state: Option<Anchor>,
    refinement: Refinement,
    smoother: Option<OneEuro>,
}

/// Per feature vertex, the other vertices within `radius_cm` on the rest face, nearest first,
/// with their distances (cm).
pub(crate) fn feature_neighbours(face: &Face, needed: &[u32], radius_cm: f32) -> BTreeMap<u32, Vec<(u32, f32)>> {
    let rest = &face.tissue.surface.positions_cm;
    needed
        .iter()
        .map(|&v| {
            let at = Vec3::from(rest[v as usize]);
            let mut near: Vec<(u32, f32)> = (0u32..)
                .zip(rest)
                .filter(|&(u, _)| u != v)
                .map(|(u, &p)| (u, at.distance(Vec3::from(p))))
                .filter(|&(_, d)| d <= radius_cm)
                .collect();
            near.sort_by(|a, b| a.1.total_cmp(&b.1));
            (v, near)
        })
        .collect()
}

/// The mean of `near`'s motions (px), each weighed by the inverse square of its distance
/// (cm); `None` when there are none.
pub(crate) fn inverse_square_mean(near: impl Iterator<Item = (Vec2, f32)>) -> Option<Vec2> {
    let (mut sum, mut weight) = (Vec2::ZERO, 0.0);
    for (moved_px, d_cm) in near {
        let w = 1.0 / (d_cm * d_cm).max(1e-4);
        sum += w * moved_px;
        weight += w;
    }
    (weight > 0.0).then(|| sum / weight)
}

/// Whether feature vertex `v` is measured or has a measured neighbour (see
/// [`feature_neighbours`]).
fn is_covered(neighbours: &BTreeMap<u32, Vec<(u32, f32)>>, v: &u32, measured: impl Fn(u32) -> bool) -> bool {
    measured(*v) || neighbours.get(v).is_some_and(|near| near.iter().any(|&(u, _)| measured(u)))
}

/// How well a frame's points cover the feature points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Coverage {
    /// Feature points measured, or interpolated from measured vertices nearby.
    pub covered: usize,
    /// Feature points the networks read.
    pub needed: usize,
    /// How many of them a frame may leave uncovered
    /// ([`EstimateParams::max_missing_feature_fraction`]).
    pub allowed_uncovered: usize,
}

impl Coverage {
    /// Whether the frame can be estimated: at most `allowed_uncovered` feature points
    /// uncovered, as on the neutral frame.
    pub fn is_enough(&self) -> bool {
        self.needed - self.covered <= self.allowed_uncovered
    }

    /// The fewest covered points a frame can be estimated with.
    pub fn least_enough(&self) -> usize {
        self.needed - self.allowed_uncovered
    }
}

/// A frame's head pose: an affine camera, or a rigid pose seen through a known pinhole.
#[derive(Clone, Copy, Debug, PartialEq)]
enum HeadPose {
    Affine(AffineCamera),
    Rigid(Pinhole, RigidPose),
}

impl HeadPose {
    /// The motion from `self` (the neutral frame's pose) to `frame`.
    fn motion_to(&self, frame: &Self) -> HeadMotion {
        match (*self, *frame) {
            (Self::Rigid(pinhole, neutral), Self::Rigid(_, frame)) => {
                HeadMotion::Perspective { pinhole, neutral, frame }
            }
            (Self::Affine(neutral), Self::Affine(frame)) => HeadMotion::affine(neutral, frame),
            _ => unreachable!("a sequence's poses are all of one kind"),
        }
    }
}

/// The head pose of a frame: fitted on the stable points it shows, or, with fewer than
/// [`EstimateParams::min_stable_points`] of them (markers sit on feature points, which
/// expressions do move), on every point with the worst-fitting two fifths dropped; pulled
/// toward `prior` (the neutral frame's pose) with [`EstimateParams::pose_prior_weight`].
/// Without a prior (the neutral frame) a rigid pose starts facing the way `camera` faces the
/// model, and otherwise from the prior.
fn fit_head_pose(
    face_cm: &[[f32; 3]],
    points: &BTreeMap<u32, Vec2>,
    prior: Option<&HeadPose>,
    params: &EstimateParams,
    camera: &Camera,
) -> Option<HeadPose> {
    let pairs = |vertices: &mut dyn Iterator<Item = u32>| -> (Vec<Vec3>, Vec<Vec2>) {
        vertices.filter_map(|v| Some((Vec3::from(*face_cm.get(v as usize)?), *points.get(&v)?))).unzip()
    };
    let (mut from, mut to) = pairs(&mut STABLE_VERTICES.iter().copied());
    let mut drop_fraction = 0.2;
    if from.len() < params.min_stable_points {
        (from, to) = pairs(&mut points.keys().copied());
        drop_fraction = 0.4;
    }
    let weight = params.pose_prior_weight;
    match (prior, params.focal_px.zip(params.principal_px)) {
        (Some(HeadPose::Affine(prior)), _) => {
            AffineCamera::fit_trimmed(&from, &to, drop_fraction, Some((prior, weight))).map(HeadPose::Affine)
        }
        (Some(HeadPose::Rigid(pinhole, prior)), _) => {
            RigidPose::fit_trimmed(pinhole, &from, &to, drop_fraction, prior, Some((prior, weight)))
                .map(|pose| HeadPose::Rigid(*pinhole, pose))
        }
        (None, None) => AffineCamera::fit_trimmed(&from, &to, drop_fraction, None).map(HeadPose::Affine),
        (None, Some((focal_px, principal_px))) => {
            let pinhole = Pinhole { focal_px, principal_px: Vec2::from(principal_px) };
            let start = RigidPose::initial(&pinhole, &from, &to, camera.pose.rotation())?;
            RigidPose::fit_trimmed(&pinhole, &from, &to, drop_fraction, &start, None)
                .map(|pose| HeadPose::Rigid(pinhole, pose))
        }
    }
}

impl Sequence {
    /// Fits the face to the points of the neutral frame, `neutral_frame` of the input.
    pub fn start(
        model: Model,
        mut solver: Solver,
        neutral_frame: usize,
        neutral: &BTreeMap<u32, [f32; 2]>,
        params: &EstimateParams,
    ) -> Result<Self, EstimateError> {
        let (face, features, camera) = (&*model.face, &*model.features, &model.camera);
        if params.focal_px.is_some() && params.principal_px.is_none() {
            return Err(EstimateError::NoPrincipalPoint);
        }
        let neutral_px: BTreeMap<u32, Vec2> = neutral.iter().map(|(&v, &p)| (v, Vec2::from(p))).collect();
        let mut needed: Vec<u32> = features.points.iter().map(|p| p.vertex).collect();
        needed.sort_unstable();
        needed.dedup();
        let neighbours = feature_neighbours(face, &needed, params.interpolation_radius_cm);
        let missing: Vec<u32> = needed.iter().copied().filter(|v| !neutral_px.contains_key(v)).collect();
        let (interpolated, uncovered): (Vec<u32>, Vec<u32>) =
            missing.iter().partition(|v| is_covered(&neighbours, v, |u| neutral_px.contains_key(&u)));
        if uncovered.len() > params.max_uncovered(needed.len()) {
            return Err(EstimateError::TooFewPoints {
                frame: neutral_frame,
                found: needed.len() - uncovered.len(),
                needed: needed.len(),
                missing: uncovered.len(),
                example: uncovered[0],
            });
        }
        let model_neutral_px = crate::fitting::rest_face_px(face, camera);
        let (from, to): (Vec<Vec2>, Vec<Vec2>) = neutral_px
            .iter()
            .filter_map(|(&v, &p)| Some((model_neutral_px.get(v as usize).copied().flatten()?, p)))
            .unzip();
        let model_to_image = Affine2::fit(&from, &to).ok_or(EstimateError::Degenerate { frame: neutral_frame })?;
        let similarity = fit_similarity(&from, &to).ok_or(EstimateError::Degenerate { frame: neutral_frame })?;
        let measured_offsets: BTreeMap<u32, Vec2> = neutral_px
            .iter()
            .filter_map(|(&v, &p)| {
                Some((v, p - model_to_image.apply(model_neutral_px.get(v as usize).copied().flatten()?)))
            })
            .collect();
        let shape_offsets_px = spread_shape_offsets(face, &measured_offsets);
        let fit = NeutralFit {
            model_to_image,
            shape_offsets_px,
            similarity_residual_px: similarity.rms_residual_px(&from, &to),
            affine_residual_px: model_to_image.rms_residual_px(&from, &to),
            points: from.len(),
            missing_feature_points: missing,
            interpolated_feature_points: interpolated,
        };
        // Reference points of §3-5 that were not measured (markers sit on feature points only)
        // come from the fitted model.
        let neutral_vec: Vec<Option<Vec2>> = (0..face.tissue.surface_count() as u32)
            .map(|v| neutral_px.get(&v).copied().or_else(|| Some(model_to_image.apply(model_neutral_px[v as usize]?))))
            .collect();
        let axes = FaceAxes::measure(features, &neutral_vec)
            .map_err(|source| EstimateError::Axes { frame: neutral_frame, source })?;
        let rest_cm = &face.tissue.rest_positions_cm;
        let neutral_pose = fit_head_pose(rest_cm, &neutral_px, None, params, camera)
            .ok_or(EstimateError::Degenerate { frame: neutral_frame })?;
        let pose_rest_cm = match &neutral_pose {
            HeadPose::Affine(_) => rest_cm.clone(),
            HeadPose::Rigid(pinhole, pose) => (0..rest_cm.len())
                .map(|v| {
                    let rest = Vec3::from(rest_cm[v]);
                    let offset = fit.shape_offsets_px.get(&(v as u32)).copied().unwrap_or(Vec2::ZERO);
                    let seen = neutral_px.get(&(v as u32)).copied().or_else(|| {
                        Some(fit.model_to_image.apply(model_neutral_px.get(v).copied().flatten()?) + offset)
                    });
                    seen.map_or(rest, |px| pose.head_point(pinhole, px, rest)).to_array()
                })
                .collect(),
        };
        let response = LinearResponse::measure(face, &mut solver)
            .map_err(|source| EstimateError::Solve { frame: neutral_frame, source })?;
        let refine_params = params.refinement.unwrap_or_default();
        let refinement = Refinement::new(
            face,
            &response,
            camera,
            fit.model_to_image.matrix,
            &refined_vertices(&needed, &neutral_px, &model_neutral_px, &refine_params),
            &needed,
            refine_params,
        );
        let stable_neighbours = feature_neighbours(face, &STABLE_VERTICES, params.interpolation_radius_cm);
        Ok(Self {
            smoother: params.smoothing.map(OneEuro::new),
            params: params.clone(),
            model,
            solver,
            neutral_px,
            model_neutral_px,
            axes,
            fit,
            neutral_pose,
            pose_rest_cm,
            neighbours,
            stable_neighbours,
            state: None,
            refinement,
        })
    }

    /// The model estimated with.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The parameters estimated with.
    pub fn params(&self) -> &EstimateParams {
        &self.params
    }

    /// The neutral fit.
    pub fn fit(&self) -> &NeutralFit {
        &self.fit
    }

    /// Where each vertex lies on the neutral frame (px): measured, or from the fitted model.
    pub fn neutral_image_px(&self) -> Vec<Option<Vec2>> {
        self.model_neutral_px
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let v = v as u32;
                self.neutral_px.get(&v).copied().or_else(|| Some(self.fit.model_to_image.apply((*p)?)))
            })
            .collect()
    }

    /// How well `points` cover the feature points, measured on the neutral frame or
    /// interpolated from measured neighbours; a frame that [`Coverage::is_enough`] rejects
    /// must not be given to [`Sequence::frames`].
    pub fn coverage(&self, points: &BTreeMap<u32, [f32; 2]>) -> Coverage {
        let measured = |u: u32| points.contains_key(&u) && self.neutral_px.contains_key(&u);
        let needed = self.neighbours.len();
        let covered = self.neighbours.keys().filter(|v| is_covered(&self.neighbours, v, measured)).count();
        Coverage { covered, needed, allowed_uncovered: self.params.max_uncovered(needed) }
    }

    /// The solver's backend.
    pub fn backend_name(&self) -> String {
        self.solver.backend_name()
    }

    /// Estimates one frame.
    pub fn frame(
        &mut self,
        frame: usize,
        points: &BTreeMap<u32, [f32; 2]>,
        time_s: f32,
    ) -> Result<FrameResult, EstimateError> {
        let mut results = self.frames(&[FrameInput { frame, points, time_s }])?;
        Ok(results.remove(0))
    }

    /// Estimates consecutive frames, in order. Their tissue settles run as one batch, so a
    /// batch of B frames keeps B threads busy. Each frame's vector is refined (see
    /// [`crate::refine`]) from the state the batch starts at (the last frame of the batch
    /// before) and settled from there, moved where the frame's jaw carries the skin
    /// ([`Face::carried_state`]); each settle then corrects the refinement's response.
    /// Results therefore depend a little on how frames are batched: a batch's later frames
    /// are refined from further away. With [`RefineParams::passes`] above 1, each further
    /// round refines every frame again from its own settled state and settles from there.
    pub fn frames(&mut self, inputs: &[FrameInput]) -> Result<Vec<FrameResult>, EstimateError> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        let previous = self.state.take();
        let Rounds { prepared, mut settled, steps } = match self.rounds(inputs, previous.as_ref()) {
            Ok(rounds) => rounds,
            Err(error) => {
                self.state = previous;
                return Err(error);
            }
        };
        let results = inputs
            .iter()
            .zip(prepared)
            .zip(settled.iter().zip(&steps))
            .map(|((input, prepared), (a, &steps))| self.finish(input, prepared, &a.state, steps))
            .collect::<Vec<FrameResult>>();
        self.state = settled.pop();
        Ok(results)
    }

    /// The refine-and-settle rounds of one batch (see [`Sequence::frames`]) from `previous`,
    /// the last batch's last settled frame (none: the first batch, from rest).
    fn rounds(&mut self, inputs: &[FrameInput], previous: Option<&Anchor>) -> Result<Rounds, EstimateError> {
        let face = Arc::clone(&self.model.face);
        let anchor = previous.cloned().unwrap_or_else(|| Anchor {
            state: TissueState::at_rest(&face.tissue),
            muscles: MuscleVector::neutral(&face.layout),
            features_px: vec![Vec2::ZERO; self.refinement.vertices().len()],
        });
        let passes = self.params.refinement.map_or(1, |r| r.passes);
        let pose_shape_cm = self.pose_shape_cm(&anchor.state);
        let mut prepared: Vec<Prepared> =
            inputs.iter().map(|input| self.prepare(input, &anchor, &pose_shape_cm, passes == 1)).collect();
        let mut drives: Vec<Drive> = prepared.iter().map(|p| face.drive(&p.muscles)).collect();
        // Each frame starts where its jaw carries the skin: from the last settled state, or in
        // the first batch from rest.
        let from = previous.map(|p| face.drive(&p.muscles));
        let starts: Vec<(&TissueState, &Drive)> = match (previous, &from) {
            (Some(previous), Some(from)) => vec![(&previous.state, from); inputs.len()],
            _ => Vec::new(),
        };
        let (mut settled, mut steps) = self.settle(inputs, &prepared, &drives, &starts)?;
        if self.params.refinement.is_some() {
            let settles: Vec<_> = settled
                .iter()
                .map(|s| ((&anchor.muscles, anchor.features_px.as_slice()), (&s.muscles, s.features_px.as_slice())))
                .collect();
            self.refinement.learn(&settles);
        }
        for pass in 2..=passes {
            for ((p, s), input) in prepared.iter_mut().zip(&settled).zip(inputs) {
                p.muscles = self.refinement.refine(&p.network, &s.muscles, &s.features_px, &p.measured_px);
                if pass == passes {
                    self.smooth(&mut p.muscles, input.time_s);
                }
            }
            let next_drives: Vec<Drive> = prepared.iter().map(|p| face.drive(&p.muscles)).collect();
            let starts: Vec<(&TissueState, &Drive)> = settled.iter().map(|s| &s.state).zip(&drives).collect();
            let (next, next_steps) = self.settle(inputs, &prepared, &next_drives, &starts)?;
            let settles: Vec<_> = settled
                .iter()
                .zip(&next)
                .map(|(from, to)| {
                    ((&from.muscles, from.features_px.as_slice()), (&to.muscles, to.features_px.as_slice()))
                })
                .collect();
            self.refinement.learn(&settles);
            for (steps, more) in steps.iter_mut().zip(next_steps) {
                *steps += more;
            }
            (settled, drives) = (next, next_drives);
        }
        Ok(Rounds { prepared, settled, steps })
    }

    /// Settles each frame's prepared vector, whose drive is `drives`' (`face.drive` of it),
    /// as one batch, each from its start: a settled state and the drive it settled under,
    /// moved where the frame's jaw carries the skin, or from rest when `starts` is empty. The
    /// settled states and the steps each took.
    fn settle(
        &mut self,
        inputs: &[FrameInput],
        prepared: &[Prepared],
        drives: &[Drive],
        starts: &[(&TissueState, &Drive)],
    ) -> Result<(Vec<Anchor>, Vec<u32>), EstimateError> {
        let face = &self.model.face;
        let mut states: Vec<TissueState> = if starts.is_empty() {
            drives.iter().map(|d| face.start_state(d)).collect()
        } else {
            drives.iter().zip(starts).map(|(d, (state, from))| face.carried_state(state, from, d)).collect()
        };
        let reports = self.solver.settle_batch(&mut states, drives).map_err(|source| {
            let frame = source.simulation().map_or(inputs[0].frame, |b| inputs[b].frame);
            EstimateError::Solve { frame, source }
        })?;
        let settled = states
            .into_iter()
            .zip(prepared)
            .map(|(state, p)| {
                let features_px = self.feature_displacements_px(&state);
                Anchor { state, muscles: p.muscles.clone(), features_px }
            })
            .collect();
        Ok((settled, reports.iter().map(|r| r.steps).collect()))
    }

    /// Runs the muscle curves' filter, when smoothing is on, on a frame's vector.
    fn smooth(&mut self, muscles: &mut MuscleVector, time_s: f32) {
        if let Some(smoother) = &mut self.smoother {
            smoother.filter(muscles, time_s);
        }
    }

    /// The shape the head pose is fitted to: the pose's rest shape moved by
    /// [`EstimateParams::pose_shape_share`] of `regenerated`'s displacement from rest (cm).
    fn pose_shape_cm(&self, regenerated: &TissueState) -> Vec<[f32; 3]> {
        let share = self.params.pose_shape_share;
        (self.pose_rest_cm.iter().zip(&self.model.face.tissue.rest_positions_cm))
            .zip(&regenerated.positions_cm)
            .map(|((&base, &rest), &now)| (Vec3::from(base) + share * (Vec3::from(now) - Vec3::from(rest))).to_array())
            .collect()
    }

    /// The refinement's feature points' displacements from rest in `state`, carried into the
    /// neutral image (px).
    fn feature_displacements_px(&self, state: &TissueState) -> Vec<Vec2> {
        let matrix = self.fit.model_to_image.matrix;
        self.refinement
            .vertices()
            .iter()
            .map(|&v| {
                let now = self.model.camera.project(state.positions_cm[v as usize]).map(Vec2::from);
                match (now, self.model_neutral_px[v as usize]) {
                    (Some(now), Some(rest)) => matrix * (now - rest),
                    _ => Vec2::ZERO,
                }
            })
            .collect()
    }

    /// `points` with a stand-in for each stable vertex they miss that the neutral frame
    /// measured: its neutral point moved as its nearest measured neighbours moved (image
    /// px). The head pose is then fitted on the same points every frame: one point fewer
    /// tilts it (on py-feat's happiness followed by flow, a cheek vertex the flow left out of
    /// one frame made the estimate there jump by 0.4 in three muscles).
    fn with_stable_stand_ins(&self, points: &BTreeMap<u32, Vec2>) -> BTreeMap<u32, Vec2> {
        let mut all = points.clone();
        for &v in &STABLE_VERTICES {
            let Some(&neutral) = self.neutral_px.get(&v).filter(|_| !points.contains_key(&v)) else { continue };
            let near = self
                .stable_neighbours
                .get(&v)
                .into_iter()
                .flatten()
                .filter_map(|&(u, d_cm)| Some((*points.get(&u)? - *self.neutral_px.get(&u)?, d_cm)));
            if let Some(moved_px) = inverse_square_mean(near.take(self.params.interpolation_neighbours)) {
                all.insert(v, neutral + moved_px);
            }
        }
        all
    }

    /// Head pose and muscle vector of one frame: the networks' estimate, refined from
    /// `anchor` (see [`crate::refine`]) and, with `smooth`, smoothed; the pose fitted to
    /// `pose_shape_cm`.
    fn prepare(&mut self, input: &FrameInput, anchor: &Anchor, pose_shape_cm: &[[f32; 3]], smooth: bool) -> Prepared {
        let points: BTreeMap<u32, Vec2> = input.points.iter().map(|(&v, &p)| (v, Vec2::from(p))).collect();
        let pose_points = self.with_stable_stand_ins(&points);
        let pose =
            fit_head_pose(pose_shape_cm, &pose_points, Some(&self.neutral_pose), &self.params, &self.model.camera)
                .unwrap_or(self.neutral_pose);
        let head_motion = self.neutral_pose.motion_to(&pose);
        let rest = &self.model.face.tissue.rest_positions_cm;
        let measured = |v: u32| -> Option<Vec2> {
            let (&p, &q) = (points.get(&v)?, self.neutral_px.get(&v)?);
            Some(head_motion.neutral_image_point(Vec3::from(rest[v as usize]), q, p) - q)
        };
        let interpolated = |v: u32| -> Option<Vec2> {
            let near = self.neighbours.get(&v)?.iter().filter_map(|&(u, d)| Some((measured(u)?, d)));
            inverse_square_mean(near.take(self.params.interpolation_neighbours))
        };
        // A feature point the frame does not measure (not on the neutral frame, or lost in this
        // one) moves with its measured neighbours.
        let displacement = |v: u32| measured(v).or_else(|| interpolated(v)).unwrap_or(Vec2::ZERO);
        let network = self.model.estimator.estimate(&self.model.face, &self.axes, displacement);
        let mut measured_px = Vec::new();
        let mut muscles = if self.params.refinement.is_some() {
            measured_px =
                self.refinement
                    .vertices()
                    .iter()
                    .zip(&anchor.features_px)
                    .map(|(&v, &settled)| {
                        if self.neighbours.contains_key(&v) { displacement(v) } else { measured(v).unwrap_or(settled) }
                    })
                    .collect();
            self.refinement.refine(&network, &anchor.muscles, &anchor.features_px, &measured_px)
        } else {
            network.clone()
        };
        if smooth {
            self.smooth(&mut muscles, input.time_s);
        }
        Prepared { muscles, head_motion, network, measured_px }
    }

    /// The regenerated face of one frame, in the input image, and its error.
    fn finish(&self, input: &FrameInput, prepared: Prepared, state: &TissueState, solver_steps: u32) -> FrameResult {
        let rest = &self.model.face.tissue.rest_positions_cm;
        let regenerated_px: Vec<Option<Vec2>> = state
            .surface_cm(&self.model.face.tissue)
            .iter()
            .enumerate()
            .map(|(v, &p)| {
                let model = Vec2::from(self.model.camera.project(p)?);
                let offset = self.fit.shape_offsets_px.get(&(v as u32)).copied().unwrap_or(Vec2::ZERO);
                let at_neutral_px = self.fit.model_to_image.apply(model) + offset;
                Some(prepared.head_motion.frame_image_point(Vec3::from(rest[v]), at_neutral_px))
            })
            .collect();
        let distances: Vec<f32> = self
            .model
            .features
            .points
            .iter()
            .filter_map(|p| {
                Some(Vec2::from(*input.points.get(&p.vertex)?).distance(regenerated_px[p.vertex as usize]?))
            })
            .collect();
        FrameResult {
            frame: input.frame,
            muscles: prepared.muscles,
            feature_error_px: distances.iter().sum::<f32>() / distances.len().max(1) as f32,
            feature_points_seen: distances.len(),
            regenerated_px,
            surface_cm: state.surface_cm(&self.model.face.tissue).to_vec(),
            head_motion: prepared.head_motion,
            solver_steps,
        }
    }
}

/// The vertices the refinement fits: the feature points `needed`, and unless
/// [`RefineParams::other_points_weight`] is 0 every other vertex the neutral frame measures
/// that the model camera sees.
fn refined_vertices(
    needed: &[u32],
    neutral_px: &BTreeMap<u32, Vec2>,
    model_neutral_px: &[Option<Vec2>],
    params: &RefineParams,
) -> Vec<u32> {
    let mut vertices = needed.to_vec();
    if params.other_points_weight > 0.0 {
        let seen = |v: u32| model_neutral_px.get(v as usize).is_some_and(Option::is_some);
        vertices.extend(neutral_px.keys().copied().filter(|&v| seen(v)));
        vertices.sort_unstable();
        vertices.dedup();
    }
    vertices
}

/// One frame's input to [`Sequence::frames`].
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'p> {
    /// Frame number.
    pub frame: usize,
    /// The points measured in it (px), by vertex.
    pub points: &'p BTreeMap<u32, [f32; 2]>,
    /// Its time (s), for the smoothing filter.
    pub time_s: f32,
}

/// What the next batch is refined from and settled from: a settled state, its vector, and its
/// feature points' displacements in the neutral image (px, in the refinement's vertex order).
#[derive(Clone, Debug)]
struct Anchor {
    state: TissueState,
    muscles: MuscleVector,
    features_px: Vec<Vec2>,
}

struct Prepared {
    /// The vector settled: refined and smoothed.
    muscles: MuscleVector,
    head_motion: HeadMotion,
    /// The networks' estimate: the refinement's prior.
    network: MuscleVector,
    /// The measured displacements the refinement fits (px, in its vertex order; empty
    /// without refinement).
    measured_px: Vec<Vec2>,
}

/// What a batch's refine-and-settle rounds ([`Sequence::frames`]) give, per frame.
struct Rounds {
    /// The vector and pose of the last round.
    prepared: Vec<Prepared>,
    /// The state the last round settled to.
    settled: Vec<Anchor>,
    /// The steps every round's settle took.
    steps: Vec<u32>,
}

/// Parameters of the One-Euro filter (Casiez, Roussel, Vogel 2012) on muscle curves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroParams {
    /// Cut-off frequency at rest (Hz): lower is smoother.
    pub min_cutoff_hz: f32,
    /// How fast the cut-off rises with speed (per unit of contraction per second).
    pub beta: f32,
    /// Cut-off for the speed estimate (Hz).
    pub derivative_cutoff_hz: f32,
}

impl Default for OneEuroParams {
    fn default() -> Self {
        Self { min_cutoff_hz: 1.5, beta: 0.5, derivative_cutoff_hz: 1.0 }
    }
}

#[derive(Clone, Debug)]
struct OneEuro {
    params: OneEuroParams,
    last: Option<(f32, Vec<f32>, Vec<f32>)>,
}

impl OneEuro {
    fn new(params: OneEuroParams) -> Self {
        Self { params, last: None }
    }

    fn alpha(cutoff_hz: f32, dt_s: f32) -> f32 {
        let tau = 1.0 / (2.0 * std::f32::consts::PI * cutoff_hz);
        1.0 / (1.0 + tau / dt_s)
    }

    fn filter(&mut self, muscles: &mut MuscleVector, time_s: f32) {
        let mut values: Vec<f32> = muscles.contractions.clone();
        values.push(muscles.jaw);
        let Some((last_time, last_values, last_speeds)) = &self.last else {
            self.last = Some((time_s, values.clone(), vec![0.0; values.len()]));
            return;
        };
        let dt = (time_s - last_time).max(1e-4);
        let mut speeds = vec![0.0; values.len()];
        for i in 0..values.len() {
            let raw_speed = (values[i] - last_values[i]) / dt;
            let a_d = Self::alpha(self.params.derivative_cutoff_hz, dt);
            speeds[i] = last_speeds[i] + a_d * (raw_speed - last_speeds[i]);
            let cutoff = self.params.min_cutoff_hz + self.params.beta * speeds[i].abs();
            let a = Self::alpha(cutoff, dt);
            values[i] = last_values[i] + a * (values[i] - last_values[i]);
        }
        muscles.jaw = values[values.len() - 1];
        muscles.contractions.copy_from_slice(&values[..values.len() - 1]);
        self.last = Some((time_s, values, speeds));
    }
}
