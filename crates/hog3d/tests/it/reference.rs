//! The DPM HOG as it was written before its row passes were vectorised
//! (one pixel at a time, the same bands of rows): the optimised `hog` must
//! give the same features to the bit.
#![allow(clippy::needless_range_loop)]

use image::RgbImage;

const HOG_DIMS: usize = 32;
const INSENSITIVE: usize = 18;
const UU: [f32; 9] = [1.0000, 0.9397, 0.7660, 0.500, 0.1736, -0.1736, -0.5000, -0.7660, -0.9397];
const VV: [f32; 9] = [0.0000, 0.3420, 0.6428, 0.8660, 0.9848, 0.9848, 0.8660, 0.6428, 0.3420];

/// `(cells per row, rows, values)` of the DPM HOG with cells of `sbin`.
pub(crate) fn reference_hog(img: &RgbImage, sbin: usize) -> (usize, usize, Vec<f32>) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let round = |n: usize| (n as f64 / sbin as f64).round() as usize;
    let (bw, bh) = (round(w), round(h));
    let (ow, oh) = (bw.saturating_sub(2), bh.saturating_sub(2));
    if ow == 0 || oh == 0 || w < 3 || h < 3 {
        return (ow, oh, Vec::new());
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
    let row = |y: usize| &raw[3 * y * w..3 * (y + 1) * w];
    // One band of pixel rows into a histogram of its own (the cell rows it
    // can touch); bands are fixed, and merged in order, so the sums do not
    // depend on the number of threads.
    let band = |y0: usize, y1: usize| -> (usize, Vec<f32>) {
        let cy0 = ys[y0].0.max(0) as usize;
        let cy1 = ((ys[y1 - 1].0 + 2).max(0) as usize).min(bh);
        let mut hist = vec![0f32; (cy1 - cy0) * bw * 18];
        for (y, &(iyp, vy0)) in ys.iter().enumerate().take(y1).skip(y0) {
            // Pixel reads are clamped to the last-but-one row/column.
            let yc = y.min(h - 2);
            let (up, mid, down) = (row(yc - 1), row(yc), row(yc + 1));
            let vy1 = 1.0 - vy0;
            for (x, &(ixp, vx0)) in xs.iter().enumerate().take(vw - 1).skip(1) {
                let xc = x.min(w - 2);
                let (mut dx, mut dy, mut v) = (0f32, 0f32, -1f32);
                for c in 0..3 {
                    let gx = mid[3 * (xc + 1) + c] as f32 - mid[3 * (xc - 1) + c] as f32;
                    let gy = down[3 * xc + c] as f32 - up[3 * xc + c] as f32;
                    let m = gx * gx + gy * gy;
                    if m > v {
                        (dx, dy, v) = (gx, gy, m);
                    }
                }
                // Snap to one of 18 orientations: the largest |dot| (first
                // one on ties), its sign choosing o or o + 9 — the same
                // choice as `features.cc`'s two-branch test, written so it
                // compiles to selects.
                let (mut best, mut bo) = (0f32, 0usize);
                for o in 0..9 {
                    let dot = UU[o] * dx + VV[o] * dy;
                    let a = dot.abs();
                    let take = a > best;
                    best = if take { a } else { best };
                    let bin = if dot > 0.0 { o } else { o + 9 };
                    bo = if take { bin } else { bo };
                }
                let vx1 = 1.0 - vx0;
                let mag = v.sqrt();
                let mut vote = |cx: isize, cy: isize, wgt: f32| {
                    if cx >= 0 && cy >= cy0 as isize && (cx as usize) < bw && (cy as usize) < cy1 {
                        hist[((cy as usize - cy0) * bw + cx as usize) * 18 + bo] += wgt * mag;
                    }
                };
                vote(ixp, iyp, vx1 * vy1);
                vote(ixp + 1, iyp, vx0 * vy1);
                vote(ixp, iyp + 1, vx1 * vy0);
                vote(ixp + 1, iyp + 1, vx0 * vy0);
            }
        }
        (cy0, hist)
    };
    const BAND_ROWS: usize = 32;
    let bands: Vec<(usize, usize)> =
        (1..vh - 1).step_by(BAND_ROWS).map(|y0| (y0, (y0 + BAND_ROWS).min(vh - 1))).collect();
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
    let mut data = vec![0f32; ow * oh * HOG_DIMS];
    for y in 0..oh {
        for x in 0..ow {
            // The four 2×2 blocks that contain histogram cell (x+1, y+1).
            let n = [
                1.0 / (energy(x + 1, y + 1) + EPS).sqrt(),
                1.0 / (energy(x + 1, y) + EPS).sqrt(),
                1.0 / (energy(x, y + 1) + EPS).sqrt(),
                1.0 / (energy(x, y) + EPS).sqrt(),
            ];
            let src = &hist[((y + 1) * bw + x + 1) * 18..((y + 1) * bw + x + 2) * 18];
            let dst = &mut data[(y * ow + x) * HOG_DIMS..(y * ow + x + 1) * HOG_DIMS];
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
    }
    (ow, oh, data)
}
