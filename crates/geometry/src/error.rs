//! The error type of the crate.

use crate::mesh::MeshFormat;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A mesh file could not be parsed; `line` is 1-based (0 when the
    /// problem concerns the file as a whole).
    #[error("{format} line {line}: {message}")]
    Parse {
        /// Which parser reported the problem.
        format: MeshFormat,
        /// 1-based line number (0 = the file as a whole).
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A three.js JSON document is valid JSON but a field is wrong.
    #[error("three.js json field `{field}`: {message}")]
    JsonField {
        /// The field, with an index where useful (`faces[12]`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The mesh has no triangles (or no vertices).
    #[error("mesh is empty: {vertices} vertices, {triangles} triangles")]
    EmptyMesh {
        /// Number of vertices.
        vertices: usize,
        /// Number of triangles.
        triangles: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {count} vertices")]
    IndexOutOfRange {
        /// Index of the offending triangle.
        triangle: usize,
        /// The vertex index it uses.
        index: u64,
        /// How many vertices there are.
        count: usize,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NotFinite {
        /// Which quantity.
        what: String,
        /// Its value.
        value: f64,
    },
    /// An interval whose lower end lies above its upper end.
    #[error("inverted interval for {what}: [{lo}, {hi}]")]
    InvertedInterval {
        /// Which quantity.
        what: String,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// A camera with a zero width or height.
    #[error("camera image size must be positive, got {width}x{height}")]
    ZeroSizeCamera {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
    },
    /// A parameter outside its valid range.
    #[error("invalid {what}: {message}")]
    InvalidParameter {
        /// Which parameter.
        what: String,
        /// Why it is invalid.
        message: String,
    },
    /// Reading from a `Read` source failed.
    #[error("reading {format} input: {source}")]
    Io {
        /// The format being read.
        format: MeshFormat,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that `value` is finite, naming it otherwise.
pub(crate) fn finite(what: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NotFinite { what: what.to_owned(), value })
    }
}
