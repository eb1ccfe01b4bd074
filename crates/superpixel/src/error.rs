//! The error type of the crate.

/// Everything that can go wrong when segmenting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The image has no pixels.
    #[error("image is empty ({width}x{height})")]
    EmptyImage {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// A parameter is out of range (non-positive, NaN, …).
    #[error("invalid parameter {what} = {value}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        message: &'static str,
    },
    /// Two inputs that must have the same size do not.
    #[error("size mismatch: {what} has {got} pixels, the segmentation {expected}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Pixels expected.
        expected: usize,
        /// Pixels given.
        got: usize,
    },
    /// A label map with labels outside `0..count`.
    #[error("label {label} at pixel {pixel} is not below the segment count {count}")]
    BadLabel {
        /// The label.
        label: u32,
        /// Pixel index.
        pixel: usize,
        /// Segment count.
        count: u32,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks `value > 0` and finite.
pub(crate) fn positive(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { what, value, message: "must be positive and finite" })
    }
}
