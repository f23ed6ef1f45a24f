//! Loading surface meshes: what is accepted, and the errors for what is not.

use std::path::Path;
use tissue::{MeshError, SurfaceMesh};

const QUAD_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";

fn obj(text: &str) -> Result<SurfaceMesh, MeshError> {
    SurfaceMesh::from_obj_str("test.obj", text)
}

#[test]
fn the_canonical_face_keeps_the_mediapipe_vertex_numbering() {
    let mesh = SurfaceMesh::load(&muscle_face::assets::checkout_dir().join(muscle_face::assets::MESH)).unwrap();
    assert_eq!(mesh.vertex_count(), 468);
    assert_eq!(mesh.triangles.len(), 898);
    // Values from the file's first and second `v` lines.
    assert_eq!(mesh.positions_cm[0], [0.0, -3.406404, 5.979507]);
    assert_eq!(mesh.positions_cm[1], [0.0, -1.126865, 7.475604]);
    assert!(mesh.uvs.is_some());
}

#[test]
fn a_polygon_is_triangulated_as_a_fan_with_its_texture_coordinates() {
    let mesh = obj(QUAD_OBJ).unwrap();
    assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(mesh.uvs.unwrap()[2], [1.0, 1.0]);
}

#[test]
fn an_empty_mesh_is_an_error_naming_the_file() {
    let error = obj("# nothing\n").unwrap_err();
    assert!(matches!(error, MeshError::Empty { .. }));
    assert!(error.to_string().starts_with("test.obj"), "{error}");
}

#[test]
fn a_non_finite_coordinate_is_an_error_naming_the_vertex() {
    let error = obj("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert!(matches!(error, MeshError::NonFinite { vertex: 1, .. }), "{error}");
}

#[test]
fn a_degenerate_triangle_is_an_error() {
    let error = obj("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap_err();
    assert!(matches!(error, MeshError::Degenerate { triangle: 0, .. }), "{error}");
}

#[test]
fn a_face_with_two_corners_or_a_bad_index_cannot_be_triangulated() {
    let error = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n").unwrap_err();
    assert!(matches!(error, MeshError::NotTriangulable { face: 1, .. }), "{error}");
    let error = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err();
    assert!(error.to_string().contains("line 4"), "{error}");
}

#[test]
fn a_vertex_no_triangle_uses_is_an_error() {
    let error = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n").unwrap_err();
    assert!(matches!(error, MeshError::UnusedVertex { vertex: 3, .. }), "{error}");
}

#[test]
fn a_missing_file_and_an_unknown_format_are_errors_naming_the_path() {
    let error = SurfaceMesh::load(Path::new("/nonexistent/face.obj")).unwrap_err();
    assert!(error.to_string().contains("/nonexistent/face.obj"), "{error}");
    let error = SurfaceMesh::load(Path::new("face.ply")).unwrap_err();
    assert!(matches!(error, MeshError::Format(_)), "{error}");
}

#[test]
fn a_gltf_mesh_loads_in_centimetres() {
    // Two triangles of a 1 m square, positions and indices in one embedded buffer.
    let mut bytes = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let encoded = base64_encode(&bytes);
    let gltf = format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{encoded}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":12}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#,
        len = bytes.len()
    );
    let path = std::env::temp_dir().join(format!("muscle-face-test-{}.gltf", std::process::id()));
    std::fs::write(&path, gltf).unwrap();
    let mesh = SurfaceMesh::load(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(mesh.positions_cm[2], [100.0, 100.0, 0.0]);
}

fn base64_encode(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
