//! The view of the face: upright, centred and about two thirds of the view's height from
//! the front; painted back to front; the overlays where they belong.

use egui::{Pos2, Rect};
use face::MuscleVector;
use muscle_editor::state::orbit::Orbit;
use muscle_editor::state::{TissueLayer, ViewOptions};
use muscle_editor::view::{FaceGeometry, MuscleShape, ViewFrame, face_mesh, face_shapes, projector};
use std::sync::OnceLock;

fn face() -> &'static (face::Face, FaceGeometry) {
    static FACE: OnceLock<(face::Face, FaceGeometry)> = OnceLock::new();
    FACE.get_or_init(|| {
        let face = muscle_face::default_face().expect("the default face builds");
        let features = muscle_face::default_feature_points(&face).expect("the default feature points load");
        let geometry = FaceGeometry::new(&face, &features);
        (face, geometry)
    })
}

fn view_rect() -> Rect {
    Rect::from_min_size(Pos2::new(300.0, 40.0), egui::vec2(900.0, 800.0))
}

#[test]
fn from_the_front_the_face_is_upright_centred_and_two_thirds_of_the_view_tall() {
    let (face, geometry) = face();
    let rest = &face.tissue.rest_positions_cm[..geometry.surface_count];
    let mesh = face_mesh(geometry, rest, &ViewOptions::default(), &projector(&Orbit::front(), view_rect()));
    let bounds = mesh.calc_bounds();
    let share = bounds.height() / view_rect().height();
    assert!((0.55..0.8).contains(&share), "the face is {share:.2} of the view's height");
    assert!((bounds.center().x - view_rect().center().x).abs() < 20.0, "centred: {bounds:?}");
    // MediaPipe landmark 10 is the top of the forehead, 152 the chin.
    let (forehead, chin) = (mesh.vertices[10].pos, mesh.vertices[152].pos);
    assert!(forehead.y < chin.y, "the forehead is above the chin");
}

#[test]
fn triangles_are_painted_from_the_farthest_to_the_nearest() {
    let (face, geometry) = face();
    let rest = &face.tissue.rest_positions_cm[..geometry.surface_count];
    let orbit = Orbit { yaw_rad: 0.7, ..Orbit::front() };
    let projector = projector(&orbit, view_rect());
    let mesh = face_mesh(geometry, rest, &ViewOptions::default(), &projector);
    let depths: Vec<f32> = mesh
        .indices
        .chunks(3)
        .map(|t| t.iter().map(|&v| projector.camera.depth_cm(rest[v as usize])).sum::<f32>())
        .collect();
    assert_eq!(depths.len(), geometry.triangles.len(), "every triangle is in front of the camera");
    assert!(depths.windows(2).all(|w| w[0] >= w[1]), "depths decrease along the mesh");
}

#[test]
fn the_wireframe_adds_three_edges_per_triangle() {
    let (face, geometry) = face();
    let rest = &face.tissue.rest_positions_cm[..geometry.surface_count];
    let projector = projector(&Orbit::front(), view_rect());
    let shaded = face_mesh(geometry, rest, &ViewOptions::default(), &projector);
    let wired = face_mesh(geometry, rest, &ViewOptions { wireframe: true, ..ViewOptions::default() }, &projector);
    assert_eq!(wired.indices.len(), shaded.indices.len() + geometry.triangles.len() * 3 * 6);
}

#[test]
fn each_layer_is_drawn_from_its_own_nodes_the_skull_inside_the_skin() {
    let (face, geometry) = face();
    let all = &face.tissue.rest_positions_cm;
    let skin = geometry.layer_positions(all, TissueLayer::Epidermis);
    let skull = geometry.layer_positions(all, TissueLayer::Skull);
    // The nose tip (landmark 1) is the face's most forward point.
    assert!(skull[1][2] < skin[1][2] - 0.3, "the skull node lies under the skin: {:?} vs {:?}", skull[1], skin[1]);
}

#[test]
fn a_mandible_muscle_line_follows_the_jaw_down() {
    let (face, geometry) = face();
    let mentalis = face.layout.index_of("mentalis_left").unwrap();
    let MuscleShape::Line { anchor_node, .. } = geometry.muscles[mentalis] else { panic!("mentalis is linear") };
    let open = MuscleVector { jaw: 1.0, ..MuscleVector::neutral(&face.layout) };
    let drive = face.drive(&open);
    let start = face.start_state(&drive);
    let drop_cm = face.tissue.rest_positions_cm[anchor_node][1] - start.positions_cm[anchor_node][1];
    assert!(drop_cm > 0.3, "the mentalis' bone attachment drops {drop_cm} cm with the jaw open");
}

#[test]
fn the_overlays_add_a_shape_per_feature_point_and_muscle() {
    let (face, geometry) = face();
    let muscles = MuscleVector::neutral(&face.layout);
    let count = |options: ViewOptions| {
        let frame = ViewFrame {
            positions_cm: &face.tissue.rest_positions_cm,
            muscles: &muscles,
            options: &options,
            hovered: None,
        };
        face_shapes(geometry, &frame, &projector(&Orbit::front(), view_rect())).len()
    };
    let plain = count(ViewOptions::default());
    assert_eq!(plain, 1, "the face alone is one mesh");
    let features = count(ViewOptions { feature_points: true, ..ViewOptions::default() });
    assert_eq!(features - plain, 2 * geometry.feature_vertices.len(), "a disc and its outline per point");
    let lines = count(ViewOptions { muscle_lines: true, ..ViewOptions::default() });
    assert!(lines - plain >= face.layout.len(), "at least one shape per muscle");
}
