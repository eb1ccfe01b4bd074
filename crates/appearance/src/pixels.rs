//! Per-pixel measurements at half resolution: Lab colour, the 17-filter
//! bank of TextonBoost (specs/08 §2), and contrast-insensitive gradient
//! orientation.
//!
//! Everything is computed on the image box-averaged 2×2 (the filter scales
//! are halved, so they stay the bank's scales in full-resolution pixels):
//! four times less work, and superpixels of a few hundred pixels still get
//! enough samples for their histograms.

use image::RgbImage;

/// Responses of the filter bank.
pub const FILTERS: usize = 17;
/// Contrast-insensitive orientation bins.
pub const ORIENTATIONS: usize = 9;

/// The half-resolution measurements of one image.
#[derive(Clone, Debug)]
pub(crate) struct PixelData {
    /// Half-resolution width and height.
    pub(crate) w: usize,
    pub(crate) h: usize,
    /// Lab colour per sample.
    pub(crate) lab: Vec<[f32; 3]>,
    /// Filter responses per sample.
    pub(crate) bank: Vec<[f32; FILTERS]>,
    /// Gradient orientation bin and magnitude per sample.
    pub(crate) grad: Vec<(u8, f32)>,
}

/// Lab of the image averaged over 2×2 blocks (the last odd row / column
/// is dropped).
fn half_lab(img: &RgbImage) -> (usize, usize, Vec<[f32; 3]>) {
    let (w, h) = ((img.width() / 2).max(1) as usize, (img.height() / 2).max(1) as usize);
    let mut out = Vec::with_capacity(w * h);
    let (iw, ih) = (img.width(), img.height());
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0f64; 3];
            let mut n = 0.0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (px, py) = (2 * x as u32 + dx, 2 * y as u32 + dy);
                if px < iw && py < ih {
                    let lab = superpixel::srgb8_to_lab_d65(img.get_pixel(px, py).0);
                    for k in 0..3 {
                        acc[k] += lab[k];
                    }
                    n += 1.0;
                }
            }
            out.push(acc.map(|v| (v / n) as f32));
        }
    }
    (w, h, out)
}

/// A normalised Gaussian and its first and second derivatives, truncated
/// at ±⌈3σ⌉.
fn kernels(sigma: f64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let r = (3.0 * sigma).ceil() as i64;
    let g: Vec<f64> = (-r..=r).map(|x| (-(x * x) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f64 = g.iter().sum();
    let g: Vec<f64> = g.iter().map(|v| v / s).collect();
    let d1: Vec<f32> =
        (-r..=r).zip(&g).map(|(x, v)| (-(x as f64) / (sigma * sigma) * v) as f32).collect();
    let d2: Vec<f32> = (-r..=r)
        .zip(&g)
        .map(|(x, v)| (((x * x) as f64 / sigma.powi(4) - 1.0 / (sigma * sigma)) * v) as f32)
        .collect();
    (g.iter().map(|&v| v as f32).collect(), d1, d2)
}

/// Mirror index into `0..n`.
fn mirror(i: i64, n: usize) -> usize {
    let n = n as i64;
    if n == 1 {
        return 0;
    }
    let p = 2 * (n - 1);
    let m = i.rem_euclid(p);
    (if m >= n { p - m } else { m }) as usize
}

/// Separable filtering of one channel: `kx` along x, then `ky` along y.
fn separable(src: &[f32], w: usize, h: usize, kx: &[f32], ky: &[f32]) -> Vec<f32> {
    let (rx, ry) = ((kx.len() / 2) as i64, (ky.len() / 2) as i64);
    let mut tmp = vec![0f32; w * h];
    // Each row mirrored out by the kernel's radius once, so the taps read a
    // plain window (the same sums, in the same order, as mirroring per tap).
    let mut padded = vec![0f32; w + 2 * rx as usize];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        for (j, v) in padded.iter_mut().enumerate() {
            *v = row[mirror(j as i64 - rx, w)];
        }
        for (t, window) in tmp[y * w..(y + 1) * w].iter_mut().zip(padded.windows(kx.len())) {
            let mut acc = 0f32;
            for (&c, &v) in kx.iter().zip(window) {
                acc += c * v;
            }
            *t = acc;
        }
    }
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        for (k, &c) in ky.iter().enumerate() {
            let sy = mirror(y as i64 + k as i64 - ry, h);
            let (o, s) = (&mut out[y * w..(y + 1) * w], &tmp[sy * w..(sy + 1) * w]);
            for x in 0..w {
                o[x] += c * s[x];
            }
        }
    }
    out
}

