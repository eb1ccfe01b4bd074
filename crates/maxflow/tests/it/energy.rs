//! crf-core energies minimised through the Boykov–Kolmogorov graph equal
//! the brute-force minimum.

use crf_core::{BinaryEnergy, Labeling};
use maxflow::Graph;
use proptest::prelude::*;

fn energy_strategy() -> impl Strategy<Value = BinaryEnergy> {
    (1usize..=12).prop_flat_map(|n| {
        let unary = proptest::collection::vec((-10.0f64..10.0, -10.0f64..10.0), n);
        let pairs = proptest::collection::vec(
            (0..n, 0..n, any::<bool>(), proptest::array::uniform4(-5.0f64..5.0)),
            0..3 * n,
        );
        (Just(n), unary, pairs).prop_map(|(n, unary, pairs)| {
            let mut e = BinaryEnergy::new(n);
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
    fn graph_cut_minimum_equals_brute_force(e in energy_strategy()) {
        let mut g = Graph::<f64>::new();
        let min = e.minimize(&mut g).unwrap();
        let n = e.len();
        let best = (0..1u32 << n)
            .map(|m| e.energy(&Labeling::from((0..n).map(|i| (m >> i) & 1 == 1).collect::<Vec<_>>())).unwrap())
            .fold(f64::INFINITY, f64::min);
        prop_assert!((min.energy - best).abs() <= 1e-9 * (1.0 + best.abs()),
            "graph cut {} vs brute force {best}", min.energy);
        prop_assert!((min.info.flow + min.info.constant - min.energy).abs() <= 1e-9 * (1.0 + best.abs()));
    }
}

#[test]
fn a_graph_is_reusable_across_energies() {
    let mut g = Graph::<f64>::new();
    let mut e = BinaryEnergy::new(2);
    e.add_unary(0, 0.0, 1.0).unwrap();
    e.add_unary(1, 1.0, 0.0).unwrap();
    assert_eq!(e.minimize(&mut g).unwrap().labeling.as_slice(), &[false, true]);
    let mut e2 = BinaryEnergy::new(3);
    e2.add_unary(2, 5.0, 0.0).unwrap();
    e2.add_potts(0, 2, 10.0).unwrap();
    let m = e2.minimize(&mut g).unwrap();
    assert_eq!(m.labeling.as_slice(), &[true, false, true]);
    assert_eq!(m.energy, 0.0);
}
