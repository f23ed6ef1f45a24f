//! Pyramidal Lucas–Kanade point tracking with a forward–backward check.

use crate::image::{GreyImage, Pyramid};
use glam::{Mat2, Vec2};
use rayon::prelude::*;

/// What became of a tracked point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackStatus {
    /// Tracked.
    Tracked,
    /// Its window in the first image has too little texture to fix a motion (the smaller
    /// eigenvalue of its structure tensor is under [`LucasKanade::min_eigenvalue`]).
    Flat,
    /// It left the image (or started outside it).
    OutOfImage,
    /// Tracked back from where it went, it missed its start by more than
    /// [`LucasKanade::max_round_trip_px`].
    Inconsistent,
    /// The iteration diverged.
    Lost,
    /// Where it went, the window does not look like its window in the first image: their
    /// correlation is under [`LucasKanade::min_correlation`] (something else covers it now).
    Mismatched,
    /// It moved unlike the points nearest it (see [`crate::AnchoredTracker`]): it matched a
    /// look-alike elsewhere.
    Incoherent,
}

/// One point's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    /// Where it went (px); its start when it was not tracked.
    pub position_px: Vec2,
    /// Whether it can be trusted.
    pub status: TrackStatus,
    /// With [`LucasKanade::track_checked`]: how far the round trip missed its start (px).
    pub round_trip_px: Option<f32>,
}

impl Track {
    /// Whether it was tracked (and passed the check, if it was checked).
    pub fn is_tracked(&self) -> bool {
        self.status == TrackStatus::Tracked
    }
}

/// The default [`LucasKanade::min_correlation`]. Measured on textured faces making
/// expressions their model did not make (`out_of_model`'s markerless block) and a hand of
/// skin-like texture over a quarter of one (`tests/out_of_model.rs`): with no such check
/// the regenerated face was 2.41 px from the truth and 9 of the 108 points under the hand were
/// taken for the face; at 0.8, 2.43 px and 5; at 0.9, 2.46 px and 1.
pub const MIN_CORRELATION: f32 = 0.8;

/// The tracker's parameters; [`LucasKanade::default`] gives the values it was measured with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LucasKanade {
    /// The window is `2 r + 1` px square at the coarser levels.
    pub window_radius_px: usize,
    /// The window's `r` at the finest level. Measured on textured faces making expressions
    /// their model did not make (`out_of_model`'s markerless block, `tools/flow_compare.py`):
    /// with r = 4, 5, 6, 7, 8, 9 the points kept were 0.60, 0.64, 0.68, 0.74, 0.78, 0.83 px from
    /// the truth and 14.8, 13.4, 12.7, 12.4, 12.0, 12.0 % were left out; the regenerated face
    /// was 2.75, 2.75, 2.42, 2.42, 2.41, 2.42 px from it. A smaller window deforms less with the
    /// skin but holds less texture. (Those figures are of the uniform window, before
    /// `window_sigma_share`.)
    pub finest_window_radius_px: usize,
    /// The window's pixels are weighted by a Gaussian of this share of its radius about the
    /// point (0: every pixel alike), so the skin's motion at the point counts more than at the
    /// window's edge, where an expression deforms it away from a shift. Measured as above,
    /// with r = 6 at the finest level and four levels back in the check: shares 0, 0.35, 0.5,
    /// 0.6 gave points kept 0.68, 0.59, 0.63, 0.64 px from the truth, 12.7, 16.2, 12.0, 11.3 %
    /// left out, the regenerated face 2.33, 2.28, 2.22, 2.23 px; on the point-frames that DIS medium also kept, 0.654, 0.561,
    /// 0.601, 0.615 px against its 0.635, 0.599, 0.634, 0.637. With r = 8, 0.4 and 0.5 gave
    /// 2.29 and 2.30 px, with r = 5 and 0.6 2.33 px.
    pub window_sigma_share: f32,
    /// Pyramid levels used (the pyramids may have more).
    pub levels: usize,
    /// Gauss–Newton steps per level at most.
    pub max_iterations: usize,
    /// A step shorter than this ends a level's iteration (px).
    pub epsilon_px: f32,
    /// The smaller eigenvalue of a window's structure tensor over its pixel count, below
    /// which the point is [`TrackStatus::Flat`] (grey levels² per px²).
    pub min_eigenvalue: f32,
    /// Pyramid levels of the forward–backward check's track back (at most `levels`): it
    /// starts where the point came from, so it needs the coarse levels only to find a point
    /// that went wrong far from there. Measured as for `window_sigma_share` (with it): 4, 2, 1
    /// levels left 12.0, 11.7, 9.7 % out, the points kept 0.631, 0.646, 0.745 px from the
    /// truth (0.601, 0.613, 0.665 on the point-frames DIS medium also kept, against its 0.634,
    /// 0.636, 0.654), the regenerated face 2.22, 2.21, 2.16 px; 2 levels instead of 4 made a
    /// frame of a sequence about 1.4 times faster (`flow_time`, eight alternating rounds).
    pub backward_levels: usize,
    /// The largest round-trip error [`LucasKanade::track_checked`] accepts (px). Measured on
    /// textured faces making expressions their model did not make (`out_of_model`'s
    /// markerless block, with a 15 px window at every level and no correlation check): 0.5 px
    /// left 15 % of the point-frames out and the regenerated face was 0.67 of no motion's
    /// error from the truth, 1 px 10.5 % and 0.57, 2 px 0.54 (the points followed 0.63, 0.70
    /// and 0.76 px from the truth).
    pub max_round_trip_px: f32,
    /// The smallest correlation (−1 to 1) of a point's window in the first image and where it
    /// went, below which the point is [`TrackStatus::Mismatched`].
    pub min_correlation: f32,
}

