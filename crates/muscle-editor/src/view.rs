//! The face as the view draws it: the settled positions projected through the orbit camera
//! into an [`egui::Mesh`], shaded, with the overlays (wireframe, feature points, muscle
//! lines, jaw pivot) as shapes on top.
//!
//! Shading is Lambert under a headlight, two-sided because the mesh is an open shell seen
//! from anywhere: a vertex's colour is `skin · (AMBIENT + DIFFUSE · |n · l|)`, with `n` the
//! area-weighted vertex normal ([`render::vertex_normals`]) and `l` the direction from the
//! vertex to the eye. Triangles are painted back to front by their mean depth (the painter's
//! algorithm; egui has no depth buffer), and with the wireframe on each triangle's edges are
//! painted right after it, so nearer skin hides the edges behind it. Meshes drawn this way
//! work in every egui backend, egui_kittest's included.

use crate::state::{TissueLayer, ViewOptions};
use egui::epaint::{Mesh, Vertex, WHITE_UV};
use egui::{Color32, Pos2, Rect, Shape, Stroke};
use face::{Face, FeaturePoints, MuscleKind, MuscleVector};
use glam::Vec3;
use render::Camera;

/// Light that reaches every surface, as a share of the skin colour.
pub const AMBIENT: f32 = 0.3;
/// Light from the headlight at normal incidence, as a share of the skin colour.
pub const DIFFUSE: f32 = 0.7;
/// Points nearer the eye than this are not drawn (cm): they would project far off the view.
pub const NEAR_CM: f32 = 0.5;
/// Wireframe line width (px).
pub const WIREFRAME_WIDTH_PX: f32 = 0.8;
/// Colour of each layer in the view.
pub fn layer_colour(layer: TissueLayer) -> [u8; 3] {
    match layer {
        TissueLayer::Epidermis => render::DEFAULT_SKIN_COLOUR,
        TissueLayer::Fascia => [214, 120, 118],
        TissueLayer::Skull => [222, 216, 196],
    }
}

/// How a muscle is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum MuscleShape {
    /// A linear muscle: from its bone attachment to its insertion on the skin. The
    /// attachment moves with the skull node nearest it, so the mandible's muscles follow
    /// the jaw.
    Line {
        /// Bone attachment at rest (cm).
        origin_cm: [f32; 3],
        /// The skull node nearest the attachment.
        anchor_node: usize,
        /// That node's rest position (cm).
        anchor_rest_cm: [f32; 3],
        /// Insertion vertex.
        insertion_vertex: u32,
    },
    /// An orbicularis oculi ring: through its vertices, closed.
    Ring {
        /// The ring's vertices, in order.
        vertices: Vec<u32>,
    },
    /// A sphincter: a disc at its centre.
    Centre {
        /// The ellipse's centre (cm).
        centre_cm: [f32; 3],
    },
}

/// What the view needs of the face, taken once.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceGeometry {
    /// Surface vertices.
    pub surface_count: usize,
    /// The surface triangles (the openings cut).
    pub triangles: Vec<[u32; 3]>,
    /// The feature points' vertices.
    pub feature_vertices: Vec<u32>,
    /// Each muscle's shape, in layout order.
    pub muscles: Vec<MuscleShape>,
    /// The jaw's pivot (cm).
    pub jaw_pivot_cm: [f32; 3],
    /// The jaw's axis (unit).
    pub jaw_axis: [f32; 3],
}

impl FaceGeometry {
    /// The geometry of `face` with `feature_points`.
    pub fn new(face: &Face, feature_points: &FeaturePoints) -> Self {
        let muscles = face
            .layout
            .muscles
            .iter()
            .map(|m| match &m.kind {
                MuscleKind::Linear { origin_cm, insertion_vertex } => {
                    let anchor_node = nearest_skull_node(face, *origin_cm);
                    MuscleShape::Line {
                        origin_cm: *origin_cm,
                        anchor_node,
                        anchor_rest_cm: face.tissue.rest_positions_cm[anchor_node],
                        insertion_vertex: *insertion_vertex,
                    }
                }
                MuscleKind::Ring { vertices } => MuscleShape::Ring { vertices: vertices.clone() },
                MuscleKind::Sphincter { centre_cm } => MuscleShape::Centre { centre_cm: *centre_cm },
            })
            .collect();
        Self {
            surface_count: face.tissue.surface_count(),
            triangles: face.tissue.surface.triangles.clone(),
            feature_vertices: feature_points.points.iter().map(|p| p.vertex).collect(),
            muscles,
            jaw_pivot_cm: face.layout.jaw.pivot_cm,
            jaw_axis: face.layout.jaw.axis,
        }
    }

