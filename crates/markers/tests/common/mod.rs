//! Synthetic frames for the tests and the timing example: anti-aliased shapes of a colour on a
//! skin-coloured background, blur, illumination and sensor noise, all from a seeded PRNG so
//! that every run paints the same pixels.
//!
//! Shapes are anti-aliased by supersampling each pixel on a 16 × 16 grid, so a pixel's value
//! is the area-weighted mix of shape and background to within 1/256 of coverage. The centre of
//! a painted disc is therefore its true centre to within about 0.002 px.

// Each test binary uses a different part of the painter.
#![allow(dead_code)]

use markers::RgbView;

/// Linear RGB in [0, 1] of the skin background.
pub const SKIN: [f32; 3] = [0.87, 0.68, 0.58];
/// Linear RGB in [0, 1] of a green marker (hue about 130°, saturation 0.71).
pub const GREEN: [f32; 3] = [0.20, 0.70, 0.30];
/// Linear RGB in [0, 1] of a red marker.
pub const RED: [f32; 3] = [0.85, 0.15, 0.15];

/// Random draws for test scenes, from the workspace's seeded generator.
#[derive(Debug, Clone)]
pub struct Rng {
    bits: mlp::SplitMix64,
    /// The second normal of the last Box–Muller pair.
    spare_normal: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self { bits: mlp::SplitMix64::new(seed), spare_normal: None }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.bits.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.bits.unit_f64()
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Zero mean, unit variance, nearly normal: the sum of four uniforms (Irwin–Hall), scaled.
    /// It lacks only the tails beyond ±3.5 σ and costs one draw, which matters for noise on
    /// every channel of every pixel of every frame.
    pub fn quick_normal(&mut self) -> f64 {
        let bits = self.next_u64();
        let sum: u64 = (0..4).map(|k| (bits >> (16 * k)) & 0xffff).sum();
        // Each 16-bit part is uniform with mean 32767.5 and variance (65536² − 1) / 12.
        let centred = sum as f64 - 4.0 * 32767.5;
        centred / (4.0 * (65536.0f64 * 65536.0 - 1.0) / 12.0).sqrt()
    }

    /// Standard normal (Box–Muller, both values of each pair used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        let radius = (-2.0 * (1.0 - self.uniform()).ln()).sqrt();
        let (sin, cos) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        self.spare_normal = Some(radius * sin);
        radius * cos
    }
}

/// A floating-point RGB image being painted.
#[derive(Debug, Clone)]
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    rgb: Vec<[f32; 3]>,
}

impl Canvas {
    /// A canvas of one colour.
    pub fn filled(width: usize, height: usize, colour: [f32; 3]) -> Self {
        Self { width, height, rgb: vec![colour; width * height] }
    }

    /// A skin-coloured 640 × 480 canvas.
    pub fn skin_vga() -> Self {
        Self::filled(640, 480, SKIN)
    }

    /// Paints the set `inside(x, y)` (continuous pixel coordinates) within the box
    /// `[x0, x1] × [y0, y1]`, blending each pixel by its covered fraction.
    pub fn paint(&mut self, bbox: [f64; 4], colour: [f32; 3], inside: impl Fn(f64, f64) -> bool) {
        self.paint_coverage(bbox, colour, |i, j| supersampled_coverage(i, j, &inside));
    }

    /// Blends `colour` into each pixel (i, j) of the box by `coverage(i, j)` in [0, 1].
    fn paint_coverage(&mut self, [x0, y0, x1, y1]: [f64; 4], colour: [f32; 3], coverage: impl Fn(usize, usize) -> f32) {
        let clamp_x = |v: f64| (v.floor().max(0.0) as usize).min(self.width - 1);
        let clamp_y = |v: f64| (v.floor().max(0.0) as usize).min(self.height - 1);
        for j in clamp_y(y0)..=clamp_y(y1) {
            for i in clamp_x(x0)..=clamp_x(x1) {
                let a = coverage(i, j);
                if a > 0.0 {
                    let px = &mut self.rgb[j * self.width + i];
                    for c in 0..3 {
                        px[c] = a * colour[c] + (1.0 - a) * px[c];
                    }
                }
            }
        }
    }

    /// An anti-aliased disc.
    pub fn disc(&mut self, [cx, cy]: [f64; 2], radius_px: f64, colour: [f32; 3]) {
        let r2 = radius_px * radius_px;
        let bbox = [cx - radius_px, cy - radius_px, cx + radius_px, cy + radius_px];
        let inside = |x: f64, y: f64| (x - cx).powi(2) + (y - cy).powi(2) <= r2;
        self.paint_coverage(bbox, colour, |i, j| {
            // Pixels whose every point is inside or outside need no supersampling
            // (a pixel reaches at most √2 / 2 from its centre).
            let d = (i as f64 + 0.5 - cx).hypot(j as f64 + 0.5 - cy);
            if d <= radius_px - 0.71 {
                1.0
            } else if d >= radius_px + 0.71 {
                0.0
            } else {
                supersampled_coverage(i, j, &inside)
            }
        });
    }

