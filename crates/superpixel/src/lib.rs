//! Superpixels for the CRF: Quickshift as VLFeat computes it, SLIC, and the
//! region adjacency graph.
//!
//! - [`quickshift`] ([`QuickshiftParams`], VLFeat's `vl_quickseg` defaults):
//!   the paper's superpixels. The colour conversion (gamma-2.2 CIE RGB →
//!   XYZ → Lab with illuminant E, scaled by `ratio`), the Parzen density over
//!   a ⌈3σ⌉ window, the links to the nearest strictly denser pixel within
//!   `max_dist` and the tie-breaking noise follow `vl_quickshift.c`; the
//!   trees are the superpixels, optionally split into 4-connected regions.
//! - [`slic`] ([`SlicParams`]): a faster over-segmentation with connectivity
//!   enforced. [`Algorithm`] picks one of the two.
//! - [`RegionGraph`]: area, bounding box, centroid and mean LUV of every
//!   superpixel and the adjacency with shared boundary lengths `L_ij`;
//!   [`Segmentation`] has the helpers the pipeline needs (counts inside a
//!   mask, majority ground-truth labels, painting values back, boundary
//!   recall).
//!
//! Rows are processed in parallel with the `parallel` feature (on by
//! default); the labels are the same on one thread or many. The crate knows
//! nothing of CRFs or poses.
//!
//! # Example
//! ```
//! use image::{Rgb, RgbImage};
//! use superpixel::{segment, Algorithm, QuickshiftParams, RegionGraph};
//!
//! // Left half red, right half blue.
//! let img = RgbImage::from_fn(40, 20, |x, _| if x < 20 { Rgb([200, 30, 30]) } else { Rgb([30, 30, 200]) });
//! let seg = segment(&img, &Algorithm::Quickshift(QuickshiftParams::default()))?;
//! // No superpixel straddles the colour edge.
//! assert!((0..20).all(|y| seg.label(19, y) != seg.label(20, y)));
//! let graph = RegionGraph::build(&seg, &img)?;
//! assert_eq!(graph.area.iter().sum::<u32>(), 40 * 20);
//! # Ok::<(), superpixel::Error>(())
//! ```

mod color;
mod error;
mod fastexp;
mod graph;
mod quickshift;
mod segmentation;
mod slic;

pub use color::{rgb_to_xyz_vlfeat, srgb8_to_lab_d65, srgb_to_lab_d65, xyz_to_lab_e, xyz_to_luv_e};
pub use error::{Error, Result};
pub use graph::{Adjacency, RegionGraph};
pub use quickshift::{quickshift, quickshift_forest, Forest, LinkRule, QuickshiftParams};
pub use segmentation::Segmentation;
pub use slic::{slic, SlicParams};

/// Which over-segmentation to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Algorithm {
    /// Quick shift (the paper's choice).
    Quickshift(QuickshiftParams),
    /// SLIC.
    Slic(SlicParams),
}

impl Default for Algorithm {
    fn default() -> Self {
        Algorithm::Quickshift(QuickshiftParams::default())
    }
}

/// Runs the chosen algorithm.
///
/// # Errors
/// [`Error::EmptyImage`], [`Error::InvalidParameter`].
pub fn segment(img: &image::RgbImage, algorithm: &Algorithm) -> Result<Segmentation> {
    match algorithm {
        Algorithm::Quickshift(p) => quickshift(img, p),
        Algorithm::Slic(p) => slic(img, p),
    }
}
