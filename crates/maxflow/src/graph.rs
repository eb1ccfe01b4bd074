//! The Boykov–Kolmogorov max-flow algorithm (PAMI 2004), with the data
//! layout and heuristics of Kolmogorov's maxflow v3: arcs stored in
//! reverse pairs (the sister of arc `a` is `a ^ 1`), per-node singly linked
//! arc lists, a two-queue FIFO of active nodes, and the timestamp/distance
//! heuristics in growth and adoption.

use std::collections::VecDeque;

use crate::capacity::Capacity;
use crate::error::{Error, Result};

/// Index sentinel: no parent (a free node), end of a list, not in the queue.
const NONE: u32 = u32::MAX;
/// Parent sentinel of a tree root (linked to its terminal directly).
const TERMINAL: u32 = u32::MAX - 1;
/// Parent sentinel of an orphan awaiting adoption.
const ORPHAN: u32 = u32::MAX - 2;
/// `Node::next` of an active node.
const ACTIVE: u32 = u32::MAX - 3;
/// Distance meaning "does not reach a terminal".
const INFINITE_D: u32 = u32::MAX;
/// Largest number of nodes or arcs (indices stay below the sentinels).
const MAX_INDEX: usize = (u32::MAX - 4) as usize;

/// Which side of the minimum cut a node lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Segment {
    /// The source side (also nodes reachable from neither terminal).
    Source,
    /// The sink side.
    Sink,
}

/// Counters of one [`Graph::maxflow`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MaxflowInfo {
    /// Growth steps (active nodes expanded).
    pub growths: u64,
    /// Augmenting paths pushed.
    pub augmentations: u64,
    /// Orphans processed in adoption.
    pub orphans: u64,
}

#[derive(Clone, Copy, Debug)]
struct Node<T> {
    /// First arc out of the node (`NONE` = no arcs).
    first: u32,
    /// Arc to the parent, or `NONE` (free), `TERMINAL`, `ORPHAN`.
    parent: u32,
    /// The parent node (the head of `parent`) when `parent` is an arc. Kept
    /// beside the arc so that walks up a tree chase one link per step.
    parent_node: u32,
    /// `ACTIVE` when the node is in the active queue (or is the node being
    /// grown), `NONE` otherwise.
    next: u32,
    /// Time stamp of the last distance update.
    ts: u32,
    /// Distance to the terminal along the tree.
    dist: u32,
    /// Residual terminal capacity: > 0 from the source, < 0 to the sink.
    tr_cap: T,
    /// Which tree the node is in (valid when `parent != NONE`).
    is_sink: bool,
}

#[derive(Clone, Copy, Debug)]
struct Arc<T> {
    /// The node the arc points to.
    head: u32,
    /// Next arc out of the same tail node.
    next: u32,
    /// Residual capacity.
    r_cap: T,
}

/// A directed graph with a source and a sink, and the Boykov–Kolmogorov
/// max-flow on it.
///
/// Nodes are `0..node_count()`. Build it with [`Graph::add_nodes`],
/// [`Graph::add_edge`] and [`Graph::add_tweights`], call
/// [`Graph::maxflow`], then read [`Graph::what_segment`]. More terminal
/// weights or edges may be added after a max-flow; the next call continues
/// from the residual graph and returns the new total.
///
/// # Example
/// ```
/// use maxflow::{Graph, Segment};
///
/// let mut g = Graph::<i64>::new();
/// let a = g.add_nodes(2);
/// g.add_tweights(a, 5, 1)?;        // source → a: 5, a → sink: 1
/// g.add_tweights(a + 1, 0, 4)?;    // a+1 → sink: 4
/// g.add_edge(a, a + 1, 3, 0)?;     // a → a+1: 3
/// assert_eq!(g.maxflow(), 1 + 3);
/// assert_eq!(g.what_segment(a), Segment::Source);
/// assert_eq!(g.what_segment(a + 1), Segment::Sink);
/// # Ok::<(), maxflow::Error>(())
/// ```
///
/// # Complexity
/// Worst case O(m·n²·|C|); close to linear on the grid and superpixel
/// graphs of vision problems. Memory: 32 bytes per node and 2 × 16 bytes per
/// edge for 64-bit capacities.
#[derive(Clone, Debug)]
pub struct Graph<T: Capacity> {
    nodes: Vec<Node<T>>,
    arcs: Vec<Arc<T>>,
    flow: T,
    /// The active nodes: `queue[0][queue_pos..]` is read, `queue[1]` is
    /// appended to; when the first runs out the two swap (maxflow v3's two
    /// FIFO lists, kept in vectors so that activating a node writes to a
    /// sequential buffer rather than to the previous tail node).
    queue: [Vec<u32>; 2],
    queue_pos: usize,
    /// Orphans from augmentation (processed last-in first).
    orphan_stack: Vec<u32>,
    /// Orphans found during adoption (processed first-in first).
    orphan_queue: VecDeque<u32>,
    time: u32,
    info: MaxflowInfo,
}

