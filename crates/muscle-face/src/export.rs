//! The regenerated face for other tools: one face as Wavefront OBJ, and one face or a whole
//! animation as binary glTF 2.0 (`.glb`) that Blender and other DCC tools open.
//!
//! OBJ carries the positions as the tool keeps them, in centimetres (as the shipped canonical
//! mesh does). glTF's unit is the metre, so the glTF files are in metres. An animation is one
//! mesh whose morph targets are the frames' faces (each target the displacement of its frame
//! from the first) and one weight track: at frame k's time, target k weighs 1 and the others
//! 0, linearly blended between frames, so every frame shows exactly its regenerated face
//! (Blender imports the targets as shape keys with animated values). Vertex order is the
//! mesh's, so vertex i is MediaPipe landmark i in both.

use glam::Vec3;
use serde_json::json;
use std::fmt::Write;

/// Metres per centimetre.
const M_PER_CM: f32 = 0.01;

/// A face as OBJ text: `v` lines in cm, then triangles (1-based), named `name`.
pub fn obj_text(name: &str, positions_cm: &[[f32; 3]], triangles: &[[u32; 3]]) -> String {
    let mut text = format!("# {name}: regenerated face, positions in cm\no {name}\n");
    for p in positions_cm {
        let _ = writeln!(text, "v {} {} {}", p[0], p[1], p[2]);
    }
    for t in triangles {
        let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    text
}

/// Why a glTF file cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// No frame to export.
    #[error("there is no frame to export")]
    NoFrames,
    /// A frame has another vertex count than the first.
    #[error("frame {frame} has {found} vertices, the first frame {expected}")]
    VertexCount {
        /// The frame (index in the list).
        frame: usize,
        /// Its vertex count.
        found: usize,
        /// The first frame's.
        expected: usize,
    },
    /// A position is NaN or infinite.
    #[error("frame {frame}, vertex {vertex}: the position is not finite")]
    NotFinite {
        /// The frame (index in the list).
        frame: usize,
        /// The vertex.
        vertex: usize,
    },
    /// The frame rate is not a positive number.
    #[error("the frame rate {0} is not a positive number of frames per second")]
    FrameRate(f32),
    /// A triangle names a vertex past the end.
    #[error("triangle {triangle} names vertex {vertex}, but the face has {count}")]
    Triangle {
        /// The triangle.
        triangle: usize,
        /// The vertex it names.
        vertex: u32,
        /// The vertex count.
        count: usize,
    },
}

