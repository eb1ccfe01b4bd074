//! The superpixel graph and the per-superpixel helpers the CRF needs.

use image::RgbImage;

use crate::color::{rgb_to_xyz_vlfeat, xyz_to_luv_e};
use crate::error::{Error, Result};
use crate::segmentation::Segmentation;

/// One edge of the region adjacency graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Adjacency {
    /// The smaller label.
    pub a: u32,
    /// The larger label.
    pub b: u32,
    /// `L_ab`: number of 4-neighbour pixel pairs with one pixel in each.
    pub length: u32,
}

/// Per-superpixel geometry and colour, and the adjacency with shared
/// boundary lengths (specs/03 §4–5).
#[derive(Clone, Debug, PartialEq)]
pub struct RegionGraph {
    /// Pixel count `|S_i|`.
    pub area: Vec<u32>,
    /// Bounding box `[x0, y0, x1, y1)` in pixels.
    pub bbox: Vec<[u32; 4]>,
    /// Centroid of the pixel centres `(x + ½, y + ½)`.
    pub centroid: Vec<[f64; 2]>,
    /// Mean CIE LUV (VLFeat's conversion: gamma 2.2, white point E).
    pub mean_luv: Vec<[f64; 3]>,
    /// Edges sorted by `(a, b)`.
    pub edges: Vec<Adjacency>,
    /// For each superpixel, indices into `edges` of its edges.
    pub neighbours: Vec<Vec<u32>>,
}

impl RegionGraph {
    /// Builds the graph of a segmentation of `img`.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] if the image and the segmentation differ in
    /// size.
    pub fn build(seg: &Segmentation, img: &RgbImage) -> Result<RegionGraph> {
        let (w, h) = (seg.width() as usize, seg.height() as usize);
        if img.width() != seg.width() || img.height() != seg.height() {
            return Err(Error::SizeMismatch {
                what: "image",
                expected: w * h,
                got: img.width() as usize * img.height() as usize,
            });
        }
        let k = seg.count() as usize;
        let labels = seg.labels();
        let mut area = vec![0u32; k];
        let mut bbox = vec![[u32::MAX, u32::MAX, 0, 0]; k];
        let mut csum = vec![[0.0f64; 2]; k];
        let mut luv = vec![[0.0f64; 3]; k];
        for (i, px) in img.pixels().enumerate() {
            let l = labels[i] as usize;
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            area[l] += 1;
            let b = &mut bbox[l];
            b[0] = b[0].min(x);
            b[1] = b[1].min(y);
            b[2] = b[2].max(x + 1);
            b[3] = b[3].max(y + 1);
            csum[l][0] += x as f64 + 0.5;
            csum[l][1] += y as f64 + 0.5;
            let c = xyz_to_luv_e(rgb_to_xyz_vlfeat([0, 1, 2].map(|c| px[c] as f64 / 255.0)));
            for (s, v) in luv[l].iter_mut().zip(c) {
                *s += v;
            }
        }
        let centroid =
            csum.iter().zip(&area).map(|(s, &a)| [s[0] / a as f64, s[1] / a as f64]).collect();
        let mean_luv = luv.iter().zip(&area).map(|(s, &a)| s.map(|v| v / a as f64)).collect();
        let mut pairs: Vec<u64> = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let li = labels[i];
                if x + 1 < w && labels[i + 1] != li {
                    pairs.push(key(li, labels[i + 1]));
                }
                if y + 1 < h && labels[i + w] != li {
                    pairs.push(key(li, labels[i + w]));
                }
            }
        }
        pairs.sort_unstable();
        let mut edges: Vec<Adjacency> = Vec::new();
        for p in pairs {
            let (a, b) = ((p >> 32) as u32, p as u32);
            match edges.last_mut() {
                Some(e) if e.a == a && e.b == b => e.length += 1,
                _ => edges.push(Adjacency { a, b, length: 1 }),
            }
        }
        let mut neighbours = vec![Vec::new(); k];
        for (e, edge) in edges.iter().enumerate() {
            neighbours[edge.a as usize].push(e as u32);
            neighbours[edge.b as usize].push(e as u32);
        }
        Ok(RegionGraph { area, bbox, centroid, mean_luv, edges, neighbours })
    }

    /// Number of superpixels.
    pub fn len(&self) -> usize {
        self.area.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.area.is_empty()
    }
}

