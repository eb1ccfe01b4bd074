//! The matching map `H(u, v, w)` of the shape score and its range-maximum
//! tables (specs/01 §5 and §8.5a).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::hog::{HogFeatures, INSENSITIVE};

/// Contrast-insensitive orientation bins.
pub const BINS: usize = 9;

/// The largest value of a DPM HOG channel: `0.5 · 4 · 0.2`.
const CHANNEL_MAX: f32 = 0.4;

/// How the HOG channels become the matching values `H(u, v, w)`.
///
/// DPM's block normalisation lifts even sensor noise to near full range:
/// on a flat, noisy patch every bin reads about 0.8 of the channel's
/// maximum. With [`MatchNorm::Plain`] a primitive then scores almost as
/// much on texture-free background as on an edge, and the shape score
/// mostly counts visible primitives. [`MatchNorm::ZeroMean`] keeps what a
/// bin has above the cell's mean over its nine bins, so a cell scores only
/// in the orientations that stand out in it. \[DESIGN\]: the paper speaks
/// of "normalized quantized HOG features" without the details.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MatchNorm {
    /// `H = min(1, c_w / 0.4)`: the channel rescaled to `[0, 1]`.
    #[default]
    Plain,
    /// `H = max(0, h_w − mean_k h_k)` with `h` the plain values: what a bin
    /// has above the cell's mean, in `[0, 8/9]`.
    ZeroMean,
}

/// `H(u, v, w)`: the 9 contrast-insensitive HOG channels of every cell,
/// rescaled to `[0, 1]`, optionally quantised to `levels` values
/// (`⌊v·Q⌋/Q`), with a sparse table per orientation answering the maximum
/// over any rectangle of cells in O(1).
#[derive(Clone, Debug, PartialEq)]
pub struct MatchMap {
    width: usize,
    height: usize,
    /// `values[(y·width + x)·9 + w]`.
    values: Vec<f32>,
    /// `tables[ky][kx]`: for every cell and bin, the maximum over the
    /// `2^kx × 2^ky` box starting there (same layout as `values`).
    tables: Vec<Vec<Vec<f32>>>,
    /// For a masked map, which cells hold a car pixel.
    cells_on: Option<Vec<bool>>,
}

fn log2_floor(n: usize) -> usize {
    (usize::BITS - 1 - n.leading_zeros()) as usize
}

impl MatchMap {
    /// The map of HOG features ([`MatchNorm::Plain`]); `levels = Some(Q)`
    /// quantises the values.
    pub fn new(hog: &HogFeatures, levels: Option<u32>) -> MatchMap {
        MatchMap::with_norm(hog, MatchNorm::Plain, levels)
    }

    /// The map of HOG features with the values made by `norm`, then
    /// quantised to `⌊v·Q⌋/Q` when `levels = Some(Q)`.
    ///
    /// # Example
    /// ```
    /// use hog3d::{hog, HogParams, MatchMap, MatchNorm, BINS};
    /// let img = image::RgbImage::from_fn(64, 48, |x, y| {
    ///     if x > 30 { image::Rgb([200, 200, 200]) } else { image::Rgb([20, 20, 20]) }
    /// });
    /// let f = hog(&img, &HogParams::default())?;
    /// let map = MatchMap::with_norm(&f, MatchNorm::ZeroMean, None);
    /// // On the vertical edge the horizontal-gradient bin stands out.
    /// let (u, v) = (30 / 8 - 1, 2);
    /// let best = (0..BINS).max_by(|&a, &b| map.value(u, v, a).total_cmp(&map.value(u, v, b)));
    /// assert_eq!(best, Some(0));
    /// # Ok::<(), hog3d::Error>(())
    /// ```
    pub fn with_norm(hog: &HogFeatures, norm: MatchNorm, levels: Option<u32>) -> MatchMap {
        let (width, height) = (hog.width(), hog.height());
        let mut values = Vec::with_capacity(width * height * BINS);
        let mut cell = [0f32; BINS];
        for y in 0..height {
            for x in 0..width {
                let c = hog.cell(x, y);
                for (w, v) in cell.iter_mut().enumerate() {
                    *v = (c[INSENSITIVE + w] / CHANNEL_MAX).clamp(0.0, 1.0);
                }
                if norm == MatchNorm::ZeroMean {
                    let mean = cell.iter().sum::<f32>() / BINS as f32;
                    for v in &mut cell {
                        *v = (*v - mean).max(0.0);
                    }
                }
                for &v in &cell {
                    values.push(match levels {
                        Some(q) if q > 0 => (v * q as f32).floor() / q as f32,
                        _ => v,
                    });
                }
            }
        }
        let tables = build_tables(width, height, &values);
        MatchMap { width, height, values, tables, cells_on: None }
    }

