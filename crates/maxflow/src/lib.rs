//! Boykov–Kolmogorov max-flow / min-cut.
//!
//! [`Graph`] is the augmenting-path algorithm of Boykov & Kolmogorov
//! (PAMI 2004) with the data layout and heuristics of Kolmogorov's maxflow
//! v3 (the code behind PyMaxflow): search trees grown from both terminals,
//! a two-queue FIFO of active nodes, orphan adoption with timestamps and
//! distance estimates. Capacities are any [`Capacity`]: `i64`/`i32` (exact)
//! or `f64`/`f32`.
//!
//! The graph implements [`crf_core::StGraph`] for `f64`, so a
//! [`crf_core::BinaryEnergy`] is minimised with
//! `energy.minimize(&mut Graph::<f64>::new())`. [`Dimacs`] reads and writes
//! the DIMACS max-flow format.
//!
//! The crate knows nothing of images or of what a node means.
//!
//! # Example
//! ```
//! use crf_core::BinaryEnergy;
//! use maxflow::Graph;
//!
//! let mut e = BinaryEnergy::new(3);
//! e.add_unary(0, 0.0, 5.0)?;
//! e.add_unary(2, 4.0, 0.0)?;
//! e.add_potts(0, 1, 1.0)?;
//! e.add_potts(1, 2, 2.0)?;
//! let min = e.minimize(&mut Graph::<f64>::new())?;
//! assert_eq!(min.labeling.as_slice(), &[false, true, true]);
//! assert_eq!(min.energy, 1.0);
//! # Ok::<(), crf_core::Error>(())
//! ```
//!
//! # References
//! Y. Boykov, V. Kolmogorov, "An experimental comparison of min-cut/max-flow
//! algorithms for energy minimization in vision", PAMI 26(9), 2004.

mod capacity;
mod dimacs;
mod error;
mod graph;
mod stgraph;

pub use capacity::Capacity;
pub use dimacs::{Dimacs, DimacsArc, DimacsGraph};
pub use error::{Error, Result};
pub use graph::{Graph, MaxflowInfo, Segment};
