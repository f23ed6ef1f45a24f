//! The view's camera as orbit parameters: a target point, a distance and two angles, turned
//! into a pinhole [`render::Camera`] for the view's size.
//!
//! World space is the face's: cm, y up, the face looks along +z, x < 0 is the subject's
//! right. The eye sits at `target + distance · (cos p · sin y, sin p, cos p · cos y)` for yaw
//! y and pitch p, so yaw 0 and pitch 0 look at the face from the front and yaw +90° from the
//! subject's left.

use glam::Vec3;
use render::{Camera, Intrinsics};

/// Pitch is kept this far from straight above or below, where "up" would be undefined (rad).
pub const MAX_PITCH_RAD: f32 = 85.0 * std::f32::consts::PI / 180.0;
/// Nearest the eye may come to the target (cm).
pub const MIN_DISTANCE_CM: f32 = 12.0;
/// Farthest the eye may go from the target (cm).
pub const MAX_DISTANCE_CM: f32 = 200.0;
/// Focal length as a share of the view's shorter side: at the default distance the face
/// fills about two thirds of it, as in `assets/camera/default.toml` (600 px for 480 px).
pub const FOCAL_PER_SIDE: f32 = 1.25;
/// The default camera's distance from the face's origin (cm, `assets/camera/default.toml`).
pub const DEFAULT_DISTANCE_CM: f32 = 40.0;
/// The default camera's target: halfway between chin and hairline (cm).
pub const DEFAULT_TARGET_CM: [f32; 3] = [0.0, -0.57, 0.0];

/// Where the view looks from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// The point looked at and orbited around (cm).
    pub target_cm: [f32; 3],
    /// Eye to target (cm).
    pub distance_cm: f32,
    /// Turn about the vertical axis; 0 is the front, +π/2 the subject's left (rad).
    pub yaw_rad: f32,
    /// Elevation; positive looks down from above (rad).
    pub pitch_rad: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        Self::front()
    }
}

impl Orbit {
    /// In front of the face, as the default camera sees it.
    pub fn front() -> Self {
        Self { target_cm: DEFAULT_TARGET_CM, distance_cm: DEFAULT_DISTANCE_CM, yaw_rad: 0.0, pitch_rad: 0.0 }
    }

    /// From the subject's left, level.
    pub fn side() -> Self {
        Self { yaw_rad: std::f32::consts::FRAC_PI_2, ..Self::front() }
    }

    /// Turns the eye about the target by `yaw_rad` and `pitch_rad`; pitch stays within
    /// ±[`MAX_PITCH_RAD`], yaw within (−π, π].
    pub fn rotate(&mut self, yaw_rad: f32, pitch_rad: f32) {
        use std::f32::consts::{PI, TAU};
        let yaw = (self.yaw_rad + yaw_rad).rem_euclid(TAU);
        self.yaw_rad = if yaw > PI { yaw - TAU } else { yaw };
        self.pitch_rad = (self.pitch_rad + pitch_rad).clamp(-MAX_PITCH_RAD, MAX_PITCH_RAD);
    }

    /// Moves the eye toward the target (`factor` < 1) or away (> 1), within
    /// [[`MIN_DISTANCE_CM`], [`MAX_DISTANCE_CM`]].
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_cm = (self.distance_cm * factor).clamp(MIN_DISTANCE_CM, MAX_DISTANCE_CM);
        }
    }

    /// Moves target and eye together so that what was under the pointer follows a drag of
    /// `right_px`, `down_px` in a view `height_px` tall (at the target's depth).
    pub fn pan(&mut self, right_px: f32, down_px: f32, width_px: f32, height_px: f32) {
        let focal_px = focal_px(width_px, height_px);
        let cm_per_px = self.distance_cm / focal_px;
        let (right, up) = self.screen_axes();
        let target = Vec3::from(self.target_cm) - right * right_px * cm_per_px + up * down_px * cm_per_px;
        if target.is_finite() {
            self.target_cm = target.to_array();
        }
    }

    /// The eye's position (cm).
    pub fn eye_cm(&self) -> [f32; 3] {
        (Vec3::from(self.target_cm) + self.direction() * self.distance_cm).to_array()
    }

    /// The pinhole camera for a view `width_px` × `height_px` (at least 1 × 1), principal
    /// point at its centre.
    pub fn camera(&self, width_px: f32, height_px: f32) -> Camera {
        let (width, height) = (width_px.round().clamp(1.0, 8192.0), height_px.round().clamp(1.0, 8192.0));
        let focal = focal_px(width, height);
        let intrinsics = Intrinsics {
            width_px: width as u32,
            height_px: height as u32,
            focal_px: [focal, focal],
            principal_px: [width / 2.0, height / 2.0],
        };
        // The pitch clamp keeps the view direction off the up axis, so this cannot fail for
        // finite parameters; the front view stands in for anything else.
        Camera::look_at(intrinsics, self.eye_cm(), self.target_cm, [0.0, 1.0, 0.0]).unwrap_or_else(|_| {
            let front = Self::front();
            Camera::look_at(intrinsics, front.eye_cm(), front.target_cm, [0.0, 1.0, 0.0])
                .expect("the front view is a valid camera")
        })
    }

    fn direction(&self) -> Vec3 {
        let (sin_yaw, cos_yaw) = self.yaw_rad.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch_rad.sin_cos();
        Vec3::new(cos_pitch * sin_yaw, sin_pitch, cos_pitch * cos_yaw)
    }

    /// The world directions that appear right and up on screen.
    fn screen_axes(&self) -> (Vec3, Vec3) {
        let back = self.direction();
        let right = Vec3::Y.cross(back).normalize_or(Vec3::X);
        (right, back.cross(right))
    }
}

/// Focal length of a view `width_px` × `height_px` (px).
pub fn focal_px(width_px: f32, height_px: f32) -> f32 {
    FOCAL_PER_SIDE * width_px.min(height_px).max(1.0)
}
