//! The error type of the detector.

/// Everything that can go wrong in training or detection.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// HOG features of an image or a crop.
    #[error("hog: {0}")]
    Hog(#[from] hog3d::Error),
    /// A parameter out of range, training data without boxes, or a
    /// detector file that does not fit this build.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter or input.
        what: &'static str,
        /// Why.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn invalid(what: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidParameter { what, message: message.into() }
}
