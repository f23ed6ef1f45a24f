//! Fitting the model to a person in the image, and separating head motion from expression.
//!
//! The neutral fit is a 2D affine map from the model's projected rest face onto the measured
//! neutral points (pose, scale and the face's width and height proportions). The head pose of
//! every frame, the neutral one included, is an [`AffineCamera`]: the model's 3D rest
//! positions of points that expressions move little onto their image positions, with the
//! worst-fitting fifth dropped and the fit repeated, so a point that an expression does move
//! cannot pull the pose. Being 3D, it moves points nearer the camera further when the head
//! turns, which a 2D map between images cannot. With the camera's focal length known, the
//! pose is a [`RigidPose`] seen through a [`Pinhole`] instead: a rotation and a translation,
//! which sees a turning head's perspective as it is.

use face::Face;
use glam::{DMat3, DVec3, Mat2, Mat3, Vec2, Vec3};
use render::Camera;
use std::collections::BTreeMap;

/// Every vertex of the model's rest face projected through the model camera (px; `None`
/// behind the camera): the model side of the neutral fit.
pub fn rest_face_px(face: &Face, camera: &Camera) -> Vec<Option<Vec2>> {
    projected_px(camera, &face.tissue.surface.positions_cm)
}

/// Every point of `points_cm` projected through `camera` (px; `None` behind the camera).
pub fn projected_px(camera: &Camera, points_cm: &[[f32; 3]]) -> Vec<Option<Vec2>> {
    points_cm.iter().map(|&p| camera.project(p).map(Vec2::from)).collect()
}

/// x ↦ A x + t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine2 {
    /// Linear part.
    pub matrix: Mat2,
    /// Translation (px).
    pub translation_px: Vec2,
}

impl Affine2 {
    /// The identity.
    pub const IDENTITY: Self = Self { matrix: Mat2::IDENTITY, translation_px: Vec2::ZERO };

    /// Applies the map.
    pub fn apply(&self, p: Vec2) -> Vec2 {
        self.matrix * p + self.translation_px
    }

    /// The inverse map, if the linear part is invertible.
    pub fn inverse(&self) -> Option<Self> {
        let det = self.matrix.determinant();
        if det.abs() < 1e-9 || !det.is_finite() {
            return None;
        }
        let matrix = self.matrix.inverse();
        Some(Self { matrix, translation_px: -(matrix * self.translation_px) })
    }

    /// Least-squares affine map taking `from[i]` to `to[i]`; `None` with fewer than three
    /// points or when they are collinear.
    pub fn fit(from: &[Vec2], to: &[Vec2]) -> Option<Self> {
        Self::fit_weighted(from, to, None)
    }

    /// [`Affine2::fit`] with each pair weighted by `weights[i]` (positive; `None`: all 1).
    pub fn fit_weighted(from: &[Vec2], to: &[Vec2], weights: Option<&[f32]>) -> Option<Self> {
        if from.len() < 3 || from.len() != to.len() || weights.is_some_and(|w| w.len() != from.len()) {
            return None;
        }
        let weight = |i: usize| weights.map_or(1.0, |w| f64::from(w[i]));
        let n: f64 = (0..from.len()).map(weight).sum();
        if n.is_nan() || n <= 0.0 {
            return None;
        }
        let mean = |points: &[Vec2]| {
            points.iter().enumerate().fold(glam::DVec2::ZERO, |a, (i, p)| a + weight(i) * p.as_dvec2()) / n
        };
        let (mean_from, mean_to) = (mean(from), mean(to));
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        let (mut ux, mut uy, mut vx, mut vy) = (0.0, 0.0, 0.0, 0.0);
        for (i, (p, q)) in from.iter().zip(to).enumerate() {
            let w = weight(i);
            let a = p.as_dvec2() - mean_from;
            let b = q.as_dvec2() - mean_to;
            sxx += w * a.x * a.x;
            sxy += w * a.x * a.y;
            syy += w * a.y * a.y;
            ux += w * b.x * a.x;
            uy += w * b.x * a.y;
            vx += w * b.y * a.x;
            vy += w * b.y * a.y;
        }
        let det = sxx * syy - sxy * sxy;
        if det.abs() < 1e-9 * (sxx * syy).max(1e-30) {
            return None;
        }
        // Rows of the linear map solve [sxx sxy; sxy syy] r = (u or v).
        let solve = |bx: f64, by: f64| glam::DVec2::new((bx * syy - by * sxy) / det, (by * sxx - bx * sxy) / det);
        let row0 = solve(ux, uy);
        let row1 = solve(vx, vy);
        let matrix = glam::DMat2::from_cols(glam::DVec2::new(row0.x, row1.x), glam::DVec2::new(row0.y, row1.y));
        let translation = mean_to - matrix * mean_from;
        Some(Self { matrix: matrix.as_mat2(), translation_px: translation.as_vec2() })
    }

