//! The interface to an s-t minimum-cut solver.

/// A directed graph with a source and a sink whose minimum cut a solver can
/// compute. Implemented by the `maxflow` crate (Boykov–Kolmogorov); any
/// other max-flow code can be plugged in.
///
/// Convention: a node on the **sink** side of the cut gets label 1.
///
/// # Contract
/// Callers (such as [`BinaryEnergy::minimize`](crate::BinaryEnergy::minimize))
/// only pass node indices `< n` from the last [`StGraph::reset`], `i ≠ j`
/// for edges, finite capacities, and non-negative edge capacities; terminal
/// capacities may be negative. Implementations may panic when this contract
/// is broken.
pub trait StGraph {
    /// Clears the graph and makes `n` nodes, numbered `0..n`, with no edges.
    fn reset(&mut self, n: usize);

    /// Adds capacity `source_cap` on the edge source → `i` and `sink_cap` on
    /// `i` → sink (either may be negative; only their difference and the
    /// constant `min` matter, which the solver adds to the flow).
    fn add_tweights(&mut self, i: usize, source_cap: f64, sink_cap: f64);

    /// Adds the edge `i → j` with capacity `cap` and `j → i` with `rev_cap`.
    fn add_edge(&mut self, i: usize, j: usize, cap: f64, rev_cap: f64);

    /// Computes the maximum flow and returns its value (the minimum cut).
    fn maxflow(&mut self) -> f64;

    /// After [`StGraph::maxflow`]: whether node `i` is on the sink side.
    fn is_sink(&self, i: usize) -> bool;
}
