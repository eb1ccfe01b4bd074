//! The error type of the crate.

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A malformed JSON document.
    #[error("json line {line}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A parameter out of range.
    #[error("invalid parameter {what}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