impl Default for LucasKanade {
    fn default() -> Self {
        Self {
            window_radius_px: 7,
            finest_window_radius_px: 6,
            window_sigma_share: 0.5,
            backward_levels: 2,
            levels: 4,
            max_iterations: 20,
            epsilon_px: 0.01,
            min_eigenvalue: 1.0,
            max_round_trip_px: 1.0,
            min_correlation: MIN_CORRELATION,
        }
    }
}

/// A point's window in the first image at one level: the sums the Gauss–Newton step needs,
/// and the inverse of its structure tensor.
#[derive(Clone)]
struct Template {
    /// Its values less their mean.
    values: Vec<f32>,
    /// The gradient at each of its pixels, times the pixel's weight.
    gradients: Vec<Vec2>,
    /// Σ (value − mean) × gradient.
    value_gradient: Vec2,
    /// Σ gradient.
    gradient_sum: Vec2,
    /// The standard deviation of its values.
    deviation: f32,
    /// Its radius (px): it is `2 r + 1` px square.
    radius: usize,
    inverse_tensor: Mat2,
    min_eigenvalue: f32,
}

/// Points of one image made ready to be tracked from it ([`LucasKanade::prepare`]): each
/// point's windows at every level, computed once. A sequence tracked against one frame (its
/// neutral frame) reuses them at every frame.
#[derive(Clone)]
pub struct Prepared {
    points_px: Vec<Vec2>,
    /// Per point, per level from the finest: its window there, `None` at a coarse level
    /// where the window does not fit in the image (it is skipped); no levels at all for a
    /// point outside the image or with a flat window.
    windows: Vec<Result<Vec<Option<Template>>, TrackStatus>>,
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared").field("points", &self.points_px.len()).finish_non_exhaustive()
    }
}

impl Prepared {
    /// The points, px.
    pub fn points_px(&self) -> &[Vec2] {
        &self.points_px
    }
}