fn key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

impl Segmentation {
    /// `|S_i ∩ M|` for every superpixel `i` of a pixel mask `M` (row-major).
    ///
    /// # Errors
    /// [`Error::SizeMismatch`].
    pub fn counts_in_mask(&self, mask: &[bool]) -> Result<Vec<u32>> {
        self.check_len("mask", mask.len())?;
        let mut out = vec![0u32; self.count() as usize];
        for (&l, &m) in self.labels().iter().zip(mask) {
            out[l as usize] += m as u32;
        }
        Ok(out)
    }

    /// The majority ground-truth label of every superpixel, ignoring pixels
    /// labelled `void` (VOC's 255); `None` for a superpixel that is all void.
    /// Ties go to the smaller label.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`].
    pub fn majority_labels(&self, gt: &[u8], void: u8) -> Result<Vec<Option<u8>>> {
        self.check_len("ground truth", gt.len())?;
        let mut hist = vec![[0u32; 256]; self.count() as usize];
        for (&l, &g) in self.labels().iter().zip(gt) {
            if g != void {
                hist[l as usize][g as usize] += 1;
            }
        }
        Ok(hist
            .iter()
            .map(|h| {
                let (best, n) =
                    h.iter()
                        .enumerate()
                        .fold((0usize, 0u32), |acc, (v, &c)| if c > acc.1 { (v, c) } else { acc });
                (n > 0).then_some(best as u8)
            })
            .collect())
    }

    /// Paints one value per superpixel back to a pixel map.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] if `values` does not have one entry per
    /// superpixel.
    pub fn paint<T: Copy>(&self, values: &[T]) -> Result<Vec<T>> {
        if values.len() != self.count() as usize {
            return Err(Error::SizeMismatch {
                what: "per-superpixel values",
                expected: self.count() as usize,
                got: values.len(),
            });
        }
        Ok(self.labels().iter().map(|&l| values[l as usize]).collect())
    }

    fn check_len(&self, what: &'static str, got: usize) -> Result<()> {
        let expected = self.labels().len();
        if got != expected {
            return Err(Error::SizeMismatch { what, expected, got });
        }
        Ok(())
    }

    /// Boundary recall against a binary ground-truth mask: the fraction of
    /// ground-truth boundary pixels (pixels with a 4-neighbour of the other
    /// value) within `tolerance` pixels (Chebyshev distance) of a superpixel
    /// boundary. 1 when the mask has no boundary.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`].
    pub fn boundary_recall(&self, mask: &[bool], tolerance: u32) -> Result<f64> {
        self.check_len("mask", mask.len())?;
        let (w, h) = (self.width() as usize, self.height() as usize);
        let sp = self.boundary();
        let t = tolerance as isize;
        let (mut total, mut hit) = (0u64, 0u64);
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let edge = (x + 1 < w && mask[i] != mask[i + 1])
                    || (y + 1 < h && mask[i] != mask[i + w])
                    || (x > 0 && mask[i] != mask[i - 1])
                    || (y > 0 && mask[i] != mask[i - w]);
                if !edge {
                    continue;
                }
                total += 1;
                let found = (-t..=t).any(|dy| {
                    let yy = y as isize + dy;
                    yy >= 0
                        && yy < h as isize
                        && (-t..=t).any(|dx| {
                            let xx = x as isize + dx;
                            xx >= 0 && xx < w as isize && sp[yy as usize * w + xx as usize]
                        })
                });
                hit += found as u64;
            }
        }
        Ok(if total == 0 { 1.0 } else { hit as f64 / total as f64 })
    }
}
