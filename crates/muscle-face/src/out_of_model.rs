//! An out-of-model test: expressions made by py-feat's map from action units to the mesh
//! ([`crate::au_mesh`], fitted on real faces), not by this project's muscle model, fed to the
//! estimator as 2D points, and the regenerated face scored against them on every vertex.
//!
//! The map's neutral face (every action unit at 0) is placed on the model's rest face by the
//! least-squares similarity without rotation (a uniform scale and a shift: both are frontal,
//! y up), which keeps the person's own shape: it is not the model's, and the estimator has to
//! cope with that as with a real person. Each expression ramps from neutral to full in
//! [`RAMP_FRAMES`] frames and is projected through the model's camera, head still, or with the
//! head turning ([`HeadTurn`]: yaw, pitch, roll and a sideways shift along the ramp, frontal at
//! the neutral frame), seen in perspective.
//!
//! Two baselines give the numbers their scale: *no motion* (the neutral frame's points
//! repeated) and *head only* (the neutral points moved by the best 2D affine map onto each
//! frame's points). A regenerated face worth having is nearer the truth than both.

use crate::au_mesh::AuMesh;
use crate::fitting::Affine2;
use anyhow::{Result, bail};
use glam::{Vec2, Vec3};
use render::Camera;

/// Frames of a ramp, neutral first, full last (the paper's 11 steps).
pub const RAMP_FRAMES: usize = 11;

/// An expression as action units at full intensity (on the map's scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AuExpression {
    /// Its name.
    pub name: &'static str,
    /// Its action units and their intensities.
    pub aus: &'static [(&'static str, f32)],
}

/// The six basic emotions as EMFACS-style prototypes, within the map's 20 action units (AU16
/// of disgust is not among them; AU10 stands beside AU9).
pub const EXPRESSIONS: &[AuExpression] = &[
    AuExpression { name: "happiness", aus: &[("AU06", 1.0), ("AU12", 1.0)] },
    AuExpression { name: "sadness", aus: &[("AU01", 1.0), ("AU04", 1.0), ("AU15", 1.0), ("AU17", 1.0)] },
    AuExpression { name: "surprise", aus: &[("AU01", 1.0), ("AU02", 1.0), ("AU05", 1.0), ("AU26", 1.0)] },
    AuExpression {
        name: "fear",
        aus: &[("AU01", 1.0), ("AU02", 1.0), ("AU04", 1.0), ("AU05", 1.0), ("AU07", 1.0), ("AU20", 1.0), ("AU26", 1.0)],
    },
    AuExpression { name: "anger", aus: &[("AU04", 1.0), ("AU05", 1.0), ("AU07", 1.0), ("AU23", 1.0), ("AU24", 1.0)] },
    AuExpression { name: "disgust", aus: &[("AU09", 1.0), ("AU10", 1.0), ("AU15", 1.0), ("AU17", 1.0)] },
];

/// A head turning along a ramp: at ramp position t (0 neutral, 1 full) the head is turned by
/// yaw `yaw_deg`·sin 2πt (about y), pitch `pitch_deg`·sin πt (about x) and roll
/// `roll_deg`·sin 2πt (about z) about a pivot `pivot_depth_cm` behind the face's centre, and
/// shifted sideways by `shift_cm`·sin πt: frontal and still at the neutral frame, every
/// direction reached within the ramp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadTurn {
    /// Largest yaw (degrees).
    pub yaw_deg: f32,
    /// Largest pitch (degrees).
    pub pitch_deg: f32,
    /// Largest roll (degrees).
    pub roll_deg: f32,
    /// Largest sideways shift (cm).
    pub shift_cm: f32,
    /// The pivot's depth behind the centre of the face's vertices (cm), about the neck's.
    pub pivot_depth_cm: f32,
}

impl HeadTurn {
    /// Yaw ±12°, pitch ±7°, roll ±5°, a 1.5 cm shift, about a pivot 8 cm behind the face.
    pub const DEFAULT: Self = Self { yaw_deg: 12.0, pitch_deg: 7.0, roll_deg: 5.0, shift_cm: 1.5, pivot_depth_cm: 8.0 };

