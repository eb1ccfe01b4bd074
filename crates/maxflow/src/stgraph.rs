//! `crf_core::StGraph` for the Boykov–Kolmogorov graph with `f64`
//! capacities.

use crf_core::StGraph;

use crate::graph::{Graph, Segment};

impl StGraph for Graph<f64> {
    fn reset(&mut self, n: usize) {
        self.clear();
        self.add_nodes(n);
    }

    fn add_tweights(&mut self, i: usize, source_cap: f64, sink_cap: f64) {
        // The StGraph contract (finite values, valid index) is upheld by
        // crf-core's validated energies; check it in debug builds.
        debug_assert!(source_cap.is_finite() && sink_cap.is_finite() && i < self.node_count());
        self.push_tweights(i, source_cap, sink_cap);
    }

    fn add_edge(&mut self, i: usize, j: usize, cap: f64, rev_cap: f64) {
        debug_assert!(i != j && i < self.node_count() && j < self.node_count());
        debug_assert!(cap >= 0.0 && rev_cap >= 0.0 && cap.is_finite() && rev_cap.is_finite());
        self.push_edge(i, j, cap, rev_cap);
    }

    fn maxflow(&mut self) -> f64 {
        Graph::maxflow(self)
    }

    fn is_sink(&self, i: usize) -> bool {
        self.what_segment(i) == Segment::Sink
    }
}
