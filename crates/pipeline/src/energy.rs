//! The paper's energies on superpixels and segmentation given a pose.
//!
//! `E(X, T) = w · Ψ(X, T)` with the joint features (each normalised so the
//! weights have comparable scales, specs/05 §1):
//!
//! | term | `Ψ` | normalised by |
//! | --- | --- | --- |
//! | `unary` | `Σ_i φ_i(x_i)` | `|I|` |
//! | `pairwise` | `Σ_(i,j) ψ_ij [x_i ≠ x_j]` | `|I|` |
//! | `shape` | `−f_seg(X, T)` | `M`, the primitives |
//! | `volume_in` | `−|X ∩ π(T)|` | `|I|` |
//! | `volume_out` | `−|Xᶜ ∩ πᶜ(T)|` | `|I|` |
//! | `colour` | `Σ_p −ln p(z_p | x_p)`, the image's own colour mixtures | `|I|` |
//!
//! The colour term is not the paper's: it is GrabCut's data term, fitted
//! on the image inside a car box ([`crate::Frame::fit_colour`]); without a
//! fitted colour model it is 0. With one, superpixels mostly outside the
//! box may not be car (the box as a constraint, as in GrabCut).
//!
//! The models are the weight patterns: Unary (`unary`), Unary+Pairwise
//! (`+ pairwise`), Shape (`+ shape`), Volume (every term); every weight is
//! ≥ 0. The normalisation lives in [`Scale`] and the per-superpixel
//! contribution in [`Features::site`], once: the features, the graph cut's
//! unaries and the pose objective's score all go through them.

use crf_core::BinaryEnergy;
use geometry::Pose;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::frame::Frame;
use crate::labels::{PixelMask, SuperpixelLabels};
use crate::shape::CarModel3d;

/// Number of joint features.
pub const FEATURES: usize = 6;

/// The cost added to a superpixel outside the car box for being car: far
/// above any sum of the normalised terms, so the cut never pays it.
const OUTSIDE_BOX: f64 = 1e6;

/// Which of the paper's models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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
    /// The four models, in the paper's order.
    pub const ALL: [ModelKind; 4] =
        [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume];

    /// Lower-case name (`unary`, `unary_pairwise`, `shape`, `volume`).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Unary => "unary",
            ModelKind::UnaryPairwise => "unary_pairwise",
            ModelKind::Shape => "shape",
            ModelKind::Volume => "volume",
        }
    }

    /// The model of a name (as [`ModelKind::name`] gives).
    pub fn from_name(name: &str) -> Option<ModelKind> {
        ModelKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// One value per term of the energy: the weights `w`, or the joint
/// features `Ψ` of a labelling and pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Terms {
    /// The unaries' term.
    pub unary: f64,
    /// The contrast-sensitive pairwise term.
    pub pairwise: f64,
    /// The shape term (projected wireframe against HOG inside the car).
    pub shape: f64,
    /// The volume term inside the car: the projected hull against the car.
    pub volume_in: f64,
    /// The volume term outside: the hull's complement against the background.
    pub volume_out: f64,
    /// The image-specific colour term (0 without a fitted colour model).
    pub colour: f64,
}

/// The weights `w ≥ 0` of the joint features.
pub type Weights = Terms;

/// The joint features `Ψ(X, T)`, normalised.
pub type Features = Terms;

/// The two serde forms of [`Terms`]: the named one (what is written) and
/// the positional array of models written before the terms had names.
#[derive(Deserialize)]
#[serde(untagged)]
enum TermsForm {
    Named {
        unary: f64,
        pairwise: f64,
        shape: f64,
        volume_in: f64,
        volume_out: f64,
        #[serde(default)]
        colour: f64,
    },
    Array([f64; 5]),
}

impl<'de> Deserialize<'de> for Terms {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        Ok(match TermsForm::deserialize(d)? {
            TermsForm::Named { unary, pairwise, shape, volume_in, volume_out, colour } => {
                Terms { unary, pairwise, shape, volume_in, volume_out, colour }
            }
            TermsForm::Array([unary, pairwise, shape, volume_in, volume_out]) => {
                Terms { unary, pairwise, shape, volume_in, volume_out, colour: 0.0 }
            }
        })
    }
}

impl Terms {
    /// The No-Seg model: `f_det` alone, weight 1 (its argmax does not
    /// depend on the weight).
    pub const NO_SEG: Weights = Terms {
        unary: 0.0,
        pairwise: 0.0,
        shape: 1.0,
        volume_in: 0.0,
        volume_out: 0.0,
        colour: 0.0,
    };

