//! Borrowed RGB frames.

use crate::MarkerError;

/// A borrowed 8-bit RGB frame: 3 bytes per pixel (red, green, blue), rows stored top to bottom
/// without padding, origin at the top-left corner.
#[derive(Debug, Clone, Copy)]
pub struct RgbView<'a> {
    width: usize,
    height: usize,
    data: &'a [u8],
}

impl<'a> RgbView<'a> {
    /// Wraps `data`, which must hold exactly `width × height × 3` bytes.
    pub fn new(width: usize, height: usize, data: &'a [u8]) -> Result<Self, MarkerError> {
        let expected = width.checked_mul(height).and_then(|n| n.checked_mul(3)).ok_or(MarkerError::FrameSize {
            width,
            height,
            len: data.len(),
            expected: usize::MAX,
        })?;
        if data.len() != expected {
            return Err(MarkerError::FrameSize { width, height, len: data.len(), expected });
        }
        Ok(Self { width, height, data })
    }

    /// Frame width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height, px.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixel bytes, `[r, g, b]` per pixel, row-major.
    pub fn data(&self) -> &'a [u8] {
        self.data
    }

    /// The `[r, g, b]` bytes of the pixel with linear index `y × width + x`.
    #[inline]
    pub(crate) fn pixel(&self, index: usize) -> [u8; 3] {
        let i = 3 * index;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}
