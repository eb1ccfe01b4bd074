//! A viewpoint classifier for a car's box: which azimuth sector the car is
//! seen from, as log-probabilities over `bins` equal sectors of the turn.
//!
//! \[DESIGN\], beyond the paper: the paper's pose comes from the wireframe's
//! shape and volume terms alone, which on real photos cannot tell a car's
//! front from its back (docs/experiments.md). A box's appearance can: a
//! multinomial logistic regression on the DPM HOG of the box resized to a
//! fixed grid (plus the box's log aspect ratio, which also varies with the
//! view) learns it from boxes with known azimuths. Every training box is
//! used twice, as seen and mirrored left to right (a mirrored car at
//! azimuth `a` is seen at `π − a`).
//!
//! Sector `k` is centred on `k·2π/bins` and spans half a sector either side,
//! so with 8 bins the classes are the 8-way azimuth classes of the paper's
//! tables (0°, 45°, …; an angle half-way goes to the larger).

use image::{imageops, RgbImage};
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use hog3d::{hog, HogParams, HOG_DIMS};

/// The version of [`ViewClassifier`]'s serde form.
pub const VIEW_VERSION: u32 = 1;

/// Settings of [`ViewClassifier::train`] (and of its features).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewParams {
    /// Azimuth sectors.
    pub bins: usize,
    /// HOG cells across the resized box.
    pub cells_x: usize,
    /// HOG cells down the resized box.
    pub cells_y: usize,
    /// HOG cell size, pixels.
    pub cell_size: usize,
    /// The L2 penalty `λ/2·‖W‖²` on the weights (not on the biases), per
    /// example's mean loss.
    pub l2: f64,
    /// Iterations of accelerated gradient descent.
    pub iterations: usize,
    /// Train on every box mirrored too.
    pub mirror: bool,
}

impl Default for ViewParams {
    fn default() -> Self {
        ViewParams {
            bins: 8,
            cells_x: 16,
            cells_y: 8,
            cell_size: 8,
            l2: 0.02,
            iterations: 400,
            mirror: true,
        }
    }
}

impl ViewParams {
    fn validate(&self) -> Result<()> {
        if self.bins < 2 {
            return Err(invalid("bins", format!("{} (at least 2)", self.bins)));
        }
        if self.cells_x == 0 || self.cells_y == 0 || self.cell_size == 0 {
            return Err(invalid(
                "view grid",
                format!("{}×{} cells of {} px", self.cells_x, self.cells_y, self.cell_size),
            ));
        }
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(invalid("l2", format!("{} (need finite ≥ 0)", self.l2)));
        }
        Ok(())
    }

    /// Feature length: the HOG cells, the log aspect ratio and a bias.
    fn dims(&self) -> usize {
        self.cells_x * self.cells_y * HOG_DIMS + 2
    }
}

/// A box with a known azimuth (radians, the paper's convention).
pub struct ViewExample<'a> {
    /// The photo.
    pub image: &'a RgbImage,
    /// The car's box `[x0, y0, x1, y1]`, pixels, inclusive.
    pub bbox: [f64; 4],
    /// Its azimuth.
    pub azimuth: f64,
}

/// The trained classifier (plain serde data with a version).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewClassifier {
    /// [`VIEW_VERSION`].
    pub version: u32,
    /// What it was trained with (its features use them too).
    pub params: ViewParams,
    /// `bins` rows of [`ViewParams`]' feature length: the weights of each
    /// sector, the last entry its bias.
    pub weights: Vec<Vec<f32>>,
}

/// The sector of an azimuth among `bins`.
pub fn view_bin(azimuth: f64, bins: usize) -> usize {
    let turns = azimuth.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
    ((turns * bins as f64 + 0.5).floor() as usize) % bins
}

