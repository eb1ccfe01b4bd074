//! A HOG sliding-window car detector: boxes out of an image.
//!
//! It stands in for the DPM boxes of the paper's "-DPM" rows: a few root
//! templates (one per aspect-ratio group, no parts), each a linear
//! classifier on the DPM HOG cells of [`hog3d`], trained as an L1-loss
//! linear SVM by dual coordinate descent with hard-negative rounds, and
//! slid over an image pyramid with greedy non-maximum suppression.
//!
//! The crate knows nothing of poses, CRFs or file layouts: it takes
//! images and boxes as values, and its model is plain serde data (the
//! caller chooses the file format).
//!
//! Entry points: [`Detector::train`] on [`DetectorImage`]s, then
//! [`Detector::detect`] (every box above the threshold, after NMS) or
//! [`Detector::best`] (the highest-scoring box), and [`voc_overlap`].
//!
//! # Example
//!
//! A template learnt from one bright square on a dark background finds a
//! square in a new image.
//!
//! ```
//! use detector::{voc_overlap, Detector, DetectorImage, DetectorParams};
//! use image::{Rgb, RgbImage};
//!
//! let scene = |x0: u32, y0: u32| {
//!     RgbImage::from_fn(160, 120, |x, y| {
//!         let inside = (x0..x0 + 48).contains(&x) && (y0..y0 + 32).contains(&y);
//!         if inside { Rgb([220, 200, 40]) } else { Rgb([20, 30, 40]) }
//!     })
//! };
//! let train: Vec<RgbImage> = (0..4).map(|k| scene(20 + 25 * k, 30 + 10 * k)).collect();
//! let imgs: Vec<DetectorImage<'_>> = train
//!     .iter()
//!     .enumerate()
//!     .map(|(k, img)| {
//!         let (x0, y0) = (20.0 + 25.0 * k as f64, 30.0 + 10.0 * k as f64);
//!         DetectorImage { image: img, boxes: vec![[x0, y0, x0 + 47.0, y0 + 31.0]], ignore: vec![] }
//!     })
//!     .collect();
//! let params = DetectorParams { components: 1, hard_negative_images: 2, ..DetectorParams::default() };
//! let det = Detector::train(&imgs, &params)?;
//! let best = det.best(&scene(60, 50))?.expect("a box");
//! assert!(voc_overlap(best.bbox, [60.0, 50.0, 107.0, 81.0]) > 0.5, "{:?}", best.bbox);
//! # Ok::<(), detector::Error>(())
//! ```

mod boxes;
mod detector;
mod error;
mod view;

pub use boxes::voc_overlap;
pub use detector::{
    Component, Detection, Detector, DetectorImage, DetectorParams, DETECTOR_VERSION,
};
pub use error::{Error, Result};
pub use view::{view_bin, ViewClassifier, ViewExample, ViewParams, VIEW_VERSION};