impl<T: Capacity> Default for Graph<T> {
    fn default() -> Self {
        Graph::new()
    }
}

impl<T: Capacity> Graph<T> {
    /// An empty graph.
    pub fn new() -> Self {
        Graph::with_capacity(0, 0)
    }

    /// An empty graph with room for `nodes` nodes and `edges` edges.
    pub fn with_capacity(nodes: usize, edges: usize) -> Self {
        Graph {
            nodes: Vec::with_capacity(nodes),
            arcs: Vec::with_capacity(2 * edges),
            flow: T::ZERO,
            queue: [Vec::new(), Vec::new()],
            queue_pos: 0,
            orphan_stack: Vec::new(),
            orphan_queue: VecDeque::new(),
            time: 0,
            info: MaxflowInfo::default(),
        }
    }

    /// Removes every node and edge, keeping the allocations.
    pub fn clear(&mut self) {
        self.nodes.clear();
        self.arcs.clear();
        self.flow = T::ZERO;
        self.info = MaxflowInfo::default();
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of edges (arc pairs).
    pub fn edge_count(&self) -> usize {
        self.arcs.len() / 2
    }

    /// Adds one node with no edges and returns its index.
    ///
    /// # Panics
    /// If the graph would exceed 2³² − 5 nodes.
    pub fn add_node(&mut self) -> usize {
        self.add_nodes(1)
    }

    /// Adds `n` nodes with no edges and returns the index of the first.
    ///
    /// # Panics
    /// If the graph would exceed 2³² − 5 nodes (see [`Graph::try_add_nodes`]).
    pub fn add_nodes(&mut self, n: usize) -> usize {
        self.try_add_nodes(n).expect("node count fits in 32 bits")
    }

    /// Adds `n` nodes, or fails if indices would not fit in 32 bits.
    ///
    /// # Errors
    /// [`Error::TooLarge`].
    pub fn try_add_nodes(&mut self, n: usize) -> Result<usize> {
        let first = self.nodes.len();
        if first + n > MAX_INDEX {
            return Err(Error::TooLarge { what: format!("{} nodes", first + n) });
        }
        self.nodes.resize(
            first + n,
            Node {
                first: NONE,
                parent: NONE,
                parent_node: NONE,
                next: NONE,
                ts: 0,
                dist: 0,
                tr_cap: T::ZERO,
                is_sink: false,
            },
        );
        Ok(first)
    }

    fn check_node(&self, i: usize) -> Result<()> {
        if i < self.nodes.len() {
            Ok(())
        } else {
            Err(Error::NodeOutOfRange { node: i, len: self.nodes.len() })
        }
    }

    /// Adds the edge `i → j` with capacity `cap` and `j → i` with `rev_cap`.
    ///
    /// # Errors
    /// [`Error::NodeOutOfRange`], [`Error::SelfLoop`], [`Error::BadCapacity`]
    /// for a negative or non-finite capacity, [`Error::TooLarge`].
    pub fn add_edge(&mut self, i: usize, j: usize, cap: T, rev_cap: T) -> Result<()> {
        self.check_node(i)?;
        self.check_node(j)?;
        if i == j {
            return Err(Error::SelfLoop { node: i });
        }
        for c in [cap, rev_cap] {
            // `!(c >= 0)` also catches NaN.
            if !c.is_finite() || c < T::ZERO || c.partial_cmp(&T::ZERO).is_none() {
                return Err(Error::BadCapacity {
                    what: format!("edge {i} -> {j}"),
                    value: c.to_string(),
                });
            }
        }
        if self.arcs.len() + 2 > MAX_INDEX {
            return Err(Error::TooLarge { what: format!("{} arcs", self.arcs.len() + 2) });
        }
        self.push_edge(i, j, cap, rev_cap);
        Ok(())
    }

    /// [`Graph::add_edge`] without the checks (the caller guarantees them).
    #[inline]
    pub(crate) fn push_edge(&mut self, i: usize, j: usize, cap: T, rev_cap: T) {
        let a = self.arcs.len() as u32;
        self.arcs.push(Arc { head: j as u32, next: self.nodes[i].first, r_cap: cap });
        self.arcs.push(Arc { head: i as u32, next: self.nodes[j].first, r_cap: rev_cap });
        self.nodes[i].first = a;
        self.nodes[j].first = a + 1;
    }

    /// Adds `source_cap` to the edge source → `i` and `sink_cap` to `i` →
    /// sink. Negative values are allowed: only `source_cap − sink_cap`
    /// enters the graph, and `min` of the two (after folding in what the
    /// node already had) goes straight into the flow.
    ///
    /// # Errors
    /// [`Error::NodeOutOfRange`], [`Error::BadCapacity`] if not finite.
    pub fn add_tweights(&mut self, i: usize, source_cap: T, sink_cap: T) -> Result<()> {
        self.check_node(i)?;
        for c in [source_cap, sink_cap] {
            if !c.is_finite() || c.partial_cmp(&T::ZERO).is_none() {
                return Err(Error::BadCapacity {
                    what: format!("t-link of node {i}"),
                    value: c.to_string(),
                });
            }
        }
        self.push_tweights(i, source_cap, sink_cap);
        Ok(())
    }

    /// [`Graph::add_tweights`] without the checks.
    #[inline]
    pub(crate) fn push_tweights(&mut self, i: usize, mut source_cap: T, mut sink_cap: T) {
        let delta = self.nodes[i].tr_cap;
        if delta > T::ZERO {
            source_cap += delta;
        } else {
            sink_cap -= delta;
        }
        self.flow += if source_cap < sink_cap { source_cap } else { sink_cap };
        self.nodes[i].tr_cap = source_cap - sink_cap;
    }

    /// The flow found so far (including the constants of
    /// [`Graph::add_tweights`]).
    pub fn flow(&self) -> T {
        self.flow
    }

    /// Counters of the last [`Graph::maxflow`].
    pub fn info(&self) -> MaxflowInfo {
        self.info
    }

    /// After [`Graph::maxflow`]: the side of the minimum cut of node `i`.
    /// Nodes reachable from neither terminal are reported on the source
    /// side.
    ///
    /// # Panics
    /// If `i` is not a node.
    pub fn what_segment(&self, i: usize) -> Segment {
        let n = &self.nodes[i];
        if n.parent != NONE && n.is_sink {
            Segment::Sink
        } else {
            Segment::Source
        }
    }

    /// Residual capacity of the `k`-th edge added, in its forward direction
    /// `i → j` and its reverse.
    pub fn residual(&self, k: usize) -> (T, T) {
        (self.arcs[2 * k].r_cap, self.arcs[2 * k + 1].r_cap)
    }

    // ------------------------------------------------------------- access

    // The hot loops below index nodes and arcs by the `u32` links stored in
    // the graph. Every stored link is a valid index or one of the sentinels,
    // which the loops test for before following a link: `push_edge` writes
    // heads and list links only after bounds-checked indexing of both end
    // nodes, and the algorithm only ever stores indices read from those
    // links. The accessors therefore skip the bounds check in release
    // builds and keep it (debug_assert) in debug builds and tests.

    #[inline(always)]
    #[allow(unsafe_code)]
    fn node(&self, i: u32) -> &Node<T> {
        debug_assert!((i as usize) < self.nodes.len());
        // SAFETY: `i` is a stored link, valid by the invariant above.
        unsafe { self.nodes.get_unchecked(i as usize) }
    }

    #[inline(always)]
    #[allow(unsafe_code)]
    fn node_mut(&mut self, i: u32) -> &mut Node<T> {
        debug_assert!((i as usize) < self.nodes.len());
        // SAFETY: as in `node`.
        unsafe { self.nodes.get_unchecked_mut(i as usize) }
    }

    #[inline(always)]
    #[allow(unsafe_code)]
    fn arc(&self, a: u32) -> &Arc<T> {
        debug_assert!((a as usize) < self.arcs.len());
        // SAFETY: `a` is a stored link (or its sister `a ^ 1`, which exists
        // because arcs are pushed in pairs), valid by the invariant above.
        unsafe { self.arcs.get_unchecked(a as usize) }
    }

    #[inline(always)]
    #[allow(unsafe_code)]
    fn arc_mut(&mut self, a: u32) -> &mut Arc<T> {
        debug_assert!((a as usize) < self.arcs.len());
        // SAFETY: as in `arc`.
        unsafe { self.arcs.get_unchecked_mut(a as usize) }
    }

    // ----------------------------------------------------------------- queue

    #[inline]
    fn set_active(&mut self, i: u32) {
        // `next` is only a flag now: NONE = not active.
        if self.node(i).next == NONE {
            self.queue[1].push(i);
            self.node_mut(i).next = ACTIVE;
        }
    }

    /// Pops the next active node that is still in a tree, or `NONE`.
    #[inline]
    fn next_active(&mut self) -> u32 {
        loop {
            if self.queue_pos == self.queue[0].len() {
                self.queue.swap(0, 1);
                self.queue[1].clear();
                self.queue_pos = 0;
                if self.queue[0].is_empty() {
                    return NONE;
                }
            }
            let i = self.queue[0][self.queue_pos];
            self.queue_pos += 1;
            self.node_mut(i).next = NONE;
            if self.node(i).parent != NONE {
                return i;
            }
        }
    }

    // ------------------------------------------------------------- algorithm

    fn init(&mut self) {
        self.queue[0].clear();
        self.queue[1].clear();
        self.queue_pos = 0;
        self.orphan_stack.clear();
        self.orphan_queue.clear();
        self.time = 0;
        self.info = MaxflowInfo::default();
        for i in 0..self.nodes.len() {
            let n = &mut self.nodes[i];
            n.next = NONE;
            n.ts = 0;
            if n.tr_cap > T::ZERO {
                n.is_sink = false;
                n.parent = TERMINAL;
                n.dist = 1;
                self.set_active(i as u32);
            } else if n.tr_cap < T::ZERO {
                n.is_sink = true;
                n.parent = TERMINAL;
                n.dist = 1;
                self.set_active(i as u32);
            } else {
                n.parent = NONE;
            }
        }
    }

    /// Advances the global clock; on the (rare) wrap-around every stamp is
    /// reset so that a stale stamp can never equal the current time.
    #[inline]
    fn tick(&mut self) {
        if self.time >= u32::MAX - 1 {
            for n in &mut self.nodes {
                n.ts = 0;
            }
            self.time = 0;
        }
        self.time += 1;
    }

    /// Computes the maximum flow and returns its value (also the capacity
    /// of the minimum cut).
    pub fn maxflow(&mut self) -> T {
        self.init();
        let mut current = NONE;
        loop {
            let mut i = current;
            if i != NONE {
                self.node_mut(i).next = NONE;
                if self.node(i).parent == NONE {
                    i = NONE;
                }
            }
            if i == NONE {
                i = self.next_active();
                if i == NONE {
                    break;
                }
            }
            self.info.growths += 1;
            let middle = self.grow(i);
            self.tick();
            if middle != NONE {
                // Keep `i` marked active while it is processed again.
                self.node_mut(i).next = ACTIVE;
                current = i;
                self.augment(middle);
                self.adopt();
            } else {
                current = NONE;
            }
        }
        self.flow
    }

    /// Grows the tree of `i` over its residual arcs; returns the arc (from
    /// the source tree to the sink tree) of an augmenting path, or `NONE`.
    #[inline]
    fn grow(&mut self, i: u32) -> u32 {
        let ni = *self.node(i);
        let mut a = ni.first;
        if !ni.is_sink {
            while a != NONE {
                let arc = *self.arc(a);
                if arc.r_cap != T::ZERO {
                    let nj = self.node_mut(arc.head);
                    if nj.parent == NONE {
                        nj.is_sink = false;
                        nj.parent = a ^ 1;
                        nj.parent_node = i;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                        self.set_active(arc.head);
                    } else if nj.is_sink {
                        return a;
                    } else if nj.ts <= ni.ts && nj.dist > ni.dist {
                        nj.parent = a ^ 1;
                        nj.parent_node = i;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                    }
                }
                a = arc.next;
            }
        } else {
            while a != NONE {
                let arc = *self.arc(a);
                if self.arc(a ^ 1).r_cap != T::ZERO {
                    let nj = self.node_mut(arc.head);
                    if nj.parent == NONE {
                        nj.is_sink = true;
                        nj.parent = a ^ 1;
                        nj.parent_node = i;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                        self.set_active(arc.head);
                    } else if !nj.is_sink {
                        return a ^ 1;
                    } else if nj.ts <= ni.ts && nj.dist > ni.dist {
                        nj.parent = a ^ 1;
                        nj.parent_node = i;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                    }
                }
                a = arc.next;
            }
        }
        NONE
    }

    #[inline]
    fn set_orphan_front(&mut self, i: u32) {
        self.node_mut(i).parent = ORPHAN;
        self.orphan_stack.push(i);
    }

    #[inline]
    fn set_orphan_rear(&mut self, i: u32) {
        self.node_mut(i).parent = ORPHAN;
        self.orphan_queue.push_back(i);
    }

    /// Pushes the bottleneck along source root → … → `middle` → … → sink
    /// root and makes orphans of the nodes whose tree arc saturates.
    fn augment(&mut self, middle: u32) {
        self.info.augmentations += 1;
        let mut bottleneck = self.arc(middle).r_cap;
        // Source side: from the tail of `middle` up to the source root.
        let mut i = self.arc(middle ^ 1).head;
        loop {
            let n = self.node(i);
            let (a, up) = (n.parent, n.parent_node);
            if a == TERMINAL {
                break;
            }
            let c = self.arc(a ^ 1).r_cap;
            if bottleneck > c {
                bottleneck = c;
            }
            i = up;
        }
        let c = self.node(i).tr_cap;
        if bottleneck > c {
            bottleneck = c;
        }
        // Sink side: from the head of `middle` down to the sink root.
        let mut i = self.arc(middle).head;
        loop {
            let n = self.node(i);
            let (a, up) = (n.parent, n.parent_node);
            if a == TERMINAL {
                break;
            }
            let c = self.arc(a).r_cap;
            if bottleneck > c {
                bottleneck = c;
            }
            i = up;
        }
        let c = -self.node(i).tr_cap;
        if bottleneck > c {
            bottleneck = c;
        }

        self.arc_mut(middle ^ 1).r_cap += bottleneck;
        self.arc_mut(middle).r_cap -= bottleneck;
        let mut i = self.arc(middle ^ 1).head;
        loop {
            let n = self.node(i);
            let (a, up) = (n.parent, n.parent_node);
            if a == TERMINAL {
                break;
            }
            self.arc_mut(a).r_cap += bottleneck;
            let s = &mut self.arc_mut(a ^ 1).r_cap;
            *s -= bottleneck;
            if *s == T::ZERO {
                self.set_orphan_front(i);
            }
            i = up;
        }
        let t = &mut self.node_mut(i).tr_cap;
        *t -= bottleneck;
        if *t == T::ZERO {
            self.set_orphan_front(i);
        }
        let mut i = self.arc(middle).head;
        loop {
            let n = self.node(i);
            let (a, up) = (n.parent, n.parent_node);
            if a == TERMINAL {
                break;
            }
            self.arc_mut(a ^ 1).r_cap += bottleneck;
            let s = &mut self.arc_mut(a).r_cap;
            *s -= bottleneck;
            if *s == T::ZERO {
                self.set_orphan_front(i);
            }
            i = up;
        }
        let t = &mut self.node_mut(i).tr_cap;
        *t += bottleneck;
        if *t == T::ZERO {
            self.set_orphan_front(i);
        }
        self.flow += bottleneck;
    }

    /// Adoption: each orphan of the last augmentation, with every orphan it
    /// creates, in the order of maxflow v3.
    fn adopt(&mut self) {
        while let Some(i) = self.orphan_stack.pop() {
            self.process_orphan(i);
            while let Some(j) = self.orphan_queue.pop_front() {
                self.process_orphan(j);
            }
        }
    }

    /// Tries to find a new parent for orphan `i` in its own tree; otherwise
    /// frees it, activates the neighbours that could grow into it and makes
    /// orphans of its children.
    fn process_orphan(&mut self, i: u32) {
        self.info.orphans += 1;
        let sink = self.node(i).is_sink;
        let time = self.time;
        let mut a0_min = NONE;
        let mut d_min = INFINITE_D;
        let mut a0 = self.node(i).first;
        while a0 != NONE {
            // Residual capacity toward `i` along the candidate arc: for the
            // source tree j → i (the sister), for the sink tree i → j.
            let toward = if sink { a0 } else { a0 ^ 1 };
            let arc = *self.arc(a0);
            if self.arc(toward).r_cap != T::ZERO {
                let mut j = arc.head;
                let nj = *self.node(j);
                if nj.is_sink == sink && nj.parent != NONE {
                    // Does j still reach its terminal? Count the depth.
                    let mut d: u32 = 0;
                    loop {
                        let n = *self.node(j);
                        if n.ts == time {
                            d = d.saturating_add(n.dist);
                            break;
                        }
                        d += 1;
                        if n.parent == TERMINAL {
                            let n = self.node_mut(j);
                            n.ts = time;
                            n.dist = 1;
                            break;
                        }
                        if n.parent == ORPHAN {
                            d = INFINITE_D;
                            break;
                        }
                        j = n.parent_node;
                    }
                    if d < INFINITE_D {
                        if d < d_min {
                            a0_min = a0;
                            d_min = d;
                        }
                        // Stamp the path just walked with its distances.
                        let mut j = arc.head;
                        while self.node(j).ts != time {
                            let n = self.node_mut(j);
                            n.ts = time;
                            n.dist = d;
                            d = d.wrapping_sub(1);
                            j = n.parent_node;
                        }
                    }
                }
            }
            a0 = arc.next;
        }

        if a0_min != NONE {
            let up = self.arc(a0_min).head;
            let n = self.node_mut(i);
            n.parent = a0_min;
            n.parent_node = up;
            n.ts = time;
            n.dist = d_min + 1;
            return;
        }
        // No parent: `i` becomes free.
        self.node_mut(i).parent = NONE;
        let mut a0 = self.node(i).first;
        while a0 != NONE {
            let arc = *self.arc(a0);
            let j = arc.head;
            let nj = *self.node(j);
            if nj.is_sink == sink && nj.parent != NONE {
                let toward = if sink { a0 } else { a0 ^ 1 };
                if self.arc(toward).r_cap != T::ZERO {
                    self.set_active(j);
                }
                if nj.parent != TERMINAL && nj.parent != ORPHAN && nj.parent_node == i {
                    self.set_orphan_rear(j);
                }
            }
            a0 = arc.next;
        }
    }
}
