//! The surface mesh the tissue is built on: positions in cm, triangles, optional UVs.
//!
//! OBJ files are read as centimetres; glTF files are in metres by the glTF specification and
//! are converted. Vertex numbering is kept exactly as in the file, because landmark trackers
//! address vertices by index (MediaPipe landmark i is vertex i of the canonical mesh).

use crate::host::CM_PER_M;
use std::path::{Path, PathBuf};

/// A triangulated surface.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex positions (cm); y up, the face looks along +z.
    pub positions_cm: Vec<[f32; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per vertex, when the file has them.
    pub uvs: Option<Vec<[f32; 2]>>,
}

/// Why a mesh could not be used. Every variant names the source (a file path, or the name
/// the caller gave) so the message can be acted on.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read or parsed.
    #[error("{source_name}: cannot read mesh: {reason}")]
    Read {
        /// File or source name.
        source_name: String,
        /// The reader's message.
        reason: String,
    },
    /// The extension is neither .obj nor .gltf/.glb.
    #[error("{0}: unsupported mesh format (expected .obj, .gltf or .glb)")]
    Format(PathBuf),
    /// The mesh has no vertices or no triangles.
    #[error("{source_name}: the mesh is empty ({vertices} vertices, {triangles} triangles)")]
    Empty {
        /// File or source name.
        source_name: String,
        /// Vertex count.
        vertices: usize,
        /// Triangle count.
        triangles: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("{source_name}: vertex {vertex} has a non-finite coordinate {position:?}")]
    NonFinite {
        /// File or source name.
        source_name: String,
        /// Vertex index.
        vertex: usize,
        /// Its coordinates.
        position: [f32; 3],
    },
    /// A face that cannot be made of triangles (fewer than 3 corners, or an index out of range).
    #[error("{source_name}: face {face} cannot be triangulated: {reason}")]
    NotTriangulable {
        /// File or source name.
        source_name: String,
        /// Face index.
        face: usize,
        /// What is wrong.
        reason: String,
    },
    /// A triangle with (near) zero area.
    #[error("{source_name}: triangle {triangle} {corners:?} is degenerate (area {area_cm2:e} cm²)")]
    Degenerate {
        /// File or source name.
        source_name: String,
        /// Triangle index.
        triangle: usize,
        /// Its vertex indices.
        corners: [u32; 3],
        /// Its area (cm²).
        area_cm2: f32,
    },
    /// A vertex no triangle uses: it would be a node without tissue around it.
    #[error("{source_name}: vertex {vertex} is not used by any triangle")]
    UnusedVertex {
        /// File or source name.
        source_name: String,
        /// Vertex index.
        vertex: usize,
    },
}

/// Triangles whose area is below this (cm²) are degenerate: a hundredth of a square millimetre.
pub const MIN_TRIANGLE_AREA_CM2: f32 = 1e-4;

