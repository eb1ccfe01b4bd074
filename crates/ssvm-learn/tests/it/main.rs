//! Integration tests of ssvm-learn on the multiclass toy model: closed-form
//! optima with and without `w ≥ 0`, the duality gap, KKT conditions of the
//! constrained optimum, checkpoints, determinism, and typed errors.
#![allow(clippy::unwrap_used)]

use ssvm_learn::{
    bcfw, bcfw_resume, initial_state, BcfwParams, BcfwState, Error, Example, Multiclass, Sampling,
    StopReason, StructuredModel,
};
use std::ops::ControlFlow;

fn go() -> impl FnMut(&ssvm_learn::Progress<'_>) -> ControlFlow<()> {
    |_| ControlFlow::Continue(())
}

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.f64().max(1e-300), self.f64());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Gaussian classes around random centres.
fn blobs(seed: u64, n: usize, d: usize, k: usize, spread: f64) -> Vec<Example> {
    let mut r = Rng(seed);
    let centres: Vec<Vec<f64>> = (0..k).map(|_| (0..d).map(|_| r.normal()).collect()).collect();
    (0..n)
        .map(|i| {
            let y = i % k;
            (centres[y].iter().map(|c| c + spread * r.normal()).collect(), y)
        })
        .collect()
}

/// Two examples whose objective is `λ/2(a² + b²) + max(0, 1 + b − a)`
/// (both hinges are the same), with `W = [[a], [b]]`. For λ = 1 the
/// optimum is `a = ½, b = −½`, `P* = ¼`; under `w ≥ 0` it is `a = 1, b = 0`,
/// `P* = ½`.
fn closed_form() -> (Multiclass, Vec<Example>) {
    (Multiclass::new(2, 1).unwrap(), vec![(vec![1.0], 0), (vec![-1.0], 1)])
}

#[test]
fn reaches_the_closed_form_optimum() {
    let (m, data) = closed_form();
    let p = BcfwParams {
        lambda: Some(1.0),
        gap_threshold: 1e-10,
        gap_check: 1,
        ..BcfwParams::default()
    };
    let (w, info) = bcfw(&m, &data, &p, go()).unwrap();
    assert_eq!(info.stop, StopReason::Gap);
    assert!((info.last.primal - 0.25).abs() < 1e-6, "{info:?}");
    assert!((w[0] - 0.5).abs() < 1e-3 && (w[1] + 0.5).abs() < 1e-3, "{w:?}");
    // The primal comes down to the optimum.
    let primals: Vec<f64> = info.history.iter().map(|h| h.1.primal).collect();
    assert!(primals.first().unwrap() >= primals.last().unwrap());
    assert!(primals.iter().all(|&p| p >= 0.25 - 1e-9));

    let nn = BcfwParams { nonneg: true, ..p };
    let (w, info) = bcfw(&m, &data, &nn, go()).unwrap();
    assert!((info.last.primal - 0.5).abs() < 1e-6, "{info:?}");
    assert!((w[0] - 1.0).abs() < 1e-3 && w[1].abs() < 1e-3, "{w:?}");
    assert!(w.iter().all(|&v| v >= 0.0));
}

#[test]
fn gap_is_nonnegative_and_falls() {
    let data = blobs(1, 300, 8, 4, 1.2);
    let m = Multiclass::new(4, 8).unwrap();
    for nonneg in [false, true] {
        let p = BcfwParams {
            gap_check: 1,
            max_passes: 60,
            gap_threshold: 0.0,
            nonneg,
            ..BcfwParams::default()
        };
        let (_, info) = bcfw(&m, &data, &p, go()).unwrap();
        let gaps: Vec<f64> = info.history.iter().map(|h| h.1.gap).collect();
        assert_eq!(gaps.len(), 60);
        for (pass, r) in &info.history {
            assert!(r.gap >= -1e-12, "nonneg {nonneg}, pass {pass}: gap {}", r.gap);
            // With an exact oracle the gap is primal − dual.
            assert!((r.gap - (r.primal - r.dual)).abs() < 1e-9, "pass {pass}: {r:?}");
        }
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        assert!(mean(&gaps[50..]) < 0.5 * mean(&gaps[..10]), "nonneg {nonneg}: {gaps:?}");
    }
}

