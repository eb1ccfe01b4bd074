//! A small line plot as PNG (no font: the report names the axes and the
//! colours), for the curves over IoU thresholds.

use image::{Rgb, RgbImage};

/// Plots series of `y ∈ [0, 100]` over evenly spaced `x ∈ [0, 1]`, one
/// colour each, with a light grid at quarters.
pub(crate) fn curves(series: &[(&[f64], [u8; 3])]) -> RgbImage {
    let (w, h) = (640u32, 420u32);
    let (l, r, t, b) = (50i64, 20i64, 20i64, 40i64);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let (pw, ph) = (w as i64 - l - r, h as i64 - t - b);
    let to_px = |x: f64, y: f64| {
        (l + (x * pw as f64).round() as i64, t + ph - (y / 100.0 * ph as f64).round() as i64)
    };
    let put = |img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    };
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let (x, _) = to_px(f, 0.0);
        let (_, y) = to_px(0.0, 100.0 * f);
        for i in 0..=ph {
            put(&mut img, x, t + i, [225, 225, 225]);
        }
        for i in 0..=pw {
            put(&mut img, l + i, y, [225, 225, 225]);
        }
    }
    for i in 0..=pw {
        put(&mut img, l + i, t + ph, [0, 0, 0]);
    }
    for i in 0..=ph {
        put(&mut img, l, t + i, [0, 0, 0]);
    }
    for (ys, c) in series {
        let n = ys.len().max(2) - 1;
        for k in 0..ys.len().saturating_sub(1) {
            let (x0, y0) = to_px(k as f64 / n as f64, ys[k].clamp(0.0, 100.0));
            let (x1, y1) = to_px((k + 1) as f64 / n as f64, ys[k + 1].clamp(0.0, 100.0));
            let steps = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
            for s in 0..=steps {
                let x = x0 + (x1 - x0) * s / steps;
                let y = y0 + (y1 - y0) * s / steps;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    put(&mut img, x + dx, y + dy, *c);
                }
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_rising_line_goes_from_bottom_left_to_top_right() {
        let img = super::curves(&[(&[0.0, 100.0], [255, 0, 0])]);
        assert_eq!(img.get_pixel(50, 380).0, [255, 0, 0], "the start (0, 0)");
        assert_eq!(img.get_pixel(620, 20).0, [255, 0, 0], "the end (1, 100)");
        assert_eq!(img.get_pixel(600, 390).0, [255, 255, 255]);
    }
}
