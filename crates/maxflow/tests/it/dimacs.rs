//! The DIMACS reader and writer, on the committed fixture and on broken
//! inputs.

use crate::util::{Problem, Rng};
use maxflow::{Dimacs, DimacsArc, Error};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/maxflow").join(name)
}

/// `fixtures/maxflow/grid_30x20.max` (made by `gen_grid.py`): its flow,
/// 9618, was computed by PyMaxflow 1.3.2 (`peer_maxflow.py`).
#[test]
fn fixture_has_the_peers_flow_value() {
    let text = std::fs::read_to_string(fixture("grid_30x20.max")).expect("fixture is committed");
    let d = Dimacs::read(text.as_bytes()).unwrap();
    assert_eq!(d.nodes, 602);
    assert_eq!((d.source, d.sink), (600, 601));
    let mut g = d.to_graph().unwrap();
    assert_eq!(g.maxflow(), 9618);
    // The same from the independent algorithm on the unmerged arcs.
    let n = d.nodes - 2;
    let mut p = Problem { n, t: vec![(0, 0); n], e: Vec::new() };
    for a in &d.arcs {
        let (u, v) = (a.from as usize, a.to as usize);
        match (u == 600, v == 601) {
            (true, _) => p.t[v].0 += a.cap,
            (_, true) => p.t[u].1 += a.cap,
            _ => p.e.push((u, v, a.cap, 0)),
        }
    }
    assert_eq!(p.edmonds_karp(), 9618);
}

#[test]
fn write_then_read_round_trips() {
    let mut rng = Rng(77);
    for _ in 0..20 {
        let n = 3 + rng.below(50) as usize;
        let arcs = (0..rng.below(200))
            .map(|_| DimacsArc {
                from: rng.below(n as u64) as u32,
                to: rng.below(n as u64) as u32,
                cap: rng.below(1_000_000) as i64,
            })
            .collect();
        let d = Dimacs { nodes: n, source: 0, sink: (n - 1) as u32, arcs };
        let mut buf = Vec::new();
        d.write(&mut buf).unwrap();
        assert_eq!(Dimacs::read(buf.as_slice()).unwrap(), d);
    }
}

#[test]
fn terminal_arcs_self_loops_and_merging() {
    // 1 = s, 4 = t. Arcs into s, out of t and self-loops carry no flow;
    // s → t is direct flow; 2 ⇄ 3 parallel arcs merge.
    let text = "c test\np max 4 9\nn 1 s\nn 4 t\na 1 2 5\na 2 3 2\na 2 3 1\na 3 2 7\n\
                a 3 4 9\na 2 1 4\na 4 3 8\na 2 2 3\na 1 4 6\n";
    let d = Dimacs::read(text.as_bytes()).unwrap();
    let mut g = d.to_graph().unwrap();
    assert_eq!(g.graph.edge_count(), 1);
    assert_eq!(g.maxflow(), 3 + 6);
    assert_eq!(g.node_of, vec![None, Some(0), Some(1), None]);
}

fn read_err(text: &str) -> (usize, String) {
    match Dimacs::read(text.as_bytes()) {
        Err(Error::Dimacs { line, message }) => (line, message),
        other => panic!("expected a DIMACS error for {text:?}, got {other:?}"),
    }
}

#[test]
fn malformed_files_name_the_line() {
    let ok = "p max 3 1\nn 1 s\nn 3 t\na 1 2 5\n";
    assert!(Dimacs::read(ok.as_bytes()).is_ok());
    let cases = [
        ("p max 3 1\nn 1 s\nn 3 t\na 1 2 x\n", 4, "capacity"),
        ("p max 3 1\nn 1 s\nn 3 t\na 1 4 5\n", 4, "out of range"),
        ("p max 3 1\nn 1 s\nn 3 t\na 1 2 -5\n", 4, "negative"),
        ("p min 3 1\n", 1, "not `max`"),
        ("a 1 2 5\n", 1, "before the problem line"),
        ("p max 3 1\np max 3 1\n", 2, "second problem"),
        ("p max 3 1\nn 1 s\nn 2 s\n", 3, "twice"),
        ("p max 3 1\nn 1 q\n", 2, "not s or t"),
        ("p max 3 1\nn 1 s\nn 3 t\nx 1 2 5\n", 4, "unknown line type"),
        ("p max 3 1\nn 1 s\nn 3 t\na 1 2 5 6\n", 4, "extra"),
        ("p max 3 2\nn 1 s\nn 3 t\na 1 2 5\n", 0, "announces 2 arcs"),
        ("p max 3 1\nn 1 s\na 1 2 5\n", 0, "no sink"),
        ("p max 3 0\nn 1 s\nn 1 t\n", 0, "same node"),
        ("c only comments\n", 0, "no problem line"),
        ("p max 3 1\nn 1 s\nn 3 t\na 1 2 99999999999999999999\n", 4, "capacity"),
    ];
    for (text, line, needle) in cases {
        let (l, msg) = read_err(text);
        assert_eq!(l, line, "{text:?}: {msg}");
        assert!(msg.contains(needle), "{text:?}: `{msg}` lacks `{needle}`");
    }
}

#[test]
fn truncated_and_mangled_files_never_panic() {
    let text = std::fs::read_to_string(fixture("grid_30x20.max")).unwrap();
    let bytes = text.as_bytes();
    let mut rng = Rng(5);
    for _ in 0..300 {
        let mut b = bytes[..rng.below(bytes.len() as u64) as usize].to_vec();
        if !b.is_empty() && rng.below(2) == 0 {
            let k = rng.below(b.len() as u64) as usize;
            b[k] = b"0123456789 -apnst\nx"[rng.below(19) as usize];
        }
        if let Ok(d) = Dimacs::read(b.as_slice()) {
            let _ = d.to_graph().map(|mut g| g.maxflow());
        }
    }
}