    /// `face_cm` turned as at ramp position `t`.
    pub fn apply(&self, face_cm: &[[f32; 3]], t: f32) -> Vec<[f32; 3]> {
        use std::f32::consts::PI;
        let centre = face_cm.iter().map(|p| Vec3::from(*p)).sum::<Vec3>() / face_cm.len().max(1) as f32;
        let pivot = centre - Vec3::Z * self.pivot_depth_cm;
        let (full, half) = ((2.0 * PI * t).sin(), (PI * t).sin());
        let rotation = glam::Quat::from_euler(
            glam::EulerRot::YXZ,
            (self.yaw_deg * full).to_radians(),
            (self.pitch_deg * half).to_radians(),
            (self.roll_deg * full).to_radians(),
        );
        let shift = Vec3::X * self.shift_cm * half;
        face_cm.iter().map(|p| (pivot + rotation * (Vec3::from(*p) - pivot) + shift).to_array()).collect()
    }
}

/// Faces of the map placed in the model's space and camera.
#[derive(Clone, Debug)]
pub struct OutOfModel {
    map: AuMesh,
    vertices: usize,
    /// Model cm per map unit.
    scale: f32,
    /// Added after scaling (cm).
    shift_cm: Vec3,
    camera: Camera,
    /// Mean distance of the placed neutral face from the model's rest face (cm): how much the
    /// person's shape differs from the model's.
    pub shape_difference_cm: f32,
}

impl OutOfModel {
    /// The map's faces placed on `rest_cm` (the model's rest skin, one position per vertex of
    /// the first `rest_cm.len()` of the map's) and seen through `camera`.
    pub fn new(map: AuMesh, rest_cm: &[[f32; 3]], camera: Camera) -> Result<Self> {
        let neutral = map.mesh(&[])?;
        if rest_cm.len() > neutral.len() {
            bail!("the face has {} vertices, the AU-to-mesh map {}", rest_cm.len(), neutral.len());
        }
        let from: Vec<Vec3> = neutral[..rest_cm.len()].iter().map(|p| Vec3::from(*p)).collect();
        let to: Vec<Vec3> = rest_cm.iter().map(|p| Vec3::from(*p)).collect();
        let n = from.len() as f32;
        let (from_mean, to_mean) = (from.iter().sum::<Vec3>() / n, to.iter().sum::<Vec3>() / n);
        let (mut dot, mut norm) = (0.0, 0.0);
        for (a, b) in from.iter().zip(&to) {
            dot += (*a - from_mean).dot(*b - to_mean);
            norm += (*a - from_mean).length_squared();
        }
        let scale = dot / norm.max(f32::MIN_POSITIVE);
        let shift_cm = to_mean - scale * from_mean;
        let shape_difference_cm =
            from.iter().zip(&to).map(|(a, b)| (scale * *a + shift_cm).distance(*b)).sum::<f32>() / n;
        Ok(Self { map, vertices: rest_cm.len(), scale, shift_cm, camera, shape_difference_cm })
    }

    /// The shipped map's faces ([`AuMesh::load_default`]) placed on `model`'s rest skin and
    /// seen through its camera.
    pub fn of_model(model: &crate::estimate::Model) -> Result<Self> {
        let surface = model.face.tissue.surface_count();
        Self::new(AuMesh::load_default()?, &model.face.tissue.rest_positions_cm[..surface], model.camera)
    }

    /// The face of `aus` in the model's space (cm), one position per vertex of the model.
    pub fn face_cm(&self, aus: &[(&str, f32)]) -> Result<Vec<[f32; 3]>> {
        let mesh = self.map.mesh(aus)?;
        Ok(mesh[..self.vertices].iter().map(|p| (self.scale * Vec3::from(*p) + self.shift_cm).to_array()).collect())
    }

