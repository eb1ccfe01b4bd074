//! The error type of the crate.

/// Everything that can go wrong when building a graph or reading DIMACS.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A node index is not below the number of nodes.
    #[error("node {node} out of range: the graph has {len} nodes")]
    NodeOutOfRange {
        /// The index used.
        node: usize,
        /// Number of nodes.
        len: usize,
    },
    /// An edge from a node to itself.
    #[error("edge from node {node} to itself")]
    SelfLoop {
        /// The node.
        node: usize,
    },
    /// A capacity that is negative (edges) or not finite (any).
    #[error("invalid capacity {value} on {what}")]
    BadCapacity {
        /// Where the capacity was given (`edge 3 -> 7`, `t-link of node 2`).
        what: String,
        /// The value, printed.
        value: String,
    },
    /// More nodes or arcs than 32-bit indices can address.
    #[error("graph too large: {what}")]
    TooLarge {
        /// What overflowed.
        what: String,
    },
    /// A malformed DIMACS max-flow file.
    #[error("dimacs line {line}: {message}")]
    Dimacs {
        /// 1-based line number (0 = the file as a whole).
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// Reading the DIMACS input failed.
    #[error("reading dimacs input at line {line}: {source}")]
    Io {
        /// The line being read.
        line: usize,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
