//! The error type of the crate.

/// Everything that can go wrong when building or minimising an energy.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A site index is not below the number of sites.
    #[error("site {site} out of range: the energy has {len} sites")]
    SiteOutOfRange {
        /// The offending index.
        site: usize,
        /// Number of sites.
        len: usize,
    },
    /// A pairwise term joins a site to itself.
    #[error("pairwise term joins site {site} to itself")]
    SelfLoop {
        /// The site.
        site: usize,
    },
    /// A cost is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NotFinite {
        /// Which term.
        what: String,
        /// Its value.
        value: f64,
    },
    /// A pairwise table violates `E(0,0) + E(1,1) ≤ E(0,1) + E(1,0)`.
    #[error("pairwise term ({i}, {j}) is not submodular: E00 + E11 exceeds E01 + E10 by {excess}")]
    NotSubmodular {
        /// First site.
        i: usize,
        /// Second site.
        j: usize,
        /// By how much the condition fails.
        excess: f64,
    },
    /// A Potts weight is negative (which is not submodular).
    #[error("Potts weight of ({i}, {j}) is negative ({weight})")]
    NegativeWeight {
        /// First site.
        i: usize,
        /// Second site.
        j: usize,
        /// The weight.
        weight: f64,
    },
    /// A labelling has the wrong number of sites.
    #[error("labelling has {got} sites, the energy has {expected}")]
    LengthMismatch {
        /// Sites of the energy.
        expected: usize,
        /// Sites of the labelling.
        got: usize,
    },
    /// The s-t graph returned a non-finite flow.
    #[error("the max-flow solver returned a non-finite flow ({flow})")]
    SolverFailed {
        /// The value returned.
        flow: f64,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
