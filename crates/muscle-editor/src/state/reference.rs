//! What the view shows beside or behind the face: a photograph or a sequence's frame, the
//! points measured in it, and how the face lands in it.
//!
//! The face lands in an image through an [`ImageProjection`]: an affine camera and, per
//! vertex, what the estimate's regenerated point adds to it (the person's shape, which the
//! model does not have). Built from an estimate, it takes the estimated face exactly to the
//! regenerated points the estimate reports; a face edited by hand then moves in the image as
//! its vertices move in the model. Fitted to pins, it is the camera alone.

use glam::{Vec2, Vec3};
use muscle_face::fitting::AffineCamera;
use std::collections::BTreeMap;
use std::sync::Arc;

/// How the view shows the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReferenceLayout {
    /// The 3D face alone.
    #[default]
    Face,
    /// The face drawn over the photograph, where it lands in it.
    Overlay,
    /// The photograph with the face over it, beside the 3D face.
    SideBySide,
}

impl ReferenceLayout {
    /// Every layout.
    pub const ALL: [ReferenceLayout; 3] =
        [ReferenceLayout::Face, ReferenceLayout::Overlay, ReferenceLayout::SideBySide];

    /// Its name in the view's toolbar.
    pub fn label(self) -> &'static str {
        match self {
            ReferenceLayout::Face => "3D face",
            ReferenceLayout::Overlay => "Over the photograph",
            ReferenceLayout::SideBySide => "Side by side",
        }
    }
}

/// How a face (cm) lands in an image (px); see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageProjection {
    /// The camera.
    pub camera: AffineCamera,
    /// What each vertex adds to the camera's image of it (px); empty for the camera alone.
    pub offsets_px: Vec<Vec2>,
}

impl ImageProjection {
    /// The camera alone.
    pub fn camera_only(camera: AffineCamera) -> Self {
        Self { camera, offsets_px: Vec::new() }
    }

    /// The projection that takes `surface_cm` to `regenerated_px` (one per vertex, `None`
    /// where the estimate has no image point): the least-squares camera, and the remainder
    /// per vertex (zero where the point is unknown). `None` with fewer than four points.
    pub fn from_regenerated(surface_cm: &[[f32; 3]], regenerated_px: &[Option<Vec2>]) -> Option<Self> {
        let (from, to): (Vec<Vec3>, Vec<Vec2>) =
            surface_cm.iter().zip(regenerated_px).filter_map(|(x, p)| Some((Vec3::from(*x), (*p)?))).unzip();
        let camera = AffineCamera::fit(&from, &to, None)?;
        let offsets_px = surface_cm
            .iter()
            .zip(regenerated_px)
            .map(|(x, p)| p.map_or(Vec2::ZERO, |p| p - camera.apply(Vec3::from(*x))))
            .collect();
        Some(Self { camera, offsets_px })
    }

    /// Where each vertex of `surface_cm` lands (px).
    pub fn project(&self, surface_cm: &[[f32; 3]]) -> Vec<Vec2> {
        surface_cm
            .iter()
            .enumerate()
            .map(|(v, x)| self.camera.apply(Vec3::from(*x)) + self.offsets_px.get(v).copied().unwrap_or(Vec2::ZERO))
            .collect()
    }
}

/// A named point dragged onto a photograph to fit the face to it by hand.
#[derive(Clone, Debug, PartialEq)]
pub struct Pin {
    /// What it marks, e.g. "nose tip".
    pub name: &'static str,
    /// The mesh vertex it marks.
    pub vertex: u32,
    /// Where it is on the photograph (px).
    pub at_px: Vec2,
}

/// The pins, by the vertices of the MediaPipe face mesh (the default face's mesh): eye
/// corners, nose tip, mouth corners and chin. "Left" and "right" are the person's.
pub const PIN_VERTICES: [(&str, u32); 8] = [
    ("right eye, outer corner", 33),
    ("right eye, inner corner", 133),
    ("left eye, inner corner", 362),
    ("left eye, outer corner", 263),
    ("nose tip", 1),
    ("right mouth corner", 61),
    ("left mouth corner", 291),
    ("chin", 152),
];

/// How the face is fitted to a reference.
#[derive(Clone, Debug, PartialEq)]
pub enum Fit {
    /// Not fitted: the face is not drawn over it.
    None,
    /// By pins dragged onto it, and the camera they give (`None` until they give one).
    Pins {
        /// The pins.
        pins: Vec<Pin>,
        /// The camera fitted to them.
        projection: Option<ImageProjection>,
    },
    /// By an estimate.
    Estimated(ImageProjection),
    /// The regenerated points a result folder recorded (they do not follow an edit).
    Recorded(BTreeMap<u32, Vec2>),
}

/// A photograph or a frame the face is compared with.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// What it is called (a file name, "frame 12").
    pub label: String,
    /// The image, when there is one (a tracks file has points only).
    pub image: Option<Arc<image::RgbImage>>,
    /// The region of image space drawn (px): the image, or the points with a margin.
    pub extent_px: [Vec2; 2],
    /// The points measured in it, by vertex (px).
    pub measured_px: BTreeMap<u32, Vec2>,
    /// How the face is fitted to it.
    pub fit: Fit,
}

/// One measured point against the face's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointError {
    /// The vertex.
    pub vertex: u32,
    /// Where it was measured (px).
    pub measured_px: Vec2,
    /// Where the face puts it (px).
    pub face_px: Vec2,
    /// Their distance (px).
    pub error_px: f32,
}

