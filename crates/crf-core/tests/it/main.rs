//! Integration tests of crf-core with a brute-force s-t graph as the toy
//! solver: the reduction preserves every labelling's energy, and the
//! minimiser finds the brute-force optimum.
#![allow(clippy::unwrap_used)]

use crf_core::{BinaryEnergy, Error, Labeling, StGraph};
use proptest::prelude::*;

/// An s-t graph that keeps its terms and finds the minimum cut by trying
/// every cut. Only for ≤ 16 nodes.
#[derive(Default)]
struct BruteGraph {
    n: usize,
    t: Vec<(f64, f64)>,
    e: Vec<(usize, usize, f64, f64)>,
    best: u32,
}

impl BruteGraph {
    /// Capacity of the cut whose sink side is the set bits of `m`.
    fn cut(&self, m: u32) -> f64 {
        let sink = |i: usize| (m >> i) & 1 == 1;
        let mut c = 0.0;
        for (i, &(s, t)) in self.t.iter().enumerate() {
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
}

impl StGraph for BruteGraph {
    fn reset(&mut self, n: usize) {
        *self = BruteGraph { n, t: vec![(0.0, 0.0); n], ..BruteGraph::default() };
    }
    fn add_tweights(&mut self, i: usize, s: f64, t: f64) {
        self.t[i].0 += s;
        self.t[i].1 += t;
    }
    fn add_edge(&mut self, i: usize, j: usize, c: f64, r: f64) {
        assert!(c >= 0.0 && r >= 0.0, "the reduction writes non-negative capacities");
        self.e.push((i, j, c, r));
    }
    fn maxflow(&mut self) -> f64 {
        self.best =
            (0..1u32 << self.n).min_by(|&a, &b| self.cut(a).total_cmp(&self.cut(b))).unwrap();
        self.cut(self.best)
    }
    fn is_sink(&self, i: usize) -> bool {
        (self.best >> i) & 1 == 1
    }
}

fn labeling_of(m: u32, n: usize) -> Labeling {
    Labeling::from((0..n).map(|i| (m >> i) & 1 == 1).collect::<Vec<_>>())
}

/// Random energies over ≤ 12 sites: unaries in [−10, 10], Potts weights in
/// [0, 5] and submodular tables (a random table whose E01 is raised just
/// enough when it is not submodular).
fn energy_strategy() -> impl Strategy<Value = BinaryEnergy> {
    (1usize..=12).prop_flat_map(|n| {
        let unary = proptest::collection::vec((-10.0f64..10.0, -10.0f64..10.0), n);
        let pairs = proptest::collection::vec(
            (0..n, 0..n, any::<bool>(), proptest::array::uniform4(-5.0f64..5.0)),
            0..3 * n,
        );
        (Just(n), unary, pairs, -3.0f64..3.0).prop_map(|(n, unary, pairs, c)| {
            let mut e = BinaryEnergy::new(n);
            e.add_constant(c).unwrap();
            for (i, (a, b)) in unary.into_iter().enumerate() {
                e.add_unary(i, a, b).unwrap();
            }
            for (i, j, potts, [a, mut b, c, d]) in pairs {
                if i == j {
                    continue;
                }
                if potts {
                    e.add_potts(i, j, a.abs()).unwrap();
                } else {
                    // Raise E01 until the table is submodular in floating point.
                    while a + d - b - c > 0.0 {
                        b = (a + d - c).max(b.next_up());
                    }
                    e.add_pairwise(i, j, [[a, b], [c, d]]).unwrap();
                }
            }
            e
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn reduction_preserves_every_energy(e in energy_strategy()) {
        let mut g = BruteGraph::default();
        let (c, _) = e.build_graph(&mut g);
        for m in 0..1u32 << e.len() {
            let x = labeling_of(m, e.len());
            let direct = e.energy(&x).unwrap();
            let via_cut = c + g.cut(m);
            prop_assert!((direct - via_cut).abs() <= 1e-9 * (1.0 + direct.abs()),
                "labelling {m:b}: energy {direct}, cut + constant {via_cut}");
        }
    }

    #[test]
    fn minimum_equals_brute_force(e in energy_strategy()) {
        let min = e.minimize(&mut BruteGraph::default()).unwrap();
        let best = (0..1u32 << e.len())
            .map(|m| e.energy(&labeling_of(m, e.len())).unwrap())
            .fold(f64::INFINITY, f64::min);
        prop_assert!((min.energy - best).abs() <= 1e-9 * (1.0 + best.abs()));
        prop_assert!((min.info.flow + min.info.constant - min.energy).abs() <= 1e-9 * (1.0 + best.abs()));
    }
}

#[test]
fn bad_terms_are_typed_errors() {
    let mut e = BinaryEnergy::new(3);
    assert_eq!(e.add_unary(3, 0.0, 0.0), Err(Error::SiteOutOfRange { site: 3, len: 3 }));
    assert!(matches!(e.add_unary(0, f64::NAN, 0.0), Err(Error::NotFinite { .. })));
    assert!(matches!(e.add_potts(0, 1, f64::INFINITY), Err(Error::NotFinite { .. })));
    assert_eq!(e.add_potts(1, 1, 1.0), Err(Error::SelfLoop { site: 1 }));
    assert!(matches!(e.add_potts(0, 1, -1.0), Err(Error::NegativeWeight { .. })));
    let r = e.add_pairwise(0, 2, [[1.0, 0.0], [0.0, 1.0]]);
    assert!(matches!(r, Err(Error::NotSubmodular { i: 0, j: 2, excess }) if excess == 2.0));
    assert!(e.add_pairwise(0, 2, [[0.0, 1.0], [1.0, 0.0]]).is_ok());
    assert!(e.pairwise().len() == 1, "failed terms are not added");
    let r = e.energy(&Labeling::zeros(2));
    assert_eq!(r, Err(Error::LengthMismatch { expected: 3, got: 2 }));
    let msg = Error::NotSubmodular { i: 0, j: 2, excess: 2.0 }.to_string();
    assert!(msg.contains("(0, 2)") && msg.contains("not submodular"), "{msg}");
}

#[test]
fn empty_energy_minimises_to_the_constant() {
    let mut e = BinaryEnergy::new(0);
    e.add_constant(2.5).unwrap();
    let m = e.minimize(&mut BruteGraph::default()).unwrap();
    assert!(m.labeling.is_empty());
    assert_eq!(m.energy, 2.5);
}
