//! The structured model the learner trains.

/// A structured prediction model in **energy form**: the prediction for `x`
/// is `argmin_y wᵀΨ(x, y)`, and learning minimises
/// `λ/2·‖w‖² + (1/n)·Σ_i max_y [Δ(y_i, y) − wᵀ(Ψ(x_i, y) − Ψ(x_i, y_i))]`
/// (the structural SVM of the paper, §5; BCFW's score form with `φ = −Ψ`).
///
/// The trait is `Sync` so that oracle calls can run in parallel.
///
/// The joint feature and the oracle are fallible: a model whose inference
/// fails on an example returns its own error, and [`bcfw`](crate::bcfw)
/// stops and returns it (never a made-up answer). The error type must hold
/// the learner's own errors too (`From<ssvm_learn::Error>`).
pub trait StructuredModel: Sync {
    /// What the model can fail with (and what training returns).
    type Error: From<crate::Error> + Send;
    /// An input (an image with its superpixels, say).
    type Input: Sync;
    /// An output (a segmentation, a pose, a class).
    type Output: Clone + Send + Sync;

    /// Length of the joint feature and of the weights.
    fn dim(&self) -> usize;

    /// Writes the joint feature `Ψ(x, y)` into `out` (length [`dim`](Self::dim)).
    ///
    /// # Errors
    /// The model's own.
    fn joint_feature(
        &self,
        x: &Self::Input,
        y: &Self::Output,
        out: &mut [f64],
    ) -> Result<(), Self::Error>;

    /// The task loss `Δ(y_true, y) ≥ 0`, zero at `y = y_true`.
    fn loss(&self, y_true: &Self::Output, y: &Self::Output) -> f64;

    /// The loss-augmented oracle: `argmin_y wᵀΨ(x, y) − Δ(y_true, y)`.
    /// It may be approximate (a branch-and-bound cell centre, say): the
    /// learner compares its answer with `y_true` and keeps the more
    /// violated of the two, so a poor answer slows learning but does not
    /// corrupt it.
    ///
    /// # Errors
    /// The model's own.
    fn oracle(
        &self,
        w: &[f64],
        x: &Self::Input,
        y_true: &Self::Output,
    ) -> Result<Self::Output, Self::Error>;
}
