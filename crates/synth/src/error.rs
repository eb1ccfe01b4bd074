//! The error type of the crate.

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter out of its range, NaN, or inconsistent with another.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// A mesh file that could not be read or parsed.
    #[error("mesh {path}: {source}")]
    Mesh {
        /// The file.
        path: String,
        /// What the parser said.
        source: geometry::Error,
    },
    /// A file that could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A malformed line of a viewpoint table.
    #[error("{path}:{line}: {message}")]
    Table {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `Err(InvalidParameter)` unless `v` is finite and in `[lo, hi]`.
pub(crate) fn check_range(what: &'static str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::InvalidParameter { what, message: format!("{v} is not in [{lo}, {hi}]") })
    }
}
