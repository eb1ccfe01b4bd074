//! The unary model: training, prediction, the paper's unaries and the
//! versioned JSON file.

use image::RgbImage;
use serde::{Deserialize, Serialize};
use superpixel::{RegionGraph, Segmentation};

use crate::boost::{gentleboost, platt, score, Stump};
use crate::error::{Error, Result};
use crate::features::{dimension, superpixel_features, Dictionaries};
use crate::par::map;
use crate::pixels::ORIENTATIONS;
use crate::pixels::{measure, PixelData};
use crate::rng::Rng;
use crate::textons::Textons;

/// Version of the model file this build writes and reads.
pub const MODEL_VERSION: u32 = 1;

/// Training settings (\[DESIGN\] of specs/08 §4; the defaults are ours).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnaryParams {
    /// Colour textons (k-means on Lab).
    pub colour_textons: usize,
    /// Texture textons (k-means on the whitened 17 filter responses).
    pub texture_textons: usize,
    /// Pixels sampled per training image for the texton dictionaries.
    pub texton_samples_per_image: usize,
    /// Lloyd iterations.
    pub kmeans_iterations: usize,
    /// Boosting rounds.
    pub rounds: usize,
    /// Quantile bins per feature for the stumps.
    pub bins: usize,
    /// Fraction of the training images held out to calibrate.
    pub holdout_fraction: f64,
    /// `P_car` is clamped to `[clamp, 1 − clamp]` in the unaries.
    pub clamp: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Context rings of the features: 1 averages the adjacent
    /// superpixels; `r` adds the superpixels within 2, …, `r` hops
    /// (\[DESIGN\], after Fulkerson et al.'s neighbourhood histograms).
    #[serde(default = "one_ring")]
    pub context_rings: usize,
    /// Feature groups left out of training (an ablation: their values are
    /// held at 0, so no stump splits on them and the model never reads
    /// them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub without: Vec<FeatureGroup>,
}

fn one_ring() -> usize {
    1
}

/// A group of a superpixel's features, in its own part and in every
/// context ring ([`UnaryParams::without`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FeatureGroup {
    /// The Lab mean (and, of the superpixel itself, its spread) and the
    /// colour-texton histogram.
    Colour,
    /// The texture-texton histogram (the filter bank).
    Texture,
    /// The gradient-orientation histogram and the gradient magnitude.
    Gradient,
    /// The superpixel's position, area and box shape (its own part only).
    Place,
}

impl FeatureGroup {
    /// The indices of this group in a feature vector of `colour` and
    /// `texture` textons and `rings` context rings (the layout of
    /// `features::superpixel_features`).
    pub(crate) fn indices(self, colour: usize, texture: usize, rings: usize) -> Vec<usize> {
        let grad = ORIENTATIONS + 1;
        let own = 6 + colour + texture + grad;
        let ctx = 3 + colour + texture + grad;
        let mut out = Vec::new();
        let span = |out: &mut Vec<usize>, from: usize, len: usize| out.extend(from..from + len);
        match self {
            FeatureGroup::Colour => span(&mut out, 0, 6 + colour),
            FeatureGroup::Texture => span(&mut out, 6 + colour, texture),
            FeatureGroup::Gradient => span(&mut out, 6 + colour + texture, grad),
            FeatureGroup::Place => span(&mut out, own, 6),
        }
        for r in 0..rings.max(1) {
            let base = own + 6 + r * ctx;
            match self {
                FeatureGroup::Colour => span(&mut out, base, 3 + colour),
                FeatureGroup::Texture => span(&mut out, base + 3 + colour, texture),
                FeatureGroup::Gradient => span(&mut out, base + 3 + colour + texture, grad),
                FeatureGroup::Place => {}
            }
        }
        out
    }
}

impl Default for UnaryParams {
    fn default() -> Self {
        UnaryParams {
            colour_textons: 32,
            texture_textons: 48,
            texton_samples_per_image: 400,
            kmeans_iterations: 15,
            rounds: 200,
            bins: 32,
            holdout_fraction: 0.2,
            clamp: 1e-4,
            seed: 1,
            context_rings: 1,
            without: Vec::new(),
        }
    }
}