    /// The terms in the order of the paper's `Ψ`, then the colour term
    /// (the learner's vectors).
    pub fn to_array(&self) -> [f64; FEATURES] {
        [self.unary, self.pairwise, self.shape, self.volume_in, self.volume_out, self.colour]
    }

    /// The terms from the paper's order, then the colour term.
    pub fn from_array(a: [f64; FEATURES]) -> Terms {
        Terms {
            unary: a[0],
            pairwise: a[1],
            shape: a[2],
            volume_in: a[3],
            volume_out: a[4],
            colour: a[5],
        }
    }

    /// The paper's five terms, the colour term 0.
    pub fn paper(a: [f64; 5]) -> Terms {
        let [unary, pairwise, shape, volume_in, volume_out] = a;
        Terms { unary, pairwise, shape, volume_in, volume_out, colour: 0.0 }
    }

    /// The terms of a learner's vector, missing entries 0.
    pub fn from_slice(w: &[f64]) -> Terms {
        Terms::from_array(std::array::from_fn(|k| w.get(k).copied().unwrap_or(0.0)))
    }

    /// `Σ_k a_k · b_k`.
    pub fn dot(&self, o: &Terms) -> f64 {
        self.unary * o.unary
            + self.pairwise * o.pairwise
            + self.shape * o.shape
            + self.volume_in * o.volume_in
            + self.volume_out * o.volume_out
            + self.colour * o.colour
    }

    /// Every term through `f`.
    pub fn map(&self, f: impl Fn(f64) -> f64) -> Terms {
        Terms::from_array(self.to_array().map(f))
    }

    /// Checks `w ≥ 0` and finite.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`].
    pub fn validate(&self) -> Result<()> {
        if self.to_array().iter().all(|w| w.is_finite() && *w >= 0.0) {
            Ok(())
        } else {
            Err(invalid("weights", format!("{self:?} (every weight finite and ≥ 0)")))
        }
    }

    /// The terms with those the model does not use set to 0 (the unary
    /// and colour terms are every model's).
    pub fn restricted(&self, kind: ModelKind) -> Terms {
        let (p, s, v) = match kind {
            ModelKind::Unary => (false, false, false),
            ModelKind::UnaryPairwise => (true, false, false),
            ModelKind::Shape => (true, true, false),
            ModelKind::Volume => (true, true, true),
        };
        let keep = |on: bool, x: f64| if on { x } else { 0.0 };
        Terms {
            unary: self.unary,
            pairwise: keep(p, self.pairwise),
            shape: keep(s, self.shape),
            volume_in: keep(v, self.volume_in),
            volume_out: keep(v, self.volume_out),
            colour: self.colour,
        }
    }

    /// Only the pose-dependent terms (shape and volume; the others are
    /// constant in `T`).
    pub fn pose_part(&self) -> Terms {
        Terms { unary: 0.0, pairwise: 0.0, colour: 0.0, ..*self }
    }

    /// Whether the energy depends on the pose.
    pub fn uses_pose(&self) -> bool {
        self.shape > 0.0 || self.volume_in > 0.0 || self.volume_out > 0.0
    }

    /// The features of the pose terms alone: `f/M`, `v_in/|I|`,
    /// `v_out/|I|` (with the signs of a score: larger is better).
    pub fn pose_score(scale: &Scale, shape: f64, volume_in: f64, volume_out: f64) -> Terms {
        Terms {
            shape: shape / scale.primitives,
            volume_in: volume_in / scale.pixels,
            volume_out: volume_out / scale.pixels,
            ..Terms::default()
        }
    }

    /// The features one superpixel contributes with label `car`: its unary
    /// and colour costs (`[bg, car]` each), and (with the pose's terms)
    /// `−H2(i)/M` and `−|S_i ∩ π|/|I|` when it is car, `−|S_i ∩ πᶜ|/|I|`
    /// when it is background.
    pub fn site(
        scale: &Scale,
        unary: [f64; 2],
        colour: [f64; 2],
        terms: Option<&PoseTerms>,
        i: usize,
        car: bool,
    ) -> Terms {
        let l = usize::from(car);
        let mut f = Terms {
            unary: unary[l] / scale.pixels,
            colour: colour[l] / scale.pixels,
            ..Terms::default()
        };
        if let Some(t) = terms {
            if car {
                f.shape = -t.h2[i] / scale.primitives;
                f.volume_in = -f64::from(t.inside[i]) / scale.pixels;
            } else {
                f.volume_out = -f64::from(t.outside[i]) / scale.pixels;
            }
        }
        f
    }
}

impl std::ops::Add for Terms {
    type Output = Terms;
    fn add(self, o: Terms) -> Terms {
        Terms {
            unary: self.unary + o.unary,
            pairwise: self.pairwise + o.pairwise,
            shape: self.shape + o.shape,
            volume_in: self.volume_in + o.volume_in,
            volume_out: self.volume_out + o.volume_out,
            colour: self.colour + o.colour,
        }
    }
}