#[test]
fn dual_never_decreases_without_averaging() {
    let data = blobs(2, 200, 6, 3, 1.5);
    let m = Multiclass::new(3, 6).unwrap();
    for (nonneg, minibatch) in [(false, 1), (true, 1), (false, 8), (true, 8)] {
        let p = BcfwParams {
            weighted_averaging: false,
            gap_check: 1,
            max_passes: 30,
            gap_threshold: 0.0,
            nonneg,
            minibatch,
            ..BcfwParams::default()
        };
        let (_, info) = bcfw(&m, &data, &p, go()).unwrap();
        for w in info.history.windows(2) {
            assert!(w[1].1.dual >= w[0].1.dual - 1e-12, "nonneg {nonneg} b {minibatch}: {w:?}");
        }
    }
}

#[test]
fn nonneg_optimum_satisfies_kkt() {
    // Classes whose centres have negative coordinates: the unconstrained
    // optimum needs negative weights.
    let mut data = blobs(3, 120, 3, 3, 0.8);
    for (x, y) in &mut data {
        x[0] -= 2.0 * *y as f64;
    }
    let m = Multiclass::new(3, 3).unwrap();
    let lambda = 0.05;
    let base = BcfwParams {
        lambda: Some(lambda),
        max_passes: 3000,
        gap_check: 10,
        gap_threshold: 1e-7,
        ..BcfwParams::default()
    };
    let (free, _) = bcfw(&m, &data, &base, go()).unwrap();
    assert!(
        free.iter().any(|&v| v < -0.05),
        "the unconstrained optimum has negative weights: {free:?}"
    );

    let p = BcfwParams { nonneg: true, ..base };
    let (w, info) = bcfw(&m, &data, &p, go()).unwrap();
    assert!(w.iter().all(|&v| v >= 0.0), "{w:?}");
    assert!(info.last.gap <= 1e-6, "{info:?}");
    assert!((m.primal(&w, &data, lambda) - info.last.primal).abs() < 1e-12);
    // KKT of min P(w) s.t. w ≥ 0 (P convex): no feasible direction
    // decreases P. Check the coordinate directions and random ones.
    let pw = m.primal(&w, &data, lambda);
    let h = 1e-4;
    let mut r = Rng(9);
    for trial in 0..400 {
        let dir: Vec<f64> = if trial < 2 * w.len() {
            let mut d = vec![0.0; w.len()];
            d[trial / 2] = if trial % 2 == 0 { 1.0 } else { -1.0 };
            d
        } else {
            (0..w.len()).map(|_| r.normal()).collect()
        };
        let moved: Vec<f64> = w.iter().zip(&dir).map(|(a, d)| (a + h * d).max(0.0)).collect();
        let pm = m.primal(&moved, &data, lambda);
        assert!(pm >= pw - 1e-6 * h, "direction {trial}: P drops from {pw} to {pm}");
    }
    // Complementary slackness in the dual form: the constrained optimum is
    // the projection of the unconstrained dual iterate; zero weights are
    // where that iterate is ≤ 0.
    assert!(w.iter().filter(|&&v| v == 0.0).count() >= 1);
}

#[test]
fn reported_primal_matches_the_weights() {
    let data = blobs(4, 400, 10, 5, 1.0);
    let m = Multiclass::new(5, 10).unwrap();
    for averaging in [true, false] {
        let p =
            BcfwParams { max_passes: 25, weighted_averaging: averaging, ..BcfwParams::default() };
        let (w, info) = bcfw(&m, &data, &p, go()).unwrap();
        let direct = m.primal(&w, &data, info.lambda);
        assert!((direct - info.last.primal).abs() < 1e-12, "{direct} vs {}", info.last.primal);
    }
}

fn checkpoint_roundtrip(st: &BcfwState) -> BcfwState {
    serde_json::from_str(&serde_json::to_string(st).unwrap()).unwrap()
}