/// Measures one image.
pub(crate) fn measure(img: &RgbImage) -> PixelData {
    let (w, h, lab) = half_lab(img);
    let chan = |k: usize| -> Vec<f32> { lab.iter().map(|p| p[k]).collect() };
    let (l, a, b) = (chan(0), chan(1), chan(2));
    // The bank's σ are in full-resolution pixels; here a sample is two.
    let k = |s: f64| kernels(s / 2.0);
    let (g1, _, d2_1) = k(1.0);
    let (g2, d1_2, d2_2) = k(2.0);
    let (g3, _, _) = k(3.0);
    let (g4, d1_4, d2_4) = k(4.0);
    let (_, _, d2_8) = k(8.0);
    let jobs: Vec<Box<dyn Fn() -> Vec<f32> + Sync + '_>> = vec![
        Box::new(|| separable(&l, w, h, &g1, &g1)),
        Box::new(|| separable(&l, w, h, &g2, &g2)),
        Box::new(|| separable(&l, w, h, &g3, &g3)),
        Box::new(|| separable(&a, w, h, &g1, &g1)),
        Box::new(|| separable(&a, w, h, &g2, &g2)),
        Box::new(|| separable(&a, w, h, &g3, &g3)),
        Box::new(|| separable(&b, w, h, &g1, &g1)),
        Box::new(|| separable(&b, w, h, &g2, &g2)),
        Box::new(|| separable(&b, w, h, &g3, &g3)),
        // Derivatives of Gaussians on L, both directions.
        Box::new(|| separable(&l, w, h, &d1_2, &g2)),
        Box::new(|| separable(&l, w, h, &d1_4, &g3)),
        Box::new(|| separable(&l, w, h, &g2, &d1_2)),
        Box::new(|| separable(&l, w, h, &g3, &d1_4)),
        // Laplacian-like: second derivative along one axis, smoothing along
        // the other, summed over both orders: (1,1), (2,2), (4,3), (8,4).
        Box::new(|| add(separable(&l, w, h, &g1, &d2_1), &separable(&l, w, h, &d2_1, &g1))),
        Box::new(|| add(separable(&l, w, h, &g2, &d2_2), &separable(&l, w, h, &d2_2, &g2))),
        Box::new(|| add(separable(&l, w, h, &g3, &d2_4), &separable(&l, w, h, &d2_4, &g3))),
        Box::new(|| add(separable(&l, w, h, &g4, &d2_8), &separable(&l, w, h, &d2_8, &g4))),
    ];
    let responses: Vec<Vec<f32>> = crate::par::map(&jobs, |_, f| f());
    let mut bank = vec![[0f32; FILTERS]; w * h];
    for (f, r) in responses.iter().enumerate() {
        for (i, v) in r.iter().enumerate() {
            bank[i][f] = *v;
        }
    }
    // Contrast-insensitive orientation of the L gradient (central
    // differences), nearest of 9 bins over 180°.
    let mut grad = vec![(0u8, 0f32); w * h];
    for y in 0..h {
        for x in 0..w {
            let at = |xx: i64, yy: i64| l[mirror(yy, h) * w + mirror(xx, w)];
            let gx = at(x as i64 + 1, y as i64) - at(x as i64 - 1, y as i64);
            let gy = at(x as i64, y as i64 + 1) - at(x as i64, y as i64 - 1);
            let mag = (gx * gx + gy * gy).sqrt();
            let theta = gy.atan2(gx).rem_euclid(std::f32::consts::PI);
            let bin = ((theta / std::f32::consts::PI * ORIENTATIONS as f32).round() as usize)
                % ORIENTATIONS;
            grad[y * w + x] = (bin as u8, mag);
        }
    }
    PixelData { w, h, lab, bank, grad }
}

fn add(mut a: Vec<f32>, b: &[f32]) -> Vec<f32> {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filter as first written: the mirror taken per tap.
    fn separable_per_tap(src: &[f32], w: usize, h: usize, kx: &[f32], ky: &[f32]) -> Vec<f32> {
        let (rx, ry) = ((kx.len() / 2) as i64, (ky.len() / 2) as i64);
        let mut tmp = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0f32;
                for (k, &c) in kx.iter().enumerate() {
                    acc += c * src[y * w + mirror(x as i64 + k as i64 - rx, w)];
                }
                tmp[y * w + x] = acc;
            }
        }
        let mut out = vec![0f32; w * h];
        for y in 0..h {
            for (k, &c) in ky.iter().enumerate() {
                let sy = mirror(y as i64 + k as i64 - ry, h);
                for x in 0..w {
                    out[y * w + x] += c * tmp[sy * w + x];
                }
            }
        }
        out
    }

    #[test]
    fn the_padded_filter_is_the_per_tap_filter_to_the_bit() {
        let mut state = 7u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 40) as f32) / (1u64 << 24) as f32 * 100.0 - 50.0
        };
        for (w, h) in [(1, 1), (1, 9), (3, 2), (17, 11), (40, 3)] {
            let src: Vec<f32> = (0..w * h).map(|_| next()).collect();
            for sigma in [0.5, 1.5, 4.0] {
                let (g, d1, d2) = kernels(sigma);
                for (kx, ky) in [(&g, &g), (&d1, &g), (&g, &d2)] {
                    let a = separable(&src, w, h, kx, ky);
                    let b = separable_per_tap(&src, w, h, kx, ky);
                    assert!(
                        a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
                        "{w}×{h}, σ {sigma}"
                    );
                }
            }
        }
    }

    #[test]
    fn kernels_and_mirroring() {
        let (g, d1, d2) = kernels(1.5);
        assert!((g.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!(d1.iter().sum::<f32>().abs() < 1e-6, "odd");
        assert!(d2[d2.len() / 2] < 0.0, "a dip at the centre");
        assert_eq!((mirror(-1, 5), mirror(5, 5), mirror(7, 5)), (1, 3, 1));
        assert_eq!(mirror(3, 1), 0);
    }

    #[test]
    fn a_vertical_edge_has_horizontal_gradients() {
        let img = RgbImage::from_fn(40, 30, |x, _| {
            if x < 20 {
                image::Rgb([20, 20, 20])
            } else {
                image::Rgb([220, 220, 220])
            }
        });
        let d = measure(&img);
        assert_eq!((d.w, d.h), (20, 15));
        let (bin, mag) = d.grad[7 * 20 + 10];
        assert!(mag > 10.0 && bin == 0, "bin {bin} magnitude {mag}");
        assert!(d.bank[7 * 20 + 10][9].abs() > 1.0, "x-derivative responds");
        assert!(d.bank[7 * 20 + 10][11].abs() < 1e-3, "y-derivative does not");
    }
}