    /// The face of `aus` in the camera's image (px), `None` where behind it.
    pub fn face_px(&self, aus: &[(&str, f32)]) -> Result<Vec<Option<Vec2>>> {
        Ok(self.project(&self.face_cm(aus)?))
    }

    /// `face_cm` in the camera's image (px), `None` where behind it.
    fn project(&self, face_cm: &[[f32; 3]]) -> Vec<Option<Vec2>> {
        crate::fitting::projected_px(&self.camera, face_cm)
    }

    /// `expression` ramped from neutral to full over [`RAMP_FRAMES`] frames, in the image.
    pub fn ramp(&self, expression: &AuExpression) -> Result<Vec<Vec<Option<Vec2>>>> {
        self.turning_ramp(expression, None)
    }

    /// [`OutOfModel::ramp`] with the head turning as `turn` says (still with `None`).
    pub fn turning_ramp(&self, expression: &AuExpression, turn: Option<HeadTurn>) -> Result<Vec<Vec<Option<Vec2>>>> {
        (0..RAMP_FRAMES)
            .map(|k| {
                let t = k as f32 / (RAMP_FRAMES - 1) as f32;
                let aus: Vec<(&str, f32)> = expression.aus.iter().map(|&(au, full)| (au, t * full)).collect();
                let face_cm = self.face_cm(&aus)?;
                let face_cm = match turn {
                    Some(turn) => turn.apply(&face_cm, t),
                    None => face_cm,
                };
                Ok(self.project(&face_cm))
            })
            .collect()
    }
}

/// The mean distance between `a` and `b` over the vertices both have (px), `None` with none.
pub fn mean_distance_px(a: &[Option<Vec2>], b: &[Option<Vec2>]) -> Option<f32> {
    let distances: Vec<f32> = a.iter().zip(b).filter_map(|(p, q)| Some(p.as_ref()?.distance((*q)?))).collect();
    (!distances.is_empty()).then(|| distances.iter().sum::<f32>() / distances.len() as f32)
}

/// How far the regenerated motion is from the true motion, against the true motion's size:
/// over the frames after the first and the vertices both have, the mean distance between
/// each frame's motion from its own first frame (`regenerated[k] − regenerated[0]`) and the
/// truth's (`truth[k] − truth[0]`), divided by the mean length of the truth's. 0 is the true
/// motion, 1 as far off as no motion at all; a wrong neutral shape does not count, since each
/// side is measured from its own first frame. `None` without motion or common vertices.
pub fn motion_error_ratio(regenerated: &[Vec<Option<Vec2>>], truth: &[Vec<Option<Vec2>>]) -> Option<f32> {
    let (first_r, first_t) = (regenerated.first()?, truth.first()?);
    let (mut error, mut size) = (0.0f64, 0.0f64);
    for (r, t) in regenerated.iter().zip(truth).skip(1) {
        for (((r, t), r0), t0) in r.iter().zip(t).zip(first_r).zip(first_t) {
            if let (Some(r), Some(t), Some(r0), Some(t0)) = (r, t, r0, t0) {
                let (moved, truly) = (*r - *r0, *t - *t0);
                error += f64::from(moved.distance(truly));
                size += f64::from(truly.length());
            }
        }
    }
    (size > 0.0).then(|| (error / size) as f32)
}

/// The *head only* baseline of a frame: `neutral` moved by the least-squares 2D affine map
/// onto `frame` (over the vertices both have).
pub fn head_only(neutral: &[Option<Vec2>], frame: &[Option<Vec2>]) -> Vec<Option<Vec2>> {
    let (from, to): (Vec<Vec2>, Vec<Vec2>) =
        neutral.iter().zip(frame).filter_map(|(p, q)| Some(((*p)?, (*q)?))).unzip();
    match Affine2::fit(&from, &to) {
        Some(map) => neutral.iter().map(|p| p.map(|p| map.apply(p))).collect(),
        None => neutral.to_vec(),
    }
}

