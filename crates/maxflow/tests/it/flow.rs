//! Flow values against brute force and Edmonds–Karp, and flow = cut.

use crate::util::{sink_of, Problem, Rng};
use maxflow::{Error, Graph, Segment};

#[test]
fn equals_brute_force_on_tiny_graphs() {
    let mut rng = Rng(0xc0ffee);
    for round in 0..3000 {
        let n = 1 + rng.below(12) as usize;
        let m = rng.below(3 * n as u64 + 1) as usize;
        let p = Problem::random(&mut rng, n, m, 20);
        let mut g = p.graph_i64();
        let flow = g.maxflow();
        assert_eq!(flow, p.brute_force(), "round {round}: {p:?}");
        assert_eq!(p.cut(sink_of(&g)), flow, "round {round}: cut of the result");
        let mut gf = p.graph_f64();
        assert_eq!(gf.maxflow(), flow as f64, "round {round}: f64 capacities");
    }
}

#[test]
fn equals_edmonds_karp_on_larger_graphs() {
    let mut rng = Rng(0xbeef_cafe);
    for round in 0..40 {
        let p = if round % 2 == 0 {
            let w = 5 + rng.below(60) as usize;
            let h = 5 + rng.below(40) as usize;
            Problem::grid(&mut rng, w, h, 100)
        } else {
            let n = 50 + rng.below(3000) as usize;
            Problem::random(&mut rng, n, 3 * n, 1000)
        };
        let mut g = p.graph_i64();
        let flow = g.maxflow();
        assert_eq!(flow, p.edmonds_karp(), "round {round}: n = {}", p.n);
        assert_eq!(p.cut(sink_of(&g)), flow, "round {round}: cut of the result");
        let mut gf = p.graph_f64();
        let ff = gf.maxflow();
        assert!((ff - flow as f64).abs() < 1e-6, "round {round}: f64 {ff} vs {flow}");
    }
}

#[test]
fn fractional_capacities() {
    // f64 capacities that are not integers: compare with a scaled integer
    // problem (capacities multiples of 1/8 are exact in binary).
    let mut rng = Rng(99);
    for _ in 0..200 {
        let n = 2 + rng.below(30) as usize;
        let p = Problem::random(&mut rng, n, 60, 64);
        let mut g = Graph::<f64>::new();
        g.add_nodes(p.n);
        for (i, &(s, t)) in p.t.iter().enumerate() {
            g.add_tweights(i, s as f64 / 8.0, t as f64 / 8.0).unwrap();
        }
        for &(i, j, c, r) in &p.e {
            g.add_edge(i, j, c as f64 / 8.0, r as f64 / 8.0).unwrap();
        }
        assert_eq!(g.maxflow() * 8.0, p.graph_i64().maxflow() as f64);
    }
}

#[test]
fn continuing_after_more_tweights_matches_a_fresh_graph() {
    let mut rng = Rng(4242);
    for _ in 0..100 {
        let mut p = Problem::grid(&mut rng, 12, 9, 60);
        let mut g = p.graph_i64();
        let f1 = g.maxflow();
        assert_eq!(g.maxflow(), f1, "a second call finds nothing new");
        for _ in 0..10 {
            let i = rng.below(p.n as u64) as usize;
            let (s, t) = (rng.below(40) as i64, rng.below(40) as i64);
            g.add_tweights(i, s, t).unwrap();
            p.t[i].0 += s;
            p.t[i].1 += t;
        }
        assert_eq!(g.maxflow(), p.edmonds_karp());
    }
}

#[test]
fn negative_tweights_only_matter_through_their_difference() {
    let mut g = Graph::<i64>::new();
    assert_eq!((g.add_node(), g.add_node()), (0, 1));
    g.add_tweights(0, -3, -10).unwrap(); // same as (7, 0) with constant −10
    g.add_tweights(1, 0, 5).unwrap();
    g.add_edge(0, 1, 4, 0).unwrap();
    assert_eq!(g.maxflow(), -10 + 4);
    assert_eq!(g.what_segment(0), Segment::Source);
    assert_eq!(g.what_segment(1), Segment::Sink);
}

#[test]
fn bad_edges_are_typed_errors() {
    let mut g = Graph::<f64>::new();
    g.add_nodes(2);
    assert!(matches!(g.add_edge(0, 2, 1.0, 1.0), Err(Error::NodeOutOfRange { node: 2, len: 2 })));
    assert!(matches!(g.add_edge(1, 1, 1.0, 1.0), Err(Error::SelfLoop { node: 1 })));
    assert!(matches!(g.add_edge(0, 1, -1.0, 1.0), Err(Error::BadCapacity { .. })));
    assert!(matches!(g.add_edge(0, 1, f64::NAN, 1.0), Err(Error::BadCapacity { .. })));
    assert!(matches!(g.add_edge(0, 1, 1.0, f64::INFINITY), Err(Error::BadCapacity { .. })));
    assert!(matches!(g.add_tweights(0, f64::NAN, 0.0), Err(Error::BadCapacity { .. })));
    assert!(matches!(g.add_tweights(5, 1.0, 0.0), Err(Error::NodeOutOfRange { .. })));
    assert_eq!(g.edge_count(), 0, "rejected edges are not added");
    let msg = g.add_edge(0, 1, -2.0, 0.0).unwrap_err().to_string();
    assert!(msg.contains("edge 0 -> 1") && msg.contains("-2"), "{msg}");
}
