//! DIMACS max-flow files: reading, writing, and turning them into a
//! [`Graph`].
//!
//! The format: `c …` comment lines, one problem line `p max N M`, two node
//! lines `n ID s` and `n ID t`, then `M` arc lines `a U V CAP` with node ids
//! in `1..=N` and non-negative integer capacities.

use std::io::{BufRead, Write};

use crate::capacity::Capacity;
use crate::error::{Error, Result};
use crate::graph::Graph;

/// One arc of a DIMACS problem (0-based node ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DimacsArc {
    /// Tail node.
    pub from: u32,
    /// Head node.
    pub to: u32,
    /// Capacity.
    pub cap: i64,
}

/// A DIMACS max-flow problem (0-based node ids).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dimacs {
    /// Number of nodes, including source and sink.
    pub nodes: usize,
    /// The source node.
    pub source: u32,
    /// The sink node.
    pub sink: u32,
    /// The arcs, in file order.
    pub arcs: Vec<DimacsArc>,
}

/// A [`Graph`] built from a [`Dimacs`] problem, with the mapping of DIMACS
/// nodes to graph nodes.
#[derive(Clone, Debug)]
pub struct DimacsGraph<T: Capacity = i64> {
    /// The graph (source and sink are its terminals, not nodes).
    pub graph: Graph<T>,
    /// For each DIMACS node, its graph node (`None` for source and sink).
    pub node_of: Vec<Option<u32>>,
    /// Capacity of arcs straight from source to sink (always saturated).
    pub direct_flow: T,
}

impl<T: Capacity> DimacsGraph<T> {
    /// Runs the max-flow and returns the DIMACS problem's flow value.
    pub fn maxflow(&mut self) -> T {
        self.graph.maxflow() + self.direct_flow
    }
}

fn err(line: usize, message: impl Into<String>) -> Error {
    Error::Dimacs { line, message: message.into() }
}

fn parse_num<T: std::str::FromStr>(line: usize, tok: Option<&str>, what: &str) -> Result<T> {
    let tok = tok.ok_or_else(|| err(line, format!("missing {what}")))?;
    tok.parse().map_err(|_| err(line, format!("{what} `{tok}` is not a valid number")))
}

impl Dimacs {
    /// Reads a DIMACS max-flow problem.
    ///
    /// # Errors
    /// [`Error::Dimacs`] naming the line: a missing or repeated problem
    /// line, a problem that is not `max`, malformed numbers, node ids out of
    /// range, negative capacities, a missing or repeated source/sink, a
    /// source equal to the sink, or an arc count different from `M`.
    /// [`Error::Io`] if reading fails.
    pub fn read(mut r: impl BufRead) -> Result<Dimacs> {
        let mut buf = String::new();
        let mut line = 0usize;
        let mut header: Option<(usize, usize)> = None;
        let mut source: Option<u32> = None;
        let mut sink: Option<u32> = None;
        let mut arcs = Vec::new();
        loop {
            buf.clear();
            let n = r.read_line(&mut buf).map_err(|source| Error::Io { line: line + 1, source })?;
            if n == 0 {
                break;
            }
            line += 1;
            let mut toks = buf.split_ascii_whitespace();
            let Some(kind) = toks.next() else { continue };
            match kind {
                "c" => continue,
                "p" => {
                    if header.is_some() {
                        return Err(err(line, "second problem line"));
                    }
                    let ty = toks.next().unwrap_or("");
                    if ty != "max" {
                        return Err(err(line, format!("problem type `{ty}` is not `max`")));
                    }
                    let nodes: usize = parse_num(line, toks.next(), "node count")?;
                    let m: usize = parse_num(line, toks.next(), "arc count")?;
                    if nodes > u32::MAX as usize - 4 {
                        return Err(err(line, format!("{nodes} nodes is too many")));
                    }
                    header = Some((nodes, m));
                    // Reserve, but not more than a plausible file could hold.
                    arcs.reserve(m.min(1 << 26));
                }
                "n" => {
                    let (nodes, _) =
                        header.ok_or_else(|| err(line, "node line before the problem line"))?;
                    let id: usize = parse_num(line, toks.next(), "node id")?;
                    if id == 0 || id > nodes {
                        return Err(err(line, format!("node id {id} out of range 1..={nodes}")));
                    }
                    let slot = match toks.next() {
                        Some("s") => &mut source,
                        Some("t") => &mut sink,
                        other => {
                            return Err(err(
                                line,
                                format!("node designator {other:?} is not s or t"),
                            ))
                        }
                    };
                    if slot.is_some() {
                        return Err(err(line, "terminal given twice"));
                    }
                    *slot = Some((id - 1) as u32);
                }
                "a" => {
                    let (nodes, _) =
                        header.ok_or_else(|| err(line, "arc line before the problem line"))?;
                    let u: usize = parse_num(line, toks.next(), "arc tail")?;
                    let v: usize = parse_num(line, toks.next(), "arc head")?;
                    let cap: i64 = parse_num(line, toks.next(), "arc capacity")?;
                    for id in [u, v] {
                        if id == 0 || id > nodes {
                            return Err(err(
                                line,
                                format!("node id {id} out of range 1..={nodes}"),
                            ));
                        }
                    }
                    if cap < 0 {
                        return Err(err(line, format!("negative capacity {cap}")));
                    }
                    arcs.push(DimacsArc { from: (u - 1) as u32, to: (v - 1) as u32, cap });
                }
                other => return Err(err(line, format!("unknown line type `{other}`"))),
            }
            if toks.next().is_some() && kind != "c" {
                return Err(err(line, "unexpected extra fields"));
            }
        }
        let (nodes, m) = header.ok_or_else(|| err(0, "no problem line"))?;
        let source = source.ok_or_else(|| err(0, "no source node line (`n ID s`)"))?;
        let sink = sink.ok_or_else(|| err(0, "no sink node line (`n ID t`)"))?;
        if source == sink {
            return Err(err(0, format!("source and sink are the same node {}", source + 1)));
        }
        if arcs.len() != m {
            return Err(err(
                0,
                format!("problem line announces {m} arcs, file has {}", arcs.len()),
            ));
        }
        Ok(Dimacs { nodes, source, sink, arcs })
    }

