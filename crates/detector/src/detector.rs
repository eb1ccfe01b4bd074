//! A HOG sliding-window car detector: the project's stand-in for the DPM
//! boxes of the paper's "-DPM" rows (no parts; a few root templates, one
//! per aspect-ratio group, each a linear classifier on DPM HOG cells).
//!
//! Training: the positives are the training boxes (and their mirror
//! images) cropped with one cell of context and resized to the template;
//! the negatives are random windows that overlap no car by more than
//! [`DetectorParams::negative_iou`], then one round of hard negatives (the
//! false detections of the first classifier on the training images). The
//! classifier is an L1-loss linear SVM solved by dual coordinate descent
//! (Hsieh et al., ICML 2008), deterministic for a seed.
//!
//! Detection: an image pyramid of [`DetectorParams::levels_per_octave`]
//! levels per octave, every template slid over every level's HOG, boxes
//! mapped back to the image, greedy non-maximum suppression.

use image::{imageops, RgbImage};
use serde::{Deserialize, Serialize};

use crate::boxes::voc_overlap;
use crate::error::{invalid, Result};
use hog3d::{hog, HogParams, HOG_DIMS};

/// The detector file's format version.
pub const DETECTOR_VERSION: u32 = 1;

/// Settings of [`Detector::train`] and [`Detector::detect`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectorParams {
    /// HOG cell size (pixels).
    pub cell_size: usize,
    /// Aspect-ratio groups (one template each).
    pub components: usize,
    /// Cells per template (about; rounded to the group's aspect).
    pub template_cells: usize,
    /// Random negative windows per training image.
    pub negatives_per_image: usize,
    /// A window overlapping a car by less than this is a negative.
    pub negative_iou: f64,
    /// SVM cost `C`.
    pub c: f64,
    /// Dual coordinate descent sweeps.
    pub sweeps: usize,
    /// Hard-negative rounds after the first training.
    pub hard_negative_rounds: usize,
    /// Training images searched for hard negatives (spread over those where
    /// a window can be a negative).
    pub hard_negative_images: usize,
    /// Pyramid levels per octave.
    pub levels_per_octave: usize,
    /// Largest upsampling of the image (small cars).
    pub max_upsample: f64,
    /// Boxes overlapping a better one by more than this are suppressed.
    pub nms_iou: f64,
    /// Seed of the negative sampling and of the sweep order.
    pub seed: u64,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            cell_size: 8,
            components: 3,
            template_cells: 40,
            negatives_per_image: 12,
            negative_iou: 0.3,
            c: 0.1,
            sweeps: 30,
            hard_negative_rounds: 1,
            hard_negative_images: 60,
            levels_per_octave: 4,
            max_upsample: 1.0,
            nms_iou: 0.5,
            seed: 1,
        }
    }
}

/// One root template.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Width in cells.
    pub width: usize,
    /// Height in cells.
    pub height: usize,
    /// Weights, `height × width × HOG_DIMS`, row-major by cell.
    pub weights: Vec<f32>,
    /// Bias.
    pub bias: f64,
}

/// A detection: a box in inclusive pixel coordinates and its score.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// `[x0, y0, x1, y1]`.
    pub bbox: [f64; 4],
    /// Classifier score (higher is more car-like).
    pub score: f64,
    /// The template that fired.
    pub component: usize,
}

/// The trained detector (JSON with a version).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detector {
    /// [`DETECTOR_VERSION`].
    pub version: u32,
    /// The settings it was trained with (detection uses them too).
    pub params: DetectorParams,
    /// The templates.
    pub components: Vec<Component>,
    /// The score below which the best detection says "no car" (learnt on
    /// photos with and without cars; `None`: every image has one).
    #[serde(default)]
    pub threshold: Option<f64>,
}

/// A training image and its car boxes.
pub struct DetectorImage<'a> {
    /// The image.
    pub image: &'a RgbImage,
    /// Car boxes, inclusive pixel coordinates.
    pub boxes: Vec<[f64; 4]>,
    /// Regions no negative is drawn from: a window more than half inside
    /// one is never a negative (unlabelled or partly seen cars, KITTI's
    /// `DontCare`; the whole image for a crop that is all car).
    pub ignore: Vec<[f64; 4]>,
}

