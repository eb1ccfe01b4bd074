//! The paper's energies on superpixels and segmentation given a pose.
//!
//! `E(X, T) = w · Ψ(X, T)` with the joint features (each normalised so the
//! weights have comparable scales, specs/05 §1):
//!
//! | k | `Ψ_k` | normalised by |
//! | --- | --- | --- |
//! | 1 | `Σ_i φ_i(x_i)` (unaries) | `|I|` |
//! | 2 | `Σ_(i,j) ψ_ij [x_i ≠ x_j]` (pairwise) | `|I|` |
//! | 3 | `−f_seg(X, T)` (shape) | `M`, the primitives |
//! | 4 | `−|X ∩ π(T)|` (volume, inside) | `|I|` |
//! | 5 | `−|Xᶜ ∩ πᶜ(T)|` (volume, outside) | `|I|` |
//!
//! The models are the weight patterns: Unary `(w1, 0, 0, 0, 0)`,
//! Unary+Pairwise `(w1, w2, 0, 0, 0)`, Shape `(w1, w2, w3, 0, 0)`, Volume
//! `(w1, …, w5)`; every weight is ≥ 0.

use crf_core::BinaryEnergy;
use geometry::Pose;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::frame::Frame;
use crate::shape::CarModel3d;

/// Number of joint features.
pub const FEATURES: usize = 5;

/// Which of the paper's models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ModelKind {
    /// Unaries only.
    Unary,
    /// Unaries and the pairwise term.
    UnaryPairwise,
    /// … and the shape term.
    Shape,
    /// … and the two volume terms.
    Volume,
}

impl ModelKind {
    /// Which features the model uses.
    pub fn mask(self) -> [bool; FEATURES] {
        match self {
            ModelKind::Unary => [true, false, false, false, false],
            ModelKind::UnaryPairwise => [true, true, false, false, false],
            ModelKind::Shape => [true, true, true, false, false],
            ModelKind::Volume => [true; FEATURES],
        }
    }

    /// Lower-case name (`unary`, `unary_pairwise`, `shape`, `volume`).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Unary => "unary",
            ModelKind::UnaryPairwise => "unary_pairwise",
            ModelKind::Shape => "shape",
            ModelKind::Volume => "volume",
        }
    }
}

/// The weights `w ≥ 0` of the joint features.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights(pub [f64; FEATURES]);

impl Weights {
    /// The No-Seg model: `f_det` alone, weight 1 (its argmax does not
    /// depend on the weight).
    pub const NO_SEG: Weights = Weights([0.0, 0.0, 1.0, 0.0, 0.0]);

    /// Checks `w ≥ 0` and finite.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`].
    pub fn validate(&self) -> Result<()> {
        if self.0.iter().all(|w| w.is_finite() && *w >= 0.0) {
            Ok(())
        } else {
            Err(invalid("weights", format!("{:?} (every weight finite and ≥ 0)", self.0)))
        }
    }

    /// The weights with the features the model does not use set to 0.
    pub fn restricted(&self, kind: ModelKind) -> Weights {
        let m = kind.mask();
        Weights(std::array::from_fn(|k| if m[k] { self.0[k] } else { 0.0 }))
    }

    /// Whether the energy depends on the pose.
    pub fn uses_pose(&self) -> bool {
        self.0[2] > 0.0 || self.0[3] > 0.0 || self.0[4] > 0.0
    }
}

/// The per-superpixel terms a pose contributes: `H2(i)` (paper Eq. 8–11),
/// `|S_i ∩ π(T)|` and `|S_i ∩ πᶜ(T)|` (Eq. 12–13).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseTerms {
    /// `H2(i)`.
    pub h2: Vec<f64>,
    /// `|S_i ∩ π(T)|`.
    pub inside: Vec<u32>,
    /// `|S_i ∩ πᶜ(T)|`.
    pub outside: Vec<u32>,
    /// The projected volume `π(T)` as a pixel mask.
    pub hull: Vec<bool>,
}