impl UnaryParams {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad =
            |what: &'static str, message: String| Err(Error::InvalidParameter { what, message });
        if !(2..=1024).contains(&self.colour_textons) || !(2..=1024).contains(&self.texture_textons)
        {
            return bad(
                "textons",
                format!(
                    "{} colour, {} texture (2 to 1024)",
                    self.colour_textons, self.texture_textons
                ),
            );
        }
        if self.texton_samples_per_image == 0 || self.rounds == 0 || !(2..=256).contains(&self.bins)
        {
            return bad(
                "training sizes",
                format!(
                    "samples {}, rounds {}, bins {} (bins 2 to 256)",
                    self.texton_samples_per_image, self.rounds, self.bins
                ),
            );
        }
        if !(0.0..1.0).contains(&self.holdout_fraction) {
            return bad("holdout fraction", format!("{} (in [0, 1))", self.holdout_fraction));
        }
        if !(self.clamp > 0.0 && self.clamp < 0.5) {
            return bad("clamp", format!("{} (in (0, 0.5))", self.clamp));
        }
        if !(1..=6).contains(&self.context_rings) {
            return bad("context rings", format!("{} (1 to 6)", self.context_rings));
        }
        Ok(())
    }
}

/// One training image: the image, its superpixels, their graph and the
/// ground-truth car mask (row-major, the image's size).
#[derive(Clone, Copy, Debug)]
pub struct TrainingImage<'a> {
    /// The image.
    pub image: &'a RgbImage,
    /// Its superpixels.
    pub segmentation: &'a Segmentation,
    /// Their graph.
    pub graph: &'a RegionGraph,
    /// Car pixels.
    pub mask: &'a [bool],
    /// Pixels of unknown label (an occluded car part, VOC's 255), left out
    /// of training: a superpixel is labelled by the majority of its other
    /// pixels and weighed by their count; an all-void one is left out.
    pub void: Option<&'a [bool]>,
}

/// What training did.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainInfo {
    /// Superpixels the classifier was trained on.
    pub train_samples: usize,
    /// Superpixels of the held-out images (calibration).
    pub holdout_samples: usize,
    /// Area-weighted accuracy on the training superpixels.
    pub train_accuracy: f64,
    /// Area-weighted accuracy on the held-out superpixels.
    pub holdout_accuracy: f64,
    /// Stumps learnt.
    pub rounds: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// The trained model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnaryModel {
    version: u32,
    params: UnaryParams,
    dictionaries: Dictionaries,
    stumps: Vec<Stump>,
    /// Platt's `(a, b)`.
    calibration: (f64, f64),
}

fn check_inputs(
    img: &RgbImage,
    seg: &Segmentation,
    graph: &RegionGraph,
    mask: Option<&[bool]>,
) -> Result<()> {
    let n = (img.width() * img.height()) as usize;
    if img.width() < 2 || img.height() < 2 {
        return Err(Error::InvalidParameter {
            what: "image",
            message: format!("{}x{} (at least 2x2)", img.width(), img.height()),
        });
    }
    if (seg.width(), seg.height()) != img.dimensions() {
        return Err(Error::SizeMismatch {
            what: "segmentation pixels",
            got: (seg.width() * seg.height()) as usize,
            expected: n,
        });
    }
    if graph.len() != seg.count() as usize {
        return Err(Error::SizeMismatch {
            what: "region graph superpixels",
            got: graph.len(),
            expected: seg.count() as usize,
        });
    }
    if let Some(m) = mask {
        if m.len() != n {
            return Err(Error::SizeMismatch { what: "mask pixels", got: m.len(), expected: n });
        }
    }
    Ok(())
}