/// The errors of a reference's points, summed up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorSummary {
    /// Points compared.
    pub points: usize,
    /// Mean distance (px).
    pub mean_px: f32,
    /// Median distance (px).
    pub median_px: f32,
    /// Largest distance (px).
    pub max_px: f32,
}

impl Reference {
    /// A photograph, not fitted yet.
    pub fn photo(label: String, image: Arc<image::RgbImage>) -> Self {
        let extent_px = [Vec2::ZERO, Vec2::new(image.width() as f32, image.height() as f32)];
        Self { label, image: Some(image), extent_px, measured_px: BTreeMap::new(), fit: Fit::None }
    }

    /// The extent of `points` with a margin of a tenth of their size each side, for a
    /// reference without an image.
    pub fn points_extent(points: impl IntoIterator<Item = Vec2>) -> [Vec2; 2] {
        let (mut low, mut high) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in points {
            (low, high) = (low.min(p), high.max(p));
        }
        if !low.is_finite() || !high.is_finite() {
            return [Vec2::ZERO, Vec2::new(640.0, 480.0)];
        }
        let margin = ((high - low) * 0.1).max(Vec2::splat(10.0));
        [low - margin, high + margin]
    }

    /// Where the face whose skin is `surface_cm` lands in the image, vertex by vertex
    /// (`None` where unknown): through the projection, or as recorded.
    pub fn face_px(&self, surface_cm: &[[f32; 3]]) -> Vec<Option<Vec2>> {
        match &self.fit {
            Fit::None | Fit::Pins { projection: None, .. } => vec![None; surface_cm.len()],
            Fit::Pins { projection: Some(projection), .. } | Fit::Estimated(projection) => {
                projection.project(surface_cm).into_iter().map(Some).collect()
            }
            Fit::Recorded(points) => (0..surface_cm.len() as u32).map(|v| points.get(&v).copied()).collect(),
        }
    }

    /// Whether the face can be drawn over it.
    pub fn is_fitted(&self) -> bool {
        !matches!(self.fit, Fit::None | Fit::Pins { projection: None, .. })
    }

    /// Each measured point against where the face whose skin is `surface_cm` puts it, worst
    /// first.
    pub fn point_errors(&self, surface_cm: &[[f32; 3]]) -> Vec<PointError> {
        let face = self.face_px(surface_cm);
        let mut errors: Vec<PointError> = self
            .measured_px
            .iter()
            .filter_map(|(&vertex, &measured_px)| {
                let face_px = (*face.get(vertex as usize)?)?;
                Some(PointError { vertex, measured_px, face_px, error_px: measured_px.distance(face_px) })
            })
            .collect();
        errors.sort_by(|a, b| b.error_px.total_cmp(&a.error_px));
        errors
    }
}

/// The summary of `errors`, `None` when there are none.
pub fn summarise(errors: &[PointError]) -> Option<ErrorSummary> {
    if errors.is_empty() {
        return None;
    }
    let mut distances: Vec<f32> = errors.iter().map(|e| e.error_px).collect();
    distances.sort_by(f32::total_cmp);
    let n = distances.len();
    let median_px = if n % 2 == 1 { distances[n / 2] } else { 0.5 * (distances[n / 2 - 1] + distances[n / 2]) };
    Some(ErrorSummary {
        points: n,
        mean_px: distances.iter().sum::<f32>() / n as f32,
        median_px,
        max_px: distances[n - 1],
    })
}

/// Pins where the face at rest (`rest_cm`, one per vertex) lands when it is centred in an
/// image of `size_px` with its height a half of the image's: a start to drag from.
pub fn default_pins(rest_cm: &[[f32; 3]], size_px: Vec2) -> Vec<Pin> {
    let (mut low, mut high) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in rest_cm {
        (low, high) = (low.min(Vec3::from(*p)), high.max(Vec3::from(*p)));
    }
    let scale = 0.5 * size_px.y / (high.y - low.y).max(1e-3);
    let centre = 0.5 * (low + high);
    // Image y grows downward, the model's upward.
    let camera = AffineCamera {
        rows_px_per_cm: [Vec3::new(scale, 0.0, 0.0), Vec3::new(0.0, -scale, 0.0)],
        translation_px: 0.5 * size_px - Vec2::new(scale * centre.x, -scale * centre.y),
    };
    PIN_VERTICES
        .iter()
        .filter(|(_, v)| (*v as usize) < rest_cm.len())
        .map(|&(name, vertex)| Pin { name, vertex, at_px: camera.apply(Vec3::from(rest_cm[vertex as usize])) })
        .collect()
}

/// The camera that takes the pins' vertices at rest (`rest_cm`) to the pins, `None` when
/// they do not give one (fewer than four, or all in a line).
pub fn fit_pins(pins: &[Pin], rest_cm: &[[f32; 3]]) -> Option<ImageProjection> {
    let from: Vec<Vec3> = pins.iter().map(|p| Vec3::from(rest_cm[p.vertex as usize])).collect();
    let to: Vec<Vec2> = pins.iter().map(|p| p.at_px).collect();
    let camera = AffineCamera::fit(&from, &to, None)?;
    let finite = camera.rows_px_per_cm.iter().all(|r| r.is_finite()) && camera.translation_px.is_finite();
    finite.then(|| ImageProjection::camera_only(camera))
}
