//! Pinhole camera: intrinsics in pixels, a rigid world→camera pose in cm, projection.
//!
//! World (mesh) space: cm, y up, the face looks along +z, x < 0 is the subject's right.
//! Camera space is OpenCV's: x right, y down, z forward (along the optical axis), in cm.
//! A point p (world, cm) goes to camera space as `c = R p + t` and to the image as
//!
//! ```text
//! u = fx · c.x / c.z + cx,    v = fy · c.y / c.z + cy      (px)
//! ```
//!
//! Image pixels have their origin at the top-left corner, y down; pixel (i, j) covers
//! [i, i + 1) × [j, j + 1), so its centre is (i + 0.5, j + 0.5) and the principal point of a
//! centred 640 × 480 camera is (320, 240).

use glam::{Mat3, Vec3};
use serde::Deserialize;

/// The camera shipped in `assets/camera/default.toml`: 640 × 480, looking at the default face
/// from the front so that it is about 300 px tall and centred.
pub const DEFAULT_CAMERA_TOML: &str = include_str!("../../../assets/camera/default.toml");

/// Largest image side accepted, in pixels (the GPU backend's texture limit on every driver).
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;

/// Errors of camera construction and of camera files.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A value given to a constructor is out of range.
    #[error("camera field `{field}`: {problem}")]
    Invalid {
        /// The field, as named in the camera file.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// A camera file is not valid TOML or does not have the expected fields and types.
    #[error("camera file '{source_name}': {message}")]
    Parse {
        /// Where the text came from (a file name), as given by the caller.
        source_name: String,
        /// The TOML parser's message, which quotes the offending line.
        message: String,
    },
    /// A camera file parses but a field's value is out of range.
    #[error("camera file '{source_name}': field `{field}`: {problem}")]
    Field {
        /// Where the text came from (a file name), as given by the caller.
        source_name: String,
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
}

fn invalid(field: &'static str, problem: impl Into<String>) -> CameraError {
    CameraError::Invalid { field, problem: problem.into() }
}

/// Pinhole intrinsics: image size, focal lengths and principal point, all in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Focal lengths (fx, fy) in pixels.
    pub focal_px: [f32; 2],
    /// Principal point (cx, cy) in pixels from the image's top-left corner.
    pub principal_px: [f32; 2],
}

impl Intrinsics {
    /// Checks that the size is positive (and at most [`MAX_IMAGE_SIDE_PX`]), the focal lengths
    /// finite and positive and the principal point finite.
    pub fn validate(&self) -> Result<(), CameraError> {
        for (field, side) in [("width_px", self.width_px), ("height_px", self.height_px)] {
            if side == 0 || side > MAX_IMAGE_SIDE_PX {
                return Err(invalid(field, format!("must be in 1..={MAX_IMAGE_SIDE_PX} px, got {side}")));
            }
        }
        if !self.focal_px.iter().all(|f| f.is_finite() && *f > 0.0) {
            return Err(invalid("focal_px", format!("must be finite and positive, got {:?}", self.focal_px)));
        }
        if !self.principal_px.iter().all(|c| c.is_finite()) {
            return Err(invalid("principal_px", format!("must be finite, got {:?}", self.principal_px)));
        }
        Ok(())
    }
}

/// Rigid world→camera transform: `c = R p + t`, p in world cm, c in camera cm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The rotation R, row by row; row k is camera axis k (x right, y down, z forward)
    /// expressed in world coordinates.
    pub rotation_world_to_camera: [[f32; 3]; 3],
    /// The translation t in cm (the world origin in camera coordinates).
    pub translation_cm: [f32; 3],
}

impl Pose {
    /// A camera at `eye_cm` whose optical axis passes through `target_cm`, turned so that the
    /// world direction `up` appears up in the image (towards smaller v). The image's x axis is
    /// then `view × up`: a camera in front of the face (at +z, looking along −z) sees the
    /// subject's right (x < 0) on the image's left.
    pub fn look_at(eye_cm: [f32; 3], target_cm: [f32; 3], up: [f32; 3]) -> Result<Self, CameraError> {
        let (eye, target, up) = (Vec3::from(eye_cm), Vec3::from(target_cm), Vec3::from(up));
        if !eye.is_finite() {
            return Err(invalid("eye_cm", format!("must be finite, got {eye_cm:?}")));
        }
        if !target.is_finite() {
            return Err(invalid("target_cm", format!("must be finite, got {target_cm:?}")));
        }
        if !up.is_finite() || up.length() == 0.0 {
            return Err(invalid("up", format!("must be a finite non-zero direction, got {up:?}")));
        }
        let view = target - eye;
        if view.length() < 1e-6 {
            return Err(invalid("target_cm", format!("must differ from eye_cm, both are {eye_cm:?}")));
        }
        let z_axis = view.normalize();
        let x_axis = z_axis.cross(up);
        // sin of the angle between the view direction and up below 1e-4: no stable roll.
        if x_axis.length() < 1e-4 * up.length() {
            return Err(invalid("up", format!("must not be parallel to the view direction {:?}", z_axis.to_array())));
        }
        let x_axis = x_axis.normalize();
        let y_axis = z_axis.cross(x_axis);
        let rotation = Mat3::from_cols(x_axis, y_axis, z_axis).transpose();
        Ok(Self {
            rotation_world_to_camera: [x_axis.to_array(), y_axis.to_array(), z_axis.to_array()],
            translation_cm: (-(rotation * eye)).to_array(),
        })
    }

