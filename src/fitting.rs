//! Fitting the model to a person in the image, and separating head motion from expression.
//!
//! Both are 2D affine maps fitted by least squares: the neutral fit maps the model's
//! projected rest face onto the measured neutral points (pose, scale and the face's width and
//! height proportions); the per-frame head pose maps a frame's points onto the neutral frame's
//! using only points that expressions move little, with the worst-fitting fifth dropped and the
//! fit repeated, so a point that an expression does move cannot pull the pose.

use glam::{Mat2, Vec2};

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
        if from.len() < 3 || from.len() != to.len() {
            return None;
        }
        let n = from.len() as f64;
        let mean_from = from.iter().fold(glam::DVec2::ZERO, |a, p| a + p.as_dvec2()) / n;
        let mean_to = to.iter().fold(glam::DVec2::ZERO, |a, p| a + p.as_dvec2()) / n;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        let (mut ux, mut uy, mut vx, mut vy) = (0.0, 0.0, 0.0, 0.0);
        for (p, q) in from.iter().zip(to) {
            let a = p.as_dvec2() - mean_from;
            let b = q.as_dvec2() - mean_to;
            sxx += a.x * a.x;
            sxy += a.x * a.y;
            syy += a.y * a.y;
            ux += b.x * a.x;
            uy += b.x * a.y;
            vx += b.y * a.x;
            vy += b.y * a.y;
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
        let first = Self::fit(from, to)?;
        let mut order: Vec<usize> = (0..from.len()).collect();
        order.sort_by(|&a, &b| first.apply(from[a]).distance(to[a]).total_cmp(&first.apply(from[b]).distance(to[b])));
        let keep = ((from.len() as f32 * (1.0 - drop_fraction)).ceil() as usize).max(3).min(from.len());
        let kept = &order[..keep];
        let from_kept: Vec<Vec2> = kept.iter().map(|&i| from[i]).collect();
        let to_kept: Vec<Vec2> = kept.iter().map(|&i| to[i]).collect();
        Self::fit(&from_kept, &to_kept).or(Some(first))
    }

    /// Root-mean-square distance of the mapped `from` to `to` (px).
    pub fn rms_residual_px(&self, from: &[Vec2], to: &[Vec2]) -> f32 {
        let sum: f32 = from.iter().zip(to).map(|(p, q)| self.apply(*p).distance_squared(*q)).sum();
        (sum / from.len().max(1) as f32).sqrt()
    }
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

/// MediaPipe landmarks (canonical-mesh vertices) that facial expressions move least: the nose
/// bridge and tip, the inner and outer eye corners, the upper forehead and the temples.
pub const STABLE_VERTICES: [u32; 20] =
    [6, 168, 197, 195, 5, 4, 1, 133, 362, 33, 263, 10, 151, 9, 8, 127, 356, 234, 454, 21];