    /// [`Affine2::fit`], then refitted without the worst `drop_fraction` of the points.
    pub fn fit_trimmed(from: &[Vec2], to: &[Vec2], drop_fraction: f32) -> Option<Self> {
        fit_trimmed(from, to, drop_fraction, 3, Self::fit, Self::apply)
    }

    /// Root-mean-square distance of the mapped `from` to `to` (px).
    pub fn rms_residual_px(&self, from: &[Vec2], to: &[Vec2]) -> f32 {
        let sum: f32 = from.iter().zip(to).map(|(p, q)| self.apply(*p).distance_squared(*q)).sum();
        (sum / from.len().max(1) as f32).sqrt()
    }
}

/// Fits `from` → `to`, then refits without the worst `drop_fraction` of the points (keeping at
/// least `min_points`); the first fit if the refit fails.
fn fit_trimmed<P: Copy, M>(
    from: &[P],
    to: &[Vec2],
    drop_fraction: f32,
    min_points: usize,
    fit: impl Fn(&[P], &[Vec2]) -> Option<M>,
    apply: impl Fn(&M, P) -> Vec2,
) -> Option<M> {
    let first = fit(from, to)?;
    let error = |i: usize| apply(&first, from[i]).distance(to[i]);
    let mut order: Vec<usize> = (0..from.len()).collect();
    order.sort_by(|&a, &b| error(a).total_cmp(&error(b)));
    let keep = ((from.len() as f32 * (1.0 - drop_fraction)).ceil() as usize).max(min_points).min(from.len());
    let (from_kept, to_kept): (Vec<P>, Vec<Vec2>) = order[..keep].iter().map(|&i| (from[i], to[i])).unzip();
    fit(&from_kept, &to_kept).or(Some(first))
}

/// A similarity (rotation, uniform scale, translation) taking `from` to `to` (Umeyama), for
/// reporting how much of the neutral fit is pose and how much is the person's proportions.
pub fn fit_similarity(from: &[Vec2], to: &[Vec2]) -> Option<Affine2> {
    if from.len() < 2 || from.len() != to.len() {
        return None;
    }
    let n = from.len() as f32;
    let mean_from = from.iter().copied().sum::<Vec2>() / n;
    let mean_to = to.iter().copied().sum::<Vec2>() / n;
    let (mut a, mut b, mut var) = (0.0, 0.0, 0.0);
    for (p, q) in from.iter().zip(to) {
        let p = *p - mean_from;
        let q = *q - mean_to;
        a += p.dot(q);
        b += p.perp_dot(q);
        var += p.length_squared();
    }
    if var <= 0.0 {
        return None;
    }
    let (c, s) = (a / var, b / var);
    let matrix = Mat2::from_cols(Vec2::new(c, s), Vec2::new(-s, c));
    Some(Affine2 { matrix, translation_px: mean_to - matrix * mean_from })
}

/// An affine camera: a model point X (cm) ↦ M X + t (px), M a 2×3 matrix; the head's pose in
/// one frame, up to the person's shape, which [`HeadMotion`] carries from the neutral frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineCamera {
    /// Rows of M: image x and y per cm along the model's x, y and z.
    pub rows_px_per_cm: [Vec3; 2],
    /// t (px).
    pub translation_px: Vec2,
}

impl AffineCamera {
    /// Applies the camera.
    pub fn apply(&self, x: Vec3) -> Vec2 {
        Vec2::new(self.rows_px_per_cm[0].dot(x), self.rows_px_per_cm[1].dot(x)) + self.translation_px
    }

