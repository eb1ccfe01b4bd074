//! Images resampled into a [`TurnedView`]: the perspective crop that puts
//! a car seen far off the optical axis back on it, where the paper's
//! projection is exact (see `geometry::TurnedView`).

use geometry::TurnedView;
use glam::DVec2;
use image::{Rgb, RgbImage};

use crate::error::{invalid, Result};

/// `image` (seen by `view.real()`) as the virtual camera of `view` sees it:
/// each virtual pixel takes the bilinear sample of the real image at
/// [`TurnedView::to_real`] of its centre; pixels whose ray leaves the real
/// image are black.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] when the image is not the real
/// camera's size.
pub fn warp_to_view(image: &RgbImage, view: &TurnedView) -> Result<RgbImage> {
    let real = view.real();
    if image.dimensions() != (real.width(), real.height()) {
        return Err(invalid(
            "turned view",
            format!(
                "a {}×{} image for a {}×{} camera",
                image.width(),
                image.height(),
                real.width(),
                real.height()
            ),
        ));
    }
    let (w, h) = (f64::from(image.width()), f64::from(image.height()));
    let v = view.view();
    Ok(RgbImage::from_fn(v.width(), v.height(), |x, y| {
        let Some(p) = view.to_real(DVec2::new(f64::from(x), f64::from(y))) else {
            return Rgb([0, 0, 0]);
        };
        if !(p.x > -0.5 && p.y > -0.5 && p.x < w - 0.5 && p.y < h - 0.5) {
            return Rgb([0, 0, 0]);
        }
        let (fx, fy) = (p.x.clamp(0.0, w - 1.0), p.y.clamp(0.0, h - 1.0));
        let (xa, ya) = (fx.floor() as u32, fy.floor() as u32);
        let (xb, yb) = ((xa + 1).min(image.width() - 1), (ya + 1).min(image.height() - 1));
        let (tx, ty) = (fx - f64::from(xa), fy - f64::from(ya));
        Rgb(std::array::from_fn(|c| {
            let g = |x: u32, y: u32| f64::from(image.get_pixel(x, y).0[c]);
            let top = g(xa, ya) * (1.0 - tx) + g(xb, ya) * tx;
            let bottom = g(xa, yb) * (1.0 - tx) + g(xb, yb) * tx;
            (top * (1.0 - ty) + bottom * ty).round().clamp(0.0, 255.0) as u8
        }))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Camera;

    #[test]
    fn a_turned_view_centres_the_chosen_pixel_and_a_straight_one_only_shifts() {
        let cam = Camera::pinhole(200, 100, 150.0, 150.0, 60.0, 40.0).unwrap();
        // A bright square around pixel (170, 70).
        let img = RgbImage::from_fn(200, 100, |x, y| {
            if (165..=175).contains(&x) && (65..=75).contains(&y) {
                Rgb([255, 255, 255])
            } else {
                Rgb([20, 20, 20])
            }
        });
        let v = TurnedView::towards_pixel(&cam, DVec2::new(170.0, 70.0)).unwrap();
        let out = warp_to_view(&img, &v).unwrap();
        assert_eq!(out.get_pixel(100, 50).0, [255, 255, 255], "the square at the centre");
        // Looking along the real axis the view is the image moved so the
        // principal point sits at the centre: (60, 40) → (100, 50).
        let straight = TurnedView::towards_pixel(&cam, cam.principal_point()).unwrap();
        let out = warp_to_view(&img, &straight).unwrap();
        assert_eq!(out.get_pixel(10, 5).0, [0, 0, 0], "(−30, −5) is off the real image: black");
        assert_eq!(out.get_pixel(150, 80).0, img.get_pixel(110, 70).0);
        assert_eq!(out.get_pixel(199, 84).0, img.get_pixel(159, 74).0);
        // The square (real x 165–175) moved off the view's right edge.
        assert!(out.pixels().all(|p| p.0 != [255, 255, 255]));
        // The wrong size is an error.
        assert!(warp_to_view(&RgbImage::new(10, 10), &v).is_err());
    }
}
