//! The mesh readers: what is accepted, and the errors for what is not, read from files
//! (`SurfaceMesh::load`) and from the bytes it parses once it has read one.

mod common;

use std::path::Path;
use tissue::{MeshError, SurfaceMesh};

const QUAD_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";

fn obj(text: &str) -> Result<SurfaceMesh, MeshError> {
    SurfaceMesh::from_obj_str("test.obj", text)
}

#[test]
fn the_canonical_face_keeps_the_mediapipe_vertex_numbering() {
    let mesh = SurfaceMesh::load(&common::asset("mediapipe-face/canonical_face_model.obj")).unwrap();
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
    // Two triangles of a 1 m square, positions and 16-bit indices in one embedded buffer.
    let mut bytes = square_positions();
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

/// A binary glTF (GLB) of `json` and the binary chunk `bin`, both padded to 4 bytes as the
/// specification requires.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut json = json.as_bytes().to_vec();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Positions (m) of the corners of a 1 m square, 48 bytes.
fn square_positions() -> Vec<u8> {
    let corners = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    corners.iter().flatten().flat_map(|c| c.to_le_bytes()).collect()
}

/// Positions (m) of a 1 m square and the indices of its two triangles, as one buffer.
fn square_buffer(indices: [u32; 6]) -> Vec<u8> {
    let mut bytes = square_positions();
    for i in indices {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    bytes
}

/// The glTF JSON of [`square_buffer`], the buffer given by `buffer` (a JSON object).
fn square_json(buffer: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{buffer}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5125,"count":6,"type":"SCALAR"}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}]}}"#
    )
}

#[test]
fn a_glb_binary_chunk_holds_the_mesh_in_metres() {
    let bytes = glb(&square_json(r#"{"byteLength":72}"#), &square_buffer([0, 1, 2, 0, 2, 3]));
    let mesh = SurfaceMesh::from_gltf_slice("square.glb", &bytes).unwrap();
    assert_eq!(mesh.triangles, [[0, 1, 2], [0, 2, 3]]);
    assert_eq!(mesh.positions_cm[2], [100.0, 100.0, 0.0]);
}

#[test]
fn gltf_bytes_cannot_reach_a_buffer_in_another_file() {
    let json = square_json(r#"{"byteLength":72,"uri":"square.bin"}"#);
    let error = SurfaceMesh::from_gltf_slice("square.gltf", json.as_bytes()).unwrap_err();
    assert!(matches!(error, MeshError::Read { .. }), "{error}");
    assert!(error.to_string().starts_with("square.gltf: "), "{error}");
}

#[test]
fn a_position_attribute_naming_a_missing_accessor_is_an_error_naming_it() {
    let json = r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let error = SurfaceMesh::from_gltf_slice("no-accessors.gltf", json.as_bytes()).unwrap_err();
    assert!(matches!(error, MeshError::Read { .. }), "{error}");
    assert!(error.to_string().contains("POSITION names accessor 0, but the file has 0 accessors"), "{error}");
}

#[test]
fn a_triangle_index_past_its_primitive_is_an_error_naming_it() {
    // The largest u32 index would also overflow the offset of a second primitive's vertices.
    let bytes = glb(&square_json(r#"{"byteLength":72}"#), &square_buffer([0, 1, 2, 0, 2, u32::MAX]));
    let error = SurfaceMesh::from_gltf_slice("square.glb", &bytes).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("mesh 0 primitive 0: index 4294967295 is out of range (the primitive has 4 vertices)"),
        "{error}"
    );
}

#[test]
fn indices_that_are_not_unsigned_integers_are_an_error_naming_the_accessor() {
    let json = square_json(r#"{"byteLength":72}"#).replace(r#""componentType":5125"#, r#""componentType":5126"#);
    let error =
        SurfaceMesh::from_gltf_slice("square.glb", &glb(&json, &square_buffer([0, 1, 2, 0, 2, 3]))).unwrap_err();
    assert!(error.to_string().contains("mesh 0 primitive 0: indices: accessor 1 is Scalar of F32"), "{error}");
}

#[test]
fn an_accessor_reaching_past_its_buffer_view_is_an_error() {
    // 5 positions of 12 bytes do not fit in the 48-byte view of 4.
    let json = square_json(r#"{"byteLength":72}"#).replace(r#""count":4"#, r#""count":5"#);
    let error =
        SurfaceMesh::from_gltf_slice("square.glb", &glb(&json, &square_buffer([0, 1, 2, 0, 2, 3]))).unwrap_err();
    assert!(
        error.to_string().contains("POSITION: accessor 0 (5 elements from byte 0) does not fit in buffer view 0"),
        "{error}"
    );
}

#[test]
fn an_accessor_without_elements_is_an_error() {
    let json = square_json(r#"{"byteLength":72}"#).replace(r#""count":6"#, r#""count":0"#);
    let error =
        SurfaceMesh::from_gltf_slice("square.glb", &glb(&json, &square_buffer([0, 1, 2, 0, 2, 3]))).unwrap_err();
    assert!(error.to_string().contains("indices: accessor 1 has no elements"), "{error}");
}

#[test]
fn a_glb_declaring_a_length_shorter_than_its_header_is_an_error() {
    let mut bytes = glb(&square_json(r#"{"byteLength":72}"#), &square_buffer([0, 1, 2, 0, 2, 3]));
    bytes[8..12].copy_from_slice(&4u32.to_le_bytes());
    let error = SurfaceMesh::from_gltf_slice("square.glb", &bytes).unwrap_err();
    assert!(error.to_string().contains("the GLB header gives a total length of 4 bytes"), "{error}");
}

#[test]
fn a_buffer_uri_that_percent_decodes_to_invalid_utf8_is_an_error_naming_the_buffer() {
    let json = square_json(r#"{"byteLength":72,"uri":"face%FF.bin"}"#);
    let error = SurfaceMesh::from_gltf_slice("square.gltf", json.as_bytes()).unwrap_err();
    assert!(
        error.to_string().contains(r#"buffer 0: the URI "face%FF.bin" percent-decodes to bytes that are not UTF-8"#),
        "{error}"
    );
}
