//! What to draw: a triangle mesh in cm with its colour or texture, lighting, an optional
//! wireframe, markers and a background; and the image that comes out.

use glam::Vec3;

use crate::RenderError;

/// A borrowed RGBA image, 8 bits per channel, rows from the top, no padding.
#[derive(Clone, Copy, Debug)]
pub struct RgbaView<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, row-major from the top-left pixel.
    pub rgba: &'a [u8],
}

/// A texture painted onto the mesh (for example the photograph the face was fitted to).
#[derive(Clone, Copy, Debug)]
pub struct SceneTexture<'a> {
    /// The image. Its bytes are used as they are (no sRGB decoding), like every colour here.
    pub image: RgbaView<'a>,
    /// Per-vertex texture coordinates in the image's pixels (origin top-left, y down, pixel
    /// centres at +0.5), sampled bilinearly; outside the image the edge pixels repeat.
    pub texcoords_px: &'a [[f32; 2]],
}

/// Smooth-shaded Lambert + ambient lighting with one directional light.
///
/// A surface colour `c` (the base colour or the texture sample) is shown as
/// `c · (ambient + diffuse · max(n · l, 0))`, clamped to [0, 1], where `n` is the interpolated
/// per-vertex normal turned towards the camera (both sides of the surface are lit alike) and
/// `l` the unit direction towards the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Direction from the surface towards the light, world space (need not be unit length).
    pub direction_to_light: [f32; 3],
    /// Ambient term, unitless (0: black where unlit).
    pub ambient: f32,
    /// Diffuse term, unitless.
    pub diffuse: f32,
}

impl Default for Lighting {
    /// Light from the front and above (30° up), ambient 0.3, diffuse 0.7.
    fn default() -> Self {
        Self { direction_to_light: [0.0, 0.5, 0.866], ambient: 0.3, diffuse: 0.7 }
    }
}

/// Triangle edges drawn over the shaded surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wireframe {
    /// Line colour, RGB bytes.
    pub colour: [u8; 3],
    /// Width of a line between two triangles, pixels (each triangle draws half of it);
    /// edges are anti-aliased over one pixel.
    pub width_px: f32,
}

impl Default for Wireframe {
    /// Dark grey, 1 px.
    fn default() -> Self {
        Self { colour: [40, 40, 40], width_px: 1.0 }
    }
}

/// A disc drawn at a vertex's projection when the vertex is visible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Mesh vertex index.
    pub vertex: u32,
    /// Disc colour, RGB bytes.
    pub colour: [u8; 3],
    /// Disc radius, pixels. Edge pixels get the exact fraction of their area that the disc
    /// covers, so the coverage-weighted centroid is the projected vertex.
    pub radius_px: f32,
}

/// Everything one frame draws.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a> {
    /// Vertex positions, world space, cm.
    pub positions_cm: &'a [[f32; 3]],
    /// Triangles as vertex indices (either winding; both sides are drawn).
    pub triangles: &'a [[u32; 3]],
    /// Texture replacing the base colour, if any.
    pub texture: Option<SceneTexture<'a>>,
    /// Surface colour without a texture, RGB bytes.
    pub base_colour: [u8; 3],
    /// Lighting.
    pub lighting: Lighting,
    /// Wireframe overlay, if any.
    pub wireframe: Option<Wireframe>,
    /// Marker discs, drawn in order over the face.
    pub markers: &'a [Marker],
    /// A marker is drawn when its vertex is at most this far behind the nearest surface at
    /// its pixel, cm. The surface at a vertex's own pixel is up to half a pixel away from the
    /// vertex, so on slanted skin it lies a little in front of it; 0.5 cm covers slopes of
    /// about 80° at the default camera while still hiding vertices behind the nose.
    pub marker_depth_tolerance_cm: f32,
    /// Background colour, RGB bytes.
    pub background: [u8; 3],
}

/// A light skin tone, RGB bytes.
pub const DEFAULT_SKIN_COLOUR: [u8; 3] = [226, 184, 160];
/// A dark blue-grey, RGB bytes.
pub const DEFAULT_BACKGROUND: [u8; 3] = [32, 36, 44];

