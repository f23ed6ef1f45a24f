// Face renderer. CPU twin: crates/render/src/cpu/render_face.rs (same function names, same
// formulas, to be read side by side).
//
// Pass 1 (face_vertex, face_fragment): one instance per triangle, three vertices each. The
// colour is the base colour or a bilinear texture sample times Lambert + ambient shading of
// the perspective-interpolated normal, mixed with an anti-aliased wireframe. Depth is
// near_cm / z (1 at the near plane, 0 at infinity), tested with `greater`; the fragment also
// writes its bits to a second, R32Uint target, which pass 2 can read on every backend (GLSL
// cannot load from a depth texture, and GLES cannot render to R32Float).
// Pass 2 (marker_vertex, marker_fragment): one instance per marker, a quad around the
// vertex's projection; each pixel gets the exact area of the disc inside it as alpha. A marker
// whose vertex lies behind the face at its own pixel (reading pass 1's depth) is not drawn.
//
// Image coordinates: px, origin top-left, y down, pixel centres at (i + 0.5, j + 0.5), which
// is what @builtin(position).xy holds in a fragment shader.

// Matches `FrameUniforms` in crates/render/src/frame.rs.
struct Frame {
    rotation_row_x: vec4<f32>,
    rotation_row_y: vec4<f32>,
    rotation_row_z: vec4<f32>,
    translation_cm: vec4<f32>,
    eye_cm: vec4<f32>,
    direction_to_light: vec4<f32>,
    base_colour: vec4<f32>,
    wireframe_colour: vec4<f32>,
    focal_px: vec2<f32>,
    principal_px: vec2<f32>,
    viewport_px: vec2<f32>,
    near_cm: f32,
    marker_depth_tolerance_cm: f32,
    ambient: f32,
    diffuse: f32,
    wireframe_half_width_px: f32,
    textured: u32,
}

// Must match GUARD_BAND_PX in crates/render/src/frame.rs.
const GUARD_BAND_PX: f32 = 1048576.0;

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var face_texture: texture_2d<f32>;
@group(1) @binding(0) var face_depth_bits: texture_2d<u32>;

fn to_camera_cm(point_cm: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        dot(frame.rotation_row_x.xyz, point_cm),
        dot(frame.rotation_row_y.xyz, point_cm),
        dot(frame.rotation_row_z.xyz, point_cm),
    ) + frame.translation_cm.xyz;
}

fn project_to_image_px(camera_cm: vec3<f32>) -> vec2<f32> {
    return frame.focal_px * camera_cm.xy / camera_cm.z + frame.principal_px;
}

fn image_px_to_ndc(image_px: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(
        2.0 * image_px.x / frame.viewport_px.x - 1.0,
        1.0 - 2.0 * image_px.y / frame.viewport_px.y,
    );
}

// A position no pixel centre is inside of: all three corners of a dropped triangle go here.
const DROPPED: vec4<f32> = vec4<f32>(-2.0, -2.0, 0.0, 1.0);

// Matches `TriangleCorners` in crates/render/src/frame.rs.
struct TriangleCorners {
    @location(0) position0_cm: vec3<f32>,
    @location(1) position1_cm: vec3<f32>,
    @location(2) position2_cm: vec3<f32>,
    @location(3) normal0: vec3<f32>,
    @location(4) normal1: vec3<f32>,
    @location(5) normal2: vec3<f32>,
    @location(6) texcoord0_px: vec2<f32>,
    @location(7) texcoord1_px: vec2<f32>,
    @location(8) texcoord2_px: vec2<f32>,
}

struct FaceVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_cm: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) texcoord_px: vec2<f32>,
    // The triangle's corners in the image (px), the same at all three vertices.
    @location(3) @interpolate(flat) corner01_px: vec4<f32>,
    @location(4) @interpolate(flat) corner2_px: vec2<f32>,
}