impl PoseTerms {
    /// The terms of a pose.
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn new(frame: &Frame, model: &CarModel3d, pose: &Pose) -> Result<PoseTerms> {
        let h2 = model.shape.h2(&frame.map, pose, frame.segmentation.labels(), frame.len())?;
        let hull = model.volume.hull(pose)?.mask.to_bools();
        let inside = frame.segmentation.counts_in_mask(&hull)?;
        let outside = inside.iter().zip(&frame.graph.area).map(|(&i, &a)| a - i).collect();
        Ok(PoseTerms { h2, inside, outside, hull })
    }
}

/// The joint features `Ψ(X, T)` of a superpixel labelling (`terms` for the
/// pose; `None` when the weights do not use it — then `Ψ3..5 = 0`).
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a labelling of the wrong length.
pub fn features(
    frame: &Frame,
    labels: &[bool],
    terms: Option<&PoseTerms>,
    primitives: usize,
) -> Result<[f64; FEATURES]> {
    if labels.len() != frame.len() {
        return Err(invalid(
            "labelling",
            format!("{} labels for {} superpixels", labels.len(), frame.len()),
        ));
    }
    let n = frame.pixels() as f64;
    let m = primitives.max(1) as f64;
    let mut psi = [0.0; FEATURES];
    for (i, &x) in labels.iter().enumerate() {
        psi[0] += frame.unaries[i][usize::from(x)];
        if let Some(t) = terms {
            if x {
                psi[2] -= t.h2[i];
                psi[3] -= t.inside[i] as f64;
            } else {
                psi[4] -= t.outside[i] as f64;
            }
        }
    }
    psi[1] = frame
        .pairs
        .iter()
        .filter(|(a, b, _)| labels[*a as usize] != labels[*b as usize])
        .map(|p| p.2)
        .sum();
    Ok([psi[0] / n, psi[1] / n, psi[2] / m, psi[3] / n, psi[4] / n])
}

/// `E = w · Ψ`.
///
/// # Errors
/// As [`features`].
pub fn energy(
    frame: &Frame,
    labels: &[bool],
    terms: Option<&PoseTerms>,
    primitives: usize,
    w: &Weights,
) -> Result<f64> {
    let psi = features(frame, labels, terms, primitives)?;
    Ok(psi.iter().zip(&w.0).map(|(p, w)| p * w).sum())
}

/// The binary energy of the segmentation given a pose (the pose's terms
/// become unaries: paper Eq. 8–13), plus `extra[i] = [cost of bg, cost of
/// car]` (the loss of loss-augmented inference, say).
///
/// # Errors
/// [`crate::Error::Crf`] for a non-finite term.
pub fn seg_energy(
    frame: &Frame,
    terms: Option<&PoseTerms>,
    primitives: usize,
    w: &Weights,
    extra: Option<&[[f64; 2]]>,
) -> Result<BinaryEnergy> {
    w.validate()?;
    let n = frame.pixels() as f64;
    let m = primitives.max(1) as f64;
    let mut e = BinaryEnergy::new(frame.len());
    for i in 0..frame.len() {
        let mut bg = w.0[0] * frame.unaries[i][0] / n;
        let mut car = w.0[0] * frame.unaries[i][1] / n;
        if let Some(t) = terms {
            car -= w.0[2] * t.h2[i] / m + w.0[3] * t.inside[i] as f64 / n;
            bg -= w.0[4] * t.outside[i] as f64 / n;
        }
        if let Some(x) = extra {
            bg += x[i][0];
            car += x[i][1];
        }
        e.add_unary(i, bg, car)?;
    }
    if w.0[1] > 0.0 {
        for &(a, b, psi) in &frame.pairs {
            e.add_potts(a as usize, b as usize, w.0[1] * psi / n)?;
        }
    }
    Ok(e)
}

/// Segmentation given a pose (or none, for the Unary and Unary+Pairwise
/// models): the exact minimiser by graph cut, with its energy.
///
/// # Errors
/// As [`seg_energy`], and the graph cut's.
pub fn segment_given_pose(
    frame: &Frame,
    terms: Option<&PoseTerms>,
    primitives: usize,
    w: &Weights,
    extra: Option<&[[f64; 2]]>,
) -> Result<(Vec<bool>, f64)> {
    let e = seg_energy(frame, terms, primitives, w, extra)?;
    let mut g = maxflow::Graph::<f64>::new();
    let min = e.minimize(&mut g)?;
    Ok((min.labeling.into_vec(), min.energy))
}