    /// Least-squares camera taking `from[i]` to `to[i]`, pulled toward `prior`'s camera with
    /// its weight relative to the data's (see [`POSE_PRIOR_WEIGHT`]; without a prior, a ridge
    /// of 1e-6 keeps the solve defined). `None` with fewer than four points.
    pub fn fit(from: &[Vec3], to: &[Vec2], prior: Option<(&Self, f64)>) -> Option<Self> {
        if from.len() < 4 || from.len() != to.len() {
            return None;
        }
        let n = from.len() as f64;
        let mean_from = from.iter().fold(DVec3::ZERO, |a, p| a + p.as_dvec3()) / n;
        let mean_to = to.iter().fold(glam::DVec2::ZERO, |a, p| a + p.as_dvec2()) / n;
        let mut normal = DMat3::ZERO;
        let (mut bx, mut by) = (DVec3::ZERO, DVec3::ZERO);
        for (p, q) in from.iter().zip(to) {
            let a = p.as_dvec3() - mean_from;
            let b = q.as_dvec2() - mean_to;
            normal += DMat3::from_cols(a * a.x, a * a.y, a * a.z);
            bx += a * b.x;
            by += a * b.y;
        }
        let weight = prior.map_or(1e-6, |(_, weight)| weight);
        let lambda = weight * (normal.x_axis.x + normal.y_axis.y + normal.z_axis.z) / 3.0;
        if lambda.is_nan() || lambda <= 0.0 {
            return None;
        }
        let (prior_x, prior_y) = prior
            .map(|(camera, _)| camera)
            .map_or((DVec3::ZERO, DVec3::ZERO), |c| (c.rows_px_per_cm[0].as_dvec3(), c.rows_px_per_cm[1].as_dvec3()));
        let regularised = normal + DMat3::from_diagonal(DVec3::splat(lambda));
        if regularised.determinant().abs() < 1e-12 * lambda.powi(3) {
            return None;
        }
        let inverse = regularised.inverse();
        let row_x = inverse * (bx + lambda * prior_x);
        let row_y = inverse * (by + lambda * prior_y);
        let translation = mean_to - glam::DVec2::new(row_x.dot(mean_from), row_y.dot(mean_from));
        Some(Self { rows_px_per_cm: [row_x.as_vec3(), row_y.as_vec3()], translation_px: translation.as_vec2() })
    }

    /// [`AffineCamera::fit`], then refitted without the worst `drop_fraction` of the points.
    pub fn fit_trimmed(from: &[Vec3], to: &[Vec2], drop_fraction: f32, prior: Option<(&Self, f64)>) -> Option<Self> {
        fit_trimmed(from, to, drop_fraction, 4, |f, t| Self::fit(f, t, prior), Self::apply)
    }

    /// The 2×2 map that takes image displacements seen through `self` to the same displacements
    /// of the face seen through `other`: L = M_other M_selfᵀ (M_self M_selfᵀ)⁻¹.
    pub fn displacements_to(&self, other: &Self) -> Mat2 {
        let [a0, a1] = self.rows_px_per_cm;
        let [b0, b1] = other.rows_px_per_cm;
        let gram = Mat2::from_cols(Vec2::new(a0.dot(a0), a1.dot(a0)), Vec2::new(a0.dot(a1), a1.dot(a1)));
        let cross = Mat2::from_cols(Vec2::new(b0.dot(a0), b1.dot(a0)), Vec2::new(b0.dot(a1), b1.dot(a1)));
        if gram.determinant().abs() < 1e-9 {
            return Mat2::IDENTITY;
        }
        cross * gram.inverse()
    }
}

/// The default weight of the prior (the neutral frame's pose) in a frame's pose fit, relative
/// to the data's ([`crate::estimate::EstimateParams::pose_prior_weight`]). Points nearly in one plane leave the depth column undetermined, and markers sit on
/// points that expressions move; the prior keeps those from tilting the pose, yet lets it
/// follow a head that turns by 0.1 rad and moves by a centimetre. Chosen on the open test, the
/// marker sample and the real landmark track (1e-3 to 10 tried; 1e-2 is the one that does
/// not worsen any of them).
pub const POSE_PRIOR_WEIGHT: f64 = 1e-2;

/// A frame's head motion relative to the neutral frame: the two head poses. A vertex's
/// expression displacement in the neutral image is what the frame shows beyond where its
/// neutral self would be under the frame's pose, carried into the neutral view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeadMotion {
    /// Two affine cameras: no focal length known.
    Affine {
        /// The neutral frame's pose.
        neutral: AffineCamera,
        /// This frame's pose.
        frame: AffineCamera,
        /// Frame image displacements → neutral image displacements.
        to_neutral: Mat2,
    },
    /// Two rigid poses seen through one pinhole.
    Perspective {
        /// The camera.
        pinhole: Pinhole,
        /// The neutral frame's pose.
        neutral: RigidPose,
        /// This frame's pose.
        frame: RigidPose,
    },
}

impl HeadMotion {
    /// The motion from `neutral` to `frame`, two affine cameras.
    pub fn affine(neutral: AffineCamera, frame: AffineCamera) -> Self {
        Self::Affine { neutral, frame, to_neutral: frame.displacements_to(&neutral) }
    }