/// The pixels of `image`'s `(2 r + 1)²` window about `centre`, bilinearly interpolated, in
/// row order, to `visit`. Every pixel of the window shares one set of interpolation weights;
/// a window inside the image is read without clamping.
fn for_window(image: &GreyImage, centre: Vec2, r: usize, mut visit: impl FnMut(usize, f32)) {
    let (x0, y0) = (centre.x.floor(), centre.y.floor());
    let (fx, fy) = (centre.x - x0, centre.y - y0);
    let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    let (x0, y0, r) = (x0 as isize, y0 as isize, r as isize);
    let (w, h) = (image.width() as isize, image.height() as isize);
    let side = 2 * r + 1;
    if x0 - r >= 0 && y0 - r >= 0 && x0 + r + 1 < w && y0 + r + 1 < h {
        let pixels = image.pixels();
        for dy in 0..side {
            let row = ((y0 - r + dy) * w + x0 - r) as usize;
            let (top, bottom) = (
                &pixels[row..row + side as usize + 1],
                &pixels[row + w as usize..row + w as usize + side as usize + 1],
            );
            for dx in 0..side as usize {
                let value = weights[0] * top[dx]
                    + weights[1] * top[dx + 1]
                    + weights[2] * bottom[dx]
                    + weights[3] * bottom[dx + 1];
                visit(dy as usize * side as usize + dx, value);
            }
        }
    } else {
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (x0 + dx, y0 + dy);
                let value = weights[0] * image.at(x, y)
                    + weights[1] * image.at(x + 1, y)
                    + weights[2] * image.at(x, y + 1)
                    + weights[3] * image.at(x + 1, y + 1);
                visit(((dy + r) * side + dx + r) as usize, value);
            }
        }
    }
}