@vertex
fn face_vertex(@builtin(vertex_index) corner: u32, triangle: TriangleCorners) -> FaceVarying {
    let camera0_cm = to_camera_cm(triangle.position0_cm);
    let camera1_cm = to_camera_cm(triangle.position1_cm);
    let camera2_cm = to_camera_cm(triangle.position2_cm);
    let image0_px = project_to_image_px(camera0_cm);
    let image1_px = project_to_image_px(camera1_cm);
    let image2_px = project_to_image_px(camera2_cm);

    var out: FaceVarying;
    out.corner01_px = vec4<f32>(image0_px, image1_px);
    out.corner2_px = image2_px;
    out.world_cm = triangle.position0_cm;
    out.normal = triangle.normal0;
    out.texcoord_px = triangle.texcoord0_px;
    var camera_cm = camera0_cm;
    var image_px = image0_px;
    if corner == 1u {
        out.world_cm = triangle.position1_cm;
        out.normal = triangle.normal1;
        out.texcoord_px = triangle.texcoord1_px;
        camera_cm = camera1_cm;
        image_px = image1_px;
    } else if corner == 2u {
        out.world_cm = triangle.position2_cm;
        out.normal = triangle.normal2;
        out.texcoord_px = triangle.texcoord2_px;
        camera_cm = camera2_cm;
        image_px = image2_px;
    }

    let nearest_cm = min(camera0_cm.z, min(camera1_cm.z, camera2_cm.z));
    let farthest_px = max(max(abs(image0_px), abs(image1_px)), abs(image2_px));
    if !(nearest_cm >= frame.near_cm) || !(max(farthest_px.x, farthest_px.y) <= GUARD_BAND_PX) {
        out.clip = DROPPED;
        return out;
    }
    // Depth near/z, written as clip z = near with w = z.
    out.clip = vec4<f32>(image_px_to_ndc(image_px) * camera_cm.z, frame.near_cm, camera_cm.z);
    return out;
}

fn texel(x: i32, y: i32) -> vec3<f32> {
    let last = vec2<i32>(textureDimensions(face_texture)) - vec2<i32>(1, 1);
    return textureLoad(face_texture, clamp(vec2<i32>(x, y), vec2<i32>(0, 0), last), 0).rgb;
}

// Bilinear interpolation between the four texel centres around `texcoord_px`.
fn bilinear_sample(texcoord_px: vec2<f32>) -> vec3<f32> {
    // Clamped to one texel beyond the edges, which samples the same, so that the integer
    // corner indices below cannot overflow.
    let size = vec2<f32>(textureDimensions(face_texture));
    let p = clamp(texcoord_px - vec2<f32>(0.5, 0.5), vec2<f32>(-1.0, -1.0), size);
    let base = floor(p);
    let f = p - base;
    let i = vec2<i32>(base);
    let top = mix(texel(i.x, i.y), texel(i.x + 1, i.y), f.x);
    let bottom = mix(texel(i.x, i.y + 1), texel(i.x + 1, i.y + 1), f.x);
    return mix(top, bottom, f.y);
}

// ambient + diffuse · max(n · l, 0), with n turned towards the camera.
fn shade(world_cm: vec3<f32>, normal: vec3<f32>) -> f32 {
    let normal_length = length(normal);
    if !(normal_length > 0.0) {
        return frame.ambient;
    }
    var n = normal / normal_length;
    if dot(n, frame.eye_cm.xyz - world_cm) < 0.0 {
        n = -n;
    }
    return frame.ambient + frame.diffuse * max(dot(n, frame.direction_to_light.xyz), 0.0);
}

fn distance_to_line_px(p: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> f32 {
    let ab = b - a;
    let ab_length = length(ab);
    if !(ab_length > 0.0) {
        return length(p - a);
    }
    return abs(ab.x * (p.y - a.y) - ab.y * (p.x - a.x)) / ab_length;
}

// Fraction of the pixel at `pixel_px` that the triangle's own half of its edges covers: full
// within (half width − 0.5) px of an edge, falling linearly to 0 at (half width + 0.5) px.
fn wireframe_coverage(pixel_px: vec2<f32>, corner0_px: vec2<f32>, corner1_px: vec2<f32>, corner2_px: vec2<f32>) -> f32 {
    if !(frame.wireframe_half_width_px > 0.0) {
        return 0.0;
    }
    let d = min(
        distance_to_line_px(pixel_px, corner0_px, corner1_px),
        min(distance_to_line_px(pixel_px, corner1_px, corner2_px), distance_to_line_px(pixel_px, corner2_px, corner0_px)),
    );
    return clamp(frame.wireframe_half_width_px + 0.5 - d, 0.0, 1.0);
}

struct FaceOutput {
    @location(0) colour: vec4<f32>,
    // The bits of near_cm / z, the value the depth test kept.
    @location(1) depth_bits: u32,
}

@fragment
fn face_fragment(in: FaceVarying) -> FaceOutput {
    var albedo = frame.base_colour.rgb;
    if frame.textured != 0u {
        albedo = bilinear_sample(in.texcoord_px);
    }
    let lit = clamp(albedo * shade(in.world_cm, in.normal), vec3<f32>(0.0), vec3<f32>(1.0));
    let coverage = wireframe_coverage(in.clip.xy, in.corner01_px.xy, in.corner01_px.zw, in.corner2_px);
    return FaceOutput(vec4<f32>(mix(lit, frame.wireframe_colour.rgb, coverage), 1.0), bitcast<u32>(in.clip.z));
}

// Matches `MarkerInstance` in crates/render/src/frame.rs.
struct MarkerInstance {
    @location(0) centre_cm_radius_px: vec4<f32>,
    @location(1) colour: vec4<f32>,
}

struct MarkerVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) centre_px: vec2<f32>,
    @location(1) @interpolate(flat) radius_px: f32,
    @location(2) @interpolate(flat) colour: vec3<f32>,
}