    /// Where the point `seen_px` of the vertex at model rest position `rest_cm`, neutral image
    /// position `neutral_px`, would be in the neutral image without the head motion. Through
    /// a pinhole: `seen_px` is taken back along its ray to the depth the person's neutral
    /// vertex has under the frame's pose, into the head's frame, and seen under the neutral
    /// pose.
    pub fn neutral_image_point(&self, rest_cm: Vec3, neutral_px: Vec2, seen_px: Vec2) -> Vec2 {
        match self {
            Self::Affine { neutral, frame, to_neutral } => {
                let person_px = neutral_px - neutral.apply(rest_cm);
                neutral.apply(rest_cm)
                    + *to_neutral * (seen_px - frame.apply(rest_cm) - affine_frame_displacement(to_neutral, person_px))
                    + person_px
            }
            Self::Perspective { pinhole, neutral, frame } => {
                let person_cm = neutral.head_point(pinhole, neutral_px, rest_cm);
                let depth_cm = frame.camera_cm(person_cm).z;
                let head_cm = frame.to_head(pinhole.back_project(seen_px, depth_cm));
                pinhole.project(neutral.camera_cm(head_cm)).unwrap_or(neutral_px)
            }
        }
    }

    /// Where a point at `at_neutral_px` in the neutral image, of the vertex at model rest
    /// position `rest_cm`, is in this frame: the inverse of [`HeadMotion::neutral_image_point`].
    pub fn frame_image_point(&self, rest_cm: Vec3, at_neutral_px: Vec2) -> Vec2 {
        match self {
            Self::Affine { neutral, frame, to_neutral } => {
                frame.apply(rest_cm) + affine_frame_displacement(to_neutral, at_neutral_px - neutral.apply(rest_cm))
            }
            Self::Perspective { pinhole, neutral, frame } => {
                let head_cm = neutral.head_point(pinhole, at_neutral_px, rest_cm);
                pinhole.project(frame.camera_cm(head_cm)).unwrap_or(at_neutral_px)
            }
        }
    }
}

fn affine_frame_displacement(to_neutral: &Mat2, neutral_displacement_px: Vec2) -> Vec2 {
    if to_neutral.determinant().abs() < 1e-9 {
        return neutral_displacement_px;
    }
    to_neutral.inverse() * neutral_displacement_px
}

/// A pinhole camera as the head pose sees it: square pixels, the focal length and the
/// principal point in pixels; camera coordinates x right, y down, z forward (cm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Focal length (px).
    pub focal_px: f32,
    /// Principal point (px from the image's top-left corner).
    pub principal_px: Vec2,
}

impl Pinhole {
    /// The image point of camera point `c` (cm); `None` behind or at the camera.
    pub fn project(&self, c: Vec3) -> Option<Vec2> {
        (c.z > 1e-3).then(|| self.focal_px * Vec2::new(c.x, c.y) / c.z + self.principal_px)
    }

    /// The camera point on the ray of image point `p` at depth `depth_cm`.
    pub fn back_project(&self, p: Vec2, depth_cm: f32) -> Vec3 {
        let xy = (p - self.principal_px) / self.focal_px * depth_cm;
        Vec3::new(xy.x, xy.y, depth_cm)
    }
}

/// A rigid head pose: a model point X (cm) ↦ camera point R X + t (cm), seen through a
/// [`Pinhole`]. The model's size is taken for the person's, so a face's distance follows from
/// its size in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidPose {
    /// R: model axes → camera axes.
    pub rotation: Mat3,
    /// t (cm).
    pub translation_cm: Vec3,
}

/// Gauss–Newton iterations of a rigid pose fit at most; it stops earlier when a step moves
/// the pose by less than 1e-7 (rad and cm).
const RIGID_ITERATIONS: usize = 30;

impl RigidPose {
    /// The camera point of model point `x` (cm).
    pub fn camera_cm(&self, x: Vec3) -> Vec3 {
        self.rotation * x + self.translation_cm
    }

    /// The model point of camera point `c` (cm).
    pub fn to_head(&self, c: Vec3) -> Vec3 {
        self.rotation.transpose() * (c - self.translation_cm)
    }

    /// Where the person's vertex that shows at `image_px` lies in the head's frame: on that
    /// pixel's ray, at the depth of the model's vertex `rest_cm` under this pose.
    pub fn head_point(&self, pinhole: &Pinhole, image_px: Vec2, rest_cm: Vec3) -> Vec3 {
        self.to_head(pinhole.back_project(image_px, self.camera_cm(rest_cm).z))
    }

    /// The image point of model point `x`; `None` behind the camera.
    pub fn apply(&self, pinhole: &Pinhole, x: Vec3) -> Option<Vec2> {
        pinhole.project(self.camera_cm(x))
    }