#[test]
fn resume_from_checkpoint_is_bit_identical() {
    let data = blobs(5, 250, 7, 4, 1.3);
    let m = Multiclass::new(4, 7).unwrap();
    for (sampling, nonneg, minibatch) in [
        (Sampling::Uniform, false, 1),
        (Sampling::Permutation, true, 1),
        (Sampling::Uniform, true, 6),
    ] {
        let p = BcfwParams {
            max_passes: 40,
            gap_check: 5,
            gap_threshold: 0.0,
            sampling,
            nonneg,
            minibatch,
            ..BcfwParams::default()
        };
        let (w_full, info_full) = bcfw(&m, &data, &p, go()).unwrap();

        // Interrupt after pass 17, keeping the checkpoint as JSON.
        let mut saved = None;
        let (_, info_cut) = bcfw(&m, &data, &p, |pr| {
            if pr.pass == 17 {
                saved = Some(serde_json::to_string(pr.state).unwrap());
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert_eq!(info_cut.stop, StopReason::Callback);
        let state: BcfwState = serde_json::from_str(&saved.unwrap()).unwrap();
        assert_eq!(state.passes(), 17);
        assert_eq!(checkpoint_roundtrip(&state), state);
        let (w_res, info_res) = bcfw_resume(&m, &data, &p, state, go()).unwrap();
        assert_eq!(w_res, w_full, "{sampling:?} nonneg {nonneg} b {minibatch}");
        assert_eq!(info_res.last, info_full.last);
        assert_eq!(info_res.history, info_full.history);
        assert_eq!(info_res.iterations, info_full.iterations);
    }
}

#[test]
fn same_weights_on_one_thread_or_many() {
    let data = blobs(6, 300, 9, 3, 1.1);
    let m = Multiclass::new(3, 9).unwrap();
    for minibatch in [1, 5] {
        let p = BcfwParams { max_passes: 15, gap_check: 3, minibatch, ..BcfwParams::default() };
        let run = |t: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            pool.install(|| bcfw(&m, &data, &p, go()).unwrap())
        };
        let (w1, i1) = run(1);
        let (w3, i3) = run(3);
        assert_eq!(w1, w3, "minibatch {minibatch}");
        assert_eq!(i1.history, i3.history);
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let m = Multiclass::new(2, 1).unwrap();
    let empty: Vec<Example> = Vec::new();
    assert_eq!(bcfw(&m, &empty, &BcfwParams::default(), go()).unwrap_err(), Error::EmptyData);
    let (_, data) = closed_form();
    for lambda in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let p = BcfwParams { lambda: Some(lambda), ..BcfwParams::default() };
        assert!(matches!(bcfw(&m, &data, &p, go()), Err(Error::BadLambda { .. })), "{lambda}");
    }
    let p = BcfwParams { minibatch: 0, ..BcfwParams::default() };
    assert!(matches!(bcfw(&m, &data, &p, go()), Err(Error::InvalidParams { .. })));
    // NaN in a feature: caught while training.
    let nan = vec![(vec![f64::NAN], 0), (vec![1.0], 1)];
    assert!(matches!(bcfw(&m, &nan, &BcfwParams::default(), go()), Err(Error::NotFinite { .. })));
    // …and when reading a file, with the line.
    let e = Multiclass::read_text("0 1.0 2.0\n1 nan 3.0\n").unwrap_err();
    assert!(matches!(e, Error::Parse { line: 2, .. }), "{e}");
    let e = Multiclass::read_text("0 1.0 2.0\n1 3.0\n").unwrap_err();
    assert!(matches!(e, Error::Parse { line: 2, .. }), "{e}");
    let e = Multiclass::read_text("x 1.0\n").unwrap_err();
    assert!(matches!(e, Error::Parse { line: 1, .. }), "{e}");
    assert_eq!(Multiclass::read_text("# nothing\n\n").unwrap_err(), Error::EmptyData);
    // A checkpoint from another problem.
    let other = blobs(7, 10, 1, 2, 1.0);
    let st = initial_state(&m, &other, &BcfwParams::default()).unwrap();
    assert!(matches!(
        bcfw_resume(&m, &data, &BcfwParams::default(), st, go()),
        Err(Error::BadCheckpoint { .. })
    ));
}

#[test]
fn read_text_parses_labels_and_features() {
    let (m, data) =
        Multiclass::read_text("# header\n2 0.5 -1\n0 1e-3 4\n\n1 2 2 # comment\n").unwrap();
    assert_eq!((m.classes(), m.features()), (3, 2));
    assert_eq!(data, vec![(vec![0.5, -1.0], 2), (vec![1e-3, 4.0], 0), (vec![2.0, 2.0], 1)]);
    assert_eq!(m.dim(), 6);
}

/// A model whose oracle is poor (it answers the ground truth's neighbour
/// class regardless of the weights): every step still moves to a feasible
/// dual point, so the dual never decreases (without averaging) and stays a
/// lower bound of the exact optimum (weak duality).
#[test]
fn approximate_oracles_do_not_corrupt_learning() {
    struct Sloppy(Multiclass);
    impl StructuredModel for Sloppy {
        type Error = ssvm_learn::Error;
        type Input = Vec<f64>;
        type Output = usize;
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn joint_feature(&self, x: &Vec<f64>, y: &usize, out: &mut [f64]) -> Result<(), Error> {
            self.0.joint_feature(x, y, out)
        }
        fn loss(&self, a: &usize, b: &usize) -> f64 {
            self.0.loss(a, b)
        }
        fn oracle(&self, _: &[f64], _: &Vec<f64>, y: &usize) -> Result<usize, Error> {
            Ok((y + 1) % self.0.classes())
        }
    }
    let data = blobs(8, 100, 4, 3, 1.0);
    let m = Sloppy(Multiclass::new(3, 4).unwrap());
    let p = BcfwParams {
        max_passes: 20,
        gap_check: 1,
        gap_threshold: f64::NEG_INFINITY,
        weighted_averaging: false,
        ..BcfwParams::default()
    };
    let (w, info) = bcfw(&m, &data, &p, go()).unwrap();
    assert!(w.iter().all(|v| v.is_finite()));
    for win in info.history.windows(2) {
        assert!(win[1].1.dual >= win[0].1.dual - 1e-12, "{win:?}");
    }
    let (w_exact, _) = bcfw(&m.0, &data, &BcfwParams { max_passes: 200, ..p }, go()).unwrap();
    let upper = m.0.primal(&w_exact, &data, info.lambda);
    assert!(
        info.last.dual <= upper + 1e-12,
        "dual {} above a primal value {upper}",
        info.last.dual
    );
}

/// A model whose oracle fails on one example stops training with that
/// error, serial and in mini-batches (not a zero feature, not the truth).
#[test]
fn a_failing_oracle_stops_training_with_its_error() {
    #[derive(Debug, PartialEq)]
    enum ModelError {
        Learner(Error),
        Oracle { example: usize },
    }
    impl From<Error> for ModelError {
        fn from(e: Error) -> Self {
            ModelError::Learner(e)
        }
    }
    /// The multiclass model, except that the oracle fails on the input
    /// whose first feature is exactly `bad`.
    struct Failing(Multiclass, f64);
    impl StructuredModel for Failing {
        type Error = ModelError;
        type Input = Vec<f64>;
        type Output = usize;
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn joint_feature(
            &self,
            x: &Vec<f64>,
            y: &usize,
            out: &mut [f64],
        ) -> Result<(), ModelError> {
            Ok(self.0.joint_feature(x, y, out)?)
        }
        fn loss(&self, a: &usize, b: &usize) -> f64 {
            self.0.loss(a, b)
        }
        fn oracle(&self, w: &[f64], x: &Vec<f64>, y: &usize) -> Result<usize, ModelError> {
            if x[0] == self.1 {
                return Err(ModelError::Oracle { example: 17 });
            }
            Ok(self.0.oracle(w, x, y)?)
        }
    }
    let data = blobs(8, 60, 4, 3, 1.0);
    let m = Failing(Multiclass::new(3, 4).unwrap(), data[17].0[0]);
    for minibatch in [1, 4] {
        let p = BcfwParams { max_passes: 5, minibatch, ..BcfwParams::default() };
        let r = bcfw(&m, &data, &p, go());
        assert_eq!(r.err(), Some(ModelError::Oracle { example: 17 }), "minibatch {minibatch}");
    }
    // The learner's own errors come back in the model's type.
    let p = BcfwParams { lambda: Some(-1.0), ..BcfwParams::default() };
    assert!(matches!(bcfw(&m, &data, &p, go()), Err(ModelError::Learner(Error::BadLambda { .. }))));
    // A joint feature that fails is an error too.
    let bad = vec![(vec![0.0; 4], 7usize)];
    let r = bcfw(&m.0, &bad, &BcfwParams::default(), go());
    assert!(matches!(r, Err(Error::InvalidParams { what: "class", .. })), "{r:?}");
}