    /// The positions of `layer`'s nodes out of every node's `positions_cm`.
    pub fn layer_positions<'a>(&self, positions_cm: &'a [[f32; 3]], layer: TissueLayer) -> &'a [[f32; 3]] {
        let n = self.surface_count;
        let start = match layer {
            TissueLayer::Epidermis => 0,
            TissueLayer::Fascia => n,
            TissueLayer::Skull => 2 * n,
        };
        &positions_cm[start..start + n]
    }
}

/// The skull node of `face` nearest `point_cm` (at rest).
fn nearest_skull_node(face: &Face, point_cm: [f32; 3]) -> usize {
    let point = Vec3::from(point_cm);
    (0..face.tissue.surface_count())
        .map(|v| face.tissue.skull(v))
        .min_by(|&a, &b| {
            let distance = |node: usize| Vec3::from(face.tissue.rest_positions_cm[node]).distance_squared(point);
            distance(a).total_cmp(&distance(b))
        })
        .unwrap_or(0)
}

/// What one frame of the view shows.
#[derive(Clone, Copy, Debug)]
pub struct ViewFrame<'a> {
    /// Every node's position (cm).
    pub positions_cm: &'a [[f32; 3]],
    /// The vector the positions were settled for (colours the muscle lines).
    pub muscles: &'a MuscleVector,
    /// What to draw.
    pub options: &'a ViewOptions,
    /// The muscle to highlight.
    pub hovered: Option<usize>,
}

/// A projector from world (cm) to the view (points).
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    /// The camera, sized to the view.
    pub camera: Camera,
    /// The view's top-left corner.
    pub origin: Pos2,
}

impl Projector {
    /// Where `point_cm` lands in the view, or `None` when it is nearer than [`NEAR_CM`].
    pub fn project(&self, point_cm: [f32; 3]) -> Option<Pos2> {
        (self.camera.depth_cm(point_cm) > NEAR_CM).then(|| {
            let [u, v] = self.camera.project(point_cm).unwrap_or([0.0, 0.0]);
            self.origin + egui::vec2(u, v)
        })
    }
}

/// Everything the view paints for `frame` seen through `projector`: the face mesh, then the
/// overlays.
pub fn face_shapes(geometry: &FaceGeometry, frame: &ViewFrame<'_>, projector: &Projector) -> Vec<Shape> {
    let layer = geometry.layer_positions(frame.positions_cm, frame.options.layer);
    let mut shapes = vec![Shape::mesh(face_mesh(geometry, layer, frame.options, projector))];
    let skin = geometry.layer_positions(frame.positions_cm, TissueLayer::Epidermis);
    if frame.options.muscle_lines {
        muscle_line_shapes(geometry, skin, frame, projector, &mut shapes);
    }
    if frame.options.feature_points {
        for &v in &geometry.feature_vertices {
            if let Some(p) = projector.project(skin[v as usize]) {
                shapes.push(Shape::circle_filled(p, 3.0, Color32::from_rgb(40, 220, 90)));
                shapes.push(Shape::circle_stroke(p, 3.0, Stroke::new(1.0, Color32::from_rgb(10, 60, 20))));
            }
        }
    }
    if frame.options.jaw_pivot {
        let pivot = Vec3::from(geometry.jaw_pivot_cm);
        let axis = Vec3::from(geometry.jaw_axis) * 7.0;
        let colour = Color32::from_rgb(250, 200, 40);
        if let (Some(a), Some(b)) =
            (projector.project((pivot - axis).to_array()), projector.project((pivot + axis).to_array()))
        {
            shapes.extend(Shape::dashed_line(&[a, b], Stroke::new(1.5, colour), 6.0, 4.0));
        }
        if let Some(p) = projector.project(pivot.to_array()) {
            shapes.push(Shape::circle_filled(p, 5.0, colour));
        }
    }
    shapes
}

