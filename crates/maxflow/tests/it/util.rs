//! Random graphs, an independent Edmonds–Karp, and cut capacities.

use maxflow::{Graph, Segment};
use std::collections::VecDeque;

/// xorshift64*: a deterministic generator for the tests.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// A max-flow problem kept as plain lists, to build either solver from.
#[derive(Clone, Debug)]
pub(crate) struct Problem {
    pub(crate) n: usize,
    /// (source capacity, sink capacity) per node.
    pub(crate) t: Vec<(i64, i64)>,
    /// (i, j, cap i→j, cap j→i).
    pub(crate) e: Vec<(usize, usize, i64, i64)>,
}

impl Problem {
    /// Random sparse graph: each node gets t-links with probability ½ each,
    /// `m` random edges with random capacities (often one-directional).
    pub(crate) fn random(rng: &mut Rng, n: usize, m: usize, maxcap: u64) -> Problem {
        let t = (0..n)
            .map(|_| {
                let s = if rng.below(2) == 0 { rng.below(maxcap) as i64 } else { 0 };
                let k = if rng.below(2) == 0 { rng.below(maxcap) as i64 } else { 0 };
                (s, k)
            })
            .collect();
        let mut e = Vec::with_capacity(m);
        while e.len() < m && n > 1 {
            let i = rng.below(n as u64) as usize;
            let j = rng.below(n as u64) as usize;
            if i == j {
                continue;
            }
            let c = rng.below(maxcap) as i64;
            let r = if rng.below(3) == 0 { 0 } else { rng.below(maxcap) as i64 };
            e.push((i, j, c, r));
        }
        Problem { n, t, e }
    }

    /// A `w × h` 4-connected grid with random t-links and symmetric-ish
    /// n-links, like a segmentation graph.
    pub(crate) fn grid(rng: &mut Rng, w: usize, h: usize, maxcap: u64) -> Problem {
        let n = w * h;
        let t = (0..n)
            .map(|_| {
                let c = rng.below(maxcap) as i64;
                if rng.below(2) == 0 {
                    (c, 0)
                } else {
                    (0, c)
                }
            })
            .collect();
        let mut e = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                if x + 1 < w {
                    e.push((k, k + 1, rng.below(maxcap / 2) as i64, rng.below(maxcap / 2) as i64));
                }
                if y + 1 < h {
                    e.push((k, k + w, rng.below(maxcap / 2) as i64, rng.below(maxcap / 2) as i64));
                }
            }
        }
        Problem { n, t, e }
    }

    pub(crate) fn graph_i64(&self) -> Graph<i64> {
        let mut g = Graph::new();
        g.add_nodes(self.n);
        for (i, &(s, t)) in self.t.iter().enumerate() {
            g.add_tweights(i, s, t).unwrap();
        }
        for &(i, j, c, r) in &self.e {
            g.add_edge(i, j, c, r).unwrap();
        }
        g
    }

    pub(crate) fn graph_f64(&self) -> Graph<f64> {
        let mut g = Graph::new();
        g.add_nodes(self.n);
        for (i, &(s, t)) in self.t.iter().enumerate() {
            g.add_tweights(i, s as f64, t as f64).unwrap();
        }
        for &(i, j, c, r) in &self.e {
            g.add_edge(i, j, c as f64, r as f64).unwrap();
        }
        g
    }

    /// Capacity of the cut whose sink side is `sink(i)`.
    pub(crate) fn cut(&self, sink: impl Fn(usize) -> bool) -> i64 {
        let mut c = 0;
        for (i, &(s, t)) in self.t.iter().enumerate() {
            // Both t-links are present; the min of the two is a constant
            // every cut pays, the rest is paid by the cut side.
            c += if sink(i) { s } else { t };
        }
        for &(i, j, f, r) in &self.e {
            if !sink(i) && sink(j) {
                c += f;
            }
            if sink(i) && !sink(j) {
                c += r;
            }
        }
        c
    }

    /// Minimum cut by enumeration (n ≤ 16).
    pub(crate) fn brute_force(&self) -> i64 {
        assert!(self.n <= 16);
        (0..1u32 << self.n).map(|m| self.cut(|i| (m >> i) & 1 == 1)).min().unwrap()
    }

    /// Max-flow by Edmonds–Karp (shortest augmenting paths by BFS) on an
    /// explicit residual network with source `n` and sink `n + 1`. Written
    /// independently of the crate: adjacency lists of arc indices, no trees.
    pub(crate) fn edmonds_karp(&self) -> i64 {
        let (s, t) = (self.n, self.n + 1);
        let nn = self.n + 2;
        let mut head = Vec::new();
        let mut cap = Vec::new();
        let mut adj = vec![Vec::new(); nn];
        let mut add = |u: usize, v: usize, c: i64, r: i64, adj: &mut Vec<Vec<usize>>| {
            adj[u].push(head.len());
            head.push(v);
            cap.push(c);
            adj[v].push(head.len());
            head.push(u);
            cap.push(r);
        };
        for (i, &(a, b)) in self.t.iter().enumerate() {
            add(s, i, a, 0, &mut adj);
            add(i, t, b, 0, &mut adj);
        }
        for &(i, j, c, r) in &self.e {
            add(i, j, c, r, &mut adj);
        }
        let mut flow = 0;
        loop {
            let mut pred = vec![usize::MAX; nn];
            let mut q = VecDeque::from([s]);
            pred[s] = usize::MAX - 1;
            while let Some(u) = q.pop_front() {
                if u == t {
                    break;
                }
                for &a in &adj[u] {
                    if cap[a] > 0 && pred[head[a]] == usize::MAX {
                        pred[head[a]] = a;
                        q.push_back(head[a]);
                    }
                }
            }
            if pred[t] == usize::MAX {
                return flow;
            }
            let mut b = i64::MAX;
            let mut v = t;
            while v != s {
                let a = pred[v];
                b = b.min(cap[a]);
                v = head[a ^ 1];
            }
            let mut v = t;
            while v != s {
                let a = pred[v];
                cap[a] -= b;
                cap[a ^ 1] += b;
                v = head[a ^ 1];
            }
            flow += b;
        }
    }
}

pub(crate) fn sink_of(g: &Graph<i64>) -> impl Fn(usize) -> bool + '_ {
    move |i| g.what_segment(i) == Segment::Sink
}
