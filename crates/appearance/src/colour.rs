//! Image-specific colour models: a Gaussian mixture of the car's colours
//! and one of the background's, fitted on the image itself (GrabCut's data
//! term, Rother, Kolmogorov and Blake, SIGGRAPH 2004).
//!
//! - components are seeded by Orchard–Bouman splitting (the cluster of
//!   largest spread is cut at its mean across its principal axis, until
//!   there are `components`), which needs no random numbers, then refined
//!   by hard-assignment EM as GrabCut does (each sample to its most likely
//!   component, then weights, means and full covariances re-estimated);
//! - the colour space is sRGB (GrabCut's) or CIE L\*a\*b\* (D65), see
//!   [`ColourSpace`];
//! - [`ColourModel::costs`] gives each pixel `−ln p(z | car)` and
//!   `−ln p(z | background)`, with the smaller of the two subtracted (only
//!   the difference matters to a cut).
//!
//! # Example
//! ```
//! use appearance::{ColourModel, ColourParams};
//! use image::{Rgb, RgbImage};
//! // A red square on green: the square is the car.
//! let img = RgbImage::from_fn(40, 40, |x, y| {
//!     let n = ((x * 7 + y * 13) % 5) as u8;
//!     if (10..30).contains(&x) && (10..30).contains(&y) { Rgb([200 + n, 20, 20]) } else { Rgb([20, 180 + n, 30]) }
//! });
//! let car: Vec<bool> = (0..40 * 40).map(|i| (10..30).contains(&(i % 40)) && (10..30).contains(&(i / 40))).collect();
//! let model = ColourModel::fit(&img, &car, None, &ColourParams::default()).unwrap();
//! let costs = model.costs(&img).unwrap();
//! let centre = 20 * 40 + 20;
//! assert!(costs[centre][1] < costs[centre][0]); // car is cheaper for a red pixel
//! assert!(costs[0][0] < costs[0][1]); // background for a green one
//! ```

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::par::map_range;

/// The colour space the mixtures live in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourSpace {
    /// sRGB in 0–255, GrabCut's (the default: on IG02 validation it gave
    /// 84.0 true-box car I/U against Lab's 81.8, docs/experiments.md).
    #[default]
    Rgb,
    /// CIE L\*a\*b\* (D65).
    Lab,
}

/// How the colour models are fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourParams {
    /// Components per mixture (GrabCut's 5).
    pub components: usize,
    /// Hard-assignment EM iterations after the seeding.
    pub iterations: usize,
    /// Most samples a mixture is fitted on (taken at an even stride).
    pub max_samples: usize,
    /// Added to every covariance's diagonal (squared colour units), so
    /// that a flat region gives a proper Gaussian.
    pub min_variance: f64,
    /// The colour space.
    pub space: ColourSpace,
}

impl Default for ColourParams {
    fn default() -> Self {
        ColourParams {
            components: 5,
            iterations: 4,
            max_samples: 20_000,
            min_variance: 1.0,
            space: ColourSpace::Rgb,
        }
    }
}

impl ColourParams {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for 0 components or samples, or a
    /// variance floor that is not finite and positive.
    pub fn validate(&self) -> Result<()> {
        if self.components == 0 || self.max_samples == 0 {
            return Err(invalid("colour params", "components and max_samples must be ≥ 1"));
        }
        if !(self.min_variance.is_finite() && self.min_variance > 0.0) {
            return Err(invalid("colour params", format!("min_variance {}", self.min_variance)));
        }
        Ok(())
    }
}

fn invalid(what: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidParameter { what, message: message.into() }
}

/// One Gaussian: weight, mean, and the Cholesky factor of its inverse
/// covariance folded into the constant of its log density.
#[derive(Clone, Debug, PartialEq)]
struct Component {
    /// `ln π_k − ½ ln |Σ_k| − (3/2) ln 2π`.
    log_norm: f64,
    mean: [f64; 3],
    /// Lower-triangular `L` with `Σ = L Lᵀ` (row-major, 6 entries:
    /// l00, l10, l11, l20, l21, l22).
    chol: [f64; 6],
}

impl Component {
    /// `ln (π_k N(z; μ_k, Σ_k))`.
    fn log_density(&self, z: [f64; 3]) -> f64 {
        let d = [z[0] - self.mean[0], z[1] - self.mean[1], z[2] - self.mean[2]];
        let l = &self.chol;
        // Solve L y = d; the Mahalanobis distance is |y|².
        let y0 = d[0] / l[0];
        let y1 = (d[1] - l[1] * y0) / l[2];
        let y2 = (d[2] - l[3] * y0 - l[4] * y1) / l[5];
        self.log_norm - 0.5 * (y0 * y0 + y1 * y1 + y2 * y2)
    }
}