impl SurfaceMesh {
    /// Builds and validates a mesh from its parts; `source_name` is used in errors.
    pub fn from_parts(
        source_name: &str,
        positions_cm: Vec<[f32; 3]>,
        faces: Vec<Vec<u32>>,
        uvs: Option<Vec<[f32; 2]>>,
    ) -> Result<Self, MeshError> {
        let name = || source_name.to_string();
        if positions_cm.is_empty() || faces.is_empty() {
            return Err(MeshError::Empty { source_name: name(), vertices: positions_cm.len(), triangles: faces.len() });
        }
        if let Some((vertex, position)) =
            positions_cm.iter().enumerate().find(|(_, p)| p.iter().any(|c| !c.is_finite()))
        {
            return Err(MeshError::NonFinite { source_name: name(), vertex, position: *position });
        }
        let mut triangles = Vec::with_capacity(faces.len());
        for (face, corners) in faces.iter().enumerate() {
            if corners.len() < 3 {
                return Err(MeshError::NotTriangulable {
                    source_name: name(),
                    face,
                    reason: format!("it has {} corners", corners.len()),
                });
            }
            if let Some(bad) = corners.iter().find(|&&c| c as usize >= positions_cm.len()) {
                return Err(MeshError::NotTriangulable {
                    source_name: name(),
                    face,
                    reason: format!(
                        "vertex index {bad} is out of range (the mesh has {} vertices)",
                        positions_cm.len()
                    ),
                });
            }
            // A fan from the first corner; the area check below rejects fans of non-planar or
            // collinear polygons.
            for k in 1..corners.len() - 1 {
                triangles.push([corners[0], corners[k], corners[k + 1]]);
            }
        }
        let mut used = vec![false; positions_cm.len()];
        for (triangle, corners) in triangles.iter().enumerate() {
            let area_cm2 = triangle_area_cm2(&positions_cm, *corners);
            if area_cm2.is_nan() || area_cm2 < MIN_TRIANGLE_AREA_CM2 {
                return Err(MeshError::Degenerate { source_name: name(), triangle, corners: *corners, area_cm2 });
            }
            for &c in corners {
                used[c as usize] = true;
            }
        }
        if let Some(vertex) = used.iter().position(|&u| !u) {
            return Err(MeshError::UnusedVertex { source_name: name(), vertex });
        }
        let uvs = uvs.filter(|uv| uv.len() == positions_cm.len());
        Ok(Self { positions_cm, triangles, uvs })
    }

