//! Pictures of a result: masks tinted over the image, the projected
//! wireframe drawn on it, panels side by side. One renderer for `infer`'s
//! overlay and `eval`'s four-panel overlays.

use geometry::Pose;
use image::{Rgb, RgbImage};

use crate::error::{invalid, Result};
use crate::shape::CarModel3d;

/// Tint colours: a mask's pixels become `image / 2 + tint`.
pub const RED: [u8; 3] = [127, 0, 0];
/// The segmentation's tint.
pub const GREEN: [u8; 3] = [0, 127, 0];
/// The projected volume's tint.
pub const BLUE: [u8; 3] = [0, 0, 100];
/// The wireframe's colour.
pub const YELLOW: [u8; 3] = [255, 255, 0];

/// `image` with the pixels of `mask` (row-major, the image's size) shown
/// as `image / 2 + tint`; the others halved too when `dim_outside`, else
/// unchanged.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a mask of the wrong size.
pub fn tinted(
    image: &RgbImage,
    mask: &[bool],
    tint: [u8; 3],
    dim_outside: bool,
) -> Result<RgbImage> {
    let (w, h) = image.dimensions();
    if mask.len() != (w as usize) * (h as usize) {
        return Err(invalid("overlay mask", format!("{} pixels for a {w}×{h} image", mask.len())));
    }
    let mut out = image.clone();
    if w == 0 {
        return Ok(out);
    }
    let tint_row = |(row, m): (&mut [u8], &[bool])| {
        for (px, &car) in row.chunks_exact_mut(3).zip(m) {
            if car {
                for (v, t) in px.iter_mut().zip(tint) {
                    *v = *v / 2 + t;
                }
            } else if dim_outside {
                for v in px.iter_mut() {
                    *v /= 2;
                }
            }
        }
    };
    let rows = out.chunks_exact_mut(3 * w as usize).zip(mask.chunks_exact(w as usize));
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        let rows: Vec<_> = rows.collect();
        rows.into_par_iter().for_each(tint_row);
    }
    #[cfg(not(feature = "parallel"))]
    rows.for_each(tint_row);
    Ok(out)
}

/// The visible wireframe primitives of `model` at `pose`, as pixels inside
/// a `w × h` image.
pub fn wireframe_pixels(model: &CarModel3d, pose: &Pose, w: u32, h: u32) -> Vec<(u32, u32)> {
    model
        .shape
        .project(pose)
        .into_iter()
        .flatten()
        .filter(|p| {
            p.visible
                && p.pixel.x >= 0.0
                && p.pixel.y >= 0.0
                && p.pixel.x < f64::from(w)
                && p.pixel.y < f64::from(h)
        })
        .map(|p| (p.pixel.x as u32, p.pixel.y as u32))
        .collect()
}

/// Paints `pixels` in `colour`.
pub fn draw_pixels(image: &mut RgbImage, pixels: &[(u32, u32)], colour: [u8; 3]) {
    for &(x, y) in pixels {
        if x < image.width() && y < image.height() {
            image.put_pixel(x, y, Rgb(colour));
        }
    }
}

/// Paints a `(2r + 1)²` square of `colour` at each of `pixels` (a
/// wireframe that shows on a large photo), clipped to the image.
pub fn draw_dots(image: &mut RgbImage, pixels: &[(u32, u32)], colour: [u8; 3], r: u32) {
    let (w, h) = image.dimensions();
    for &(x, y) in pixels {
        for yy in y.saturating_sub(r)..=(y + r).min(h.saturating_sub(1)) {
            for xx in x.saturating_sub(r)..=(x + r).min(w.saturating_sub(1)) {
                image.put_pixel(xx, yy, Rgb(colour));
            }
        }
    }
}

/// The outline of a box `[x0, y0, x1, y1]` (pixels, clipped to the image)
/// in `colour`, `thickness` pixels wide, drawn inwards.
pub fn draw_box(image: &mut RgbImage, bbox: [f64; 4], colour: [u8; 3], thickness: u32) {
    let (w, h) = (image.width() as f64, image.height() as f64);
    if w == 0.0 || h == 0.0 || bbox.iter().any(|v| !v.is_finite()) {
        return;
    }
    let c = |v: f64, hi: f64| v.round().clamp(0.0, hi - 1.0) as u32;
    let (x0, y0, x1, y1) = (c(bbox[0], w), c(bbox[1], h), c(bbox[2], w), c(bbox[3], h));
    if x1 < x0 || y1 < y0 {
        return;
    }
    for t in 0..thickness {
        let (xa, xb) = ((x0 + t).min(x1), x1.saturating_sub(t).max(x0));
        let (ya, yb) = ((y0 + t).min(y1), y1.saturating_sub(t).max(y0));
        for x in x0..=x1 {
            image.put_pixel(x, ya, Rgb(colour));
            image.put_pixel(x, yb, Rgb(colour));
        }
        for y in y0..=y1 {
            image.put_pixel(xa, y, Rgb(colour));
            image.put_pixel(xb, y, Rgb(colour));
        }
    }
}