/// A Gaussian mixture in three colour channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Gmm {
    components: Vec<Component>,
}

/// Sums of a cluster: count, Σz and Σzzᵀ.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    n: f64,
    s: [f64; 3],
    ss: [[f64; 3]; 3],
}

impl Moments {
    fn add(&mut self, z: [f64; 3]) {
        self.n += 1.0;
        for a in 0..3 {
            self.s[a] += z[a];
            for b in 0..3 {
                self.ss[a][b] += z[a] * z[b];
            }
        }
    }

    fn mean(&self) -> [f64; 3] {
        self.s.map(|s| s / self.n)
    }

    fn covariance(&self, floor: f64) -> [[f64; 3]; 3] {
        let m = self.mean();
        let mut c = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                c[a][b] = self.ss[a][b] / self.n - m[a] * m[b];
            }
            c[a][a] += floor;
        }
        c
    }
}

/// The principal eigenvector and eigenvalue of a symmetric 3×3 matrix by
/// power iteration (enough to choose a split direction).
fn principal_axis(c: &[[f64; 3]; 3]) -> ([f64; 3], f64) {
    let mut v = [1.0, 0.7, 0.3];
    let mut lambda = 0.0;
    for _ in 0..50 {
        let w = [0, 1, 2].map(|a| c[a][0] * v[0] + c[a][1] * v[1] + c[a][2] * v[2]);
        let n = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        if n <= f64::MIN_POSITIVE {
            return ([1.0, 0.0, 0.0], 0.0);
        }
        lambda = n;
        v = w.map(|x| x / n);
    }
    (v, lambda)
}

/// The Cholesky factor of a symmetric positive definite 3×3 matrix, or
/// `None` when it is not (numerically) positive definite.
fn cholesky(c: &[[f64; 3]; 3]) -> Option<[f64; 6]> {
    let l00 = c[0][0].sqrt();
    let l10 = c[1][0] / l00;
    let l11 = (c[1][1] - l10 * l10).sqrt();
    let l20 = c[2][0] / l00;
    let l21 = (c[2][1] - l20 * l10) / l11;
    let l22 = (c[2][2] - l20 * l20 - l21 * l21).sqrt();
    let l = [l00, l10, l11, l20, l21, l22];
    (l00 > 0.0 && l11 > 0.0 && l22 > 0.0 && l.iter().all(|x| x.is_finite())).then_some(l)
}

impl Gmm {
    /// Fits a mixture to colour samples.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for no samples, a non-finite sample or
    /// invalid settings.
    pub fn fit(samples: &[[f64; 3]], params: &ColourParams) -> Result<Gmm> {
        params.validate()?;
        if samples.is_empty() {
            return Err(invalid("colour samples", "none (an empty region)"));
        }
        if let Some(k) = samples.iter().position(|z| z.iter().any(|x| !x.is_finite())) {
            return Err(invalid("colour samples", format!("sample {k} is not finite")));
        }
        let stride = samples.len().div_ceil(params.max_samples).max(1);
        let z: Vec<[f64; 3]> = samples.iter().step_by(stride).copied().collect();
        // Orchard–Bouman seeding: split the cluster of largest spread.
        let mut assign = vec![0usize; z.len()];
        let mut clusters = 1;
        while clusters < params.components.min(z.len()) {
            let mut m = vec![Moments::default(); clusters];
            for (x, &a) in z.iter().zip(&assign) {
                m[a].add(*x);
            }
            let (best, axis, spread) = (0..clusters)
                .filter(|&k| m[k].n >= 2.0)
                .map(|k| {
                    let (v, l) = principal_axis(&m[k].covariance(0.0));
                    (k, v, l)
                })
                .fold((usize::MAX, [0.0; 3], -1.0), |acc, c| if c.2 > acc.2 { c } else { acc });
            if best == usize::MAX || spread <= 0.0 {
                break;
            }
            let centre = m[best].mean();
            let dot = |x: &[f64; 3]| {
                (x[0] - centre[0]) * axis[0]
                    + (x[1] - centre[1]) * axis[1]
                    + (x[2] - centre[2]) * axis[2]
            };
            for (x, a) in z.iter().zip(assign.iter_mut()) {
                if *a == best && dot(x) > 0.0 {
                    *a = clusters;
                }
            }
            clusters += 1;
        }
        let mut gmm = Gmm::from_assignment(&z, &assign, clusters, params.min_variance);
        for _ in 0..params.iterations {
            for (x, a) in z.iter().zip(assign.iter_mut()) {
                *a = gmm.most_likely(*x);
            }
            gmm = Gmm::from_assignment(&z, &assign, gmm.components.len(), params.min_variance);
        }
        Ok(gmm)
    }