impl UnaryModel {
    /// Trains on images with ground truth: texton dictionaries from pixels
    /// sampled over the images, superpixel features, GentleBoost on the
    /// superpixels of the non-held-out images (label: at least half car,
    /// weight: area), and Platt calibration on the held-out ones.
    /// Deterministic for `params.seed`, on any number of threads.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for bad parameters, no images, or
    /// training data with one class only; [`Error::SizeMismatch`] for an
    /// image whose segmentation, graph or mask do not match it.
    pub fn train(
        images: &[TrainingImage<'_>],
        params: &UnaryParams,
    ) -> Result<(UnaryModel, TrainInfo)> {
        let start = std::time::Instant::now();
        params.validate()?;
        if images.is_empty() {
            return Err(Error::InvalidParameter {
                what: "training images",
                message: "none given".into(),
            });
        }
        for t in images {
            check_inputs(t.image, t.segmentation, t.graph, Some(t.mask))?;
            if let Some(v) = t.void {
                check_inputs(t.image, t.segmentation, t.graph, Some(v))?;
            }
        }
        let pixels: Vec<PixelData> = map(images, |_, t| measure(t.image));
        // Texton dictionaries from samples of every image (seeded per image).
        let (mut lab, mut bank) = (Vec::new(), Vec::new());
        for (k, p) in pixels.iter().enumerate() {
            let mut r = Rng::new(params.seed ^ (k as u64).wrapping_mul(0x517C_C1B7_2722_0A95));
            for _ in 0..params.texton_samples_per_image {
                let s = r.below(p.lab.len());
                lab.push(p.lab[s].to_vec());
                bank.push(p.bank[s].to_vec());
            }
        }
        let dictionaries = Dictionaries {
            colour: Textons::learn(
                &lab,
                params.colour_textons,
                params.kmeans_iterations,
                params.seed,
            ),
            texture: Textons::learn(
                &bank,
                params.texture_textons,
                params.kmeans_iterations,
                params.seed.wrapping_add(1),
            ),
        };
        let left_out: Vec<usize> = params
            .without
            .iter()
            .flat_map(|g| {
                g.indices(
                    dictionaries.colour.len(),
                    dictionaries.texture.len(),
                    params.context_rings,
                )
            })
            .collect();
        let feats: Vec<Vec<Vec<f32>>> = map(images, |k, t| {
            let mut f = superpixel_features(
                &pixels[k],
                t.segmentation,
                t.graph,
                &dictionaries,
                params.context_rings,
            );
            for v in &mut f {
                for &i in &left_out {
                    v[i] = 0.0;
                }
            }
            f
        });
        let labels: Vec<(Vec<bool>, Vec<f64>)> = images
            .iter()
            .map(|t| {
                // Per superpixel: its known (non-void) pixels and the car
                // pixels among them (a pixel marked car and void is void).
                let (car, known) = match t.void {
                    Some(v) => {
                        let car_known: Vec<bool> =
                            t.mask.iter().zip(v).map(|(&c, &v)| c && !v).collect();
                        let car = t.segmentation.counts_in_mask(&car_known).unwrap_or_default();
                        let void = t.segmentation.counts_in_mask(v).unwrap_or_default();
                        let known =
                            t.graph.area.iter().zip(&void).map(|(&a, &v)| a - v.min(a)).collect();
                        (car, known)
                    }
                    None => (
                        t.segmentation.counts_in_mask(t.mask).unwrap_or_default(),
                        t.graph.area.clone(),
                    ),
                };
                let y = car.iter().zip(&known).map(|(&c, &n): (&u32, &u32)| 2 * c >= n).collect();
                (y, known.iter().map(|&n| f64::from(n)).collect())
            })
            .collect();
        // Held-out images: a seeded choice (all images train when there is
        // only one).
        let mut order: Vec<usize> = (0..images.len()).collect();
        let mut r = Rng::new(params.seed ^ 0x00C0_FFEE);
        for i in (1..order.len()).rev() {
            order.swap(i, r.below(i + 1));
        }
        let n_hold = ((images.len() as f64 * params.holdout_fraction).round() as usize)
            .min(images.len() - 1);
        let (hold, train): (Vec<usize>, Vec<usize>) =
            (order[..n_hold].to_vec(), order[n_hold..].to_vec());
        let gather = |ids: &[usize]| {
            let (mut x, mut y, mut w) = (Vec::new(), Vec::new(), Vec::new());
            for &k in ids {
                for ((xi, &yi), &wi) in feats[k].iter().zip(&labels[k].0).zip(&labels[k].1) {
                    if wi > 0.0 {
                        x.push(xi.clone());
                        y.push(yi);
                        w.push(wi);
                    }
                }
            }
            (x, y, w)
        };
        let (xt, yt, wt) = gather(&train);
        let (pos, neg) = (yt.iter().filter(|&&c| c).count(), yt.iter().filter(|&&c| !c).count());
        if pos == 0 || neg == 0 {
            return Err(Error::InvalidParameter {
                what: "training images",
                message: format!(
                    "{pos} car and {neg} background superpixels: both classes are needed"
                ),
            });
        }
        // Normalise the weights to mean 1 (areas vary by orders of magnitude).
        let mean_w = wt.iter().sum::<f64>() / wt.len() as f64;
        let w0: Vec<f64> = wt.iter().map(|w| w / mean_w).collect();
        let stumps = gentleboost(&xt, &yt, &w0, params.rounds, params.bins);
        let (xh, yh, wh) =
            if hold.is_empty() { (xt.clone(), yt.clone(), wt.clone()) } else { gather(&hold) };
        let fh: Vec<f64> = xh.iter().map(|x| score(&stumps, x)).collect();
        let calibration = platt(&fh, &yh, &wh);
        let accuracy = |x: &[Vec<f32>], y: &[bool], w: &[f64]| {
            let (mut ok, mut tot) = (0.0, 0.0);
            for ((xi, &yi), &wi) in x.iter().zip(y).zip(w) {
                if (score(&stumps, xi) > 0.0) == yi {
                    ok += wi;
                }
                tot += wi;
            }
            if tot > 0.0 {
                ok / tot
            } else {
                0.0
            }
        };
        let info = TrainInfo {
            train_samples: xt.len(),
            holdout_samples: if hold.is_empty() { 0 } else { xh.len() },
            train_accuracy: accuracy(&xt, &yt, &wt),
            holdout_accuracy: accuracy(&xh, &yh, &wh),
            rounds: stumps.len(),
            seconds: start.elapsed().as_secs_f64(),
        };
        Ok((
            UnaryModel {
                version: MODEL_VERSION,
                params: params.clone(),
                dictionaries,
                stumps,
                calibration,
            },
            info,
        ))
    }

    /// The model with its calibrated log-odds moved by `delta`:
    /// `P' = σ(logit P + delta)`, a change of the prior odds of car by
    /// `e^delta` (say, so that `P' > 1/2` picks the superpixels that give
    /// the best I/U on held-out photos where car is rare).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite `delta`.
    pub fn with_prior_shift(&self, delta: f64) -> Result<UnaryModel> {
        if !delta.is_finite() {
            return Err(Error::InvalidParameter {
                what: "prior shift",
                message: format!("{delta}"),
            });
        }
        let mut m = self.clone();
        m.calibration.1 += delta;
        Ok(m)
    }

    /// The training settings.
    pub fn params(&self) -> &UnaryParams {
        &self.params
    }

    /// Length of a superpixel's feature vector.
    pub fn feature_dimension(&self) -> usize {
        dimension(
            self.dictionaries.colour.len(),
            self.dictionaries.texture.len(),
            self.params.context_rings,
        )
    }

    /// The feature vectors of an image's superpixels.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] if the inputs disagree in size.
    pub fn features(
        &self,
        img: &RgbImage,
        seg: &Segmentation,
        graph: &RegionGraph,
    ) -> Result<Vec<Vec<f32>>> {
        check_inputs(img, seg, graph, None)?;
        Ok(superpixel_features(
            &measure(img),
            seg,
            graph,
            &self.dictionaries,
            self.params.context_rings,
        ))
    }

    /// `P_car` of every superpixel (calibrated, not clamped).
    ///
    /// # Errors
    /// As [`UnaryModel::features`].
    pub fn predict(
        &self,
        img: &RgbImage,
        seg: &Segmentation,
        graph: &RegionGraph,
    ) -> Result<Vec<f64>> {
        let (a, b) = self.calibration;
        Ok(self
            .features(img, seg, graph)?
            .iter()
            .map(|x| 1.0 / (1.0 + (-(a * score(&self.stumps, x) + b)).exp()))
            .collect())
    }

    /// The paper's unaries (specs/08 §3): `[φ_i(bg), φ_i(car)] =
    /// [−|S_i| ln(1 − P), −|S_i| ln P]` with `P` clamped.
    ///
    /// # Errors
    /// As [`UnaryModel::features`].
    pub fn unaries(
        &self,
        img: &RgbImage,
        seg: &Segmentation,
        graph: &RegionGraph,
    ) -> Result<Vec<[f64; 2]>> {
        let p = self.predict(img, seg, graph)?;
        let c = self.params.clamp;
        Ok(p.iter()
            .zip(&graph.area)
            .map(|(&p, &a)| {
                let p = p.clamp(c, 1.0 - c);
                [-(a as f64) * (1.0 - p).ln(), -(a as f64) * p.ln()]
            })
            .collect())
    }

    /// The model as JSON (with its format version).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a model of finite numbers serialises")
    }

