//! Fitting the model to a person in the image, and separating head motion from expression.
//!
//! The neutral fit is a 2D affine map from the model's projected rest face onto the measured
//! neutral points (pose, scale and the face's width and height proportions). The head pose of
//! every frame, the neutral one included, is an [`AffineCamera`]: the model's 3D rest
//! positions of points that expressions move little onto their image positions, with the
//! worst-fitting fifth dropped and the fit repeated, so a point that an expression does move
//! cannot pull the pose. Being 3D, it moves points nearer the camera further when the head
//! turns, which a 2D map between images cannot.

use face::Face;
use glam::{DMat3, DVec3, Mat2, Vec2, Vec3};
use render::Camera;

/// Every vertex of the model's rest face projected through the model camera (px; `None`
/// behind the camera): the model side of the neutral fit.
pub fn rest_face_px(face: &Face, camera: &Camera) -> Vec<Option<Vec2>> {
    face.tissue.surface.positions_cm.iter().map(|&p| camera.project(p).map(Vec2::from)).collect()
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
pub struct HeadMotion {
    /// The neutral frame's pose.
    pub neutral: AffineCamera,
    /// This frame's pose.
    pub frame: AffineCamera,
    /// Frame image displacements → neutral image displacements.
    pub to_neutral: Mat2,
}

impl HeadMotion {
    /// The motion from `neutral` to `frame`.
    pub fn new(neutral: AffineCamera, frame: AffineCamera) -> Self {
        Self { neutral, frame, to_neutral: frame.displacements_to(&neutral) }
    }

    /// Where the point `seen_px` of the vertex at model rest position `rest_cm`, neutral image
    /// position `neutral_px`, would be in the neutral image without the head motion.
    pub fn neutral_image_point(&self, rest_cm: Vec3, neutral_px: Vec2, seen_px: Vec2) -> Vec2 {
        let person_px = neutral_px - self.neutral.apply(rest_cm);
        self.neutral.apply(rest_cm)
            + self.to_neutral * (seen_px - self.frame.apply(rest_cm) - self.frame_displacement(person_px))
            + person_px
    }

    /// Where a point at `at_neutral_px` in the neutral image, of the vertex at model rest
    /// position `rest_cm`, is in this frame: the inverse of [`HeadMotion::neutral_image_point`].
    pub fn frame_image_point(&self, rest_cm: Vec3, at_neutral_px: Vec2) -> Vec2 {
        self.frame.apply(rest_cm) + self.frame_displacement(at_neutral_px - self.neutral.apply(rest_cm))
    }

    fn frame_displacement(&self, neutral_displacement_px: Vec2) -> Vec2 {
        if self.to_neutral.determinant().abs() < 1e-9 {
            return neutral_displacement_px;
        }
        self.to_neutral.inverse() * neutral_displacement_px
    }
}

/// MediaPipe landmarks (canonical-mesh vertices) that facial expressions move least: the nose
/// from its lower bridge to its tip, and the face's edge from the temples to the cheekbones'
/// level: the model moves each by 1.2-2.8 px at most under any preset, any single muscle at
/// full strength or the jaw. The eye corners, the forehead and the upper bridge are left out
/// (orbicularis oculi, frontalis and procerus move them by 4-15 px), and so is the jaw line,
/// which on a real face moves with the jaw.
pub const STABLE_VERTICES: [u32; 20] =
    [197, 195, 5, 4, 1, 19, 21, 251, 162, 389, 127, 356, 34, 264, 234, 454, 227, 447, 93, 323];

/// The thin-plate spline through `values[i]` at `sites[i]` (2D), evaluated at `queries`: the
/// smoothest 2D field (least bending energy) that takes those values there and is affine far
/// away. `smoothing` (≥ 0, in the kernel's units) relaxes it toward a fit rather than an
/// interpolation, for noisy values. `None` with fewer than three sites or when they are
/// collinear.
pub fn thin_plate(sites: &[Vec2], values: &[Vec2], queries: &[Vec2], smoothing: f64) -> Option<Vec<Vec2>> {
    let n = sites.len();
    if n < 3 || values.len() != n {
        return None;
    }
    let kernel = |a: Vec2, b: Vec2| {
        let r2 = f64::from(a.distance_squared(b));
        if r2 <= 0.0 { 0.0 } else { 0.5 * r2 * r2.ln() }
    };
    // [K + sI, P; Pᵀ, 0] [w; a] = [v; 0], P = [1 x y], for x and y at once.
    let size = n + 3;
    let mut m = vec![0.0f64; size * size];
    let mut rhs = vec![[0.0f64; 2]; size];
    for i in 0..n {
        for j in 0..n {
            m[i * size + j] = kernel(sites[i], sites[j]) + if i == j { smoothing } else { 0.0 };
        }
        let p = [1.0, f64::from(sites[i].x), f64::from(sites[i].y)];
        for (k, &pk) in p.iter().enumerate() {
            m[i * size + n + k] = pk;
            m[(n + k) * size + i] = pk;
        }
        rhs[i] = [f64::from(values[i].x), f64::from(values[i].y)];
    }
    let solution = solve_dense(&mut m, &mut rhs, size)?;
    Some(
        queries
            .iter()
            .map(|&q| {
                let mut out = [solution[n][0], solution[n][1]];
                for c in 0..2 {
                    out[c] += solution[n + 1][c] * f64::from(q.x) + solution[n + 2][c] * f64::from(q.y);
                }
                for (i, &s) in sites.iter().enumerate() {
                    let k = kernel(q, s);
                    out[0] += solution[i][0] * k;
                    out[1] += solution[i][1] * k;
                }
                Vec2::new(out[0] as f32, out[1] as f32)
            })
            .collect(),
    )
}

/// Solves `m x = rhs` (`size × size`, row-major; two right-hand sides) by Gaussian elimination
/// with partial pivoting; `None` when `m` is singular.
fn solve_dense(m: &mut [f64], rhs: &mut [[f64; 2]], size: usize) -> Option<Vec<[f64; 2]>> {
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
    let mut x = vec![[0.0f64; 2]; size];
    for row in (0..size).rev() {
        for c in 0..2 {
            let mut sum = rhs[row][c];
            for k in row + 1..size {
                sum -= m[row * size + k] * x[k][c];
            }
            x[row][c] = sum / m[row * size + row];
        }
    }
    Some(x)
}
