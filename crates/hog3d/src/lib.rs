//! The shape cost of the paper: HOG features and the 3-D wireframe car
//! model matched against them.
//!
//! - [`hog`]: the DPM / voc-release 31-D HOG (plus the 32nd truncation
//!   channel) with 8-pixel cells, exactly as `features.cc` computes it.
//! - [`MatchMap`]: `H(u, v, w)`, the 9 contrast-insensitive channels in
//!   `[0, 1]` (optionally quantised), with O(1) range maxima over cell
//!   rectangles and orientation sets; [`MatchMap::masked`] and
//!   [`MatchMap::remask`] zero the cells without car pixels, so that the
//!   same bound covers `f_seg`.
//! - [`Wireframe`]: [`EdgePrimitive`]s `(p, e, n1, n2)` from a mesh's
//!   feature and contour-capable edges ([`ExtractParams`]), with its JSON
//!   file.
//! - [`ShapeModel`]: the primitives seen by a `geometry::Camera` — their
//!   projection, `f_det(T)`, `f_seg(X, T)`, the per-superpixel `H2(i)` that
//!   turns the shape term into unaries at a fixed pose (paper Eq. 8–11), and
//!   [`ShapeModel::bound_det`], an upper bound of `f_det` (or of `f_seg`
//!   with a masked map) over every pose of a `geometry::PoseCell`, from
//!   sound interval projection, reachable orientation bins and possible
//!   visibility.
//!
//! It knows nothing of CRFs, masks beyond a pixel bitmap, or search.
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
pub use matching::{MatchMap, MatchNorm, BINS};
pub use score::{BoundCache, ProjectedPrimitive, ShapeModel};
pub use wireframe::{EdgePrimitive, ExtractParams, Wireframe};
