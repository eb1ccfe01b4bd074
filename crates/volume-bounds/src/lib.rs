//! The volume cost of the paper: the projected volume `π(T)` of the car
//! model, bit masks, integral images, and upper bounds of the two volume
//! terms over pose cells.
//!
//! - [`alpha_shape`]: the Delaunay triangulation ([`triangulate`], a
//!   sweep-hull construction, about 4× faster than spade's here) of the
//!   projected points, alpha = the 95th percentile of its edge lengths (MATLAB
//!   `prctile`), triangles of circumradius ≤ alpha kept, their union
//!   rasterised at pixel centres into a [`Mask`], with its unclipped area.
//! - [`IntegralImage`]: pixel counts in any rectangle in O(1).
//! - [`VolumeModel`]: `|X ∩ π(T)|` and `|Xᶜ ∩ πᶜ(T)|` for a fixed
//!   segmentation ([`Segment`]) at a pose, and two upper bounds over a
//!   [`geometry::PoseCell`] ([`BoundKind`]).
//! - [`synthetic`]: a two-box car point set for runs without real meshes.
//!
//! # The certified bounds, and why they hold
//!
//! *Term 1.* Every kept triangle is a Delaunay triangle of the projected
//! points, so `π(T) ⊆ conv{p_m(T)}`. For every pose of the cell, `p_m(T)`
//! lies in the interval rectangle `R_m` (`geometry::Camera::project_interval`,
//! sound by outward-rounded interval arithmetic), so
//! `conv{p_m(T)} ⊆ conv(∪_m R_m) ⊆ P = ∩_k {q : n_k·q ≤ h_k}` where
//! `h_k = max_m max_{q ∈ R_m} n_k·q` over 16 directions `n_k` (each
//! half-plane holds every rectangle, hence their hull). A pixel of `π(T)` has
//! its centre in a kept triangle, hence in `P`; the bound counts, row by row
//! with an outward slack, the pixels of `X` whose centre lies in `P`. So
//! `|X ∩ π(T)| ≤ |X ∩ P|` for every pose of the cell. If some point may lie
//! behind the camera in the cell, the bound is `|X|`. Only the vertices of
//! the model's 3-D convex hull need rectangles (a projection in front of
//! the camera maps the hull onto the hull of the image points); the hull is
//! computed once on points moved by a 10⁻¹⁰-relative jitter, and the
//! rectangles are widened by the image of the resulting distance (a
//! fraction of a micro-pixel), so the argument stays exact. The bound is
//! also capped by the most pixels any pose of the cell can cover,
//! whatever its translation: `π(T)` lies in a translate of the convex hull
//! `Q` of the rectangles taken before the translation, so it holds at most
//! `A + L/2 + 1` pixel centres, `A` and `L` the area and perimeter of `Q`
//! (Nosarzewski's lattice-point inequality for convex sets). That cap is
//! what bounds cells of far, small cars whose translation is wide.
//!
//! *Term 2.* `|Xᶜ ∩ πᶜ(T)| = |Xᶜ| − |Xᶜ ∩ π(T)|`, so an upper bound needs a
//! lower bound on how much of `π(T)` is certainly present. For an alpha
//! shape none exists from the rectangles alone: the kept set of triangles
//! (and the percentile that decides it) can change anywhere in the cell,
//! and the shape of points sampled along curves can lose all its interior.
//! The certified bound is therefore `|Xᶜ|` — sound, and constant over
//! cells — unless `π` is the convex hull (`AlphaParams::alpha =
//! Some(f64::INFINITY)`, [`VolumeModel::is_convex`]): then the pixels that
//! every pose of the cell covers are certified (the hull vertices'
//! rectangles, the 16 corner-to-corner lines of each hull edge, the common
//! translation by `u`, `v` taken out of the rectangles, the cell's depth
//! range cut into parts) and the bound is `|Xᶜ|` less
//! the background among them. The paper's recipe ([`BoundKind::Paper`]) is tighter but
//! heuristic; its failure rate is measured in the tests and
//! `docs/benchmarks.md`.
//!
//! The crate knows nothing of HOG, CRFs or the `image` crate.
//!
//! # Example
//! ```
//! use glam::DVec2;
//! use volume_bounds::{alpha_shape, AlphaParams};
//!
//! // An L-shaped cloud: the alpha shape keeps the notch out.
//! let mut pts = Vec::new();
//! for i in 0..40 {
//!     for j in 0..40 {
//!         if i < 15 || j < 15 {
//!             pts.push(DVec2::new(2.0 + i as f64, 2.0 + j as f64));
//!         }
//!     }
//! }
//! let hull = alpha_shape(&pts, 48, 48, &AlphaParams::default())?;
//! let convex = alpha_shape(&pts, 48, 48, &AlphaParams { alpha: Some(f64::INFINITY), ..Default::default() })?;
//! // The L covers 39² − 25² = 896 px²; its convex hull 39² − 25²/2.
//! assert!((hull.area - 896.0).abs() < 10.0);
//! assert!((convex.area - 1208.5).abs() < 1e-6);
//! # Ok::<(), volume_bounds::Error>(())
//! ```

mod alpha;
mod delaunay;
mod error;
mod hull3d;
mod mask;
pub mod synthetic;
mod volume;

pub use alpha::{alpha_shape, delaunay, prctile, AlphaParams, Hull};
pub use delaunay::{triangulate, Delaunay, NO_EDGE};
pub use error::{Error, Result};
pub use mask::{IntegralImage, Mask};
pub use volume::{BoundKind, Segment, VolumeModel, VolumeTerms};
