//! The error type of the crate.

/// Everything that can go wrong in training.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No training examples.
    #[error("no training examples")]
    EmptyData,
    /// The regularisation weight is not positive and finite.
    #[error("lambda must be positive and finite, got {lambda}")]
    BadLambda {
        /// The value given.
        lambda: f64,
    },
    /// A parameter is out of range.
    #[error("invalid parameter {what}: {message}")]
    InvalidParams {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// A joint feature or a loss is NaN or infinite.
    #[error("{what} of example {example} is not finite ({value})")]
    NotFinite {
        /// `joint feature` or `loss` (or a feature name).
        what: String,
        /// Index of the example.
        example: usize,
        /// The value.
        value: f64,
    },
    /// A joint feature has the wrong length.
    #[error(
        "joint feature of example {example} has length {got}, the model's dimension is {expected}"
    )]
    DimensionMismatch {
        /// Index of the example.
        example: usize,
        /// The model's dimension.
        expected: usize,
        /// What was produced.
        got: usize,
    },
    /// A malformed line of a training-data file.
    #[error("line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A checkpoint does not fit the data or the model.
    #[error("checkpoint does not match: {message}")]
    BadCheckpoint {
        /// What differs.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
