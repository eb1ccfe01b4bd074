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
    Ok(RgbImage::from_fn(w, h, |x, y| {
        let o = image.get_pixel(x, y).0;
        if mask[(y * w + x) as usize] {
            Rgb(std::array::from_fn(|c| o[c] / 2 + tint[c]))
        } else if dim_outside {
            Rgb(o.map(|v| v / 2))
        } else {
            Rgb(o)
        }
    }))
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
