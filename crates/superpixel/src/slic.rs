//! SLIC superpixels (Achanta et al., PAMI 2012): k-means in
//! (L, a, b, x, y) with a window of twice the grid step, then connectivity
//! enforced.

use image::RgbImage;

use crate::color::srgb_to_lab_d65;
use crate::error::{positive, Error, Result};
use crate::segmentation::{connected_components, Segmentation};

/// Settings of [`slic`]. `Default` follows scikit-image's `slic` (the peer):
/// 400 segments requested, compactness 10, 10 iterations, segments smaller
/// than half the average size merged into a neighbour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlicParams {
    /// Approximate number of superpixels.
    pub n_segments: u32,
    /// Weight `m` of position against colour: `D² = d_lab² + (d_xy·m/S)²`.
    pub compactness: f64,
    /// k-means iterations.
    pub max_iter: u32,
    /// Components smaller than this fraction of `N/n_segments` pixels are
    /// merged into an adjacent superpixel.
    pub min_size_factor: f64,
}

impl Default for SlicParams {
    fn default() -> Self {
        SlicParams { n_segments: 400, compactness: 10.0, max_iter: 10, min_size_factor: 0.5 }
    }
}

#[derive(Clone, Copy, Default)]
struct Centre {
    l: f64,
    a: f64,
    b: f64,
    x: f64,
    y: f64,
}

/// SLIC superpixels of an RGB image, every one 4-connected.
///
/// Centres start on a regular grid of step `S = √(N/n_segments)`; each
/// iteration assigns every pixel to the nearest centre among those whose
/// `2S × 2S` window holds it (ties: the lower centre index) and moves every
/// centre to the mean of its pixels. Rows are processed in parallel with
/// per-row partial sums merged in row order, so the result does not depend
/// on the thread count.
///
/// # Errors
/// [`Error::EmptyImage`], [`Error::InvalidParameter`].
pub fn slic(img: &RgbImage, params: &SlicParams) -> Result<Segmentation> {
    let (wu, hu) = (img.width(), img.height());
    if wu == 0 || hu == 0 {
        return Err(Error::EmptyImage { width: wu, height: hu });
    }
    if params.n_segments == 0 {
        return Err(Error::InvalidParameter {
            what: "n_segments",
            value: 0.0,
            message: "must be at least 1",
        });
    }
    positive("compactness", params.compactness)?;
    if !(params.min_size_factor.is_finite() && params.min_size_factor >= 0.0) {
        return Err(Error::InvalidParameter {
            what: "min_size_factor",
            value: params.min_size_factor,
            message: "must be finite and non-negative",
        });
    }
    let (w, h) = (wu as usize, hu as usize);
    let n = w * h;
    let lab: Vec<[f32; 3]> = img
        .pixels()
        .map(|p| {
            srgb_to_lab_d65([p[0] as f64 / 255.0, p[1] as f64 / 255.0, p[2] as f64 / 255.0])
                .map(|v| v as f32)
        })
        .collect();
    let step = (n as f64 / params.n_segments as f64).sqrt();
    let nx = ((w as f64 / step).round() as usize).max(1);
    let ny = ((h as f64 / step).round() as usize).max(1);
    let (gx, gy) = (w as f64 / nx as f64, h as f64 / ny as f64);
    let mut centres = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = ((i as f64 + 0.5) * gx, (j as f64 + 0.5) * gy);
            let p = lab[(y as usize).min(h - 1) * w + (x as usize).min(w - 1)];
            centres.push(Centre { l: p[0] as f64, a: p[1] as f64, b: p[2] as f64, x, y });
        }
    }
    // The window half-size covers the grid cells, so every pixel has a candidate.
    let radius = gx.max(gy).ceil();
    let m2 = (params.compactness / step).powi(2);
    let mut labels = vec![0u32; n];
    for _ in 0..params.max_iter.max(1) {
        let sums = assign(&lab, w, &centres, radius, m2, &mut labels);
        for (c, s) in centres.iter_mut().zip(sums) {
            if s[5] > 0.0 {
                *c = Centre {
                    l: s[0] / s[5],
                    a: s[1] / s[5],
                    b: s[2] / s[5],
                    x: s[3] / s[5],
                    y: s[4] / s[5],
                };
            }
        }
    }
    let min_size = (params.min_size_factor * n as f64 / params.n_segments as f64) as usize;
    let (labels, count) = enforce_connectivity(w, h, &labels, min_size);
    Ok(Segmentation::from_dense(wu, hu, labels, count))
}