/// The shaded mesh of one layer (`positions_cm`, one per surface vertex), its triangles
/// back to front, each followed by its edges when the wireframe is on.
pub fn face_mesh(
    geometry: &FaceGeometry,
    positions_cm: &[[f32; 3]],
    options: &ViewOptions,
    projector: &Projector,
) -> Mesh {
    let camera = &projector.camera;
    let eye = Vec3::from(camera.eye_cm());
    let screen: Vec<Option<Pos2>> = positions_cm.iter().map(|p| projector.project(*p)).collect();
    let depth_cm: Vec<f32> = positions_cm.iter().map(|p| camera.depth_cm(*p)).collect();
    let look = |p: Vec3| (eye - p).normalize_or_zero();
    let paint = Paint { rgb: layer_colour(options.layer), alpha: 255, wireframe: options.wireframe };
    shaded_mesh(geometry, positions_cm, &screen, &depth_cm, look, paint)
}

/// How a mesh is painted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Paint {
    /// Its colour.
    pub rgb: [u8; 3],
    /// Its opacity, 0 to 255.
    pub alpha: u8,
    /// Its edges drawn over it.
    pub wireframe: bool,
}

/// The skin `positions_cm` as it lands in an image, `face_px` (one per vertex, `None` where
/// unknown), drawn through `to_screen`: shaded as seen along `view_direction` (from the eye
/// into the scene), with the opacity and colour of `paint`.
pub fn image_face_mesh(
    geometry: &FaceGeometry,
    positions_cm: &[[f32; 3]],
    face_px: &[Option<glam::Vec2>],
    to_screen: impl Fn(glam::Vec2) -> Pos2,
    view_direction: Vec3,
    paint: Paint,
) -> Mesh {
    let screen: Vec<Option<Pos2>> = face_px.iter().map(|p| p.map(&to_screen)).collect();
    let direction = view_direction.normalize_or_zero();
    // Depth along the view from an arbitrary origin, shifted so every point is beyond the
    // near limit: only the order matters.
    let along: Vec<f32> = positions_cm.iter().map(|p| Vec3::from(*p).dot(direction)).collect();
    let nearest = along.iter().copied().fold(f32::INFINITY, f32::min);
    let depth_cm: Vec<f32> = along.iter().map(|d| d - nearest + 2.0 * NEAR_CM).collect();
    shaded_mesh(geometry, positions_cm, &screen, &depth_cm, |_| -direction, paint)
}

/// The triangles of `positions_cm` at `screen`, back to front by `depth_cm`, Lambert-shaded
/// toward `to_eye(p)`; triangles with a corner off screen or nearer than [`NEAR_CM`] are left
/// out.
fn shaded_mesh(
    geometry: &FaceGeometry,
    positions_cm: &[[f32; 3]],
    screen: &[Option<Pos2>],
    depth_cm: &[f32],
    to_eye: impl Fn(Vec3) -> Vec3,
    paint: Paint,
) -> Mesh {
    let normals = render::vertex_normals(positions_cm, &geometry.triangles);
    let [r, g, b] = paint.rgb.map(f32::from);
    let alpha = f32::from(paint.alpha) / 255.0;
    let mut mesh = Mesh::default();
    for ((p, n), at) in positions_cm.iter().zip(&normals).zip(screen) {
        let shade = AMBIENT + DIFFUSE * Vec3::from(*n).dot(to_eye(Vec3::from(*p))).abs();
        // egui blends premultiplied colours.
        let channel = |c: f32| (c * shade * alpha) as u8;
        let colour = Color32::from_rgba_premultiplied(channel(r), channel(g), channel(b), paint.alpha);
        mesh.vertices.push(Vertex { pos: at.unwrap_or(Pos2::ZERO), uv: WHITE_UV, color: colour });
    }
    let mut order: Vec<(f32, [u32; 3])> = geometry
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&v| screen[v as usize].is_some() && depth_cm[v as usize] > NEAR_CM))
        .map(|&t| (t.iter().map(|&v| depth_cm[v as usize]).sum::<f32>(), t))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let edge_colour = Color32::from_rgba_unmultiplied(40, 30, 30, (150.0 * alpha) as u8);
    for (_, triangle) in order {
        mesh.indices.extend(triangle);
        if paint.wireframe {
            for k in 0..3 {
                let (a, b) =
                    (mesh.vertices[triangle[k] as usize].pos, mesh.vertices[triangle[(k + 1) % 3] as usize].pos);
                push_segment(&mut mesh, a, b, WIREFRAME_WIDTH_PX, edge_colour);
            }
        }
    }
    mesh
}