    /// A first guess for [`RigidPose::fit`]: turned by `rotation`, at the distance where the
    /// points' spread in the image matches their spread in cm, centred on their centroid.
    /// `None` with fewer than three points or no spread.
    pub fn initial(pinhole: &Pinhole, from: &[Vec3], to: &[Vec2], rotation: Mat3) -> Option<Self> {
        if from.len() < 3 || from.len() != to.len() {
            return None;
        }
        let n = from.len() as f32;
        let mean_from = from.iter().copied().sum::<Vec3>() / n;
        let mean_to = to.iter().copied().sum::<Vec2>() / n;
        let spread_cm = from.iter().map(|&x| (rotation * (x - mean_from)).truncate().length_squared()).sum::<f32>();
        let spread_px = to.iter().map(|&p| (p - mean_to).length_squared()).sum::<f32>();
        if !(spread_cm > 0.0 && spread_px > 0.0) {
            return None;
        }
        let depth_cm = pinhole.focal_px * (spread_cm / spread_px).sqrt();
        let centre = pinhole.back_project(mean_to, depth_cm);
        Some(Self { rotation, translation_cm: centre - rotation * mean_from })
    }

    /// The pose taking model points `from` to image points `to` with least squared image
    /// error, by Gauss–Newton from `start`; pulled toward `prior`'s pose by moving each target
    /// `weight / (1 + weight)` of the way to where the prior sees the point. `None` with fewer
    /// than four points, a point behind the camera or a singular step.
    pub fn fit(
        pinhole: &Pinhole,
        from: &[Vec3],
        to: &[Vec2],
        start: &Self,
        prior: Option<(&Self, f64)>,
    ) -> Option<Self> {
        if from.len() < 4 || from.len() != to.len() {
            return None;
        }
        let targets: Vec<glam::DVec2> = match prior {
            Some((pose, weight)) => {
                let share = weight / (1.0 + weight);
                from.iter()
                    .zip(to)
                    .map(|(&x, &p)| {
                        let q = pose.apply(pinhole, x).unwrap_or(p);
                        p.as_dvec2() + share * (q - p).as_dvec2()
                    })
                    .collect()
            }
            None => to.iter().map(|p| p.as_dvec2()).collect(),
        };
        let focal = f64::from(pinhole.focal_px);
        let principal = pinhole.principal_px.as_dvec2();
        let mut rotation = start.rotation.as_dmat3();
        let mut translation = start.translation_cm.as_dvec3();
        for _ in 0..RIGID_ITERATIONS {
            let mut normal = [0.0f64; 36];
            let mut gradient = [[0.0f64; 1]; 6];
            for (x, target) in from.iter().zip(&targets) {
                let turned = rotation * x.as_dvec3();
                let c = turned + translation;
                if c.z <= 1e-3 {
                    return None;
                }
                let residual = [focal * c.x / c.z + principal.x - target.x, focal * c.y / c.z + principal.y - target.y];
                // d(image)/dc, then dc/d(ω, t) = [-[R x]×, I].
                let dc = [
                    DVec3::new(focal / c.z, 0.0, -focal * c.x / (c.z * c.z)),
                    DVec3::new(0.0, focal / c.z, -focal * c.y / (c.z * c.z)),
                ];
                for (row, r) in dc.iter().zip(residual) {
                    let jacobian = [
                        row.y * -turned.z + row.z * turned.y,
                        row.x * turned.z - row.z * turned.x,
                        -row.x * turned.y + row.y * turned.x,
                        row.x,
                        row.y,
                        row.z,
                    ];
                    for i in 0..6 {
                        gradient[i][0] -= jacobian[i] * r;
                        for j in 0..6 {
                            normal[i * 6 + j] += jacobian[i] * jacobian[j];
                        }
                    }
                }
            }
            let step = solve_dense(&mut normal, &mut gradient, 6)?;
            let turn = DVec3::new(step[0][0], step[1][0], step[2][0]);
            let shift = DVec3::new(step[3][0], step[4][0], step[5][0]);
            if !(turn.is_finite() && shift.is_finite()) {
                return None;
            }
            rotation = DMat3::from_quat(glam::DQuat::from_scaled_axis(turn)) * rotation;
            translation += shift;
            if turn.length() < 1e-7 && shift.length() < 1e-7 {
                break;
            }
        }
        Some(Self { rotation: rotation.as_mat3(), translation_cm: translation.as_vec3() })
    }