    /// Loads an OBJ (cm) or glTF/GLB (metres, converted to cm) file.
    pub fn load(path: &Path) -> Result<Self, MeshError> {
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("obj") => Self::load_obj(path),
            Some("gltf") | Some("glb") => Self::load_gltf(path),
            _ => Err(MeshError::Format(path.to_path_buf())),
        }
    }

    /// Parses OBJ text (`v`, `vt` and `f` lines; other lines are ignored); `source_name` is
    /// used in errors. Vertex i of the result is the i-th `v` line of the file: general OBJ
    /// loaders renumber vertices in the order faces use them, which would break the link
    /// between vertex indices and tracker landmarks, so the few lines needed are read here.
    /// Texture coordinates are kept when every face corner of a vertex names the same one.
    pub fn from_obj_str(source_name: &str, text: &str) -> Result<Self, MeshError> {
        let read_error = |line: usize, reason: String| MeshError::Read {
            source_name: source_name.to_string(),
            reason: format!("line {line}: {reason}"),
        };
        let mut positions_cm = Vec::new();
        let mut texcoords = Vec::new();
        let mut faces: Vec<Vec<u32>> = Vec::new();
        let mut face_texcoords: Vec<Vec<Option<usize>>> = Vec::new();
        for (number, line) in text.lines().enumerate() {
            let number = number + 1;
            let mut words = line.split_whitespace();
            match words.next() {
                Some("v") => {
                    let values: Vec<f32> = words
                        .take(3)
                        .map(|w| w.parse::<f32>().map_err(|e| read_error(number, format!("bad coordinate '{w}': {e}"))))
                        .collect::<Result<_, _>>()?;
                    if values.len() != 3 {
                        return Err(read_error(number, "a vertex needs x, y and z".into()));
                    }
                    positions_cm.push([values[0], values[1], values[2]]);
                }
                Some("vt") => {
                    let values: Vec<f32> = words
                        .take(2)
                        .map(|w| {
                            w.parse::<f32>()
                                .map_err(|e| read_error(number, format!("bad texture coordinate '{w}': {e}")))
                        })
                        .collect::<Result<_, _>>()?;
                    if values.len() != 2 {
                        return Err(read_error(number, "a texture coordinate needs u and v".into()));
                    }
                    texcoords.push([values[0], values[1]]);
                }
                Some("f") => {
                    let mut corners = Vec::new();
                    let mut corner_texcoords = Vec::new();
                    for word in words {
                        let mut parts = word.split('/');
                        let resolve = |part: Option<&str>, count: usize| -> Result<Option<usize>, MeshError> {
                            match part {
                                None | Some("") => Ok(None),
                                Some(p) => {
                                    let index: i64 =
                                        p.parse().map_err(|e| read_error(number, format!("bad index '{p}': {e}")))?;
                                    let resolved = if index < 0 { count as i64 + index } else { index - 1 };
                                    if resolved < 0 || resolved as usize >= count {
                                        return Err(read_error(
                                            number,
                                            format!("index {index} is out of range ({count} defined so far)"),
                                        ));
                                    }
                                    Ok(Some(resolved as usize))
                                }
                            }
                        };
                        let vertex = resolve(parts.next(), positions_cm.len())?
                            .ok_or_else(|| read_error(number, format!("face corner '{word}' has no vertex index")))?;
                        corners.push(vertex as u32);
                        corner_texcoords.push(resolve(parts.next(), texcoords.len())?);
                    }
                    faces.push(corners);
                    face_texcoords.push(corner_texcoords);
                }
                _ => {}
            }
        }
        let mut uv_of_vertex: Vec<Option<usize>> = vec![None; positions_cm.len()];
        let mut uvs_consistent = !texcoords.is_empty();
        for (corners, tex) in faces.iter().zip(&face_texcoords) {
            for (&v, &t) in corners.iter().zip(tex) {
                match (uv_of_vertex[v as usize], t) {
                    (_, None) => uvs_consistent = false,
                    (None, Some(t)) => uv_of_vertex[v as usize] = Some(t),
                    (Some(previous), Some(t)) if previous != t => uvs_consistent = false,
                    _ => {}
                }
            }
        }
        let uvs = if uvs_consistent {
            uv_of_vertex.iter().map(|t| t.map(|t| texcoords[t])).collect::<Option<Vec<_>>>()
        } else {
            None
        };
        Self::from_parts(source_name, positions_cm, faces, uvs)
    }

    fn load_obj(path: &Path) -> Result<Self, MeshError> {
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| MeshError::Read { source_name: source_name.clone(), reason: e.to_string() })?;
        Self::from_obj_str(&source_name, &text)
    }

    fn load_gltf(path: &Path) -> Result<Self, MeshError> {
        let source_name = path.display().to_string();
        let bytes = std::fs::read(path)
            .map_err(|e| MeshError::Read { source_name: source_name.clone(), reason: e.to_string() })?;
        Self::from_gltf_bytes(&source_name, &bytes, path.parent())
    }

    /// Parses a glTF (JSON) or GLB (binary) file's bytes, positions converted from metres to
    /// cm; `source_name` is used in errors. Only embedded buffers are read (`data:` URIs and
    /// the GLB binary chunk): a buffer in a file of its own needs [`SurfaceMesh::load`], which
    /// knows the folder. Triangle primitives of every mesh are concatenated in file order.
    pub fn from_gltf_slice(source_name: &str, bytes: &[u8]) -> Result<Self, MeshError> {
        Self::from_gltf_bytes(source_name, bytes, None)
    }

    /// The glTF reader: `folder` is where external buffers are looked for (none: they are
    /// refused). Images are not decoded; the tissue has no use for them.
    fn from_gltf_bytes(source_name: &str, bytes: &[u8], folder: Option<&Path>) -> Result<Self, MeshError> {
        use gltf::accessor::{DataType, Dimensions};
        let read_error = |reason: String| MeshError::Read { source_name: source_name.to_string(), reason };
        // gltf 1.4 subtracts the 12-byte header from the GLB's declared length unchecked.
        let glb_length = bytes
            .strip_prefix(b"glTF")
            .and_then(|rest| rest.get(4..8))
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        if let Some(length) = glb_length
            && length < 12
        {
            return Err(read_error(format!(
                "the GLB header gives a total length of {length} bytes, less than the header's 12"
            )));
        }
        let gltf::Gltf { document, blob } =
            gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| read_error(e.to_string()))?;
        let json = document.into_json();
        check_position_accessors(&json).map_err(read_error)?;
        let document = gltf::Document::from_json(json).map_err(|e| read_error(e.to_string()))?;
        for buffer in document.buffers() {
            if let gltf::buffer::Source::Uri(uri) = buffer.source() {
                check_relative_uri(uri).map_err(|e| read_error(format!("buffer {}: {e}", buffer.index())))?;
            }
        }
        let buffers = gltf::import_buffers(&document, folder, blob).map_err(|e| read_error(e.to_string()))?;
        let mut positions_cm = Vec::new();
        let mut faces = Vec::new();
        let mut uvs = Vec::new();
        let mut all_have_uvs = true;
        for mesh in document.meshes() {
            for primitive in mesh.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    return Err(read_error(format!(
                        "mesh {} has a {:?} primitive; only triangles are supported",
                        mesh.index(),
                        primitive.mode()
                    )));
                }
                let located = |what: &str| format!("mesh {} primitive {}: {what}", mesh.index(), primitive.index());
                let checks = [
                    ("POSITION", primitive.get(&gltf::Semantic::Positions), Dimensions::Vec3, &[DataType::F32][..]),
                    (
                        "TEXCOORD_0",
                        primitive.get(&gltf::Semantic::TexCoords(0)),
                        Dimensions::Vec2,
                        &[DataType::U8, DataType::U16, DataType::F32][..],
                    ),
                    (
                        "indices",
                        primitive.indices(),
                        Dimensions::Scalar,
                        &[DataType::U8, DataType::U16, DataType::U32][..],
                    ),
                ];
                for (what, accessor, dimensions, types) in checks {
                    if let Some(accessor) = accessor {
                        check_accessor(&accessor, &buffers, dimensions, types)
                            .map_err(|e| read_error(located(&format!("{what}: {e}"))))?;
                    }
                }
                let reader = primitive.reader(|buffer| Some(&buffers[buffer.index()]));
                let base = positions_cm.len() as u32;
                let Some(positions) = reader.read_positions() else {
                    continue;
                };
                let count_before = positions_cm.len();
                positions_cm.extend(positions.map(|p| [p[0] * CM_PER_M, p[1] * CM_PER_M, p[2] * CM_PER_M]));
                let added = (positions_cm.len() - count_before) as u32;
                match reader.read_tex_coords(0) {
                    Some(t) => uvs.extend(t.into_f32()),
                    None => all_have_uvs = false,
                }
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..added).collect(),
                };
                // An index addresses the primitive's own vertices; one past them would name
                // another primitive's vertex (or overflow the offset below).
                if let Some(bad) = indices.iter().find(|&&i| i >= added) {
                    return Err(read_error(format!(
                        "mesh {} primitive {}: index {bad} is out of range (the primitive has {added} vertices)",
                        mesh.index(),
                        primitive.index()
                    )));
                }
                faces.extend(indices.chunks(3).map(|c| c.iter().map(|&i| i + base).collect()));
            }
        }
        let uvs = all_have_uvs.then_some(uvs);
        Self::from_parts(source_name, positions_cm, faces, uvs)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions_cm.len()
    }

    /// Unit normals per vertex, area-weighted, pointing out of the face.
    ///
    /// The winding in the file is not trusted: if the normals point into the head on
    /// average (towards the centroid), all are flipped.
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        use glam::Vec3;
        let p: Vec<Vec3> = self.positions_cm.iter().map(|&q| Vec3::from(q)).collect();
        let mut normals = vec![Vec3::ZERO; p.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let area_normal = (p[b] - p[a]).cross(p[c] - p[a]);
            for i in [a, b, c] {
                normals[i] += area_normal;
            }
        }
        let centroid = p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let outwardness: f32 = normals.iter().zip(&p).map(|(n, q)| n.dot(*q - centroid)).sum();
        let sign = if outwardness < 0.0 { -1.0 } else { 1.0 };
        normals.iter().map(|n| (sign * n.normalize_or_zero()).to_array()).collect()
    }

    /// The unique undirected edges, each as (smaller index, larger index), sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = self
            .triangles
            .iter()
            .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
            .map(|[a, b]| [a.min(b), a.max(b)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }
}