    /// An anti-aliased ellipse with semi-axes `a`, `b`, the `a` axis at `angle_rad` from x.
    pub fn ellipse(&mut self, [cx, cy]: [f64; 2], [a, b]: [f64; 2], angle_rad: f64, colour: [f32; 3]) {
        let (s, c) = angle_rad.sin_cos();
        let r = a.max(b);
        self.paint([cx - r, cy - r, cx + r, cy + r], colour, |x, y| {
            let (dx, dy) = (x - cx, y - cy);
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            (u / a).powi(2) + (v / b).powi(2) <= 1.0
        });
    }

    /// An anti-aliased annulus.
    pub fn ring(&mut self, [cx, cy]: [f64; 2], inner_px: f64, outer_px: f64, colour: [f32; 3]) {
        let r = outer_px;
        self.paint([cx - r, cy - r, cx + r, cy + r], colour, |x, y| {
            let d2 = (x - cx).powi(2) + (y - cy).powi(2);
            d2 <= outer_px * outer_px && d2 >= inner_px * inner_px
        });
    }

    /// Separable Gaussian blur of standard deviation `sigma_px`, edges clamped.
    pub fn gaussian_blur(&mut self, sigma_px: f64) {
        let reach = (3.0 * sigma_px).ceil() as isize;
        let mut kernel: Vec<f32> =
            (-reach..=reach).map(|k| (-(k as f64).powi(2) / (2.0 * sigma_px * sigma_px)).exp() as f32).collect();
        let total: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|k| *k /= total);
        self.convolve_separable(&kernel);
    }

    /// Separable box blur over `2 · radius + 1` pixels, edges clamped.
    pub fn box_blur(&mut self, radius: usize) {
        let n = 2 * radius + 1;
        self.convolve_separable(&vec![1.0 / n as f32; n]);
    }

    fn convolve_separable(&mut self, kernel: &[f32]) {
        let reach = (kernel.len() / 2) as isize;
        let (w, h) = (self.width as isize, self.height as isize);
        let mut tmp = self.rgb.clone();
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (k, &kv) in kernel.iter().enumerate() {
                    let xx = (x + k as isize - reach).clamp(0, w - 1);
                    let px = self.rgb[(y * w + xx) as usize];
                    for c in 0..3 {
                        acc[c] += kv * px[c];
                    }
                }
                tmp[(y * w + x) as usize] = acc;
            }
        }
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (k, &kv) in kernel.iter().enumerate() {
                    let yy = (y + k as isize - reach).clamp(0, h - 1);
                    let px = tmp[(yy * w + x) as usize];
                    for c in 0..3 {
                        acc[c] += kv * px[c];
                    }
                }
                self.rgb[(y * w + x) as usize] = acc;
            }
        }
    }

    /// Multiplies every pixel by the illumination `gain(x, y)` at its centre.
    pub fn illuminate(&mut self, gain: impl Fn(f64, f64) -> f32) {
        for y in 0..self.height {
            for x in 0..self.width {
                let g = gain(x as f64 + 0.5, y as f64 + 0.5);
                self.rgb[y * self.width + x].iter_mut().for_each(|c| *c *= g);
            }
        }
    }

    /// Adds independent, nearly Gaussian noise of standard deviation `sigma` (in [0, 1] units)
    /// to every channel of every pixel.
    pub fn add_noise(&mut self, sigma: f64, rng: &mut Rng) {
        for px in &mut self.rgb {
            for c in px.iter_mut() {
                *c += (sigma * rng.quick_normal()) as f32;
            }
        }
    }

    /// The 8-bit RGB bytes, rounded and clamped.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.rgb.iter().flat_map(|px| px.map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8)).collect()
    }
}

/// Fraction of pixel (i, j) inside the set, on a 16 × 16 grid of sample points.
fn supersampled_coverage(i: usize, j: usize, inside: &impl Fn(f64, f64) -> bool) -> f32 {
    const SUB: usize = 16;
    let mut hits = 0;
    for sy in 0..SUB {
        for sx in 0..SUB {
            let x = i as f64 + (sx as f64 + 0.5) / SUB as f64;
            let y = j as f64 + (sy as f64 + 0.5) / SUB as f64;
            hits += usize::from(inside(x, y));
        }
    }
    hits as f32 / (SUB * SUB) as f32
}

/// An owned 8-bit frame, viewable as [`RgbView`].
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub data: Vec<u8>,
}

impl Frame {
    pub fn view(&self) -> RgbView<'_> {
        RgbView::new(self.width, self.height, &self.data).expect("frame size")
    }
}

impl From<&Canvas> for Frame {
    fn from(canvas: &Canvas) -> Self {
        Self { width: canvas.width, height: canvas.height, data: canvas.to_rgb8() }
    }
}

/// `count` points uniformly at random in the frame, at least `margin_px` from its border and
/// `min_separation_px` from each other (rejection sampling).
pub fn scattered_points(
    rng: &mut Rng,
    count: usize,
    [width, height]: [f64; 2],
    margin_px: f64,
    min_separation_px: f64,
) -> Vec<[f64; 2]> {
    let mut points: Vec<[f64; 2]> = Vec::with_capacity(count);
    let mut tries = 0;
    while points.len() < count {
        tries += 1;
        assert!(tries < 100_000, "cannot place {count} points that far apart");
        let p = [rng.range(margin_px, width - margin_px), rng.range(margin_px, height - margin_px)];
        let clear = points.iter().all(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= min_separation_px.powi(2));
        if clear {
            points.push(p);
        }
    }
    points
}
