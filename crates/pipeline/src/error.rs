//! The error type of the pipeline: every stage's error, wrapped.

/// Everything that can go wrong between an image and an estimate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Poses, cameras, meshes.
    #[error("geometry: {0}")]
    Geometry(#[from] geometry::Error),
    /// Superpixels.
    #[error("superpixels: {0}")]
    Superpixel(#[from] superpixel::Error),
    /// HOG and the shape model.
    #[error("shape model: {0}")]
    Hog(#[from] hog3d::Error),
    /// The volume model.
    #[error("volume model: {0}")]
    Volume(#[from] volume_bounds::Error),
    /// The unaries.
    #[error("appearance: {0}")]
    Appearance(#[from] appearance::Error),
    /// Energies.
    #[error("energy: {0}")]
    Crf(#[from] crf_core::Error),
    /// Branch and bound.
    #[error("pose search: {0}")]
    Search(#[from] bnb_pose::Error),
    /// Learning.
    #[error("learning: {0}")]
    Learn(#[from] ssvm_learn::Error),
    /// The car detector.
    #[error("detector: {0}")]
    Detector(#[from] detector::Error),
    /// A file of a trained model that does not parse or does not fit this
    /// build.
    #[error("{file}: {message}")]
    ModelFile {
        /// `model.json`, `wireframe.json`, `unary.json` or `detector.json`.
        file: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A parameter out of range, or inputs that disagree.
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