impl<'a> Scene<'a> {
    /// The mesh in the default skin colour and lighting, no texture, wireframe or markers.
    pub fn new(positions_cm: &'a [[f32; 3]], triangles: &'a [[u32; 3]]) -> Self {
        Self {
            positions_cm,
            triangles,
            texture: None,
            base_colour: DEFAULT_SKIN_COLOUR,
            lighting: Lighting::default(),
            wireframe: None,
            markers: &[],
            marker_depth_tolerance_cm: 0.5,
            background: DEFAULT_BACKGROUND,
        }
    }

    /// Checks indices, lengths and that every number is finite.
    pub fn validate(&self) -> Result<(), RenderError> {
        let vertex_count = self.positions_cm.len();
        if let Some(i) = self.positions_cm.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(RenderError::Scene(format!(
                "position of vertex {i} is not finite: {:?}",
                self.positions_cm[i]
            )));
        }
        if let Some((t, tri)) =
            self.triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&v| v as usize >= vertex_count))
        {
            return Err(RenderError::Scene(format!("triangle {t} {tri:?} refers past the {vertex_count} vertices")));
        }
        if let Some(texture) = &self.texture {
            let image = texture.image;
            if image.width == 0
                || image.height == 0
                || image.rgba.len() != image.width as usize * image.height as usize * 4
            {
                return Err(RenderError::Scene(format!(
                    "texture of {} × {} px needs {} RGBA bytes, got {}",
                    image.width,
                    image.height,
                    image.width as usize * image.height as usize * 4,
                    image.rgba.len()
                )));
            }
            if texture.texcoords_px.len() != vertex_count {
                return Err(RenderError::Scene(format!(
                    "{} texture coordinates for {vertex_count} vertices",
                    texture.texcoords_px.len()
                )));
            }
            if let Some(i) = texture.texcoords_px.iter().position(|t| !t.iter().all(|c| c.is_finite())) {
                return Err(RenderError::Scene(format!("texture coordinate of vertex {i} is not finite")));
            }
        }
        let lighting = &self.lighting;
        if !(lighting.direction_to_light.iter().all(|c| c.is_finite())
            && lighting.ambient.is_finite()
            && lighting.diffuse.is_finite())
        {
            return Err(RenderError::Scene(format!("lighting is not finite: {lighting:?}")));
        }
        if let Some(wireframe) = &self.wireframe
            && !(wireframe.width_px.is_finite() && wireframe.width_px >= 0.0)
        {
            return Err(RenderError::Scene(format!(
                "wireframe width {} px is not a finite non-negative number",
                wireframe.width_px
            )));
        }
        for (m, marker) in self.markers.iter().enumerate() {
            if marker.vertex as usize >= vertex_count {
                return Err(RenderError::Scene(format!(
                    "marker {m} is on vertex {}, past the {vertex_count} vertices",
                    marker.vertex
                )));
            }
            if !(marker.radius_px.is_finite() && marker.radius_px >= 0.0) {
                return Err(RenderError::Scene(format!("marker {m} has radius {} px", marker.radius_px)));
            }
        }
        if !(self.marker_depth_tolerance_cm.is_finite() && self.marker_depth_tolerance_cm >= 0.0) {
            return Err(RenderError::Scene(format!("marker depth tolerance {} cm", self.marker_depth_tolerance_cm)));
        }
        Ok(())
    }
}

/// Area-weighted vertex normals: the sum of the adjacent triangles' cross products
/// `(p1 − p0) × (p2 − p0)` (twice their area times their unit normal), normalised. A vertex
/// in no triangle, or whose triangles cancel, gets the zero vector. For the canonical face
/// mesh, whose triangles wind counter-clockwise seen from the front, the normals point out of
/// the face.
pub fn vertex_normals(positions_cm: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vec3::ZERO; positions_cm.len()];
    for tri in triangles {
        let [a, b, c] = tri.map(|v| Vec3::from(positions_cm[v as usize]));
        let weighted = (b - a).cross(c - a);
        for &v in tri {
            sums[v as usize] += weighted;
        }
    }
    sums.into_iter().map(|n| n.normalize_or_zero().to_array()).collect()
}

/// A rendered frame: RGBA bytes, rows from the top, no padding; alpha is always 255.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RenderedImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

impl RenderedImage {
    /// The RGBA bytes of pixel (x, y), x right and y down from the top-left pixel. Panics
    /// outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// A borrowed view, for example to paint this frame onto a mesh as a texture.
    pub fn as_view(&self) -> RgbaView<'_> {
        RgbaView { width: self.width, height: self.height, rgba: &self.rgba }
    }
}
