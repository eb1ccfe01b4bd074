//! The error type of the crate: every variant names the file.

use std::path::{Path, PathBuf};

/// Everything that can go wrong reading or writing a dataset.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file or folder could not be read, listed or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A folder or file the layout needs is not there.
    #[error("{}: missing {what}", path.display())]
    Missing {
        /// Where it was looked for.
        path: PathBuf,
        /// What it should have been.
        what: &'static str,
    },
    /// A MAT file that does not decode.
    #[error("{}: {error}", path.display())]
    Mat {
        /// The file.
        path: PathBuf,
        /// Where and what.
        error: crate::mat::MatError,
    },
    /// A file that decodes but does not hold what the layout says (a field
    /// missing or of the wrong type, a malformed line, a bad XML tag).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line or field.
        message: String,
    },
    /// An image that does not decode or encode.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
    /// Two things that must agree in size do not.
    #[error("{}: {what} is {got_w}x{got_h}, the image is {want_w}x{want_h}", path.display())]
    SizeMismatch {
        /// The file.
        path: PathBuf,
        /// Which input.
        what: &'static str,
        /// Its width.
        got_w: usize,
        /// Its height.
        got_h: usize,
        /// The image width.
        want_w: usize,
        /// The image height.
        want_h: usize,
    },
    /// A parameter or value out of range.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

pub(crate) fn format(path: &Path, message: impl Into<String>) -> Error {
    Error::Format { path: path.to_path_buf(), message: message.into() }
}

/// Reads a whole file, naming it on failure (a missing file is
/// [`Error::Missing`]).
pub(crate) fn read(path: &Path, what: &'static str) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            Error::Missing { path: path.to_path_buf(), what }
        } else {
            Error::Io { path: path.to_path_buf(), source }
        }
    })
}

/// Writes a file through a temporary name and a rename, so that a failure
/// never leaves a half-written file under the final name.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let tmp = path.with_extension(format!(
        "{}.part",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}