// Whether the vertex is in front of the near plane, projects into the image, and is at most
// the tolerance behind the face surface drawn at its pixel (or no surface is drawn there).
fn marker_visible(camera_cm: vec3<f32>, centre_px: vec2<f32>) -> bool {
    if !(camera_cm.z >= frame.near_cm) {
        return false;
    }
    let pixel = floor(centre_px);
    if !(all(pixel >= vec2<f32>(0.0)) && all(pixel < frame.viewport_px)) {
        return false;
    }
    let depth = bitcast<f32>(textureLoad(face_depth_bits, vec2<i32>(pixel), 0).r);
    return depth <= 0.0 || camera_cm.z <= frame.near_cm / depth + frame.marker_depth_tolerance_cm;
}

@vertex
fn marker_vertex(@builtin(vertex_index) corner: u32, marker: MarkerInstance) -> MarkerVarying {
    let camera_cm = to_camera_cm(marker.centre_cm_radius_px.xyz);
    let centre_px = project_to_image_px(camera_cm);
    var out: MarkerVarying;
    out.centre_px = centre_px;
    out.radius_px = marker.centre_cm_radius_px.w;
    out.colour = marker.colour.rgb;
    if !marker_visible(camera_cm, centre_px) {
        out.clip = DROPPED;
        return out;
    }
    // Two triangles (0, 1, 2) and (2, 1, 3) over the square of half side radius + 1 px, which
    // holds every pixel the disc touches.
    var quad_corners = array<u32, 6>(0u, 1u, 2u, 2u, 1u, 3u);
    let quad_corner = quad_corners[corner];
    let unit = vec2<f32>(f32(quad_corner & 1u), f32(quad_corner >> 1u));
    let image_px = centre_px + (2.0 * unit - 1.0) * (out.radius_px + 1.0);
    out.clip = vec4<f32>(image_px_to_ndc(image_px), 0.0, 1.0);
    return out;
}

// ∫ (sqrt(r² − x²) − h) dx: area between the chord y = h and the disc's upper edge, as a
// function of x.
fn disc_band_primitive(x: f32, h: f32, r: f32) -> f32 {
    return 0.5 * (x * sqrt(max(r * r - x * x, 0.0)) + r * r * asin(clamp(x / r, -1.0, 1.0))) - h * x;
}

// Area of the disc (centre 0, radius r) inside x0 ≤ x ≤ x1, y ≥ h, for h ≥ 0.
fn disc_area_above(x0: f32, x1: f32, h: f32, r: f32) -> f32 {
    if h >= r {
        return 0.0;
    }
    let s = sqrt(r * r - h * h);
    return disc_band_primitive(clamp(x1, -s, s), h, r) - disc_band_primitive(clamp(x0, -s, s), h, r);
}

// Area of the disc inside the box [x0, x1] × [y0, y1]: the parts above and below y = 0, the
// lower one mirrored up.
fn disc_box_area(x0: f32, x1: f32, y0: f32, y1: f32, r: f32) -> f32 {
    let upper = disc_area_above(x0, x1, max(y0, 0.0), r) - disc_area_above(x0, x1, max(y1, 0.0), r);
    let lower = disc_area_above(x0, x1, max(-y1, 0.0), r) - disc_area_above(x0, x1, max(-y0, 0.0), r);
    return upper + lower;
}

// Exact fraction of a pixel covered by a disc, given the pixel centre relative to the disc
// centre. Pixels wholly inside or outside skip the integral (and its rounding).
fn disc_pixel_coverage(offset_px: vec2<f32>, radius_px: f32) -> f32 {
    let r2 = radius_px * radius_px;
    let nearest = max(abs(offset_px) - vec2<f32>(0.5), vec2<f32>(0.0));
    if !(radius_px > 0.0) || dot(nearest, nearest) >= r2 {
        return 0.0;
    }
    let farthest = abs(offset_px) + vec2<f32>(0.5);
    if dot(farthest, farthest) <= r2 {
        return 1.0;
    }
    let area = disc_box_area(offset_px.x - 0.5, offset_px.x + 0.5, offset_px.y - 0.5, offset_px.y + 0.5, radius_px);
    return clamp(area, 0.0, 1.0);
}

@fragment
fn marker_fragment(in: MarkerVarying) -> @location(0) vec4<f32> {
    return vec4<f32>(in.colour, disc_pixel_coverage(in.clip.xy - in.centre_px, in.radius_px));
}