/// One assignment step; returns per centre the sums (L, a, b, x, y, count)
/// of its new pixels.
fn assign(
    lab: &[[f32; 3]],
    w: usize,
    centres: &[Centre],
    radius: f64,
    m2: f64,
    labels: &mut [u32],
) -> Vec<[f64; 6]> {
    let row = |y: usize, out: &mut [u32]| -> Vec<(u32, [f64; 6])> {
        let yc = y as f64 + 0.5;
        let mut best = vec![f64::INFINITY; w];
        for (k, c) in centres.iter().enumerate() {
            if (c.y - yc).abs() > radius {
                continue;
            }
            let x0 = (c.x - radius).floor().max(0.0) as usize;
            let x1 = ((c.x + radius).ceil() as usize).min(w);
            let dy2 = (c.y - yc) * (c.y - yc);
            for x in x0..x1 {
                let xc = x as f64 + 0.5;
                if (c.x - xc).abs() > radius {
                    continue;
                }
                let p = lab[y * w + x];
                let (dl, da, db) = (p[0] as f64 - c.l, p[1] as f64 - c.a, p[2] as f64 - c.b);
                let d = dl * dl + da * da + db * db + m2 * ((c.x - xc) * (c.x - xc) + dy2);
                if d < best[x] {
                    best[x] = d;
                    out[x] = k as u32;
                }
            }
        }
        // Partial sums of this row, per centre (sparse: only those used).
        let mut acc: Vec<(u32, [f64; 6])> = Vec::new();
        let mut last = usize::MAX;
        for (x, &k) in out.iter().enumerate() {
            let p = lab[y * w + x];
            let v = [p[0] as f64, p[1] as f64, p[2] as f64, x as f64 + 0.5, y as f64 + 0.5, 1.0];
            // Runs of equal labels are the rule: try the previous entry first.
            if last == usize::MAX || acc[last].0 != k {
                last = match acc.iter().position(|e| e.0 == k) {
                    Some(e) => e,
                    None => {
                        acc.push((k, [0.0; 6]));
                        acc.len() - 1
                    }
                };
            }
            acc[last].1.iter_mut().zip(v).for_each(|(s, v)| *s += v);
        }
        acc
    };
    #[cfg(feature = "parallel")]
    let partial: Vec<Vec<(u32, [f64; 6])>> = {
        use rayon::prelude::*;
        labels.par_chunks_mut(w).enumerate().map(|(y, out)| row(y, out)).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let partial: Vec<Vec<(u32, [f64; 6])>> =
        labels.chunks_mut(w).enumerate().map(|(y, out)| row(y, out)).collect();
    let mut sums = vec![[0.0f64; 6]; centres.len()];
    for rowsums in partial {
        for (k, v) in rowsums {
            sums[k as usize].iter_mut().zip(v).for_each(|(s, v)| *s += v);
        }
    }
    sums
}

/// Splits labels into 4-connected components and merges each component
/// smaller than `min_size` into the component of the pixel left of (or
/// above) its first pixel — Achanta's `EnforceLabelConnectivity`.
fn enforce_connectivity(w: usize, h: usize, labels: &[u32], min_size: usize) -> (Vec<u32>, u32) {
    let (comp, count) = connected_components(w, h, labels);
    let mut size = vec![0usize; count as usize];
    let mut first = vec![usize::MAX; count as usize];
    for (i, &c) in comp.iter().enumerate() {
        size[c as usize] += 1;
        if first[c as usize] == usize::MAX {
            first[c as usize] = i;
        }
    }
    // Components are numbered by first pixel, so processing them in order
    // means the neighbour's final label is already known.
    let mut target: Vec<u32> = (0..count).collect();
    for c in 0..count as usize {
        if size[c] >= min_size.max(1) {
            continue;
        }
        let i = first[c];
        let (x, y) = (i % w, i / w);
        let neighbour = if x > 0 {
            Some(comp[i - 1])
        } else if y > 0 {
            Some(comp[i - w])
        } else {
            // The very first component: merge into whatever follows it.
            (i + 1..w * h).map(|j| comp[j]).find(|&d| d != c as u32)
        };
        if let Some(d) = neighbour {
            target[c] = target[d as usize];
        }
    }
    let merged: Vec<u32> = comp.iter().map(|&c| target[c as usize]).collect();
    // Renumber 0..k in raster order.
    let mut id = vec![u32::MAX; count as usize];
    let mut k = 0u32;
    let out = merged
        .iter()
        .map(|&t| {
            if id[t as usize] == u32::MAX {
                id[t as usize] = k;
                k += 1;
            }
            id[t as usize]
        })
        .collect();
    (out, k)
}