    /// Reads a model written by [`UnaryModel::to_json`].
    ///
    /// # Errors
    /// [`Error::Version`] for a file of another version, [`Error::BadModel`]
    /// for malformed JSON or inconsistent contents.
    pub fn from_json(s: &str) -> Result<UnaryModel> {
        #[derive(Deserialize)]
        struct Head {
            version: u32,
        }
        let head: Head =
            serde_json::from_str(s).map_err(|e| Error::BadModel { message: e.to_string() })?;
        if head.version != MODEL_VERSION {
            return Err(Error::Version { found: head.version, expected: MODEL_VERSION });
        }
        let m: UnaryModel =
            serde_json::from_str(s).map_err(|e| Error::BadModel { message: e.to_string() })?;
        let dim = m.feature_dimension();
        let ok_dict = |t: &Textons, d: usize| {
            t.mean.len() == d
                && t.whiten.len() == d * d
                && !t.centres.is_empty()
                && t.centres.len() % d == 0
        };
        if !ok_dict(&m.dictionaries.colour, 3)
            || !ok_dict(&m.dictionaries.texture, crate::pixels::FILTERS)
        {
            return Err(Error::BadModel {
                message: "texton dictionaries of the wrong shape".into(),
            });
        }
        if m.stumps
            .iter()
            .any(|s| s.feature as usize >= dim || !s.left.is_finite() || !s.right.is_finite())
        {
            return Err(Error::BadModel {
                message: format!("a stump outside the {dim} features or not finite"),
            });
        }
        if !(m.calibration.0.is_finite() && m.calibration.1.is_finite()) {
            return Err(Error::BadModel { message: "calibration not finite".into() });
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::FeatureGroup;
    use crate::features::dimension;

    /// The four groups cover every feature exactly once, for any texton
    /// counts and rings.
    #[test]
    fn the_feature_groups_partition_the_feature_vector() {
        for (c, t, r) in [(32, 48, 3), (16, 16, 1), (5, 7, 2), (3, 4, 0)] {
            let mut seen = vec![0u32; dimension(c, t, r)];
            for g in [
                FeatureGroup::Colour,
                FeatureGroup::Texture,
                FeatureGroup::Gradient,
                FeatureGroup::Place,
            ] {
                for i in g.indices(c, t, r) {
                    seen[i] += 1;
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "{c} {t} {r}: {seen:?}");
        }
    }
}