/// Checks that every primitive's `POSITION` attribute names an accessor of the file. The glTF
/// validation (gltf-json 1.4) looks that accessor up before it checks the index and panics on
/// one past the end, so the index is checked here, before validating.
fn check_position_accessors(json: &gltf::json::Root) -> Result<(), String> {
    use gltf::json::validation::Checked;
    let positions = Checked::Valid(gltf::json::mesh::Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(accessor) = primitive.attributes.get(&positions)
                && accessor.value() >= json.accessors.len()
            {
                return Err(format!(
                    "mesh {m} primitive {p}: POSITION names accessor {}, but the file has {} accessors",
                    accessor.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

/// Checks that a relative URI (one without a scheme) percent-decodes to UTF-8: gltf 1.4
/// decodes it and unwraps the result. Decodes as its `urlencoding` does: `%` and two hex
/// digits make a byte, anything else is kept as it is.
fn check_relative_uri(uri: &str) -> Result<(), String> {
    if uri.contains(':') {
        return Ok(());
    }
    let bytes = uri.as_bytes();
    let mut decoded = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |k: usize| bytes.get(k).and_then(|&d| (d as char).to_digit(16)).map(|d| d as u8);
        match (bytes[i], hex(i + 1), hex(i + 2)) {
            (b'%', Some(high), Some(low)) => {
                decoded.push(high << 4 | low);
                i += 3;
            }
            (byte, _, _) => {
                decoded.push(byte);
                i += 1;
            }
        }
    }
    match String::from_utf8(decoded) {
        Ok(_) => Ok(()),
        Err(_) => Err(format!("the URI {uri:?} percent-decodes to bytes that are not UTF-8")),
    }
}

/// Checks what gltf 1.4's accessor reader leaves to debug assertions, `unreachable!` and
/// unchecked arithmetic (it panics on a count of 0, a component type or shape it does not
/// expect, a stride shorter than an element or a range that overflows): the accessor is
/// dense (not sparse), has `dimensions` and a component type in `types`, holds at least one
/// element, and lies inside its buffer view, which lies inside its buffer.
fn check_accessor(
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
    dimensions: gltf::accessor::Dimensions,
    types: &[gltf::accessor::DataType],
) -> Result<(), String> {
    let index = accessor.index();
    if accessor.dimensions() != dimensions || !types.contains(&accessor.data_type()) {
        return Err(format!(
            "accessor {index} is {:?} of {:?}, expected {dimensions:?} of one of {types:?}",
            accessor.dimensions(),
            accessor.data_type()
        ));
    }
    if accessor.sparse().is_some() {
        return Err(format!("accessor {index} is sparse, which is not supported"));
    }
    let Some(view) = accessor.view() else {
        return Err(format!("accessor {index} has no buffer view"));
    };
    if accessor.count() == 0 {
        return Err(format!("accessor {index} has no elements"));
    }
    let size = accessor.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "buffer view {} has a stride of {stride} bytes, below the {size}-byte element",
            view.index()
        ));
    }
    let end = (accessor.count() - 1)
        .checked_mul(stride)
        .and_then(|e| e.checked_add(size))
        .and_then(|e| e.checked_add(accessor.offset()));
    if end.is_none_or(|end| end > view.length()) {
        return Err(format!(
            "accessor {index} ({} elements from byte {}) does not fit in buffer view {} ({} bytes)",
            accessor.count(),
            accessor.offset(),
            view.index(),
            view.length()
        ));
    }
    let buffer_length = buffers[view.buffer().index()].len();
    if view.offset().checked_add(view.length()).is_none_or(|end| end > buffer_length) {
        return Err(format!(
            "buffer view {} ({} bytes from byte {}) does not fit in its buffer ({buffer_length} bytes)",
            view.index(),
            view.length(),
            view.offset()
        ));
    }
    Ok(())
}

fn triangle_area_cm2(positions_cm: &[[f32; 3]], [a, b, c]: [u32; 3]) -> f32 {
    use glam::Vec3;
    let p = |i: u32| Vec3::from(positions_cm[i as usize]);
    0.5 * (p(b) - p(a)).cross(p(c) - p(a)).length()
}