/// One face as binary glTF (metres).
pub fn glb_face(name: &str, positions_cm: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<Vec<u8>, ExportError> {
    glb_animation(name, &[positions_cm.to_vec()], triangles, 30.0)
}

/// Frames of one face as a binary glTF animation at `fps` (metres): the first frame is the
/// mesh; with more than one frame, every frame is a morph target and a weight track plays
/// them in order (see the module comment).
pub fn glb_animation(
    name: &str,
    frames_cm: &[Vec<[f32; 3]>],
    triangles: &[[u32; 3]],
    fps: f32,
) -> Result<Vec<u8>, ExportError> {
    let first = frames_cm.first().ok_or(ExportError::NoFrames)?;
    let count = first.len();
    if !(fps.is_finite() && fps > 0.0) {
        return Err(ExportError::FrameRate(fps));
    }
    for (frame, positions) in frames_cm.iter().enumerate() {
        if positions.len() != count {
            return Err(ExportError::VertexCount { frame, found: positions.len(), expected: count });
        }
        if let Some(vertex) = positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(ExportError::NotFinite { frame, vertex });
        }
    }
    for (triangle, t) in triangles.iter().enumerate() {
        if let Some(&vertex) = t.iter().find(|&&v| v as usize >= count) {
            return Err(ExportError::Triangle { triangle, vertex, count });
        }
    }

    let mut blob = Blob::default();
    let mut accessors = Vec::new();
    let mut views = Vec::new();
    let to_m = |p: &[f32; 3]| Vec3::from(*p) * M_PER_CM;
    // Positions, then indices.
    let base: Vec<Vec3> = first.iter().map(to_m).collect();
    let position_accessor = blob.vec3s(&base, 34962, &mut views, &mut accessors);
    let indices: Vec<u32> = triangles.iter().flatten().copied().collect();
    let index_view = blob.push(u32_bytes(&indices), Some(34963), &mut views);
    accessors.push(json!({"bufferView": index_view, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}));
    let index_accessor = accessors.len() - 1;

    let mut primitive = json!({"attributes": {"POSITION": position_accessor}, "indices": index_accessor, "mode": 4});
    let mut mesh = json!({"name": name, "primitives": []});
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "muscle-face"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": name, "mesh": 0}],
    });
    if frames_cm.len() > 1 {
        let targets: Vec<serde_json::Value> = frames_cm
            .iter()
            .map(|frame| {
                let displacement: Vec<Vec3> = frame.iter().zip(&base).map(|(p, b)| to_m(p) - *b).collect();
                json!({"POSITION": blob.vec3s(&displacement, 34962, &mut views, &mut accessors)})
            })
            .collect();
        primitive["targets"] = json!(targets);
        let n = frames_cm.len();
        mesh["weights"] = json!(vec![0.0; n]);
        mesh["extras"] = json!({"targetNames": (0..n).map(|k| format!("frame_{k:04}")).collect::<Vec<_>>()});
        // Time k / fps: target k at 1, every other at 0.
        let times: Vec<f32> = (0..n).map(|k| k as f32 / fps).collect();
        let weights: Vec<f32> = (0..n).flat_map(|k| (0..n).map(move |t| if t == k { 1.0 } else { 0.0 })).collect();
        let time_view = blob.push(f32_bytes(&times), None, &mut views);
        accessors.push(json!({"bufferView": time_view, "componentType": 5126, "count": n, "type": "SCALAR", "min": [times[0]], "max": [times[n - 1]]}));
        let time_accessor = accessors.len() - 1;
        let weight_view = blob.push(f32_bytes(&weights), None, &mut views);
        accessors.push(json!({"bufferView": weight_view, "componentType": 5126, "count": n * n, "type": "SCALAR"}));
        let weight_accessor = accessors.len() - 1;
        root["animations"] = json!([{
            "name": format!("{name} muscles"),
            "samplers": [{"input": time_accessor, "output": weight_accessor, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
        }]);
    }
    mesh["primitives"] = json!([primitive]);
    root["meshes"] = json!([mesh]);
    root["accessors"] = json!(accessors);
    root["bufferViews"] = json!(views);
    root["buffers"] = json!([{"byteLength": blob.bytes.len()}]);
    Ok(glb(&root, blob.bytes))
}

/// The binary buffer being built, its views 4-byte aligned.
#[derive(Default)]
struct Blob {
    bytes: Vec<u8>,
}

impl Blob {
    /// Appends `data` as a buffer view; returns the view's index.
    fn push(&mut self, data: Vec<u8>, target: Option<u32>, views: &mut Vec<serde_json::Value>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut view = json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()});
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.bytes.extend(data);
        views.push(view);
        views.len() - 1
    }

    /// Appends 3-vectors with the accessor glTF requires for positions (min and max); returns
    /// the accessor's index.
    fn vec3s(
        &mut self,
        values: &[Vec3],
        target: u32,
        views: &mut Vec<serde_json::Value>,
        accessors: &mut Vec<serde_json::Value>,
    ) -> usize {
        let flat: Vec<f32> = values.iter().flat_map(|v| v.to_array()).collect();
        let view = self.push(f32_bytes(&flat), Some(target), views);
        let min = values.iter().fold(Vec3::splat(f32::MAX), |a, v| a.min(*v));
        let max = values.iter().fold(Vec3::splat(f32::MIN), |a, v| a.max(*v));
        accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": values.len(), "type": "VEC3",
            "min": min.to_array(), "max": max.to_array(),
        }));
        accessors.len() - 1
    }
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn u32_bytes(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The GLB container: header, the JSON chunk (space-padded), the binary chunk (zero-padded).
fn glb(root: &serde_json::Value, mut bin: Vec<u8>) -> Vec<u8> {
    let mut json = serde_json::to_vec(root).expect("a JSON value serialises");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}
