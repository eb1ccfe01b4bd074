//! Poses, pose cells and the paper's camera.
//!
//! This crate holds the geometry that the rest of the workspace shares:
//!
//! - [`Pose`]: the six pose parameters of Mahendran & Vidal (azimuth,
//!   elevation as a camera height in metres, tilt, depth in metres, image
//!   translation `u, v`), with [`Dim`] naming each one;
//! - [`PoseCell`]: a box of poses, and [`PoseSpace`]: the root box and the
//!   leaf resolutions of branch and bound, with the paper's values as
//!   `Default` and bisection along the dimension of largest
//!   width/resolution ratio;
//! - [`Camera`]: exact projection of points and edge directions, and a
//!   *sound* interval projection — a pixel rectangle that contains the image
//!   of a point for every pose of a cell — built on [`Interval`] arithmetic
//!   with outward rounding;
//! - [`TurnedView`]: a virtual camera turned to look along a ray (a
//!   perspective crop), where the paper's image shift is exact;
//! - [`TriMesh`]: triangle meshes with parsers for Wavefront OBJ, OFF and
//!   three.js JSON, and an axis/scale normalisation into the object frame.
//!
//! It knows nothing of images, HOG, CRFs or search. Frames, units and the
//! pose parametrisation are written down in `docs/conventions.md`.
//!
//! # Example
//!
//! ```
//! use geometry::{Camera, Interval, Pose, PoseCell, TriMesh};
//! use glam::DVec3;
//!
//! let cam = Camera::new(500, 375)?;
//! let pose = Pose { azimuth: 0.3, elevation: 1.5, tilt: 0.0, depth: 8.0, u: 0.0, v: 0.0 };
//! let p = DVec3::new(2.0, 0.8, 0.5);
//! let x = cam.project(p, &pose).expect("in front of the camera");
//!
//! // Every pose of a small cell around `pose` projects `p` inside `rect`.
//! let w = |c: f64, r: f64| Interval::new(c - r, c + r);
//! let cell = PoseCell::new(w(0.3, 0.05)?, w(1.5, 0.2)?, w(0.0, 0.0)?, w(8.0, 0.5)?,
//!                          w(0.0, 0.01)?, w(0.0, 0.01)?);
//! let rect = cam.project_interval(p, &cell).expect("cell in front of the camera");
//! assert!(rect.contains(x));
//!
//! let mesh = TriMesh::from_obj_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")?;
//! assert_eq!(mesh.triangles().len(), 1);
//! # Ok::<(), geometry::Error>(())
//! ```

mod cache;
mod camera;
mod error;
mod interval;
mod mesh;
mod pose;
mod view;

#[cfg(feature = "shapes")]
pub mod shapes;

pub use cache::OrientationCache;
pub use camera::{
    AzimuthTrig, Camera, CellShift, EdgeWant, FacingNormals, IntervalProjector, NormalisedEdge,
    PixelRect, PolarXY, PoseProjection,
};
pub use error::{Error, Result};
pub use interval::Interval;
pub use mesh::{MeshFormat, NormaliseParams, Origin, SignedAxis, TriMesh};
pub use pose::{Dim, Pose, PoseCell, PoseSpace};
pub use view::TurnedView;
