//! The error type of the crate.

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Inputs that disagree in size (image, superpixels, mask).
    #[error("size mismatch: {what} has {got}, expected {expected}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// What it has.
        got: usize,
        /// What it should have.
        expected: usize,
    },
    /// A parameter out of range or training data that cannot train.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter or input.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// A model file that does not parse, or holds inconsistent data.
    #[error("model file: {message}")]
    BadModel {
        /// What is wrong.
        message: String,
    },
    /// A model file of another format version.
    #[error("model file version {found}, this build reads version {expected}")]
    Version {
        /// The file's version.
        found: u32,
        /// The version this code reads.
        expected: u32,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