    /// The mixture of hard clusters (empty clusters dropped).
    fn from_assignment(z: &[[f64; 3]], assign: &[usize], k: usize, floor: f64) -> Gmm {
        let mut m = vec![Moments::default(); k];
        for (x, &a) in z.iter().zip(assign) {
            m[a].add(*x);
        }
        let total = z.len() as f64;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let components = m
            .iter()
            .filter(|c| c.n > 0.0)
            .map(|c| {
                let mut cov = c.covariance(floor);
                // A covariance that rounding made indefinite: widen its
                // diagonal until it factors.
                let mut chol = cholesky(&cov);
                let mut extra = floor;
                while chol.is_none() {
                    for (a, row) in cov.iter_mut().enumerate() {
                        row[a] += extra;
                    }
                    extra *= 2.0;
                    chol = cholesky(&cov);
                }
                let l = chol.unwrap_or([1.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
                let log_det = 2.0 * (l[0].ln() + l[2].ln() + l[5].ln());
                Component {
                    log_norm: (c.n / total).ln() - 0.5 * log_det - 1.5 * ln2pi,
                    mean: c.mean(),
                    chol: l,
                }
            })
            .collect();
        Gmm { components }
    }

    fn most_likely(&self, z: [f64; 3]) -> usize {
        let mut best = (0, f64::NEG_INFINITY);
        for (k, c) in self.components.iter().enumerate() {
            let l = c.log_density(z);
            if l > best.1 {
                best = (k, l);
            }
        }
        best.0
    }

    /// Number of components (at most the requested number: fewer when
    /// there were fewer distinct samples).
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// Whether there are no components (never, for a fitted mixture).
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// `ln p(z)`.
    pub fn log_likelihood(&self, z: [f64; 3]) -> f64 {
        // Online log-sum-exp: the running maximum and the sum scaled by it.
        let (mut top, mut sum) = (f64::NEG_INFINITY, 0.0);
        for c in &self.components {
            let l = c.log_density(z);
            if l > top {
                sum = sum * (top - l).exp() + 1.0;
                top = l;
            } else {
                sum += (l - top).exp();
            }
        }
        top + sum.ln()
    }
}

/// The colour of a pixel in a space.
pub fn colour_of(rgb: [u8; 3], space: ColourSpace) -> [f64; 3] {
    let z = rgb.map(f64::from);
    match space {
        ColourSpace::Rgb => z,
        ColourSpace::Lab => superpixel::srgb_to_lab_d65(z.map(|x| x / 255.0)),
    }
}

/// The car's and the background's colour mixtures of one image.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourModel {
    /// The car's mixture.
    pub car: Gmm,
    /// The background's.
    pub background: Gmm,
    /// The space both live in.
    pub space: ColourSpace,
}

impl ColourModel {
    /// Fits both mixtures: the car's on the pixels of `car`, the
    /// background's on the others; pixels where `skip` is true are left
    /// out of both (void, or pixels whose label is unsure).
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] for masks of another size than the image;
    /// [`Error::InvalidParameter`] when either side has no pixels.
    pub fn fit(
        image: &RgbImage,
        car: &[bool],
        skip: Option<&[bool]>,
        params: &ColourParams,
    ) -> Result<ColourModel> {
        let n = (image.width() * image.height()) as usize;
        let check = |what, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(Error::SizeMismatch { what, got: len, expected: n })
            }
        };
        check("car mask", car.len())?;
        if let Some(s) = skip {
            check("skip mask", s.len())?;
        }
        params.validate()?;
        let (mut fg, mut bg) = (Vec::new(), Vec::new());
        for (i, &c) in car.iter().enumerate() {
            if skip.is_some_and(|s| s[i]) {
                continue;
            }
            if c {
                fg.push(i);
            } else {
                bg.push(i);
            }
        }
        if fg.is_empty() || bg.is_empty() {
            return Err(invalid(
                "colour model",
                format!("{} car and {} background pixels (both needed)", fg.len(), bg.len()),
            ));
        }
        // `Gmm::fit` keeps every k-th sample of at most `max_samples`:
        // only those pixels' colours are converted (then it keeps them
        // all), and the two mixtures are fitted side by side.
        let raw = image.as_raw();
        let fit = |pixels: &[usize]| {
            let stride = pixels.len().div_ceil(params.max_samples).max(1);
            let z: Vec<[f64; 3]> = pixels
                .iter()
                .step_by(stride)
                .map(|&i| colour_of([raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]], params.space))
                .collect();
            Gmm::fit(&z, params)
        };
        #[cfg(feature = "parallel")]
        let (car, background) = rayon::join(|| fit(&fg), || fit(&bg));
        #[cfg(not(feature = "parallel"))]
        let (car, background) = (fit(&fg), fit(&bg));
        Ok(ColourModel { car: car?, background: background?, space: params.space })
    }

    /// `[−ln p(z | background), −ln p(z | car)]` of every pixel (row-major),
    /// the smaller of the two subtracted.
    ///
    /// # Errors
    /// Never for a fitted model (the signature leaves room for a size
    /// check).
    pub fn costs(&self, image: &RgbImage) -> Result<Vec<[f32; 2]>> {
        self.costs_within(image, None)
    }

    /// [`ColourModel::costs`] of the pixels where `within` is true, `[0, 0]`
    /// elsewhere (the pixels a cut leaves fixed need none).
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] for a mask of another size than the image.
    pub fn costs_within(&self, image: &RgbImage, within: Option<&[bool]>) -> Result<Vec<[f32; 2]>> {
        let n = (image.width() * image.height()) as usize;
        if let Some(m) = within.filter(|m| m.len() != n) {
            return Err(Error::SizeMismatch { what: "cost mask", got: m.len(), expected: n });
        }
        let raw = image.as_raw();
        let rgb = |k: usize| [raw[3 * k], raw[3 * k + 1], raw[3 * k + 2]];
        let wanted = |k: usize| within.is_none_or(|m| m[k]);
        if n < DISTINCT_FROM {
            let job = |k: usize| if wanted(k) { self.cost_of(rgb(k)) } else { [0.0, 0.0] };
            return Ok(map_range(n, job));
        }
        // A photo repeats its colours: each distinct colour's costs are
        // computed once. `present` marks the colours met (one bit per 24-bit
        // RGB value), `rank` counts the marks before each word, so a
        // colour's index in the sorted list of distinct colours is its
        // word's rank plus the marks below it in the word.
        let key = |k: usize| {
            let [r, g, b] = rgb(k);
            (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
        };
        let mut present = vec![0u64; 1 << 18];
        for k in (0..n).filter(|&k| wanted(k)) {
            let c = key(k);
            present[(c >> 6) as usize] |= 1u64 << (c & 63);
        }
        let mut rank = vec![0u32; 1 << 18];
        let mut colours = Vec::new();
        let mut total = 0u32;
        for (i, &word) in present.iter().enumerate() {
            rank[i] = total;
            total += word.count_ones();
            let mut bits = word;
            while bits != 0 {
                colours.push(((i as u32) << 6) | bits.trailing_zeros());
                bits &= bits - 1;
            }
        }
        let table = map_range(colours.len(), |i| {
            let c = colours[i];
            self.cost_of([(c >> 16) as u8, (c >> 8) as u8, c as u8])
        });
        let job = |k: usize| {
            if !wanted(k) {
                return [0.0, 0.0];
            }
            let c = key(k);
            let (i, bit) = ((c >> 6) as usize, c & 63);
            let below = (present[i] & ((1u64 << bit) - 1)).count_ones();
            table[(rank[i] + below) as usize]
        };
        let out = map_range(n, job);
        Ok(out)
    }

    /// `[−ln p(z | background), −ln p(z | car)]` of one pixel's colour, the
    /// smaller subtracted.
    fn cost_of(&self, rgb: [u8; 3]) -> [f32; 2] {
        let z = colour_of(rgb, self.space);
        let bg = -self.background.log_likelihood(z);
        let car = -self.car.log_likelihood(z);
        let m = bg.min(car);
        [(bg - m) as f32, (car - m) as f32]
    }
}

/// Images of at least this many pixels get their costs by distinct colour
/// ([`ColourModel::costs_within`]); below it the 3 MB of tables cost more
/// than they save.
const DISTINCT_FROM: usize = 1 << 16;