impl DetectorImage<'_> {
    /// Whether any window can be a negative: no ignored region covers the
    /// whole image (every window would lie wholly inside it).
    fn may_hold_negatives(&self) -> bool {
        let (w, h) = (f64::from(self.image.width()), f64::from(self.image.height()));
        !self
            .ignore
            .iter()
            .any(|r| r[0] <= 0.0 && r[1] <= 0.0 && r[2] >= w - 1.0 && r[3] >= h - 1.0)
    }

    /// Whether a window may serve as a negative: it overlaps no car by
    /// `negative_iou` or more and lies at most half inside every ignored
    /// region.
    fn negative(&self, window: [f64; 4], negative_iou: f64) -> bool {
        self.boxes.iter().all(|t| voc_overlap(window, *t) < negative_iou)
            && self.ignore.iter().all(|r| inside_share(window, *r) <= 0.5)
    }
}

/// The share of `w`'s area (inclusive pixels) inside `r`.
fn inside_share(w: [f64; 4], r: [f64; 4]) -> f64 {
    let iw = (w[2].min(r[2]) - w[0].max(r[0]) + 1.0).max(0.0);
    let ih = (w[3].min(r[3]) - w[1].max(r[1]) + 1.0).max(0.0);
    let a = (w[2] - w[0] + 1.0) * (w[3] - w[1] + 1.0);
    if a <= 0.0 {
        0.0
    } else {
        iw * ih / a
    }
}

