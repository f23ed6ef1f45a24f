//! What a GPU does in fixed-function hardware, for the CPU twin: triangle setup with
//! fixed-point edge functions and the top-left fill rule, the depth test, perspective-correct
//! interpolation, conversion to 8 bits and alpha blending.
//!
//! Corners snap to 1/256 px, the sub-pixel precision of lavapipe and of most GPUs (Vulkan
//! requires at least 1/16). Edge functions are then exact 64-bit integers, evaluated
//! incrementally along rows, so a pixel centre on an edge shared by two triangles belongs to
//! exactly one of them.

use glam::Vec2;

/// Sub-pixel steps per pixel.
const SUBPIXEL: i64 = 256;

/// A point in 1/256 px.
type Fixed = [i64; 2];

fn snap(p: Vec2) -> Fixed {
    [(p.x * SUBPIXEL as f32).round() as i64, (p.y * SUBPIXEL as f32).round() as i64]
}

/// Twice the signed area of (a, b, p) in 1/256² px²; positive when p is to the right of a → b
/// in an image whose y axis points down (that is, a, b, p run clockwise on screen).
fn edge_function(a: Fixed, b: Fixed, p: Fixed) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// The centre of pixel (i, j) in 1/256 px.
fn pixel_centre(i: i64, j: i64) -> Fixed {
    [i * SUBPIXEL + SUBPIXEL / 2, j * SUBPIXEL + SUBPIXEL / 2]
}

/// One triangle ready to rasterise.
#[derive(Clone, Copy, Debug)]
pub(crate) struct EdgeSetup {
    /// Snapped corners, ordered so that `area` is positive.
    corners: [Fixed; 3],
    /// 1 / (twice the triangle's area in 1/256² px²).
    inverse_area: f32,
    /// 0 for an edge that owns the pixel centres on it (a top or left edge), −1 otherwise.
    bias: [i64; 3],
    /// Setup corner k is the caller's corner `order[k]`.
    pub order: [usize; 3],
    /// Pixel bounding box, inclusive, clipped to the image.
    pub first_px: [i64; 2],
    pub last_px: [i64; 2],
}