    /// `H_X(u, v, w) = H(u, v, w)·[cell (u, v) holds a car pixel of X]`
    /// (specs/01 §8.4): since a primitive only counts in `f_seg` when its
    /// pixel is car, this map bounds `f_seg` the way `H` bounds `f_det`.
    /// `mask` is row-major over a `width × height` image; cell `(u, v)`
    /// covers the pixels `[8(u+1), 8(u+2)) × [8(v+1), 8(v+2))` for cell size 8.
    /// The values are masked in one pass and the tables built from them
    /// (O(cells · log² cells)); to follow a changing segmentation use
    /// [`MatchMap::remask`], which rewrites only what changed.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the mask has the wrong length.
    pub fn masked(
        &self,
        mask: &[bool],
        width: usize,
        height: usize,
        cell_size: usize,
    ) -> Result<MatchMap> {
        let has = self.cells_with_car(mask, width, height, cell_size)?;
        let values: Vec<f32> = self
            .values
            .iter()
            .enumerate()
            .map(|(i, &v)| if has[i / BINS] { v } else { 0.0 })
            .collect();
        let tables = build_tables(self.width, self.height, &values);
        Ok(MatchMap { width: self.width, height: self.height, values, tables, cells_on: Some(has) })
    }

    /// Changes the mask of a masked map in place: only the cells whose
    /// car/background status changed are rewritten, and in each range
    /// table only the entries whose box meets the bounding box of those
    /// cells. Alternating minimisation changes the segmentation little
    /// between steps, so this costs a fraction of [`MatchMap::masked`]; the
    /// result is identical to it. `unmasked` is the map this one was masked
    /// from (the map of [`MatchMap::new`]). Returns the number of cells
    /// that changed.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the mask has the wrong length or
    /// `unmasked` is not a map of the same size without a mask.
    pub fn remask(
        &mut self,
        unmasked: &MatchMap,
        mask: &[bool],
        width: usize,
        height: usize,
        cell_size: usize,
    ) -> Result<usize> {
        if unmasked.cells_on.is_some()
            || (unmasked.width, unmasked.height) != (self.width, self.height)
        {
            return Err(Error::InvalidParameter {
                what: "unmasked map",
                message: format!(
                    "a {}x{} map{} for a {}x{} one",
                    unmasked.width,
                    unmasked.height,
                    if unmasked.cells_on.is_some() { " with a mask" } else { "" },
                    self.width,
                    self.height
                ),
            });
        }
        let has = unmasked.cells_with_car(mask, width, height, cell_size)?;
        let before = self.cells_on.take().unwrap_or_else(|| vec![true; has.len()]);
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        let mut changed = 0;
        for (c, (&now, &was)) in has.iter().zip(&before).enumerate() {
            if now == was {
                continue;
            }
            changed += 1;
            let (x, y) = (c % self.width, c / self.width);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            for b in 0..BINS {
                let i = c * BINS + b;
                self.values[i] = if now { unmasked.values[i] } else { 0.0 };
            }
        }
        self.cells_on = Some(has);
        if changed > 0 {
            refill_tables(
                &mut self.tables,
                self.width,
                self.height,
                &self.values,
                [x0, y0, x1, y1],
            );
        }
        Ok(changed)
    }

    /// Which cells hold a pixel of the mask.
    fn cells_with_car(
        &self,
        mask: &[bool],
        width: usize,
        height: usize,
        cell_size: usize,
    ) -> Result<Vec<bool>> {
        if mask.len() != width * height || cell_size == 0 {
            return Err(Error::InvalidParameter {
                what: "mask",
                message: format!("{} pixels for a {width}x{height} image", mask.len()),
            });
        }
        let mut has = vec![false; self.width * self.height];
        for y in 0..height {
            let v = (y / cell_size) as i64 - 1;
            if v < 0 || v as usize >= self.height {
                continue;
            }
            for x in 0..width {
                let u = (x / cell_size) as i64 - 1;
                if u >= 0 && (u as usize) < self.width && mask[y * width + x] {
                    has[v as usize * self.width + u as usize] = true;
                }
            }
        }
        Ok(has)
    }