impl ViewClassifier {
    /// Learns the classifier from boxes with azimuths.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for bad parameters, no examples,
    /// or a box that is not finite, inverted or outside its image;
    /// [`crate::Error::Hog`] from the features.
    pub fn train(examples: &[ViewExample<'_>], params: &ViewParams) -> Result<ViewClassifier> {
        params.validate()?;
        if examples.is_empty() {
            return Err(invalid("view examples", "none"));
        }
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for e in examples {
            if !e.azimuth.is_finite() {
                return Err(invalid("view example", format!("azimuth {}", e.azimuth)));
            }
            let crop = crop_box(e.image, e.bbox)?;
            xs.push(features_of(&crop, params)?);
            ys.push(view_bin(e.azimuth, params.bins));
            if params.mirror {
                xs.push(features_of(&imageops::flip_horizontal(&crop), params)?);
                ys.push(view_bin(std::f64::consts::PI - e.azimuth, params.bins));
            }
        }
        let weights = fit_softmax(&xs, &ys, params);
        Ok(ViewClassifier { version: VIEW_VERSION, params: params.clone(), weights })
    }

    /// The log-probability of each sector for the car in `bbox` (pixels,
    /// inclusive) of `image`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a box that is not finite,
    /// inverted or outside the image, or a classifier that does not fit
    /// this build ([`ViewClassifier::validate`]); [`crate::Error::Hog`].
    pub fn log_probs(&self, image: &RgbImage, bbox: [f64; 4]) -> Result<Vec<f64>> {
        self.validate()?;
        let x = features_of(&crop_box(image, bbox)?, &self.params)?;
        let z: Vec<f64> = self.weights.iter().map(|w| dot(w, &x)).collect();
        Ok(log_softmax(&z))
    }

    /// Checks the version and the weights' shape.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming what does not fit.
    pub fn validate(&self) -> Result<()> {
        if self.version != VIEW_VERSION {
            return Err(invalid(
                "view classifier",
                format!("version {} (this build reads {VIEW_VERSION})", self.version),
            ));
        }
        self.params.validate()?;
        let d = self.params.dims();
        if self.weights.len() != self.params.bins || self.weights.iter().any(|w| w.len() != d) {
            return Err(invalid(
                "view classifier",
                format!("weights are not {} rows of {d}", self.params.bins),
            ));
        }
        if self.weights.iter().flatten().any(|v| !v.is_finite()) {
            return Err(invalid("view classifier", "a weight is not finite"));
        }
        Ok(())
    }
}

/// The box's pixels (clamped to the image; at least 2×2).
fn crop_box(image: &RgbImage, b: [f64; 4]) -> Result<RgbImage> {
    let (w, h) = image.dimensions();
    if b.iter().any(|v| !v.is_finite()) || b[2] < b[0] || b[3] < b[1] {
        return Err(invalid("view box", format!("{b:?} (need finite x0 ≤ x1, y0 ≤ y1)")));
    }
    let x0 = b[0].round().max(0.0);
    let y0 = b[1].round().max(0.0);
    let x1 = b[2].round().min(f64::from(w) - 1.0);
    let y1 = b[3].round().min(f64::from(h) - 1.0);
    if x1 < x0 + 1.0 || y1 < y0 + 1.0 {
        return Err(invalid(
            "view box",
            format!("{b:?} leaves under 2×2 pixels of the {w}×{h} image"),
        ));
    }
    let (x0, y0) = (x0 as u32, y0 as u32);
    Ok(imageops::crop_imm(image, x0, y0, x1 as u32 - x0 + 1, y1 as u32 - y0 + 1).to_image())
}

/// HOG of the crop resized so that the DPM HOG (which drops a border
/// cell each side) gives `cells_x × cells_y` cells, then the log aspect
/// ratio and a constant.
fn features_of(crop: &RgbImage, p: &ViewParams) -> Result<Vec<f32>> {
    let (gw, gh) = ((p.cells_x + 2) * p.cell_size, (p.cells_y + 2) * p.cell_size);
    let resized = imageops::resize(crop, gw as u32, gh as u32, imageops::FilterType::Triangle);
    let f = hog(&resized, &HogParams { cell_size: p.cell_size })?;
    let mut x: Vec<f32> = f.data().to_vec();
    if x.len() + 2 != p.dims() {
        return Err(invalid("view features", format!("{} HOG values", x.len())));
    }
    let aspect = f64::from(crop.width()) / f64::from(crop.height());
    x.push(aspect.ln() as f32);
    x.push(1.0);
    Ok(x)
}

fn dot(w: &[f32], x: &[f32]) -> f64 {
    w.iter().zip(x).map(|(&a, &b)| f64::from(a) * f64::from(b)).sum()
}

fn log_softmax(z: &[f64]) -> Vec<f64> {
    let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lse = m + z.iter().map(|v| (v - m).exp()).sum::<f64>().ln();
    z.iter().map(|v| v - lse).collect()
}

/// Mean cross-entropy plus `l2/2·‖W‖²` (biases free), minimised by
/// Nesterov's accelerated gradient with the step `1/L` of a certified
/// Lipschitz constant (`L = max‖x‖² + l2`; the softmax's Hessian is at most
/// `‖x‖²` per example). Sums run in a fixed order: the result does not
/// depend on the thread count.
fn fit_softmax(xs: &[Vec<f32>], ys: &[usize], p: &ViewParams) -> Vec<Vec<f32>> {
    let (k, d, n) = (p.bins, p.dims(), xs.len());
    let xmax =
        xs.iter().map(|x| x.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>()).fold(0.0, f64::max);
    let step = 1.0 / (xmax + p.l2).max(1e-12);
    // `x`: the iterate (returned); `y`: the look-ahead point.
    let mut x = vec![vec![0.0f64; d]; k];
    let mut y = x.clone();
    for it in 0..p.iterations {
        // Gradient at the look-ahead point `y`.
        let probs: Vec<Vec<f64>> = xs
            .iter()
            .map(|x| {
                let z: Vec<f64> = y.iter().map(|r| dot_f64(r, x)).collect();
                log_softmax(&z).into_iter().map(f64::exp).collect()
            })
            .collect();
        let grad_row = |c: usize| -> Vec<f64> {
            let mut g = vec![0.0; d];
            for (i, x) in xs.iter().enumerate() {
                let r = probs[i][c] - f64::from(u8::from(ys[i] == c));
                if r != 0.0 {
                    for (gj, &xj) in g.iter_mut().zip(x) {
                        *gj += r * f64::from(xj);
                    }
                }
            }
            for (j, gj) in g.iter_mut().enumerate() {
                *gj /= n as f64;
                if j + 1 < d {
                    *gj += p.l2 * y[c][j];
                }
            }
            g
        };
        #[cfg(feature = "parallel")]
        let grads: Vec<Vec<f64>> = {
            use rayon::prelude::*;
            (0..k).into_par_iter().map(grad_row).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let grads: Vec<Vec<f64>> = (0..k).map(grad_row).collect();
        let momentum = it as f64 / (it as f64 + 3.0);
        for c in 0..k {
            for j in 0..d {
                let next = y[c][j] - step * grads[c][j];
                y[c][j] = next + momentum * (next - x[c][j]);
                x[c][j] = next;
            }
        }
    }
    x.into_iter().map(|r| r.into_iter().map(|v| v as f32).collect()).collect()
}

fn dot_f64(w: &[f64], x: &[f32]) -> f64 {
    w.iter().zip(x).map(|(&a, &b)| a * f64::from(b)).sum()
}