impl EdgeSetup {
    /// `None` for a triangle with no area or no pixel centre inside the image's bounds.
    pub fn new(image_px: &[Vec2; 3], width: usize, height: usize) -> Option<Self> {
        let snapped = image_px.map(snap);
        let area = edge_function(snapped[0], snapped[1], snapped[2]);
        let order = match area {
            0 => return None,
            a if a > 0 => [0, 1, 2],
            _ => [0, 2, 1],
        };
        let corners = order.map(|k| snapped[k]);
        // Edge k runs from corner k + 1 to corner k + 2, opposite corner k. With positive area
        // the interior is to the right (y down): a top edge runs exactly horizontally to the
        // right, a left edge runs upwards.
        let bias = [0, 1, 2].map(|k| {
            let (a, b) = (corners[(k + 1) % 3], corners[(k + 2) % 3]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let top_or_left = (dy == 0 && dx > 0) || dy < 0;
            if top_or_left { 0 } else { -1 }
        });
        let min = |axis: usize| corners.iter().map(|c| c[axis]).min().unwrap_or(0);
        let max = |axis: usize| corners.iter().map(|c| c[axis]).max().unwrap_or(0);
        // First pixel whose centre i·256 + 128 is ≥ the minimum, last whose centre is ≤ the
        // maximum.
        let first_px = [0, 1].map(|axis| (min(axis) - SUBPIXEL / 2 + SUBPIXEL - 1).div_euclid(SUBPIXEL).max(0));
        let last_px = [
            (max(0) - SUBPIXEL / 2).div_euclid(SUBPIXEL).min(width as i64 - 1),
            (max(1) - SUBPIXEL / 2).div_euclid(SUBPIXEL).min(height as i64 - 1),
        ];
        if first_px[0] > last_px[0] || first_px[1] > last_px[1] {
            return None;
        }
        Some(Self { corners, inverse_area: 1.0 / area.abs() as f32, bias, order, first_px, last_px })
    }

    /// The three edge functions at pixel (i, j), without bias: e\[k\] is opposite corner k.
    pub fn edges_at(&self, i: i64, j: i64) -> [i64; 3] {
        let p = pixel_centre(i, j);
        let c = &self.corners;
        [edge_function(c[1], c[2], p), edge_function(c[2], c[0], p), edge_function(c[0], c[1], p)]
    }

    /// Screen-space barycentric weights of the setup corners from edge values.
    pub fn barycentric(&self, edges: [i64; 3]) -> [f32; 3] {
        edges.map(|e| e as f32 * self.inverse_area)
    }

    /// Calls `inside(i, j, edges)` for every pixel whose centre the triangle covers, row by
    /// row, for rows `rows.start..rows.end` only.
    pub fn for_each_pixel(&self, rows: std::ops::Range<i64>, mut inside: impl FnMut(i64, i64, [i64; 3])) {
        let first_row = self.first_px[1].max(rows.start);
        let last_row = self.last_px[1].min(rows.end - 1);
        if first_row > last_row {
            return;
        }
        let c = &self.corners;
        // Per pixel step right: −dy · 256; per row down: dx · 256, for each edge.
        let step_x = [0, 1, 2].map(|k| -(c[(k + 2) % 3][1] - c[(k + 1) % 3][1]) * SUBPIXEL);
        let step_y = [0, 1, 2].map(|k| (c[(k + 2) % 3][0] - c[(k + 1) % 3][0]) * SUBPIXEL);
        let add = |a: [i64; 3], b: [i64; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        let mut row_start = add(self.edges_at(self.first_px[0], first_row), self.bias);
        for j in first_row..=last_row {
            let mut e = row_start;
            for i in self.first_px[0]..=self.last_px[0] {
                if (e[0] | e[1] | e[2]) >= 0 {
                    inside(i, j, [e[0] - self.bias[0], e[1] - self.bias[1], e[2] - self.bias[2]]);
                }
                e = add(e, step_x);
            }
            row_start = add(row_start, step_y);
        }
    }
}

/// Perspective-correct weights from screen-space barycentrics and the corners' 1/z: the
/// weights a GPU applies to `@location` varyings.
pub(crate) fn perspective_weights(barycentric: [f32; 3], inverse_depth_per_cm: [f32; 3]) -> [f32; 3] {
    let w = [0, 1, 2].map(|k| barycentric[k] * inverse_depth_per_cm[k]);
    let sum = w[0] + w[1] + w[2];
    w.map(|v| v / sum)
}

/// A colour channel in [0, 1] as an 8-bit unorm value, rounded to nearest, as a render target
/// stores it.
pub(crate) fn to_unorm8(value: f32) -> u8 {
    // + 0.5 and truncation rounds half up like `round` for non-negative values, without the
    // libm call `round` costs on baseline x86-64.
    (value.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// `src · α + dst · (1 − α)` on a stored 8-bit colour (alpha stays 255), the blend state of
/// the marker pipeline.
pub(crate) fn blend_over(dst: &mut [u8], src: [f32; 3], alpha: f32) {
    for c in 0..3 {
        let d = dst[c] as f32 / 255.0;
        dst[c] = to_unorm8(src[c] * alpha + d * (1.0 - alpha));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covered(corners: [Vec2; 3], width: usize, height: usize, counts: &mut [u32]) {
        if let Some(setup) = EdgeSetup::new(&corners, width, height) {
            setup.for_each_pixel(0..height as i64, |i, j, _| counts[j as usize * width + i as usize] += 1);
        }
    }

    #[test]
    fn triangles_sharing_edges_cover_every_pixel_centre_exactly_once() {
        // A 6 × 6 px square cut into triangles whose edges pass exactly through pixel centres
        // (horizontal, vertical and diagonal), plus a fan with corners at pixel centres.
        let (w, h) = (8, 8);
        let p = |x: f32, y: f32| Vec2::new(x, y);
        let meshes: [Vec<[Vec2; 3]>; 2] = [
            vec![[p(1.5, 1.5), p(7.5, 1.5), p(1.5, 7.5)], [p(7.5, 1.5), p(7.5, 7.5), p(1.5, 7.5)]],
            vec![
                [p(4.5, 4.5), p(1.5, 1.5), p(7.5, 1.5)],
                [p(4.5, 4.5), p(7.5, 1.5), p(7.5, 7.5)],
                [p(4.5, 4.5), p(7.5, 7.5), p(1.5, 7.5)],
                [p(4.5, 4.5), p(1.5, 7.5), p(1.5, 1.5)],
            ],
        ];
        for (m, mesh) in meshes.iter().enumerate() {
            for flip in [false, true] {
                let mut counts = vec![0u32; w * h];
                for tri in mesh {
                    let tri = if flip { [tri[0], tri[2], tri[1]] } else { *tri };
                    covered(tri, w, h, &mut counts);
                }
                // The square [1.5, 7.5]² holds the centres of pixels 1..=7 on each axis; the
                // top-left rule keeps its top and left edges (rows and columns 1) and drops
                // the bottom and right ones (7).
                for j in 0..h {
                    for i in 0..w {
                        let expected = u32::from((1..7).contains(&i) && (1..7).contains(&j));
                        assert_eq!(counts[j * w + i], expected, "mesh {m} flipped {flip}: pixel ({i}, {j})");
                    }
                }
            }
        }
    }

    #[test]
    fn barycentric_weights_reproduce_the_pixel_centre_in_either_winding() {
        let clockwise = [Vec2::new(0.3, 0.2), Vec2::new(9.7, 2.1), Vec2::new(3.3, 8.8)];
        let counter_clockwise = [clockwise[0], clockwise[2], clockwise[1]];
        for corners in [clockwise, counter_clockwise] {
            let setup = EdgeSetup::new(&corners, 10, 10).expect("triangle has area");
            let mut count = 0;
            setup.for_each_pixel(0..10, |i, j, edges| {
                let b = setup.barycentric(edges);
                assert!(b.iter().all(|&w| w >= 0.0) && (b.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{b:?}");
                let ordered = setup.order.map(|k| corners[k]);
                let p = ordered[0] * b[0] + ordered[1] * b[1] + ordered[2] * b[2];
                assert!((p - Vec2::new(i as f32 + 0.5, j as f32 + 0.5)).length() < 2e-3, "pixel ({i}, {j}) → {p}");
                count += 1;
            });
            // Area 42.08 px²: about that many centres.
            assert!((36..=48).contains(&count), "{count} pixels");
        }
    }
}