impl LucasKanade {
    /// Tracks `points` (px in `from`'s image) into `to`'s image, over the threads; `guesses`,
    /// when given, are where each is expected (px), e.g. the last frame's motion carried on.
    pub fn track(&self, from: &Pyramid, to: &Pyramid, points: &[Vec2], guesses: Option<&[Vec2]>) -> Vec<Track> {
        // Each point's windows made and used at once: kept for every point first (as
        // `prepare` does), they made a single track 1.8 times slower.
        points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| {
                let windows = self.windows(from, p, self.levels);
                self.track_point(&windows, to, p, guesses.and_then(|g| g.get(i).copied()))
            })
            .collect()
    }

    /// [`LucasKanade::track`], then each tracked point tracked back from where it went: one
    /// that misses its start by more than [`LucasKanade::max_round_trip_px`] is
    /// [`TrackStatus::Inconsistent`].
    pub fn track_checked(&self, from: &Pyramid, to: &Pyramid, points: &[Vec2], guesses: Option<&[Vec2]>) -> Vec<Track> {
        let forward = self.track(from, to, points, guesses);
        self.check(forward, from, to, points)
    }

    /// `points` of `from` made ready to be tracked from it, over the threads (see
    /// [`Prepared`]).
    pub fn prepare(&self, from: &Pyramid, points: Vec<Vec2>) -> Prepared {
        let windows = points.par_iter().map(|&p| self.windows(from, p, self.levels)).collect();
        Prepared { points_px: points, windows }
    }

    /// [`LucasKanade::track_checked`] from `prepared`, the points of `from`.
    pub fn track_prepared_checked(
        &self,
        prepared: &Prepared,
        from: &Pyramid,
        to: &Pyramid,
        guesses: Option<&[Vec2]>,
    ) -> Vec<Track> {
        let forward = prepared
            .windows
            .par_iter()
            .zip(&prepared.points_px)
            .enumerate()
            .map(|(i, (windows, &p))| self.track_point(windows, to, p, guesses.and_then(|g| g.get(i).copied())))
            .collect();
        self.check(forward, from, to, &prepared.points_px)
    }

    /// Tracks each tracked point of `forward` back from `to` into `from` (through
    /// [`LucasKanade::backward_levels`] levels, from its start), flagging a round trip that
    /// misses its start in `points`.
    fn check(&self, mut forward: Vec<Track>, from: &Pyramid, to: &Pyramid, points: &[Vec2]) -> Vec<Track> {
        forward.par_iter_mut().zip(points).filter(|(track, _)| track.is_tracked()).for_each(|(track, &start)| {
            let windows = self.windows(to, track.position_px, self.backward_levels);
            let back = self.track_point(&windows, from, track.position_px, Some(start));
            let miss = if back.is_tracked() { back.position_px.distance(start) } else { f32::INFINITY };
            track.round_trip_px = Some(miss);
            if miss > self.max_round_trip_px {
                track.status = TrackStatus::Inconsistent;
            }
        });
        forward
    }

    /// The levels `pyramid` has, of those asked for.
    fn levels_in(&self, pyramid: &Pyramid) -> usize {
        self.levels.max(1).min(pyramid.len())
    }

    /// `start`'s windows in `from`, per level from the finest, at most `levels` of them (see
    /// [`Prepared`]), or why it cannot be tracked.
    fn windows(&self, from: &Pyramid, start: Vec2, levels: usize) -> Result<Vec<Option<Template>>, TrackStatus> {
        if !start.is_finite() || !from.level(0).contains(start, 0.0) {
            return Err(TrackStatus::OutOfImage);
        }
        let finest = self.template(from, 0, start);
        if finest.min_eigenvalue < self.min_eigenvalue {
            return Err(TrackStatus::Flat);
        }
        let mut windows = vec![Some(finest)];
        for level in 1..self.levels_in(from).min(levels.max(1)) {
            let at = start / (1u32 << level) as f32;
            // A coarse level at which the window does not fit in the image is skipped: there
            // the clamped edge would take the window's place.
            let fits = from.level(level).contains(at, self.window_radius_px as f32);
            windows.push(fits.then(|| self.template(from, level, at)));
        }
        Ok(windows)
    }

    fn track_point(
        &self,
        windows: &Result<Vec<Option<Template>>, TrackStatus>,
        to: &Pyramid,
        start: Vec2,
        guess: Option<Vec2>,
    ) -> Track {
        let untracked = |status| Track { position_px: start, status, round_trip_px: None };
        let windows = match windows {
            Ok(windows) => windows,
            Err(status) => return untracked(*status),
        };
        let levels = windows.len().min(self.levels_in(to));
        let top = levels - 1;
        // The motion carried down the pyramid, in the current level's pixels.
        let mut carried = guess.map_or(Vec2::ZERO, |g| g - start) / (1u32 << top) as f32;
        for level in (0..levels).rev() {
            let at = start / (1u32 << level) as f32;
            let Some(template) = &windows[level] else {
                carried *= 2.0;
                continue;
            };
            let image = to.level(level);
            let mut step_total = Vec2::ZERO;
            for _ in 0..self.max_iterations {
                let centre = at + carried + step_total;
                let step = template.inverse_tensor * self.mismatch(template, image, centre);
                let next = centre + step;
                if !next.is_finite() || !image.contains(next, -(template.radius as f32)) {
                    // A coarse level whose window wanders off the image (its window spans
                    // much of the image there) is left out; the finer levels go on.
                    if level > 0 {
                        step_total = Vec2::ZERO;
                        break;
                    }
                    return untracked(if next.is_finite() { TrackStatus::OutOfImage } else { TrackStatus::Lost });
                }
                step_total += step;
                if step.length() < self.epsilon_px {
                    break;
                }
            }
            carried += step_total;
            if level > 0 {
                carried *= 2.0;
            }
        }
        let position_px = start + carried;
        if !to.level(0).contains(position_px, 0.0) {
            return Track { position_px, status: TrackStatus::OutOfImage, round_trip_px: None };
        }
        if let Some(Some(finest)) = windows.first()
            && self.correlation(finest, to.level(0), position_px) < self.min_correlation
        {
            return Track { position_px, status: TrackStatus::Mismatched, round_trip_px: None };
        }
        Track { position_px, status: TrackStatus::Tracked, round_trip_px: None }
    }

    /// The window of `from`'s level `level` about `at`: values less their mean, gradients times
    /// the pixels' weights, and the weighted structure tensor's inverse and smaller eigenvalue
    /// (per pixel).
    fn template(&self, from: &Pyramid, level: usize, at: Vec2) -> Template {
        let r = if level == 0 { self.finest_window_radius_px } else { self.window_radius_px };
        let count = (2 * r + 1) * (2 * r + 1);
        let (mut values, mut gradients) = (vec![0.0f32; count], vec![Vec2::ZERO; count]);
        let (gx, gy) = from.gradients(level);
        for_window(from.level(level), at, r, |k, v| values[k] = v);
        for_window(gx, at, r, |k, g| gradients[k].x = g);
        for_window(gy, at, r, |k, g| gradients[k].y = g);
        let mean = values.iter().sum::<f32>() / count as f32;
        values.iter_mut().for_each(|v| *v -= mean);
        // The Gaussian weights, separable: a row's times a column's, scaled to sum to the
        // pixel count (so the tensor's eigenvalue per pixel keeps its scale).
        let side = 2 * r + 1;
        let sigma = self.window_sigma_share * r as f32;
        let profile: Vec<f32> = (0..side)
            .map(|i| {
                let d = i as f32 - r as f32;
                if sigma > 0.0 { (-0.5 * (d / sigma).powi(2)).exp() } else { 1.0 }
            })
            .collect();
        let scale = count as f32 / profile.iter().sum::<f32>().powi(2);
        let (mut xx, mut xy, mut yy) = (0.0f32, 0.0f32, 0.0f32);
        let (mut value_gradient, mut gradient_sum) = (Vec2::ZERO, Vec2::ZERO);
        for ((row_g, row_v), &py) in gradients.chunks_mut(side).zip(values.chunks(side)).zip(&profile) {
            for ((g, v), &px) in row_g.iter_mut().zip(row_v).zip(&profile) {
                let w = scale * px * py;
                (xx, xy, yy) = (xx + w * g.x * g.x, xy + w * g.x * g.y, yy + w * g.y * g.y);
                *g *= w;
                value_gradient += *v * *g;
                gradient_sum += *g;
            }
        }
        let tensor = Mat2::from_cols(Vec2::new(xx, xy), Vec2::new(xy, yy));
        let half_trace = 0.5 * (xx + yy);
        let min_eigenvalue = (half_trace - (0.25 * (xx - yy).powi(2) + xy * xy).sqrt()) / count as f32;
        let inverse_tensor = if tensor.determinant().abs() > 1e-9 { tensor.inverse() } else { Mat2::ZERO };
        let deviation = (values.iter().map(|v| v * v).sum::<f32>() / count as f32).sqrt();
        Template {
            values,
            gradients,
            value_gradient,
            gradient_sum,
            deviation,
            radius: r,
            inverse_tensor,
            min_eigenvalue,
        }
    }

    /// The correlation of `template` and the window of `image` about `centre` (1: the same
    /// but for brightness and contrast; 0 for a window with no contrast).
    fn correlation(&self, template: &Template, image: &GreyImage, centre: Vec2) -> f32 {
        let (mut sum, mut squares, mut product) = (0.0f32, 0.0f32, 0.0f32);
        for_window(image, centre, template.radius, |k, w| {
            sum += w;
            squares += w * w;
            product += w * template.values[k];
        });
        let count = template.values.len() as f32;
        let variance = squares / count - (sum / count).powi(2);
        // Σ (w − mean) t = Σ w t, the template's values summing to 0.
        let denominator = count * template.deviation * variance.max(0.0).sqrt();
        if denominator > 1e-6 { product / denominator } else { 0.0 }
    }

    /// Σ (template − window of `image` about `centre`, each less its mean and scaled to the
    /// template's contrast) × gradient: the right-hand side of the Gauss–Newton step.
    /// Subtracting the means and matching the contrasts makes the step blind to a change of
    /// brightness and of contrast between the frames (the light turned down or up).
    fn mismatch(&self, template: &Template, image: &GreyImage, centre: Vec2) -> Vec2 {
        let (mut sum, mut squares, mut weighted) = (0.0f32, 0.0f32, Vec2::ZERO);
        for_window(image, centre, template.radius, |k, w| {
            sum += w;
            squares += w * w;
            weighted += w * template.gradients[k];
        });
        let count = template.values.len() as f32;
        let mean = sum / count;
        let deviation = (squares / count - mean * mean).max(0.0).sqrt();
        // A window with no contrast at all is compared as it is (it then fails to match).
        let gain = if deviation > 1e-3 { template.deviation / deviation } else { 1.0 };
        template.value_gradient - gain * (weighted - mean * template.gradient_sum)
    }
}
