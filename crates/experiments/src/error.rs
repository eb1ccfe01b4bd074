//! The error type of the experiments.

/// Everything that can go wrong in an experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A stage of the pipeline failed.
    #[error(transparent)]
    Pipeline(#[from] pipeline::Error),
    /// The experiment failed on one image or view.
    #[error("{id}: {source}")]
    Sample {
        /// The image id (or view index).
        id: String,
        /// What failed.
        source: Box<Error>,
    },
    /// Detections the KITTI measures cannot score.
    #[error("KITTI detections: {0}")]
    KittiEval(#[from] datasets::kitti_eval::EvalError),
    /// Inputs that do not fit the experiment.
    #[error("invalid {what}: {message}")]
    InvalidInput {
        /// Which input.
        what: &'static str,
        /// Why.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Wraps an error with the id of the sample it happened on.
pub(crate) fn on<T>(id: &str, r: Result<T, impl Into<Error>>) -> Result<T> {
    r.map_err(|e| Error::Sample { id: id.to_owned(), source: Box::new(e.into()) })
}
