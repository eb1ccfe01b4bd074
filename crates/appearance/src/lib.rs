//! Bottom-up unary potentials, car against background, on superpixels.
//!
//! The paper's unaries are TextonBoost scores; full TextonBoost training is
//! far too heavy for two cores (specs/08 §1), so this is the defensible
//! alternative of specs/08 §4:
//!
//! - per pixel, at half resolution: Lab colour, the 17-filter bank of
//!   TextonBoost (Gaussians on Lab, derivatives of Gaussians and
//!   Laplacian-like filters on L) and the contrast-insensitive gradient
//!   orientation;
//! - textons by seeded k-means on fully whitened colour and filter
//!   responses;
//! - per superpixel: Lab mean and spread, colour- and texture-texton
//!   histograms, a 9-bin gradient histogram (the role of the DPM HOG
//!   channels, computed here since this crate does not know hog3d),
//!   normalised centroid, area and box shape, and the same histograms over
//!   the adjacent superpixels, area-weighted (context);
//! - a binary GentleBoost of regression stumps, calibrated by Platt's
//!   sigmoid on held-out training images;
//! - unaries `φ_i(car) = −|S_i| ln P_car`, `φ_i(bg) = −|S_i| ln(1 − P_car)`
//!   with `P` clamped ([`UnaryModel::unaries`]).
//!
//! [`UnaryModel`] trains, predicts and saves itself as versioned JSON. It
//! knows nothing of poses or CRFs.
//!
//! # Example
//!
//! ```
//! use appearance::{TrainingImage, UnaryModel, UnaryParams};
//! use image::{Rgb, RgbImage};
//! use superpixel::{RegionGraph, Segmentation};
//!
//! // A red square on grey, superpixels on a 4×4 grid of 8×8 blocks.
//! let img = RgbImage::from_fn(32, 32, |x, y| if (8..24).contains(&x) && (8..24).contains(&y) { Rgb([200, 30, 30]) } else { Rgb([90, 90, 90]) });
//! let labels: Vec<u32> = (0..32 * 32).map(|i| ((i / 32) / 8 * 4 + (i % 32) / 8) as u32).collect();
//! let seg = Segmentation::from_labels(32, 32, &labels).unwrap();
//! let graph = RegionGraph::build(&seg, &img).unwrap();
//! let mask: Vec<bool> = (0..32 * 32).map(|i| (8..24).contains(&(i % 32)) && (8..24).contains(&(i / 32))).collect();
//! let t = TrainingImage { image: &img, segmentation: &seg, graph: &graph, mask: &mask, void: None };
//! let params = UnaryParams { rounds: 10, holdout_fraction: 0.0, ..UnaryParams::default() };
//! let (model, _) = UnaryModel::train(&[t], &params).unwrap();
//! let p = model.predict(&img, &seg, &graph).unwrap();
//! assert!(p[5] > 0.5 && p[0] < 0.5); // block (1,1) is red, block (0,0) grey
//! ```

mod boost;
mod colour;
mod error;
mod features;
mod model;
mod par;
mod pixels;
mod rng;
mod textons;

pub use colour::{colour_of, ColourModel, ColourParams, ColourSpace, Gmm};
pub use error::{Error, Result};
pub use model::{FeatureGroup, TrainInfo, TrainingImage, UnaryModel, UnaryParams, MODEL_VERSION};
pub use pixels::{FILTERS, ORIENTATIONS};
pub use textons::Textons;