    /// Checks that the values are finite and the rotation is orthonormal with determinant +1
    /// (to 1e-3).
    pub fn validate(&self) -> Result<(), CameraError> {
        let rotation = self.rotation();
        if !self.rotation_world_to_camera.iter().flatten().all(|r| r.is_finite()) {
            return Err(invalid("rotation_world_to_camera", "must be finite"));
        }
        let error = (rotation * rotation.transpose() - Mat3::IDENTITY)
            .to_cols_array()
            .iter()
            .fold(0.0f32, |m, e| m.max(e.abs()));
        if error > 1e-3 || (rotation.determinant() - 1.0).abs() > 1e-3 {
            return Err(invalid("rotation_world_to_camera", "must be a rotation (orthonormal rows, determinant +1)"));
        }
        if !self.translation_cm.iter().all(|t| t.is_finite()) {
            return Err(invalid("translation_cm", format!("must be finite, got {:?}", self.translation_cm)));
        }
        Ok(())
    }

    /// R as a glam matrix (rows of `rotation_world_to_camera`).
    pub fn rotation(&self) -> Mat3 {
        let [x, y, z] = self.rotation_world_to_camera;
        Mat3::from_cols(Vec3::from(x), Vec3::from(y), Vec3::from(z)).transpose()
    }

    /// The camera centre in world coordinates, cm: `−Rᵀ t`.
    pub fn eye_cm(&self) -> [f32; 3] {
        (-(self.rotation().transpose() * Vec3::from(self.translation_cm))).to_array()
    }
}

/// A pinhole camera: intrinsics and pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image size, focal lengths, principal point.
    pub intrinsics: Intrinsics,
    /// World→camera transform.
    pub pose: Pose,
}

/// The fields of a camera file; see `assets/camera/default.toml`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    width_px: u32,
    height_px: u32,
    focal_px: [f32; 2],
    principal_px: [f32; 2],
    eye_cm: [f32; 3],
    target_cm: [f32; 3],
    up: [f32; 3],
}

impl Camera {
    /// A validated camera.
    pub fn new(intrinsics: Intrinsics, pose: Pose) -> Result<Self, CameraError> {
        intrinsics.validate()?;
        pose.validate()?;
        Ok(Self { intrinsics, pose })
    }

    /// A camera with `intrinsics` at `eye_cm` looking at `target_cm`; see [`Pose::look_at`].
    pub fn look_at(
        intrinsics: Intrinsics,
        eye_cm: [f32; 3],
        target_cm: [f32; 3],
        up: [f32; 3],
    ) -> Result<Self, CameraError> {
        Self::new(intrinsics, Pose::look_at(eye_cm, target_cm, up)?)
    }

    /// Parses and validates a camera file (the format of `assets/camera/default.toml`).
    /// `source_name` (usually the file name) is quoted in every error, with the field.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, CameraError> {
        let file: CameraFile = toml::from_str(text)
            .map_err(|e| CameraError::Parse { source_name: source_name.to_string(), message: e.to_string() })?;
        let intrinsics = Intrinsics {
            width_px: file.width_px,
            height_px: file.height_px,
            focal_px: file.focal_px,
            principal_px: file.principal_px,
        };
        Self::look_at(intrinsics, file.eye_cm, file.target_cm, file.up).map_err(|error| match error {
            CameraError::Invalid { field, problem } => {
                CameraError::Field { source_name: source_name.to_string(), field, problem }
            }
            other => other,
        })
    }

    /// The camera of [`DEFAULT_CAMERA_TOML`].
    pub fn bundled_default() -> Self {
        // A test parses the same text, so this cannot fail in a tested build.
        Self::from_toml_str(DEFAULT_CAMERA_TOML, "assets/camera/default.toml")
            .expect("the bundled default camera is valid")
    }

    /// Image width in pixels.
    pub fn width_px(&self) -> u32 {
        self.intrinsics.width_px
    }

    /// Image height in pixels.
    pub fn height_px(&self) -> u32 {
        self.intrinsics.height_px
    }

    /// The camera centre in world coordinates, cm.
    pub fn eye_cm(&self) -> [f32; 3] {
        self.pose.eye_cm()
    }

    /// A world point (cm) in camera coordinates (cm): x right, y down, z forward.
    pub fn to_camera_cm(&self, point_cm: [f32; 3]) -> [f32; 3] {
        let [rx, ry, rz] = self.pose.rotation_world_to_camera.map(Vec3::from);
        let p = Vec3::from(point_cm);
        // Row by row, the same arithmetic as `to_camera_cm` in the shader and its CPU twin.
        (Vec3::new(rx.dot(p), ry.dot(p), rz.dot(p)) + Vec3::from(self.pose.translation_cm)).to_array()
    }

    /// Depth of a world point along the optical axis, cm (camera-space z; negative behind).
    pub fn depth_cm(&self, point_cm: [f32; 3]) -> f32 {
        self.to_camera_cm(point_cm)[2]
    }

    /// The image position (px, continuous; see the module docs) of a world point, or `None`
    /// when the point is not in front of the camera (depth ≤ 0). Points outside the image
    /// still project.
    pub fn project(&self, point_cm: [f32; 3]) -> Option<[f32; 2]> {
        let [x, y, z] = self.to_camera_cm(point_cm);
        if z <= 0.0 {
            return None;
        }
        let [fx, fy] = self.intrinsics.focal_px;
        let [cx, cy] = self.intrinsics.principal_px;
        Some([fx * x / z + cx, fy * y / z + cy])
    }

    /// [`Camera::project`] of every point.
    pub fn project_points(&self, points_cm: &[[f32; 3]]) -> Vec<Option<[f32; 2]>> {
        points_cm.iter().map(|&p| self.project(p)).collect()
    }
}
