//! Errors of the marker crate.

/// What can go wrong when building a frame view, a detector or a tracker.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MarkerError {
    /// The pixel buffer does not hold `width × height` RGB pixels.
    #[error("frame data has {len} bytes, a {width}×{height} RGB frame needs {expected}")]
    FrameSize {
        /// Frame width, px.
        width: usize,
        /// Frame height, px.
        height: usize,
        /// Bytes given.
        len: usize,
        /// Bytes needed (3 per pixel).
        expected: usize,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Field name of the parameter.
        name: &'static str,
        /// What the valid range is.
        reason: String,
    },
    /// Two expected markers share one id.
    #[error("marker id {0} is given more than once")]
    DuplicateId(u32),
}