    /// [`RigidPose::fit`], then refitted without the worst `drop_fraction` of the points.
    pub fn fit_trimmed(
        pinhole: &Pinhole,
        from: &[Vec3],
        to: &[Vec2],
        drop_fraction: f32,
        start: &Self,
        prior: Option<(&Self, f64)>,
    ) -> Option<Self> {
        fit_trimmed(
            from,
            to,
            drop_fraction,
            4,
            |f, t| Self::fit(pinhole, f, t, start, prior),
            |pose, x| pose.apply(pinhole, x).unwrap_or(Vec2::splat(f32::INFINITY)),
        )
    }
}

/// Why a sequence does not tell its camera's focal length ([`FocalEstimate::untold`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Untold {
    /// Its neutral frame shows fewer of [`STABLE_VERTICES`] than [`MIN_STABLE_POINTS`]
    /// (sparse points such as the 42 feature points hold none of them).
    TooFewStablePoints {
        /// How many it shows.
        found: usize,
    },
    /// The error is least at the shortest focal length tried, falling all the way there.
    LeastAtShortest,
    /// No focal length explains the points [`FOCAL_MIN_GAIN`] better than the longest.
    NoGain,
}

/// The fewest stable points a frame's head pose is fitted to; with fewer it is fitted to
/// every point, trimmed (`EstimateParams::min_stable_points`' default), and the focal length is
/// not looked for.
pub const MIN_STABLE_POINTS: usize = 6;

/// What a sequence says of its camera's focal length ([`estimate_focal_px`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FocalEstimate {
    /// The focal length whose rigid head explains the stable points best (px); `None` when the
    /// sequence does not tell: its best residual is not [`FOCAL_MIN_GAIN`] below the nearly
    /// affine camera's (the longest focal length tried), as when the head does not turn, or
    /// the residual is least at the shortest focal length tried (the shipped smile: 0.368 px
    /// there against 0.425 at the longest, falling all the way, where a turning head's curve
    /// has its least inside the range: 0.786 px at 873 px of 367-11,749).
    pub focal_px: Option<f32>,
    /// The focal length with the least residual, told or not (px).
    pub best_px: f32,
    /// Per focal length tried, from the shortest, the rms image error of the stable points
    /// kept by the trimmed pose fits (px).
    pub curve: Vec<(f32, f32)>,
    /// Why `focal_px` is `None`, when it is.
    pub untold: Option<Untold>,
}

/// The focal lengths [`estimate_focal_px`] tries, as multiples of the image's diagonal: 0.5
/// (a 90° diagonal field of view) to 16 (a long lens, nearly an affine camera), a quarter
/// octave apart; the best is refined between its neighbours.
pub const FOCAL_DIAGONALS: (f32, f32) = (0.5, 16.0);

/// The sequence tells its focal length when the best residual is below this share of the
/// longest focal length's.
pub const FOCAL_MIN_GAIN: f32 = 0.9;

