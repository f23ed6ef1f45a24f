//! Grey images and their pyramids.

use glam::Vec2;
use rayon::prelude::*;

/// A grey image: `width × height` luminance values (0–255), row by row, pixel centres at
/// integer coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage {
    width: usize,
    height: usize,
    pixels: Vec<f32>,
}

/// An image that cannot be made.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ImageError {
    /// Its buffer does not hold `width × height` pixels (× 3 for RGB).
    #[error("an image of {width}×{height} px needs {expected} values, got {got}")]
    WrongLength {
        /// Width (px).
        width: usize,
        /// Height (px).
        height: usize,
        /// Values needed.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A side is zero.
    #[error("an image needs a positive size, got {width}×{height} px")]
    Empty {
        /// Width (px).
        width: usize,
        /// Height (px).
        height: usize,
    },
}

impl GreyImage {
    /// The image of `pixels` (row by row).
    pub fn new(width: usize, height: usize, pixels: Vec<f32>) -> Result<Self, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::Empty { width, height });
        }
        if pixels.len() != width * height {
            return Err(ImageError::WrongLength { width, height, expected: width * height, got: pixels.len() });
        }
        Ok(Self { width, height, pixels })
    }

    /// The luminance (Rec. 601 weights) of an RGB buffer (`width × height × 3` bytes).
    pub fn from_rgb(width: usize, height: usize, rgb: &[u8]) -> Result<Self, ImageError> {
        if rgb.len() != 3 * width * height {
            return Err(ImageError::WrongLength { width, height, expected: 3 * width * height, got: rgb.len() });
        }
        let pixels =
            rgb.chunks_exact(3).map(|p| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]));
        Self::new(width, height, pixels.collect())
    }

    /// Width (px).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (px).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixel at column `x`, row `y`, clamped to the image.
    pub fn at(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.pixels[y * self.width + x]
    }

    /// The bilinear interpolation at `p` (px), clamped to the image.
    pub fn sample(&self, p: Vec2) -> f32 {
        let (x0, y0) = (p.x.floor(), p.y.floor());
        let (fx, fy) = (p.x - x0, p.y - y0);
        let (x, y) = (x0 as isize, y0 as isize);
        let top = self.at(x, y) * (1.0 - fx) + self.at(x + 1, y) * fx;
        let bottom = self.at(x, y + 1) * (1.0 - fx) + self.at(x + 1, y + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The pixels, row by row.
    pub fn pixels(&self) -> &[f32] {
        &self.pixels
    }

    /// Central differences across and down (grey levels per px; at the edges, half the
    /// one-sided difference, as the clamped image gives).
    pub fn gradients(&self) -> (GreyImage, GreyImage) {
        let (w, h) = (self.width, self.height);
        let p = &self.pixels;
        let (mut gx, mut gy) = (vec![0.0f32; w * h], vec![0.0f32; w * h]);
        gx.par_chunks_mut(w).zip(gy.par_chunks_mut(w)).enumerate().for_each(|(y, (gx, gy))| {
            let row = &p[y * w..(y + 1) * w];
            let (up, down) = (&p[y.saturating_sub(1) * w..][..w], &p[(y + 1).min(h - 1) * w..][..w]);
            for (g, (&d, &u)) in gy.iter_mut().zip(down.iter().zip(up)) {
                *g = 0.5 * (d - u);
            }
            if w > 1 {
                for (g, pair) in gx[1..w - 1].iter_mut().zip(row.windows(3)) {
                    *g = 0.5 * (pair[2] - pair[0]);
                }
                gx[0] = 0.5 * (row[1] - row[0]);
                gx[w - 1] = 0.5 * (row[w - 1] - row[w - 2]);
            }
        });
        let image = |pixels| GreyImage { width: w, height: h, pixels };
        (image(gx), image(gy))
    }

    /// Whether `p` lies inside the image, `margin` px from its edges.
    pub fn contains(&self, p: Vec2, margin: f32) -> bool {
        p.x >= margin
            && p.y >= margin
            && p.x <= self.width as f32 - 1.0 - margin
            && p.y <= self.height as f32 - 1.0 - margin
    }

    /// Half the size: blurred by the binomial [1 4 6 4 1] / 16 in each direction, then every
    /// other pixel (sides rounded up; the image clamped at its edges).
    pub fn half(&self) -> Self {
        const TAPS: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
        let (width, height) = (self.width, self.height);
        let (w, h) = (width.div_ceil(2), height.div_ceil(2));
        let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
        // Across, at the kept columns; then down, at the kept rows.
        let columns: Vec<[usize; 5]> =
            (0..w).map(|x| std::array::from_fn(|k| clamp(2 * x as isize + k as isize - 2, width))).collect();
        let mut across = vec![0.0f32; w * height];
        across.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let row = &self.pixels[y * width..(y + 1) * width];
            for (x, (value, taps)) in out.iter_mut().zip(&columns).enumerate() {
                *value = if 2 * x >= 2 && 2 * x + 2 < width {
                    let r = &row[2 * x - 2..2 * x + 3];
                    TAPS[0] * r[0] + TAPS[1] * r[1] + TAPS[2] * r[2] + TAPS[3] * r[3] + TAPS[4] * r[4]
                } else {
                    (0..5).map(|k| TAPS[k] * row[taps[k]]).sum()
                };
            }
        });
        let mut pixels = vec![0.0f32; w * h];
        pixels.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let rows: [&[f32]; 5] =
                std::array::from_fn(|k| &across[clamp(2 * y as isize + k as isize - 2, height) * w..][..w]);
            for (x, value) in out.iter_mut().enumerate() {
                *value = TAPS[0] * rows[0][x]
                    + TAPS[1] * rows[1][x]
                    + TAPS[2] * rows[2][x]
                    + TAPS[3] * rows[3][x]
                    + TAPS[4] * rows[4][x];
            }
        });
        Self { width: w, height: h, pixels }
    }
}

/// An image and its halvings, finest first, each with its gradients.
#[derive(Clone, Debug)]
pub struct Pyramid {
    levels: Vec<GreyImage>,
    gradients: Vec<(GreyImage, GreyImage)>,
}

impl Pyramid {
    /// `image` and up to `levels − 1` halvings of it (fewer when a side would drop under
    /// 16 px).
    pub fn new(image: GreyImage, levels: usize) -> Self {
        let mut all = vec![image];
        while all.len() < levels.max(1) {
            let last = &all[all.len() - 1];
            if last.width() < 32 || last.height() < 32 {
                break;
            }
            all.push(last.half());
        }
        let gradients = all.iter().map(GreyImage::gradients).collect();
        Self { levels: all, gradients }
    }

    /// Level `k`'s gradients across and down.
    pub fn gradients(&self, k: usize) -> (&GreyImage, &GreyImage) {
        (&self.gradients[k].0, &self.gradients[k].1)
    }

    /// Level `k` (0 is the image itself).
    pub fn level(&self, k: usize) -> &GreyImage {
        &self.levels[k]
    }

    /// How many levels it has.
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Never: a pyramid has its image at least.
    pub fn is_empty(&self) -> bool {
        false
    }
}
