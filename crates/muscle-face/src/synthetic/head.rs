//! Rigid head motion: a pose about a pivot, and a gentle sway over a sequence.

use super::curves::{Curve, Interpolate, Keyframe};
use glam::{Mat3, Vec3};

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