/// The sampling's generator: `rand_xoshiro`'s SplitMix64 with a uniform
/// draw.
struct Rng(rand_xoshiro::SplitMix64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(rand_core::SeedableRng::seed_from_u64(seed))
    }
    fn next(&mut self) -> u64 {
        rand_core::Rng::next_u64(&mut self.0)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The HOG of a box with one cell of context, resized to `w × h` cells.
fn window_features(
    img: &RgbImage,
    bbox: [f64; 4],
    w: usize,
    h: usize,
    cs: usize,
) -> Result<Vec<f32>> {
    let (bw, bh) = (bbox[2] - bbox[0] + 1.0, bbox[3] - bbox[1] + 1.0);
    let (px, py) = (bw / w as f64, bh / h as f64);
    let (x0, y0) = (bbox[0] - px, bbox[1] - py);
    let (tw, th) = ((w + 2) * cs, (h + 2) * cs);
    // Sample the context box into the template's pixel grid (bilinear,
    // edges clamped), then take its HOG.
    let (iw, ih) = (img.width() as f64, img.height() as f64);
    let sx = (bw + 2.0 * px) / tw as f64;
    let sy = (bh + 2.0 * py) / th as f64;
    let crop = RgbImage::from_fn(tw as u32, th as u32, |x, y| {
        let fx = (x0 + (x as f64 + 0.5) * sx - 0.5).clamp(0.0, iw - 1.0);
        let fy = (y0 + (y as f64 + 0.5) * sy - 0.5).clamp(0.0, ih - 1.0);
        let (xa, ya) = (fx.floor() as u32, fy.floor() as u32);
        let (xb, yb) = ((xa + 1).min(img.width() - 1), (ya + 1).min(img.height() - 1));
        let (tx, ty) = (fx - xa as f64, fy - ya as f64);
        let mut out = [0u8; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let v = |x: u32, y: u32| img.get_pixel(x, y).0[c] as f64;
            let top = v(xa, ya) * (1.0 - tx) + v(xb, ya) * tx;
            let bot = v(xa, yb) * (1.0 - tx) + v(xb, yb) * tx;
            *o = (top * (1.0 - ty) + bot * ty).round().clamp(0.0, 255.0) as u8;
        }
        image::Rgb(out)
    });
    let f = hog(&crop, &HogParams { cell_size: cs })?;
    if f.width() != w || f.height() != h {
        return Err(invalid(
            "template",
            format!("HOG {}×{} for a {w}×{h} template", f.width(), f.height()),
        ));
    }
    Ok(f.data().to_vec())
}

/// `w·x` with eight f32 accumulators (vectorises; the sums are short).
fn dot(w: &[f32], x: &[f32]) -> f64 {
    let mut acc = [0f32; 8];
    let (wc, xc) = (w.chunks_exact(8), x.chunks_exact(8));
    let (wr, xr) = (wc.remainder(), xc.remainder());
    for (a, b) in wc.zip(xc) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    let tail: f32 = wr.iter().zip(xr).map(|(a, b)| a * b).sum();
    acc.iter().map(|&v| v as f64).sum::<f64>() + tail as f64
}

/// L1-loss linear SVM with a bias feature of 1, by dual coordinate descent.
fn train_svm(xs: &[Vec<f32>], ys: &[f64], c: f64, sweeps: usize, seed: u64) -> (Vec<f32>, f64) {
    let dim = xs.first().map_or(0, Vec::len);
    let mut w = vec![0f64; dim];
    let mut bias = 0f64;
    let mut alpha = vec![0f64; xs.len()];
    let q: Vec<f64> = xs.iter().map(|x| dot(x, x) + 1.0).collect();
    let mut order: Vec<usize> = (0..xs.len()).collect();
    let mut rng = Rng::new(seed);
    for _ in 0..sweeps {
        for i in (1..order.len()).rev() {
            let j = (rng.next() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        let mut max_pg = 0f64;
        for &i in &order {
            let x = &xs[i];
            let wx: f64 = w.iter().zip(x).map(|(a, b)| a * (*b as f64)).sum::<f64>() + bias;
            let g = ys[i] * wx - 1.0;
            let pg = if alpha[i] <= 0.0 {
                g.min(0.0)
            } else if alpha[i] >= c {
                g.max(0.0)
            } else {
                g
            };
            max_pg = max_pg.max(pg.abs());
            if pg != 0.0 {
                let old = alpha[i];
                alpha[i] = (old - g / q[i]).clamp(0.0, c);
                let d = (alpha[i] - old) * ys[i];
                for (wk, xk) in w.iter_mut().zip(x) {
                    *wk += d * (*xk as f64);
                }
                bias += d;
            }
        }
        if max_pg < 1e-3 {
            break;
        }
    }
    (w.into_iter().map(|v| v as f32).collect(), bias)
}

/// Higher score first; ties by box and template, so the order (and the
/// suppression after it) does not depend on how the windows were gathered.
fn best_first(a: &Detection, b: &Detection) -> std::cmp::Ordering {
    b.score
        .total_cmp(&a.score)
        .then(a.bbox[0].total_cmp(&b.bbox[0]))
        .then(a.bbox[1].total_cmp(&b.bbox[1]))
        .then(a.bbox[2].total_cmp(&b.bbox[2]))
        .then(a.component.cmp(&b.component))
}

impl Detector {
    /// Trains the templates on images with their car boxes.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for no boxes, degenerate boxes or
    /// parameters out of range; HOG errors.
    pub fn train(images: &[DetectorImage<'_>], params: &DetectorParams) -> Result<Detector> {
        if params.components == 0 || params.cell_size == 0 || params.template_cells < 4 {
            return Err(invalid(
                "detector parameters",
                "components, cell_size ≥ 1 and template_cells ≥ 4",
            ));
        }
        let boxes: Vec<(usize, [f64; 4])> = images
            .iter()
            .enumerate()
            .flat_map(|(i, im)| im.boxes.iter().map(move |b| (i, *b)))
            .collect();
        if boxes.is_empty() {
            return Err(invalid("training images", "no car boxes"));
        }
        for (i, b) in &boxes {
            if b.iter().any(|v| !v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
                return Err(invalid("training box", format!("image {i}: {b:?}")));
            }
        }
        // Aspect groups by quantile of width/height.
        let aspect = |b: &[f64; 4]| (b[2] - b[0] + 1.0) / (b[3] - b[1] + 1.0);
        let mut sorted: Vec<f64> = boxes.iter().map(|(_, b)| aspect(b)).collect();
        sorted.sort_by(f64::total_cmp);
        let k = params.components.min(sorted.len());
        let edges: Vec<f64> = (1..k).map(|j| sorted[j * sorted.len() / k]).collect();
        let group = |a: f64| edges.iter().filter(|&&e| a >= e).count();
        let cs = params.cell_size;
        let mut comps = Vec::new();
        for g in 0..k {
            let members: Vec<&(usize, [f64; 4])> =
                boxes.iter().filter(|(_, b)| group(aspect(b)) == g).collect();
            if members.is_empty() {
                continue;
            }
            let mut a: Vec<f64> = members.iter().map(|(_, b)| aspect(b)).collect();
            a.sort_by(f64::total_cmp);
            let med = a[a.len() / 2];
            let h = ((params.template_cells as f64 / med).sqrt().round() as usize).max(2);
            let w = ((med * h as f64).round() as usize).max(2);
            comps.push((w, h, members));
        }
        // The images searched for hard negatives: only those where some
        // window can be a negative (a crop that is all car has none),
        // `hard_negative_images` of them spread over the set.
        let minable: Vec<&DetectorImage<'_>> =
            images.iter().filter(|im| im.may_hold_negatives()).collect();
        let step = (minable.len() / params.hard_negative_images.max(1)).max(1);
        let mined: Vec<&DetectorImage<'_>> = minable.into_iter().step_by(step).collect();
        let mut rng = Rng::new(params.seed);
        let mut components = Vec::new();
        for (ci, (w, h, members)) in comps.iter().enumerate() {
            let (w, h) = (*w, *h);
            let mut xs = Vec::new();
            let mut ys = Vec::new();
            for (i, b) in members {
                let im = images[*i].image;
                xs.push(window_features(im, *b, w, h, cs)?);
                ys.push(1.0);
                let fl = imageops::flip_horizontal(im);
                let iw = im.width() as f64;
                xs.push(window_features(
                    &fl,
                    [iw - 1.0 - b[2], b[1], iw - 1.0 - b[0], b[3]],
                    w,
                    h,
                    cs,
                )?);
                ys.push(1.0);
            }
            // Random negatives of this template's aspect.
            let ratio = w as f64 / h as f64;
            for im in images {
                let (iw, ih) = (im.image.width() as f64, im.image.height() as f64);
                let mut got = 0;
                let mut tries = 0;
                while got < params.negatives_per_image && tries < 50 * params.negatives_per_image {
                    tries += 1;
                    let bh = (h * cs) as f64 + rng.uniform() * (ih - (h * cs) as f64).max(0.0);
                    let bw = bh * ratio;
                    if bw > iw {
                        continue;
                    }
                    let x0 = rng.uniform() * (iw - bw);
                    let y0 = rng.uniform() * (ih - bh);
                    let bb = [x0, y0, x0 + bw - 1.0, y0 + bh - 1.0];
                    if !im.negative(bb, params.negative_iou) {
                        continue;
                    }
                    xs.push(window_features(im.image, bb, w, h, cs)?);
                    ys.push(-1.0);
                    got += 1;
                }
            }
            let (mut wts, mut bias) =
                train_svm(&xs, &ys, params.c, params.sweeps, params.seed + ci as u64);
            for round in 0..params.hard_negative_rounds {
                let comp = Component { width: w, height: h, weights: wts.clone(), bias };
                let det = Detector {
                    version: DETECTOR_VERSION,
                    params: params.clone(),
                    components: vec![comp],
                    threshold: None,
                };
                let mut added = 0;
                for &im in mined.iter() {
                    let mut here = 0;
                    for d in det.windows(im.image)? {
                        if here >= params.negatives_per_image {
                            break;
                        }
                        if d.score > -1.0 && im.negative(d.bbox, params.negative_iou) {
                            xs.push(window_features(im.image, d.bbox, w, h, cs)?);
                            ys.push(-1.0);
                            added += 1;
                            here += 1;
                        }
                    }
                }
                if added == 0 {
                    break;
                }
                (wts, bias) = train_svm(
                    &xs,
                    &ys,
                    params.c,
                    params.sweeps,
                    params.seed + 97 * (round as u64 + 1) + ci as u64,
                );
            }
            components.push(Component { width: w, height: h, weights: wts, bias });
        }
        Ok(Detector {
            version: DETECTOR_VERSION,
            params: params.clone(),
            components,
            threshold: None,
        })
    }

    /// Every window's score above −∞ after non-maximum suppression, best
    /// first.
    fn windows(&self, img: &RgbImage) -> Result<Vec<Detection>> {
        let p = &self.params;
        let cs = p.cell_size;
        let lpo = p.levels_per_octave.max(1) as f64;
        let (iw, ih) = (img.width() as f64, img.height() as f64);
        let min_cells = self.components.iter().map(|c| c.width.min(c.height)).min().unwrap_or(1);
        let mut levels = Vec::new();
        let mut level = -((p.max_upsample.max(1.0).log2() * lpo).round() as i64);
        loop {
            let s = 2f64.powf(-level as f64 / lpo);
            let (sw, sh) = ((iw * s).round() as u32, (ih * s).round() as u32);
            if (sw as usize) < (min_cells + 2) * cs || (sh as usize) < (min_cells + 2) * cs {
                break;
            }
            levels.push((level, sw, sh));
            level += 1;
        }
        let one = |&(level, sw, sh): &(i64, u32, u32)| -> Result<Vec<Detection>> {
            let scaled = if level == 0 {
                img.clone()
            } else {
                imageops::resize(img, sw, sh, imageops::FilterType::Triangle)
            };
            let f = hog(&scaled, &HogParams { cell_size: cs })?;
            let (sx, sy) = (iw / sw as f64, ih / sh as f64);
            let mut dets = Vec::new();
            for (ci, c) in self.components.iter().enumerate() {
                if f.width() < c.width || f.height() < c.height {
                    continue;
                }
                let row_len = c.width * HOG_DIMS;
                for y in 0..=f.height() - c.height {
                    for x in 0..=f.width() - c.width {
                        let mut score = c.bias;
                        for dy in 0..c.height {
                            let row = &f.data()[((y + dy) * f.width() + x) * HOG_DIMS..][..row_len];
                            score += dot(&c.weights[dy * row_len..][..row_len], row);
                        }
                        // Template cell (x, y) covers scaled pixels from 8(x + 1).
                        let bx0 = ((x + 1) * cs) as f64 * sx;
                        let by0 = ((y + 1) * cs) as f64 * sy;
                        let bx1 = ((x + 1 + c.width) * cs) as f64 * sx - 1.0;
                        let by1 = ((y + 1 + c.height) * cs) as f64 * sy - 1.0;
                        dets.push(Detection {
                            bbox: [bx0, by0, bx1.min(iw - 1.0), by1.min(ih - 1.0)],
                            score,
                            component: ci,
                        });
                    }
                }
            }
            Ok(dets)
        };
        #[cfg(feature = "parallel")]
        let per: Vec<Vec<Detection>> = {
            use rayon::prelude::*;
            levels.par_iter().map(one).collect::<Result<_>>()?
        };
        #[cfg(not(feature = "parallel"))]
        let per: Vec<Vec<Detection>> = levels.iter().map(one).collect::<Result<_>>()?;
        let mut dets: Vec<Detection> = per.into_iter().flatten().collect();
        // Only the best windows can survive suppression among the first
        // 200: keep the top few thousand before sorting.
        const KEEP: usize = 4000;
        if dets.len() > KEEP {
            dets.select_nth_unstable_by(KEEP, best_first);
            dets.truncate(KEEP);
        }
        dets.sort_by(best_first);
        let mut kept: Vec<Detection> = Vec::new();
        for d in dets {
            if kept.iter().all(|k| voc_overlap(k.bbox, d.bbox) <= p.nms_iou) {
                kept.push(d);
                if kept.len() >= 200 {
                    break;
                }
            }
        }
        Ok(kept)
    }

    /// Detections, best first, after non-maximum suppression.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a detector of another version
    /// or with malformed templates; HOG errors.
    pub fn detect(&self, img: &RgbImage) -> Result<Vec<Detection>> {
        self.validate()?;
        self.windows(img)
    }

    /// The best detection, if any window fits the image.
    ///
    /// # Errors
    /// As [`Detector::detect`].
    pub fn best(&self, img: &RgbImage) -> Result<Option<Detection>> {
        Ok(self.detect(img)?.into_iter().next())
    }

    /// The threshold that separates `positives` (best scores on images with
    /// a car) from `negatives` (best scores on images without one) with the
    /// fewest errors: the midpoint of the best gap, `None` if either list is
    /// empty or holds a non-finite score.
    pub fn learn_threshold(positives: &[f64], negatives: &[f64]) -> Option<f64> {
        if positives.is_empty()
            || negatives.is_empty()
            || positives.iter().chain(negatives).any(|v| !v.is_finite())
        {
            return None;
        }
        let mut all: Vec<(f64, bool)> = positives
            .iter()
            .map(|&v| (v, true))
            .chain(negatives.iter().map(|&v| (v, false)))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Cut k: everything below all[k] says "no car". Errors: positives
        // below plus negatives at or above.
        let mut pos_below = 0usize;
        let mut neg_above = negatives.len();
        let mut best = (usize::MAX, 0usize);
        for k in 0..=all.len() {
            let cut_ok = k == 0 || k == all.len() || all[k - 1].0 < all[k].0;
            if cut_ok && pos_below + neg_above < best.0 {
                best = (pos_below + neg_above, k);
            }
            if k < all.len() {
                if all[k].1 {
                    pos_below += 1;
                } else {
                    neg_above -= 1;
                }
            }
        }
        let k = best.1;
        Some(match k {
            0 => all[0].0 - 1.0,
            k if k == all.len() => all[k - 1].0 + 1.0,
            k => (all[k - 1].0 + all[k].0) / 2.0,
        })
    }

    /// Checks the version and the template sizes.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the problem.
    pub fn validate(&self) -> Result<()> {
        if self.version != DETECTOR_VERSION {
            return Err(invalid(
                "detector",
                format!("version {} (this build reads {DETECTOR_VERSION})", self.version),
            ));
        }
        if self.components.is_empty() || self.params.cell_size == 0 {
            return Err(invalid("detector", "no templates or a cell size of 0"));
        }
        for (i, c) in self.components.iter().enumerate() {
            if c.width == 0 || c.height == 0 || c.weights.len() != c.width * c.height * HOG_DIMS {
                return Err(invalid(
                    "detector",
                    format!(
                        "template {i}: {}×{} with {} weights",
                        c.width,
                        c.height,
                        c.weights.len()
                    ),
                ));
            }
            if !c.bias.is_finite() || c.weights.iter().any(|v| !v.is_finite()) {
                return Err(invalid("detector", format!("template {i}: a non-finite weight")));
            }
        }
        if self.threshold.is_some_and(|t| !t.is_finite()) {
            return Err(invalid("detector", "a non-finite threshold"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negatives_avoid_cars_and_ignored_regions() {
        let img = RgbImage::new(100, 100);
        let im = DetectorImage {
            image: &img,
            boxes: vec![[0.0, 0.0, 19.0, 19.0]],
            ignore: vec![[50.0, 50.0, 99.0, 99.0]],
        };
        // On the car, or more than half inside the ignored region: no.
        assert!(!im.negative([0.0, 0.0, 19.0, 19.0], 0.3));
        assert!(!im.negative([60.0, 60.0, 79.0, 79.0], 0.3));
        assert!(!im.negative([45.0, 60.0, 64.0, 79.0], 0.3), "15 of 20 columns inside");
        // Half inside exactly, or clear of both: yes.
        assert!(im.negative([40.0, 60.0, 59.0, 79.0], 0.3));
        assert!(im.negative([25.0, 0.0, 44.0, 19.0], 0.3));
        assert_eq!(inside_share([0.0, 0.0, 9.0, 9.0], [20.0, 20.0, 30.0, 30.0]), 0.0);
        assert_eq!(inside_share([0.0, 0.0, 9.0, 9.0], [0.0, 0.0, 99.0, 99.0]), 1.0);
        // An image wholly ignored (a crop of one car) holds no negative.
        assert!(im.may_hold_negatives());
        let crop =
            DetectorImage { image: &img, boxes: vec![], ignore: vec![[0.0, 0.0, 99.0, 99.0]] };
        assert!(!crop.may_hold_negatives());
        for x in [0.0, 30.0, 80.0] {
            assert!(!crop.negative([x, x, x + 19.0, x + 19.0], 0.3));
        }
    }

    #[test]
    fn the_threshold_makes_the_fewest_errors() {
        // Separable: the midpoint of the gap.
        assert_eq!(Detector::learn_threshold(&[1.0, 2.0, 3.0], &[-1.0, 0.0]), Some(0.5));
        // One positive among the negatives: one error whichever the cut;
        // the first (lowest) best cut is kept.
        let t = Detector::learn_threshold(&[-0.5, 2.0, 3.0], &[-1.0, 0.0, 0.5]).unwrap();
        let errors = |t: f64| {
            [-0.5, 2.0, 3.0].iter().filter(|&&p| p < t).count()
                + [-1.0, 0.0, 0.5].iter().filter(|&&n| n >= t).count()
        };
        assert_eq!(errors(t), 1);
        // Ties are never split.
        let t = Detector::learn_threshold(&[1.0, 1.0], &[1.0, 0.0]).unwrap();
        assert!(t <= 0.5 || t > 1.0, "{t}");
        // All positives above the negatives' max, or nothing to learn from.
        assert!(Detector::learn_threshold(&[5.0], &[]).is_none());
        assert!(Detector::learn_threshold(&[f64::NAN], &[0.0]).is_none());
        assert_eq!(Detector::learn_threshold(&[0.0], &[3.0]), Some(-1.0));
    }
}