    /// Cells per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows of cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// `H(u, v, w)`; 0 outside the grid.
    pub fn value(&self, u: i64, v: i64, w: usize) -> f32 {
        if u < 0 || v < 0 || u as usize >= self.width || v as usize >= self.height || w >= BINS {
            return 0.0;
        }
        self.values[(v as usize * self.width + u as usize) * BINS + w]
    }

    /// The maximum of `H` over the cells `[u0, u1) × [v0, v1)` (clipped to
    /// the grid) and the bins set in `bins` (bit `w`); 0 when empty.
    ///
    /// # Complexity
    /// O(number of bins): four table lookups per bin.
    pub fn max_in(&self, u0: i64, v0: i64, u1: i64, v1: i64, bins: u16) -> f32 {
        let (w, h) = (self.width as i64, self.height as i64);
        let (u0, u1) = (u0.clamp(0, w), u1.clamp(0, w));
        let (v0, v1) = (v0.clamp(0, h), v1.clamp(0, h));
        if u0 >= u1 || v0 >= v1 || bins == 0 {
            return 0.0;
        }
        let (u0, u1, v0, v1) = (u0 as usize, u1 as usize, v0 as usize, v1 as usize);
        let (kx, ky) = (log2_floor(u1 - u0), log2_floor(v1 - v0));
        let t = &self.tables[ky][kx];
        let (ua, ub) = (u0, u1 - (1 << kx));
        let (va, vb) = (v0, v1 - (1 << ky));
        // The four corners' bins, checked once each; then a branch-free
        // masked maximum (the values are ≥ 0, so a bin left out counts 0).
        let at = |x: usize, y: usize| -> &[f32; BINS] {
            let i = (y * self.width + x) * BINS;
            t[i..i + BINS].try_into().expect("a cell holds BINS values")
        };
        let (a, b, c, d) = (at(ua, va), at(ub, va), at(ua, vb), at(ub, vb));
        // Plain comparisons (the values are finite): one `maxss` each.
        let max = |x: f32, y: f32| if x > y { x } else { y };
        let mut best = 0f32;
        for k in 0..BINS {
            let v = max(max(a[k], b[k]), max(c[k], d[k]));
            best = max(best, v * ((bins >> k) & 1) as f32);
        }
        best
    }
}

/// The 2-D sparse tables: level (0, 0) is the values; each level doubles
/// the box in x (from the level to its left) or, in the first column, in y
/// (from the level above).
fn build_tables(width: usize, height: usize, values: &[f32]) -> Vec<Vec<Vec<f32>>> {
    if width == 0 || height == 0 {
        return vec![vec![values.to_vec()]];
    }
    let (lx, ly) = (log2_floor(width) + 1, log2_floor(height) + 1);
    let mut tables = vec![vec![values.to_vec(); lx]; ly];
    refill_tables(&mut tables, width, height, values, [0, 0, width - 1, height - 1]);
    tables
}

/// Recomputes every table entry whose box meets the cells
/// `[x0, x1] × [y0, y1]` (inclusive), level by level in the order
/// [`build_tables`] fills them, so the result equals a full rebuild.
fn refill_tables(
    tables: &mut [Vec<Vec<f32>>],
    width: usize,
    height: usize,
    values: &[f32],
    [x0, y0, x1, y1]: [usize; 4],
) {
    if width == 0 || height == 0 {
        return;
    }
    for ky in 0..tables.len() {
        let ys = (y0 + 1).saturating_sub(1 << ky)..=y1;
        for kx in 0..tables[ky].len() {
            let xs = (x0 + 1).saturating_sub(1 << kx)..=x1;
            // Split the borrow: the level being written and its source.
            let (above, here) = tables.split_at_mut(ky);
            let row = &mut here[0];
            let (left, rest) = row.split_at_mut(kx);
            let t = &mut rest[0];
            let (src, stride, half): (&[f32], usize, usize) = if kx == 0 && ky == 0 {
                (values, 0, 0)
            } else if kx > 0 {
                (&left[kx - 1], BINS, 1 << (kx - 1))
            } else {
                (&above[ky - 1][0], width * BINS, 1 << (ky - 1))
            };
            for y in ys.clone() {
                for x in xs.clone() {
                    let i = (y * width + x) * BINS;
                    let partner = if stride == 0 {
                        false
                    } else if stride == BINS {
                        x + half < width
                    } else {
                        y + half < height
                    };
                    for b in 0..BINS {
                        t[i + b] = if partner {
                            src[i + b].max(src[i + b + half * stride])
                        } else {
                            src[i + b]
                        };
                    }
                }
            }
        }
    }
}
