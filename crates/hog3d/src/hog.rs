//! The HOG features of Felzenszwalb et al.'s deformable part models
//! (voc-release `features.cc`; specs/02 §1).

use image::RgbImage;

use crate::error::{Error, Result};

/// Settings of [`hog`]. `Default` is the DPM's: 8-pixel cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HogParams {
    /// Cell size in pixels (`sbin`).
    pub cell_size: usize,
}

impl Default for HogParams {
    fn default() -> Self {
        HogParams { cell_size: 8 }
    }
}

/// Number of channels per cell: 18 contrast-sensitive orientations, 9
/// contrast-insensitive ones, 4 texture (gradient energy) channels and the
/// truncation channel (always 0 here).
pub const HOG_DIMS: usize = 32;

/// First contrast-insensitive channel.
pub const INSENSITIVE: usize = 18;

/// HOG features on a grid of cells, row-major, [`HOG_DIMS`] channels per
/// cell. Cell `(x, y)` covers the pixels `[8(x+1), 8(x+2)) × [8(y+1),
/// 8(y+2))` (the DPM drops the border cells of its histogram grid).
#[derive(Clone, Debug, PartialEq)]
pub struct HogFeatures {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl HogFeatures {
    /// Cells per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows of cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The channels of cell `(x, y)`.
    ///
    /// # Panics
    /// If the cell is outside the grid.
    pub fn cell(&self, x: usize, y: usize) -> &[f32] {
        let i = (y * self.width + x) * HOG_DIMS;
        &self.data[i..i + HOG_DIMS]
    }