    /// Writes the problem in DIMACS format (1-based ids).
    ///
    /// # Errors
    /// Whatever the writer returns.
    pub fn write(&self, mut w: impl Write) -> std::io::Result<()> {
        writeln!(w, "p max {} {}", self.nodes, self.arcs.len())?;
        writeln!(w, "n {} s", self.source + 1)?;
        writeln!(w, "n {} t", self.sink + 1)?;
        for a in &self.arcs {
            writeln!(w, "a {} {} {}", a.from + 1, a.to + 1, a.cap)?;
        }
        Ok(())
    }

    /// Builds the Boykov–Kolmogorov graph: source and sink become the
    /// terminals (arcs out of the source and into the sink are t-links),
    /// arcs into the source, out of the sink and self-loops are dropped
    /// (they cannot carry flow), source → sink arcs go to
    /// [`DimacsGraph::direct_flow`], and parallel or anti-parallel arcs
    /// between two nodes are merged into one edge pair. Edges are added in
    /// order of `(min(u, v), max(u, v))`.
    ///
    /// # Errors
    /// [`Error::TooLarge`] if the graph does not fit in 32-bit indices.
    pub fn to_graph(&self) -> Result<DimacsGraph<i64>> {
        self.to_graph_as::<i64>()
    }

    /// The sum of all arc capacities: an upper bound on every flow, residual
    /// and terminal capacity of the graph. When it fits a narrower type,
    /// that type computes the flow exactly (see [`Dimacs::to_graph_as`]).
    pub fn total_capacity(&self) -> i128 {
        self.arcs.iter().map(|a| a.cap as i128).sum()
    }

    /// [`Dimacs::to_graph`] with capacities of type `T` (say `i32`, whose
    /// arcs take 12 bytes instead of 16).
    ///
    /// # Errors
    /// [`Error::TooLarge`] if the graph does not fit in 32-bit indices or a
    /// capacity, or the total capacity, is not exact in `T`.
    pub fn to_graph_as<T: Capacity>(&self) -> Result<DimacsGraph<T>> {
        let total = i64::try_from(self.total_capacity()).ok();
        if total.and_then(T::from_i64_exact).is_none() {
            return Err(Error::TooLarge {
                what: format!(
                    "total capacity {} for the capacity type {}",
                    self.total_capacity(),
                    std::any::type_name::<T>()
                ),
            });
        }
        let cap = |c: i64| T::from_i64_exact(c).expect("each capacity is at most the total");
        let (s, t) = (self.source, self.sink);
        let mut node_of = vec![None; self.nodes];
        let mut k = 0u32;
        for (id, slot) in node_of.iter_mut().enumerate() {
            if id as u32 != s && id as u32 != t {
                *slot = Some(k);
                k += 1;
            }
        }
        let idx = |id: u32| node_of[id as usize].expect("not a terminal");
        let mut graph = Graph::<T>::with_capacity(k as usize, 0);
        graph.try_add_nodes(k as usize)?;
        let mut direct_flow = 0i64;
        // (lo, hi, cap lo→hi, cap hi→lo), merged after sorting.
        let mut pairs: Vec<(u32, u32, i64, i64)> = Vec::with_capacity(self.arcs.len());
        let mut src = vec![0i64; k as usize];
        let mut snk = vec![0i64; k as usize];
        for a in &self.arcs {
            let (u, v) = (a.from, a.to);
            if u == v || v == s || u == t {
                continue;
            }
            if u == s && v == t {
                direct_flow += a.cap;
            } else if u == s {
                src[idx(v) as usize] += a.cap;
            } else if v == t {
                snk[idx(u) as usize] += a.cap;
            } else {
                let (iu, iv) = (idx(u), idx(v));
                if iu < iv {
                    pairs.push((iu, iv, a.cap, 0));
                } else {
                    pairs.push((iv, iu, 0, a.cap));
                }
            }
        }
        pairs.sort_unstable_by_key(|p| (p.0, p.1));
        let mut merged: Option<(u32, u32, i64, i64)> = None;
        for p in pairs {
            match merged.as_mut() {
                Some(m) if m.0 == p.0 && m.1 == p.1 => {
                    m.2 += p.2;
                    m.3 += p.3;
                }
                _ => {
                    if let Some(m) = merged.replace(p) {
                        graph.add_edge(m.0 as usize, m.1 as usize, cap(m.2), cap(m.3))?;
                    }
                }
            }
        }
        if let Some(m) = merged {
            graph.add_edge(m.0 as usize, m.1 as usize, cap(m.2), cap(m.3))?;
        }
        for i in 0..k as usize {
            if src[i] != 0 || snk[i] != 0 {
                graph.push_tweights(i, cap(src[i]), cap(snk[i]));
            }
        }
        Ok(DimacsGraph { graph, node_of, direct_flow: cap(direct_flow) })
    }
}