/// The focal length (px) under which the stable points of every frame are best explained as
/// one rigid head, seen through a pinhole at `principal_px`: per focal length, the head's
/// shape is the neutral frame's stable points put on their rays at the model's depth under the
/// neutral frame's pose (as the rigid head pose does), each frame's pose is fitted to it,
/// trimmed of its worst fifth, and the kept points' image errors are summed. `frames` holds
/// each frame's points by vertex, `neutral` the index of the neutral one, `rest_cm` the model's
/// rest face and `rotation` the model's turn toward the camera (the first guess of a pose).
/// Only a head that turns tells the focal length: the further from the image plane a point
/// lies, the more perspective moves it.
pub fn estimate_focal_px(
    rest_cm: &[[f32; 3]],
    frames: &[std::collections::BTreeMap<u32, Vec2>],
    neutral: usize,
    principal_px: Vec2,
    diagonal_px: f32,
    rotation: Mat3,
) -> FocalEstimate {
    let residual = |focal_px: f32| -> f32 {
        let pinhole = Pinhole { focal_px, principal_px };
        let pairs = |points: &std::collections::BTreeMap<u32, Vec2>, shape: &dyn Fn(u32) -> Option<Vec3>| {
            STABLE_VERTICES
                .iter()
                .filter_map(|&v| Some((shape(v)?, *points.get(&v)?)))
                .unzip::<Vec3, Vec2, Vec<Vec3>, Vec<Vec2>>()
        };
        let rest = |v: u32| rest_cm.get(v as usize).map(|&p| Vec3::from(p));
        let (from, to) = pairs(&frames[neutral], &rest);
        let Some(neutral_pose) = RigidPose::initial(&pinhole, &from, &to, rotation)
            .and_then(|start| RigidPose::fit_trimmed(&pinhole, &from, &to, 0.2, &start, None))
        else {
            return f32::INFINITY;
        };
        let head: std::collections::BTreeMap<u32, Vec3> = STABLE_VERTICES
            .iter()
            .filter_map(|&v| Some((v, neutral_pose.head_point(&pinhole, *frames[neutral].get(&v)?, rest(v)?))))
            .collect();
        let (mut total, mut count) = (0.0f64, 0usize);
        let mut last = neutral_pose;
        for points in frames {
            let (from, to) = pairs(points, &|v| head.get(&v).copied());
            let Some(pose) = RigidPose::fit_trimmed(&pinhole, &from, &to, 0.2, &last, None) else { continue };
            let mut errors: Vec<f32> = from
                .iter()
                .zip(&to)
                .map(|(&x, &p)| pose.apply(&pinhole, x).map_or(f32::INFINITY, |q| q.distance_squared(p)))
                .collect();
            errors.sort_by(f32::total_cmp);
            let keep = (errors.len() as f32 * 0.8).ceil() as usize;
            total += errors[..keep].iter().map(|&e| e as f64).sum::<f64>();
            count += keep;
            last = pose;
        }
        if count == 0 { f32::INFINITY } else { (total / count as f64).sqrt() as f32 }
    };
    let (shortest, longest) = FOCAL_DIAGONALS;
    let steps = (4.0 * (longest / shortest).log2()).round() as i32;
    let mut curve: Vec<(f32, f32)> = (0..=steps)
        .map(|k| {
            let focal = diagonal_px * shortest * 2f32.powf(k as f32 / 4.0);
            (focal, residual(focal))
        })
        .collect();
    let best = (0..curve.len()).min_by(|&a, &b| curve[a].1.total_cmp(&curve[b].1)).expect("candidates");
    // Golden-section search between the best's neighbours, in log focal length.
    let (mut low, mut high) = (curve[best.saturating_sub(1)].0.ln(), curve[(best + 1).min(curve.len() - 1)].0.ln());
    let golden = 0.618_034f32;
    let (mut a, mut b) = (high - golden * (high - low), low + golden * (high - low));
    let (mut fa, mut fb) = (residual(a.exp()), residual(b.exp()));
    for _ in 0..12 {
        if fa < fb {
            high = b;
            (b, fb) = (a, fa);
            a = high - golden * (high - low);
            fa = residual(a.exp());
        } else {
            low = a;
            (a, fa) = (b, fb);
            b = low + golden * (high - low);
            fb = residual(b.exp());
        }
    }
    let (refined, refined_rms) = if fa < fb { (a.exp(), fa) } else { (b.exp(), fb) };
    let (best_px, best_rms) = if refined_rms < curve[best].1 { (refined, refined_rms) } else { curve[best] };
    curve.sort_by(|x, y| x.0.total_cmp(&y.0));
    let longest_rms = curve.last().expect("candidates").1;
    let found = STABLE_VERTICES.iter().filter(|v| frames[neutral].contains_key(v)).count();
    let untold = if found < MIN_STABLE_POINTS {
        Some(Untold::TooFewStablePoints { found })
    } else if best == 0 {
        // No minimum: points that move unlike a rigid head (a smile's cheeks pushing the
        // face's edge out) are explained ever better by ever stronger perspective.
        Some(Untold::LeastAtShortest)
    } else if !best_rms.is_finite() || best_rms >= FOCAL_MIN_GAIN * longest_rms {
        Some(Untold::NoGain)
    } else {
        None
    };
    FocalEstimate { focal_px: untold.is_none().then_some(best_px), best_px, curve, untold }
}

/// MediaPipe landmarks (canonical-mesh vertices) that facial expressions move least: the nose
/// from its lower bridge to its tip, and the face's edge from the temples to the cheekbones'
/// level: the model moves none by more than 3.1 px under any preset, any single muscle at
/// full strength or the jaw (the lower bridge, 197, under surprise; the others 2.7 px at
/// most). The eye corners, the forehead and the upper bridge are left out (orbicularis oculi,
/// frontalis and procerus move them by 4-15 px), and so is the jaw line, which on a real face
/// moves with the jaw.
pub const STABLE_VERTICES: [u32; 20] =
    [197, 195, 5, 4, 1, 19, 21, 251, 162, 389, 127, 356, 34, 264, 234, 454, 227, 447, 93, 323];