/// Panels of one height side by side, left to right.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for no panels or panels of different
/// heights.
pub fn side_by_side(panels: &[RgbImage]) -> Result<RgbImage> {
    let h = panels.first().ok_or_else(|| invalid("overlay", "no panels"))?.height();
    if panels.iter().any(|p| p.height() != h) {
        return Err(invalid("overlay", "panels of different heights"));
    }
    let w: u32 = panels.iter().map(RgbImage::width).sum();
    let mut out = RgbImage::new(w, h);
    let mut x0 = 0;
    for p in panels {
        image::imageops::replace(&mut out, p, i64::from(x0), 0);
        x0 += p.width();
    }
    Ok(out)
}

/// The overlay of a result: `mask` tinted green over the image and the
/// model's wireframe at `pose` in yellow.
///
/// # Errors
/// As [`tinted`].
pub fn result_overlay(
    image: &RgbImage,
    mask: &[bool],
    model: &CarModel3d,
    pose: &Pose,
) -> Result<RgbImage> {
    let mut ov = tinted(image, mask, GREEN, false)?;
    let (w, h) = image.dimensions();
    draw_pixels(&mut ov, &wireframe_pixels(model, pose, w, h), YELLOW);
    Ok(ov)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_outline_is_its_border_only_and_clipped() {
        let mut img = RgbImage::new(20, 10);
        draw_box(&mut img, [2.0, 3.0, 8.0, 6.0], [255, 0, 0], 1);
        let red = |x, y| img.get_pixel(x, y).0 == [255, 0, 0];
        assert!(red(2, 3) && red(8, 6) && red(5, 3) && red(2, 5) && red(8, 4));
        assert!(!red(5, 4) && !red(1, 3) && !red(9, 6) && !red(5, 7));
        let painted = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        assert_eq!(painted, 2 * 7 + 2 * 2);
        // Off the image, inverted or NaN: clipped or nothing, never a panic.
        let mut img = RgbImage::new(20, 10);
        draw_box(&mut img, [-5.0, -5.0, 50.0, 50.0], [0, 255, 0], 2);
        assert_eq!(img.get_pixel(0, 0).0, [0, 255, 0]);
        assert_eq!(img.get_pixel(19, 9).0, [0, 255, 0]);
        assert_eq!(img.get_pixel(10, 5).0, [0, 0, 0]);
        draw_box(&mut img, [8.0, 6.0, 2.0, 3.0], [0, 0, 255], 1);
        draw_box(&mut img, [f64::NAN, 0.0, 3.0, 3.0], [0, 0, 255], 1);
        assert!(img.pixels().all(|p| p.0 != [0, 0, 255]));
    }

    #[test]
    fn dots_are_squares_clipped_to_the_image() {
        let mut img = RgbImage::new(10, 10);
        draw_dots(&mut img, &[(5, 5), (0, 9)], [9, 9, 9], 1);
        assert_eq!(img.pixels().filter(|p| p.0 == [9, 9, 9]).count(), 9 + 4);
        assert_eq!(img.get_pixel(4, 6).0, [9, 9, 9]);
        assert_eq!(img.get_pixel(3, 5).0, [0, 0, 0]);
    }

    #[test]
    fn a_tint_is_half_the_pixel_plus_the_tint_and_checks_the_mask_size() {
        let img = RgbImage::from_fn(7, 5, |x, y| Rgb([(x * 30) as u8, (y * 50) as u8, 255]));
        let mask: Vec<bool> = (0..35).map(|i| i % 3 == 0).collect();
        for dim in [false, true] {
            let t = tinted(&img, &mask, GREEN, dim).unwrap();
            for (i, (a, b)) in img.pixels().zip(t.pixels()).enumerate() {
                let want: [u8; 3] = if mask[i] {
                    std::array::from_fn(|c| a.0[c] / 2 + GREEN[c])
                } else if dim {
                    a.0.map(|v| v / 2)
                } else {
                    a.0
                };
                assert_eq!(b.0, want, "pixel {i}, dim {dim}");
            }
        }
        assert!(tinted(&img, &mask[1..], GREEN, false).is_err());
        assert_eq!(tinted(&RgbImage::new(0, 0), &[], RED, true).unwrap().dimensions(), (0, 0));
    }
}
