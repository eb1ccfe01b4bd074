//! A label map: every pixel's superpixel.

use crate::error::{Error, Result};

/// A partition of a `width × height` image into `count` superpixels:
/// `labels[y·width + x] < count`, every label used at least once.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Segmentation {
    width: u32,
    height: u32,
    labels: Vec<u32>,
    count: u32,
}

impl Segmentation {
    /// A segmentation from a label map; labels are renumbered `0..count` in
    /// order of first appearance (raster order), so any integer labels work.
    ///
    /// # Errors
    /// [`Error::EmptyImage`], [`Error::SizeMismatch`].
    pub fn from_labels(width: u32, height: u32, labels: &[u32]) -> Result<Segmentation> {
        let n = width as usize * height as usize;
        if n == 0 {
            return Err(Error::EmptyImage { width, height });
        }
        if labels.len() != n {
            return Err(Error::SizeMismatch { what: "label map", expected: n, got: labels.len() });
        }
        let mut map = std::collections::HashMap::new();
        let mut out = Vec::with_capacity(n);
        for &l in labels {
            let next = map.len() as u32;
            out.push(*map.entry(l).or_insert(next));
        }
        Ok(Segmentation { width, height, labels: out, count: map.len() as u32 })
    }

    /// A segmentation that keeps the given numbering: `labels` must use
    /// every label of `0..count` (any order of first appearance).
    ///
    /// # Errors
    /// [`Error::EmptyImage`], [`Error::SizeMismatch`], and
    /// [`Error::InvalidParameter`] if a label below the largest is unused.
    pub fn from_dense_labels(width: u32, height: u32, labels: Vec<u32>) -> Result<Segmentation> {
        let n = width as usize * height as usize;
        if n == 0 {
            return Err(Error::EmptyImage { width, height });
        }
        if labels.len() != n {
            return Err(Error::SizeMismatch { what: "label map", expected: n, got: labels.len() });
        }
        let count = labels.iter().copied().max().map_or(0, |m| m + 1);
        let mut used = vec![false; count as usize];
        for &l in &labels {
            used[l as usize] = true;
        }
        if let Some(l) = used.iter().position(|&u| !u) {
            return Err(Error::InvalidParameter {
                what: "unused label of a dense label map",
                value: l as f64,
                message: "every label below the largest must be used",
            });
        }
        Ok(Segmentation { width, height, labels, count })
    }

    /// A segmentation whose labels are already `0..count`, each used.
    pub(crate) fn from_dense(
        width: u32,
        height: u32,
        labels: Vec<u32>,
        count: u32,
    ) -> Segmentation {
        debug_assert!(labels.iter().all(|&l| l < count));
        Segmentation { width, height, labels, count }
    }

    /// Image width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of superpixels.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// The label of every pixel, row-major.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The label of pixel `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn label(&self, x: u32, y: u32) -> u32 {
        self.labels[(y * self.width + x) as usize]
    }

    /// Splits every superpixel that is not 4-connected into its connected
    /// components, numbered in raster order of their first pixel.
    pub fn split_disconnected(&self) -> Segmentation {
        let (labels, count) =
            connected_components(self.width as usize, self.height as usize, &self.labels);
        Segmentation { width: self.width, height: self.height, labels, count }
    }

    /// Pixels of the image where a 4-neighbour has another label (on both
    /// sides of each boundary).
    pub fn boundary(&self) -> Vec<bool> {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut b = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if x + 1 < w && self.labels[i] != self.labels[i + 1] {
                    b[i] = true;
                    b[i + 1] = true;
                }
                if y + 1 < h && self.labels[i] != self.labels[i + w] {
                    b[i] = true;
                    b[i + w] = true;
                }
            }
        }
        b
    }

    /// Writes the label map as a binary 16-bit PGM (`P5`, big-endian), the
    /// format of the peers' `--save` (labels above 65535 are clamped).
    pub fn to_pgm16(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n65535\n", self.width, self.height).into_bytes();
        out.reserve(self.labels.len() * 2);
        for &l in &self.labels {
            out.extend_from_slice(&(l.min(65535) as u16).to_be_bytes());
        }
        out
    }
}

/// 4-connected components of a label map (union–find over right and down
/// neighbours), numbered in raster order.
pub(crate) fn connected_components(w: usize, h: usize, labels: &[u32]) -> (Vec<u32>, u32) {
    let n = w * h;
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            let g = p[p[i as usize] as usize];
            p[i as usize] = g;
            i = g;
        }
        i
    }
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            for j in [
                if x + 1 < w { Some(i + 1) } else { None },
                if y + 1 < h { Some(i + w) } else { None },
            ]
            .into_iter()
            .flatten()
            {
                if labels[i] == labels[j] {
                    let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                    if a != b {
                        // Keep the smaller index as the root: the component's
                        // first pixel in raster order.
                        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                        parent[hi as usize] = lo;
                    }
                }
            }
        }
    }
    let mut out = vec![0u32; n];
    let mut id = vec![u32::MAX; n];
    let mut count = 0u32;
    for (i, o) in out.iter_mut().enumerate() {
        let r = find(&mut parent, i as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count;
            count += 1;
        }
        *o = id[r];
    }
    (out, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_labels_keep_their_numbering() {
        let s = Segmentation::from_dense_labels(3, 1, vec![2, 0, 1]).unwrap();
        assert_eq!((s.labels(), s.count()), (&[2u32, 0, 1][..], 3));
        assert!(Segmentation::from_dense_labels(3, 1, vec![2, 0, 0]).is_err(), "label 1 unused");
        assert!(Segmentation::from_dense_labels(3, 1, vec![0, 0]).is_err());
    }
}