/// A line from `a` to `b` as a quad of `width_px`.
fn push_segment(mesh: &mut Mesh, a: Pos2, b: Pos2, width_px: f32, colour: Color32) {
    let along = b - a;
    let length = along.length();
    if length <= 0.0 {
        return;
    }
    let across = egui::vec2(-along.y, along.x) * (0.5 * width_px / length);
    let first = mesh.vertices.len() as u32;
    for pos in [a - across, a + across, b + across, b - across] {
        mesh.vertices.push(Vertex { pos, uv: WHITE_UV, color: colour });
    }
    mesh.indices.extend([first, first + 1, first + 2, first, first + 2, first + 3]);
}

/// The colour of a muscle line at `contraction` in [0, 1]: blue-grey relaxed, red contracted.
pub fn contraction_colour(contraction: f32) -> Color32 {
    let t = contraction.clamp(0.0, 1.0);
    let mix = |relaxed: f32, contracted: f32| (relaxed + t * (contracted - relaxed)) as u8;
    Color32::from_rgb(mix(110.0, 235.0), mix(150.0, 40.0), mix(200.0, 40.0))
}

fn muscle_line_shapes(
    geometry: &FaceGeometry,
    skin_cm: &[[f32; 3]],
    frame: &ViewFrame<'_>,
    projector: &Projector,
    shapes: &mut Vec<Shape>,
) {
    for (i, shape) in geometry.muscles.iter().enumerate() {
        let contraction = frame.muscles.contractions.get(i).copied().unwrap_or(0.0);
        let hovered = frame.hovered == Some(i);
        let (colour, width) = if hovered {
            (Color32::from_rgb(255, 230, 60), 3.5)
        } else {
            (contraction_colour(contraction), 1.2 + 2.0 * contraction)
        };
        let stroke = Stroke::new(width, colour);
        match shape {
            MuscleShape::Line { origin_cm, anchor_node, anchor_rest_cm, insertion_vertex } => {
                let anchor_moved = Vec3::from(frame.positions_cm[*anchor_node]) - Vec3::from(*anchor_rest_cm);
                let origin = (Vec3::from(*origin_cm) + anchor_moved).to_array();
                let (Some(a), Some(b)) =
                    (projector.project(origin), projector.project(skin_cm[*insertion_vertex as usize]))
                else {
                    continue;
                };
                shapes.push(Shape::line_segment([a, b], stroke));
                shapes.push(Shape::circle_filled(a, 1.0 + width, colour));
            }
            MuscleShape::Ring { vertices } => {
                let points: Vec<Pos2> =
                    vertices.iter().filter_map(|&v| projector.project(skin_cm[v as usize])).collect();
                if points.len() == vertices.len() {
                    shapes.push(Shape::closed_line(points, stroke));
                }
            }
            MuscleShape::Centre { centre_cm } => {
                if let Some(p) = projector.project(*centre_cm) {
                    shapes.push(Shape::circle_stroke(p, 4.0 + 2.0 * width, stroke));
                }
            }
        }
    }
}

/// The view's size in points as a camera for `rect`.
pub fn projector(orbit: &crate::state::orbit::Orbit, rect: Rect) -> Projector {
    Projector { camera: orbit.camera(rect.width(), rect.height()), origin: rect.min }
}