/// `expression`'s ramp rendered through the camera (the face's `triangles`, skin-coloured)
/// with green marker discs at `marker_vertices`, as a person wearing the markers would be
/// filmed (no blur, no noise): the marker frames of a face the model did not make.
pub fn marker_frames(
    test: &OutOfModel,
    expression: &AuExpression,
    triangles: &[[u32; 3]],
    marker_vertices: &[u32],
    renderer: &mut render::Renderer,
) -> Result<Vec<image::RgbImage>> {
    let markers: Vec<render::Marker> = marker_vertices
        .iter()
        .map(|&vertex| render::Marker {
            vertex,
            colour: crate::synthetic::MARKER_GREEN,
            radius_px: crate::synthetic::DEFAULT_MARKER_RADIUS_PX,
        })
        .collect();
    render_ramp(test, expression, triangles, &markers, None, renderer)
}

/// A skin-like texture of `width × height` px: a skin tone with blotches and pores at
/// several scales (value noise of periods 3–48 px), the detail a face's skin gives optical
/// flow to follow. The test's texture: [`skin_texture_seeded`] with seed 0.
pub fn skin_texture(width: u32, height: u32) -> image::RgbaImage {
    skin_texture_seeded(width, height, 0)
}

/// [`skin_texture`]'s kind of skin with other blotches and pores for each `seed`.
pub fn skin_texture_seeded(width: u32, height: u32, seed: u64) -> image::RgbaImage {
    let lattice = |x: i64, y: i64, octave: i64| {
        let mut h = (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (y as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
        h ^= (octave as u64).wrapping_mul(0x1656_67b1_9e37_79f9);
        h ^= seed.wrapping_mul(0x27d4_eb2f_1656_67c5);
        h ^= h >> 29;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 32;
        (h & 0xffff) as f32 / 65_535.0 - 0.5
    };
    let noise = |x: f32, y: f32, period: f32, octave: i64| {
        let (u, v) = (x / period, y / period);
        let (i, j) = (u.floor(), v.floor());
        let (fu, fv) = (u - i, v - j);
        let (su, sv) = (fu * fu * (3.0 - 2.0 * fu), fv * fv * (3.0 - 2.0 * fv));
        let (i, j) = (i as i64, j as i64);
        let top = lattice(i, j, octave) * (1.0 - su) + lattice(i + 1, j, octave) * su;
        let bottom = lattice(i, j + 1, octave) * (1.0 - su) + lattice(i + 1, j + 1, octave) * su;
        top * (1.0 - sv) + bottom * sv
    };
    image::RgbaImage::from_fn(width, height, |x, y| {
        let (x, y) = (x as f32, y as f32);
        let detail: f32 = [(48.0, 0.5), (16.0, 0.8), (7.0, 1.0), (3.0, 0.7)]
            .iter()
            .enumerate()
            .map(|(octave, &(period, weight))| weight * noise(x, y, period, octave as i64))
            .sum();
        let shade = 1.0 + 0.35 * detail;
        let tone = [224.0, 172.0, 150.0].map(|c: f32| (c * shade).clamp(0.0, 255.0) as u8);
        image::Rgba([tone[0], tone[1], tone[2], 255])
    })
}

/// `expression`'s ramp rendered through the camera with `texture` stuck to the skin at the
/// neutral frame (each vertex takes the texture's pixel where the neutral frame shows it), so
/// the texture moves with the skin: frames without markers of a face the model did not make,
/// whose every point's motion is known.
pub fn textured_frames(
    test: &OutOfModel,
    expression: &AuExpression,
    triangles: &[[u32; 3]],
    texture: &image::RgbaImage,
    renderer: &mut render::Renderer,
) -> Result<Vec<image::RgbImage>> {
    let neutral = test.face_px(&[])?;
    let texcoords_px: Vec<[f32; 2]> = neutral.iter().map(|p| p.map_or([0.0, 0.0], |p| p.to_array())).collect();
    let view = render::RgbaView { width: texture.width(), height: texture.height(), rgba: texture.as_raw() };
    let skin = render::SceneTexture { image: view, texcoords_px: &texcoords_px };
    render_ramp(test, expression, triangles, &[], Some(skin), renderer)
}

/// `expression`'s ramp rendered with `markers` and `texture`.
fn render_ramp(
    test: &OutOfModel,
    expression: &AuExpression,
    triangles: &[[u32; 3]],
    markers: &[render::Marker],
    texture: Option<render::SceneTexture<'_>>,
    renderer: &mut render::Renderer,
) -> Result<Vec<image::RgbImage>> {
    (0..RAMP_FRAMES)
        .map(|k| {
            let t = k as f32 / (RAMP_FRAMES - 1) as f32;
            let aus: Vec<(&str, f32)> = expression.aus.iter().map(|&(au, full)| (au, t * full)).collect();
            let face_cm = test.face_cm(&aus)?;
            let mut scene = render::Scene::new(&face_cm, triangles);
            scene.markers = markers;
            scene.texture = texture;
            rgb_image(&renderer.render(&test.camera, &scene)?)
        })
        .collect()
}

/// A rendered frame as the RGB image a camera would have given.
pub fn rgb_image(rendered: &render::RenderedImage) -> Result<image::RgbImage> {
    let rgb: Vec<u8> = rendered.rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    image::RgbImage::from_raw(rendered.width, rendered.height, rgb)
        .ok_or_else(|| anyhow::anyhow!("a rendered frame is not width × height pixels"))
}

/// A ramp's faces in the image (from [`OutOfModel::ramp`] or [`OutOfModel::turning_ramp`]) as
/// a tracks CSV (`frame,index,x,y`, frames from 0, every vertex it places).
pub fn tracks_csv(ramp: &[Vec<Option<Vec2>>]) -> String {
    let mut csv = crate::tracks::TRACKS_CSV_HEADER.to_string();
    for (k, frame) in ramp.iter().enumerate() {
        csv += &crate::tracks::tracks_csv_rows(k, (0u32..).zip(frame.iter().map(|p| p.map(|p| p.to_array()))));
    }
    csv
}

/// A ramp's faces in the image (from [`OutOfModel::ramp`]) as the estimator's input, frame
/// by frame from 0: the points of the vertices `keep` accepts (all of them, or the feature
/// points only).
pub fn as_points(ramp: &[Vec<Option<Vec2>>], keep: impl Fn(u32) -> bool) -> Vec<crate::tracks::FramePoints> {
    ramp.iter()
        .enumerate()
        .map(|(frame, px)| crate::tracks::FramePoints {
            frame,
            points_px: (0u32..)
                .zip(px)
                .filter(|&(v, _)| keep(v))
                .filter_map(|(v, p)| Some((v, p.as_ref()?.to_array())))
                .collect(),
            missing_reason: None,
        })
        .collect()
}

/// How closely tracked points (e.g. those optical flow followed) follow a ramp's truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Followed {
    /// Mean distance from the truth over the points tracked (px).
    pub mean_px: f32,
    /// Points tracked, over every frame.
    pub points: usize,
    /// Points of the truth that the tracking left out, over every frame.
    pub left_out: usize,
}

/// How closely `frames`' points follow `truth` (a ramp's faces, by frame number).
pub fn followed<'a>(
    frames: impl IntoIterator<Item = &'a crate::tracks::FramePoints>,
    truth: &[Vec<Option<Vec2>>],
) -> Followed {
    let (mut sum, mut points, mut left_out) = (0.0f32, 0, 0);
    for frame in frames {
        for (v, seen) in (0u32..).zip(&truth[frame.frame]) {
            let Some(seen) = seen else { continue };
            match frame.points_px.get(&v) {
                Some(p) => {
                    sum += Vec2::from(*p).distance(*seen);
                    points += 1;
                }
                None => left_out += 1,
            }
        }
    }
    Followed { mean_px: sum / points.max(1) as f32, points, left_out }
}