/// The normalisers of the terms: `|I|` (pixels) for the unary, pairwise and
/// volume terms, `M` (the wireframe's primitives) for the shape term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// `|I|`.
    pub pixels: f64,
    /// `M` (at least 1).
    pub primitives: f64,
}

impl Scale {
    /// The normalisers of a frame with a model of `primitives` primitives.
    pub fn new(frame: &Frame, primitives: usize) -> Scale {
        Scale { pixels: frame.pixels() as f64, primitives: primitives.max(1) as f64 }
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
    pub hull: PixelMask,
    /// `M`, the primitives of the model (the shape term's normaliser).
    pub primitives: usize,
    /// The frame's view prior at the pose ([`crate::Frame::view`]; 0
    /// without one): the energy subtracts it, as the pose score adds it.
    pub view: f64,
}

impl PoseTerms {
    /// The terms of a pose.
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn new(frame: &Frame, model: &CarModel3d, pose: &Pose) -> Result<PoseTerms> {
        let h2 = model.shape.h2(&frame.map, pose, frame.segmentation.labels(), frame.len())?;
        let (w, h) = frame.image.dimensions();
        let hull = PixelMask::new(w, h, model.volume.hull(pose)?.mask.to_bools())?;
        let inside = frame.segmentation.counts_in_mask(&hull)?;
        let outside = inside.iter().zip(&frame.graph.area).map(|(&i, &a)| a - i).collect();
        let view = frame.view_score(pose.azimuth);
        Ok(PoseTerms { h2, inside, outside, hull, primitives: model.primitives(), view })
    }
}

/// The normalisers for a frame and (optional) pose terms.
fn scale_of(frame: &Frame, terms: Option<&PoseTerms>) -> Scale {
    Scale::new(frame, terms.map_or(1, |t| t.primitives))
}

/// The joint features `Ψ(X, T)` of a superpixel labelling (`terms` for the
/// pose; `None` when the weights do not use it — then the pose terms are 0).
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a labelling of the wrong length.
pub fn features(
    frame: &Frame,
    labels: &SuperpixelLabels,
    terms: Option<&PoseTerms>,
) -> Result<Features> {
    if labels.len() != frame.len() {
        return Err(invalid(
            "labelling",
            format!("{} labels for {} superpixels", labels.len(), frame.len()),
        ));
    }
    let scale = scale_of(frame, terms);
    let mut psi = Features::default();
    for (i, &x) in labels.iter().enumerate() {
        psi = psi + Features::site(&scale, frame.unaries[i], frame.colour_cost(i), terms, i, x);
    }
    psi.pairwise = frame
        .pairs
        .iter()
        .filter(|(a, b, _)| labels[*a as usize] != labels[*b as usize])
        .map(|p| p.2)
        .sum::<f64>()
        / scale.pixels;
    Ok(psi)
}

/// `E = w · Ψ`.
///
/// # Errors
/// As [`features`].
pub fn energy(
    frame: &Frame,
    labels: &SuperpixelLabels,
    terms: Option<&PoseTerms>,
    w: &Weights,
) -> Result<f64> {
    Ok(w.dot(&features(frame, labels, terms)?) - terms.map_or(0.0, |t| t.view))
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
    w: &Weights,
    extra: Option<&[[f64; 2]]>,
) -> Result<BinaryEnergy> {
    w.validate()?;
    let scale = scale_of(frame, terms);
    let mut e = BinaryEnergy::new(frame.len());
    for i in 0..frame.len() {
        let colour = frame.colour_cost(i);
        let site = |car| w.dot(&Features::site(&scale, frame.unaries[i], colour, terms, i, car));
        let (mut bg, mut car) = (site(false), site(true));
        if !frame.may_be_car(i) {
            car += OUTSIDE_BOX;
        }
        if let Some(x) = extra {
            bg += x[i][0];
            car += x[i][1];
        }
        e.add_unary(i, bg, car)?;
    }
    if w.pairwise > 0.0 {
        for &(a, b, psi) in &frame.pairs {
            e.add_potts(a as usize, b as usize, w.pairwise * psi / scale.pixels)?;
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
    w: &Weights,
    extra: Option<&[[f64; 2]]>,
) -> Result<(SuperpixelLabels, f64)> {
    let e = seg_energy(frame, terms, w, extra)?;
    let mut g = maxflow::Graph::<f64>::new();
    let min = e.minimize(&mut g)?;
    Ok((min.labeling.into_vec().into(), min.energy))
}
