//! The normalisation of §3-5 (Fig. 5): feature-point displacements measured in local facial
//! axes and divided by local standard lengths, so that faces of other sizes and proportions
//! give the networks the same numbers for the same expression.
//!
//! Forehead: O is the midpoint of the inner eye corners A (subject's left) and B (right); the
//! x axis runs through O along BA, the y axis through O perpendicular to it toward E on the
//! hairline; the lengths are |AB| (x) and |OE| (y). Mouth: O is the midpoint of the lip corners
//! A and B, E the top of the nose; the lengths are |CD| (x, the face's width at the mouth) and
//! |OE| (y). All measured on the neutral frame, in image pixels (y down).

use face::{FeaturePoints, ReferencePoints, Region};
use glam::Vec2;

/// Local axes of one region on the neutral frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionAxes {
    /// Unit x axis in the image (from B toward A).
    pub x_axis: Vec2,
    /// Unit y axis in the image (toward E: up the face).
    pub y_axis: Vec2,
    /// Standard length along x (px).
    pub x_length_px: f32,
    /// Standard length along y (px).
    pub y_length_px: f32,
}

/// Axes that cannot be formed: a reference point is missing or two coincide.
#[derive(Debug, thiserror::Error)]
#[error("cannot form the {region} axes of §3-5: {problem}")]
pub struct AxesError {
    /// `forehead` or `mouth`.
    pub region: &'static str,
    /// What is wrong.
    pub problem: String,
}

impl RegionAxes {
    fn new(region: &'static str, a: Vec2, b: Vec2, e: Vec2, x_length_px: f32) -> Result<Self, AxesError> {
        let along = a - b;
        let origin = 0.5 * (a + b);
        let y_length_px = origin.distance(e);
        if !(along.length() > 1.0 && x_length_px > 1.0 && y_length_px > 1.0) {
            return Err(AxesError {
                region,
                problem: format!(
                    "|AB| = {:.2} px, x length {x_length_px:.2} px, |OE| = {y_length_px:.2} px (each must exceed 1 px)",
                    along.length()
                ),
            });
        }
        let x_axis = along.normalize();
        // Perpendicular to x, on E's side of it.
        let mut y_axis = Vec2::new(x_axis.y, -x_axis.x);
        if y_axis.dot(e - origin) < 0.0 {
            y_axis = -y_axis;
        }
        Ok(Self { x_axis, y_axis, x_length_px, y_length_px })
    }

    /// The forehead axes from the neutral positions of the reference points.
    pub fn forehead(reference: &ReferencePoints, neutral_px: impl Fn(u32) -> Option<Vec2>) -> Result<Self, AxesError> {
        let get = |name, v| reference_point("forehead", name, v, &neutral_px);
        let a = get("A", reference.forehead_a)?;
        let b = get("B", reference.forehead_b)?;
        let e = get("E", reference.forehead_e)?;
        Self::new("forehead", a, b, e, a.distance(b))
    }

    /// The mouth axes from the neutral positions of the reference points.
    pub fn mouth(reference: &ReferencePoints, neutral_px: impl Fn(u32) -> Option<Vec2>) -> Result<Self, AxesError> {
        let get = |name, v| reference_point("mouth", name, v, &neutral_px);
        let a = get("A", reference.mouth_a)?;
        let b = get("B", reference.mouth_b)?;
        let e = get("E", reference.mouth_e)?;
        let c = get("C", reference.mouth_c)?;
        let d = get("D", reference.mouth_d)?;
        Self::new("mouth", a, b, e, c.distance(d))
    }

    /// A displacement in image px as (x, y) in standard lengths.
    pub fn normalise(&self, displacement_px: Vec2) -> [f32; 2] {
        [displacement_px.dot(self.x_axis) / self.x_length_px, displacement_px.dot(self.y_axis) / self.y_length_px]
    }
}

fn reference_point(
    region: &'static str,
    name: &str,
    vertex: u32,
    neutral_px: &impl Fn(u32) -> Option<Vec2>,
) -> Result<Vec2, AxesError> {
    neutral_px(vertex).ok_or_else(|| AxesError {
        region,
        problem: format!("point {name} (vertex {vertex}) is missing on the neutral frame"),
    })
}

/// The region axes of one neutral frame.
#[derive(Clone, Copy, Debug)]
pub struct FaceAxes {
    /// Forehead axes (both forehead regions).
    pub forehead: RegionAxes,
    /// Mouth axes.
    pub mouth: RegionAxes,
}

impl FaceAxes {
    /// The axes of a neutral frame from every vertex's image position (px; `None` where
    /// unknown); only the reference points are read.
    pub fn measure(features: &FeaturePoints, neutral_px: &[Option<Vec2>]) -> Result<Self, AxesError> {
        let at = |v: u32| neutral_px.get(v as usize).copied().flatten();
        Ok(Self {
            forehead: RegionAxes::forehead(&features.reference, at)?,
            mouth: RegionAxes::mouth(&features.reference, at)?,
        })
    }

    /// The axes for `region`.
    pub fn of(&self, region: Region) -> &RegionAxes {
        match region {
            Region::Mouth => &self.mouth,
            _ => &self.forehead,
        }
    }
}
