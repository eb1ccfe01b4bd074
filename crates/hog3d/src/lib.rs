//! The shape cost of the paper: HOG features and (to come) the 3-D
//! wireframe car model matched against them.
//!
//! Today: [`hog`], the DPM / voc-release 31-D HOG (plus the 32nd truncation
//! channel) with 8-pixel cells, exactly as `features.cc` computes it, and
//! the [`MatchMap`] `H(u, v, w)` (the 9 contrast-insensitive channels in
//! `[0, 1]`, optionally quantised) with O(1) range maxima, and the
//! [`Wireframe`] of [`EdgePrimitive`]s extracted from a mesh's feature
//! edges, with its JSON file. The
//! wireframe model, the projection of its edge primitives, the detection and
//! shape scores and their sound bounds over pose cells are the rest of this
//! crate's issue.
//!
//! # Example
//! ```
//! use image::{Rgb, RgbImage};
//! use hog3d::{hog, HogParams, HOG_DIMS, INSENSITIVE};
//!
//! // A vertical edge: the gradient points along x, orientation bin 0.
//! let img = RgbImage::from_fn(64, 48, |x, _| if x < 32 { Rgb([0, 0, 0]) } else { Rgb([255, 255, 255]) });
//! let f = hog(&img, &HogParams::default())?;
//! assert_eq!((f.width(), f.height()), (6, 4));
//! let c = f.cell(3, 1);
//! assert_eq!(c.len(), HOG_DIMS);
//! assert!(c[INSENSITIVE] > 0.1 && c[INSENSITIVE + 4] == 0.0);
//! # Ok::<(), hog3d::Error>(())
//! ```

mod error;
mod hog;
mod matching;
mod score;
mod wireframe;

pub use error::{Error, Result};
pub use hog::{hog, HogFeatures, HogParams, HOG_DIMS, INSENSITIVE};
pub use matching::{MatchMap, BINS};
pub use score::{ProjectedPrimitive, ShapeModel};
pub use wireframe::{EdgePrimitive, ExtractParams, Wireframe};