/// The smoothest field over a triangle mesh that takes the `known` values at their vertices:
/// the one whose cotangent Laplacian (from the 3D positions) is least in the sum of squares
/// over the vertices (a discrete biharmonic field). It spreads along the surface, so values do
/// not cross an opening cut into the mesh (the mouth, the eyes) the way a field over the image
/// would. Per vertex (`positions_cm`'s numbering): a known value as it is, a spread one, or
/// `None` for a vertex no known vertex reaches along the triangles' edges.
pub fn biharmonic_on_mesh(
    positions_cm: &[[f32; 3]],
    triangles: &[[u32; 3]],
    known: &BTreeMap<u32, Vec2>,
) -> Vec<Option<Vec2>> {
    let n = positions_cm.len();
    let at = |v: u32| DVec3::from(positions_cm[v as usize].map(f64::from));
    // The Laplacian's rows, L = D − W with W the cotangent weights, as sparse maps.
    let mut rows: Vec<BTreeMap<usize, f64>> = vec![BTreeMap::new(); n];
    for t in triangles.iter().filter(|t| t.iter().all(|&v| (v as usize) < n)) {
        for k in 0..3 {
            let (i, j, opposite) = (t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize, t[k]);
            let (u, w) = (at(i as u32) - at(opposite), at(j as u32) - at(opposite));
            let half_cot = 0.5 * u.dot(w) / u.cross(w).length().max(1e-12);
            for (a, b) in [(i, j), (j, i)] {
                *rows[a].entry(b).or_default() -= half_cot;
                *rows[a].entry(a).or_default() += half_cot;
            }
        }
    }
    // The free vertices a known one reaches; the others stay unknown.
    let mut reached: Vec<bool> = (0..n).map(|v| known.contains_key(&(v as u32))).collect();
    let mut queue: Vec<usize> = (0..n).filter(|&v| reached[v]).collect();
    while let Some(v) = queue.pop() {
        for &u in rows[v].keys() {
            if !reached[u] {
                reached[u] = true;
                queue.push(u);
            }
        }
    }
    let free: Vec<usize> = (0..n).filter(|&v| reached[v] && !known.contains_key(&(v as u32))).collect();
    let index: BTreeMap<usize, usize> = free.iter().enumerate().map(|(k, &v)| (v, k)).collect();
    // Minimise Σ_k (L x)_k² over the free x: (Lᵀ L)_ff x_f = −(Lᵀ L)_fc x_c.
    let size = free.len();
    let (mut m, mut rhs) = (vec![0.0f64; size * size], vec![[0.0f64; 2]; size]);
    for row in &rows {
        for (&i, &li) in row {
            let Some(&fi) = index.get(&i) else { continue };
            for (&j, &lj) in row {
                match (index.get(&j), known.get(&(j as u32))) {
                    (Some(&fj), _) => m[fi * size + fj] += li * lj,
                    (None, Some(value)) => {
                        rhs[fi][0] -= li * lj * f64::from(value.x);
                        rhs[fi][1] -= li * lj * f64::from(value.y);
                    }
                    (None, None) => {}
                }
            }
        }
    }
    let spread = if size == 0 { Some(Vec::new()) } else { solve_dense(&mut m, &mut rhs, size) };
    (0..n)
        .map(|v| match (known.get(&(v as u32)), index.get(&v)) {
            (Some(&value), _) => Some(value),
            (None, Some(&k)) => spread.as_ref().map(|x| Vec2::new(x[k][0] as f32, x[k][1] as f32)),
            (None, None) => None,
        })
        .collect()
}

/// Solves `m x = rhs` (`size × size`, row-major; `C` right-hand sides) by Gaussian elimination
/// with partial pivoting; `None` when `m` is singular.
fn solve_dense<const C: usize>(m: &mut [f64], rhs: &mut [[f64; C]], size: usize) -> Option<Vec<[f64; C]>> {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(f64::MIN_POSITIVE);
    for col in 0..size {
        let pivot = (col..size).max_by(|&a, &b| m[a * size + col].abs().total_cmp(&m[b * size + col].abs()))?;
        if m[pivot * size + col].abs() <= 1e-12 * scale {
            return None;
        }
        if pivot != col {
            for k in 0..size {
                m.swap(col * size + k, pivot * size + k);
            }
            rhs.swap(col, pivot);
        }
        for row in col + 1..size {
            let factor = m[row * size + col] / m[col * size + col];
            if factor == 0.0 {
                continue;
            }
            for k in col..size {
                m[row * size + k] -= factor * m[col * size + k];
            }
            let above = rhs[col];
            for (value, a) in rhs[row].iter_mut().zip(above) {
                *value -= factor * a;
            }
        }
    }
    let mut x = vec![[0.0f64; C]; size];
    for row in (0..size).rev() {
        for c in 0..C {
            let mut sum = rhs[row][c];
            for k in row + 1..size {
                sum -= m[row * size + k] * x[k][c];
            }
            x[row][c] = sum / m[row * size + row];
        }
    }
    Some(x)
}
