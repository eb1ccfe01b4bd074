//! The error type of the crate.

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An image or mask with no pixels.
    #[error("image size must be positive, got {width}x{height}")]
    EmptyImage {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// Two masks (or a mask and a camera) of different sizes.
    #[error("size mismatch: {what} is {got_w}x{got_h}, expected {want_w}x{want_h}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Its width.
        got_w: u32,
        /// Its height.
        got_h: u32,
        /// Expected width.
        want_w: u32,
        /// Expected height.
        want_h: u32,
    },
    /// A pixel buffer of the wrong length.
    #[error("{what} has {got} entries, expected {expected}")]
    BadLength {
        /// Which buffer.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Entries expected.
        expected: usize,
    },
    /// A NaN or infinite coordinate or parameter.
    #[error("{what} is not finite ({value})")]
    NotFinite {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A parameter out of range.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// The model has no points.
    #[error("the volume model has no points")]
    EmptyModel,
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