    /// All values, cell after cell.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
}

/// The 9 unit vectors at 0°, 20°, …, 160° (y down), as `features.cc`
/// lists them.
const UU: [f32; 9] = [1.0000, 0.9397, 0.7660, 0.500, 0.1736, -0.1736, -0.5000, -0.7660, -0.9397];
const VV: [f32; 9] = [0.0000, 0.3420, 0.6428, 0.8660, 0.9848, 0.9848, 0.8660, 0.6428, 0.3420];

/// The gradient `(dx, dy)` of squared magnitude `v` as its magnitude and
/// one of 18 orientation bins (see [`hog`]), with selects only.
#[inline(always)]
fn snap(dx: f32, dy: f32, v: f32) -> (f32, u8) {
    let (mut best, mut bo) = (0f32, 0u8);
    for o in 0..9 {
        let dot = UU[o] * dx + VV[o] * dy;
        let a = dot.abs();
        let take = a > best;
        best = if take { a } else { best };
        let b = if dot > 0.0 { o as u8 } else { o as u8 + 9 };
        bo = if take { b } else { bo };
    }
    (v.sqrt(), bo)
}

/// DPM HOG features of an RGB image (values 0–255, as voc-release).
///
/// Per pixel, the colour channel with the largest gradient (central
/// differences) gives the gradient; its orientation is snapped to the
/// nearest of 18 directions; its magnitude is voted bilinearly into the 4
/// nearest cells. Each cell is normalised by its 4 surrounding 2×2 blocks
/// (`1/√(energy + 10⁻⁴)`), every normalised value truncated at 0.2, and the
/// 4 versions averaged (×0.5) into 18 contrast-sensitive and 9
/// contrast-insensitive channels, plus 4 texture channels (`0.2357·Σ`).
/// The grid is `(round(H/8) − 2) × (round(W/8) − 2)` cells (empty for small
/// images).
///
/// # Errors
/// [`Error::InvalidParameter`] for a cell size of 0.
///
/// # Complexity
/// O(W·H).
pub fn hog(img: &RgbImage, params: &HogParams) -> Result<HogFeatures> {
    let sbin = params.cell_size;
    if sbin == 0 {
        return Err(Error::InvalidParameter {
            what: "cell_size",
            message: "must be at least 1".into(),
        });
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let round = |n: usize| (n as f64 / sbin as f64).round() as usize;
    let (bw, bh) = (round(w), round(h));
    let (ow, oh) = (bw.saturating_sub(2), bh.saturating_sub(2));
    if ow == 0 || oh == 0 || w < 3 || h < 3 {
        return Ok(HogFeatures { width: ow, height: oh, data: Vec::new() });
    }
    let (vw, vh) = (bw * sbin, bh * sbin);
    let raw = img.as_raw();
    // Bilinear weights depend on x (and y) alone: tabulate them.
    let interp = |n: usize| -> Vec<(isize, f32)> {
        (0..n)
            .map(|i| {
                let p = (i as f32 + 0.5) / sbin as f32 - 0.5;
                let ip = p.floor();
                (ip as isize, p - ip)
            })
            .collect()
    };
    let (xs, ys) = (interp(vw), interp(vh));
    // Each pixel row as three planes of f32 (R, G, B), so that a row of
    // gradients is computed with contiguous, branch-free loops.
    let planes = |y: usize, out: &mut [Vec<f32>; 3]| {
        let px = &raw[3 * y * w..3 * (y + 1) * w];
        let [r, g, b] = out;
        r.resize(w, 0.0);
        g.resize(w, 0.0);
        b.resize(w, 0.0);
        for (((p, r), g), b) in px.chunks_exact(3).zip(r.iter_mut()).zip(g.iter_mut()).zip(b) {
            (*r, *g, *b) = (f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
        }
    };
    // Per pixel column, the histogram offsets of its two cell columns
    // (`None` outside the grid).
    let cols: Vec<(Option<usize>, Option<usize>)> = xs
        .iter()
        .map(|&(ixp, _)| {
            let at = |cx: isize| (cx >= 0 && (cx as usize) < bw).then(|| cx as usize * 18);
            (at(ixp), at(ixp + 1))
        })
        .collect();
    // The columns whose neighbours are not clamped: x in [1, interior).
    let interior = (vw - 1).min(w - 1);
    // One band of pixel rows into a histogram of its own (the cell rows it
    // can touch); bands are fixed, and merged in order, so the sums do not
    // depend on the number of threads.
    let band = |y0: usize, y1: usize| -> (usize, Vec<f32>) {
        let cy0 = ys[y0].0.max(0) as usize;
        let cy1 = ((ys[y1 - 1].0 + 2).max(0) as usize).min(bh);
        let mut hist = vec![0f32; (cy1 - cy0) * bw * 18];
        let new_planes = || [Vec::with_capacity(w), Vec::with_capacity(w), Vec::with_capacity(w)];
        let (mut up, mut mid, mut down) = (new_planes(), new_planes(), new_planes());
        let mut loaded = usize::MAX;
        // Per column of the row: the gradient's magnitude and its bin.
        let (mut mag, mut bin) = (vec![0f32; vw], vec![0u8; vw]);
        for (y, &(iyp, vy0)) in ys.iter().enumerate().take(y1).skip(y0) {
            // Pixel reads are clamped to the last-but-one row/column.
            let yc = y.min(h - 2);
            if yc != loaded {
                if loaded != usize::MAX && yc == loaded + 1 {
                    // Roll the three rows down by one.
                    std::mem::swap(&mut up, &mut mid);
                    std::mem::swap(&mut mid, &mut down);
                    planes(yc + 1, &mut down);
                } else {
                    planes(yc - 1, &mut up);
                    planes(yc, &mut mid);
                    planes(yc + 1, &mut down);
                }
                loaded = yc;
            }
            // The colour channel of largest gradient (the first on ties),
            // its orientation snapped to one of 18: the largest |dot| with
            // the nine directions (first on ties), its sign choosing o or
            // o + 9, as `features.cc`'s two-branch test. Over the columns
            // whose neighbours are not clamped, as contiguous loops of
            // selects that the compiler vectorises; the last few columns
            // (clamped reads) one at a time, by the same operations.
            let n = interior.saturating_sub(1);
            {
                // Each channel's four neighbours over the columns 1..=n.
                fn side(p: &[Vec<f32>; 3], c: usize, o: usize, n: usize) -> &[f32] {
                    &p[c][o..o + n]
                }
                let (l, r) = (
                    [0, 1, 2].map(|c| side(&mid, c, 0, n)),
                    [0, 1, 2].map(|c| side(&mid, c, 2, n)),
                );
                let (u, d) = (
                    [0, 1, 2].map(|c| side(&up, c, 1, n)),
                    [0, 1, 2].map(|c| side(&down, c, 1, n)),
                );
                let (mg, bn) = (&mut mag[1..n + 1], &mut bin[1..n + 1]);
                for i in 0..n {
                    let g = |c: usize| {
                        let gx = r[c][i] - l[c][i];
                        let gy = d[c][i] - u[c][i];
                        (gx, gy, gx * gx + gy * gy)
                    };
                    // The first channel always wins against the start (−1).
                    let (mut dx, mut dy, mut v) = g(0);
                    for c in 1..3 {
                        let (gx, gy, m) = g(c);
                        let take = m > v;
                        dx = if take { gx } else { dx };
                        dy = if take { gy } else { dy };
                        v = if take { m } else { v };
                    }
                    (mg[i], bn[i]) = snap(dx, dy, v);
                }
            }
            for x in interior.max(1)..vw - 1 {
                let xc = x.min(w - 2);
                let (mut dx, mut dy, mut v) = (0f32, 0f32, -1f32);
                for c in 0..3 {
                    let gx = mid[c][xc + 1] - mid[c][xc - 1];
                    let gy = down[c][xc] - up[c][xc];
                    let m = gx * gx + gy * gy;
                    if m > v {
                        (dx, dy, v) = (gx, gy, m);
                    }
                }
                (mag[x], bin[x]) = snap(dx, dy, v);
            }
            // Bilinear votes into the four nearest cells, in the same order
            // as ever (the sums are then the same to the bit); which of the
            // two cell rows and columns exist is known per row and column.
            let vy1 = 1.0 - vy0;
            let row_of = |cy: isize| {
                (cy >= cy0 as isize && (cy as usize) < cy1).then(|| (cy as usize - cy0) * bw * 18)
            };
            let (ra, rb) = (row_of(iyp), row_of(iyp + 1));
            for (x, &(_, vx0)) in xs.iter().enumerate().take(vw - 1).skip(1) {
                let (m, bo) = (mag[x], bin[x] as usize);
                let vx1 = 1.0 - vx0;
                let (ca, cb) = cols[x];
                if let Some(r) = ra {
                    if let Some(c) = ca {
                        hist[r + c + bo] += (vx1 * vy1) * m;
                    }
                    if let Some(c) = cb {
                        hist[r + c + bo] += (vx0 * vy1) * m;
                    }
                }
                if let Some(r) = rb {
                    if let Some(c) = ca {
                        hist[r + c + bo] += (vx1 * vy0) * m;
                    }
                    if let Some(c) = cb {
                        hist[r + c + bo] += (vx0 * vy0) * m;
                    }
                }
            }
        }
        (cy0, hist)
    };
    const BAND_ROWS: usize = 32;
    let bands: Vec<(usize, usize)> =
        (1..vh - 1).step_by(BAND_ROWS).map(|y0| (y0, (y0 + BAND_ROWS).min(vh - 1))).collect();
    #[cfg(feature = "parallel")]
    let parts: Vec<(usize, Vec<f32>)> = {
        use rayon::prelude::*;
        bands.par_iter().map(|&(a, b)| band(a, b)).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let parts: Vec<(usize, Vec<f32>)> = bands.iter().map(|&(a, b)| band(a, b)).collect();
    let mut hist = vec![0f32; bw * bh * 18];
    for (cy0, part) in parts {
        let off = cy0 * bw * 18;
        hist[off..off + part.len()].iter_mut().zip(part).for_each(|(h, p)| *h += p);
    }
    // Energy of each cell: squared norm of its contrast-insensitive histogram.
    let norm: Vec<f32> = hist
        .chunks_exact(18)
        .map(|c| (0..9).map(|o| (c[o] + c[o + 9]) * (c[o] + c[o + 9])).sum())
        .collect();
    let energy = |cx: usize, cy: usize| {
        norm[cy * bw + cx]
            + norm[cy * bw + cx + 1]
            + norm[(cy + 1) * bw + cx]
            + norm[(cy + 1) * bw + cx + 1]
    };
    const EPS: f32 = 0.0001;
    // One row of cells at a time (rows are independent: in parallel with
    // the feature on, the same values either way).
    let cell_row = |y: usize, out: &mut [f32]| {
        for x in 0..ow {
            // The four 2×2 blocks that contain histogram cell (x+1, y+1).
            let n = [
                1.0 / (energy(x + 1, y + 1) + EPS).sqrt(),
                1.0 / (energy(x + 1, y) + EPS).sqrt(),
                1.0 / (energy(x, y + 1) + EPS).sqrt(),
                1.0 / (energy(x, y) + EPS).sqrt(),
            ];
            let src = &hist[((y + 1) * bw + x + 1) * 18..((y + 1) * bw + x + 2) * 18];
            let dst = &mut out[x * HOG_DIMS..(x + 1) * HOG_DIMS];
            let mut t = [0f32; 4];
            for o in 0..18 {
                let hk = n.map(|nk| (src[o] * nk).min(0.2));
                dst[o] = 0.5 * (hk[0] + hk[1] + hk[2] + hk[3]);
                for k in 0..4 {
                    t[k] += hk[k];
                }
            }
            for o in 0..9 {
                let s = src[o] + src[o + 9];
                let hk = n.map(|nk| (s * nk).min(0.2));
                dst[INSENSITIVE + o] = 0.5 * (hk[0] + hk[1] + hk[2] + hk[3]);
            }
            for k in 0..4 {
                dst[27 + k] = 0.2357 * t[k];
            }
            dst[31] = 0.0;
        }
    };
    let mut data = vec![0f32; ow * oh * HOG_DIMS];
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        data.par_chunks_mut(ow * HOG_DIMS).enumerate().for_each(|(y, out)| cell_row(y, out));
    }
    #[cfg(not(feature = "parallel"))]
    data.chunks_mut(ow * HOG_DIMS).enumerate().for_each(|(y, out)| cell_row(y, out));
    Ok(HogFeatures { width: ow, height: oh, data })
}
