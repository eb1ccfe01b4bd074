//! Synthetic car scenes whose ground truth is exact.
//!
//! No real dataset can be downloaded where this project is built, so the
//! default training and evaluation run on scenes made here:
//!
//! - [`CarParams`] → [`CarModel`]: parametric cars from blueprint
//!   quantities (length, width, height, beltline, hood and deck lengths,
//!   windshield slopes, tumblehome, wheels, roundness) for four
//!   [`BodyType`]s, as a closed triangle mesh in metres with a [`Part`] per
//!   triangle. [`CarParams::mean_sedan`] is the default model's car;
//!   [`CarParams::random`] draws the data's cars, so the model never matches
//!   the data exactly. [`CarModel::load`] takes real meshes (OBJ, OFF,
//!   three.js JSON) instead.
//! - [`raster::render`]: a software rasteriser with the paper's camera
//!   (`geometry::Camera` and `Pose`): near-plane clipping, a z-buffer at
//!   pixel centres, deferred Lambert + ambient + Blinn–Phong shading,
//!   procedural textures, sky and haze, optional odd supersampling.
//! - [`render_scene`]: a car on a road among buildings, trees, poles and
//!   boxes, with random light, sometimes an occluder in front or a
//!   truncation at the border, a slight blur and sensor noise; it returns
//!   the image, the visible and amodal masks, the pose, the visible box and
//!   the flags ([`Scene`]). A scene is a pure function of its seed;
//!   [`render_scenes`] renders many in parallel with identical bytes.
//! - [`TurntableParams`]: the 3DObject-shaped set (10 cars × 8 azimuths ×
//!   2 heights × 3 distances).
//!
//! It knows nothing of HOG, CRFs or learning.
//!
//! # Example
//!
//! ```
//! use synth::{render_scene, SceneParams};
//!
//! let params = SceneParams { width: 96, height: 72, min_car_pixels: 100, ..SceneParams::default() };
//! let scene = render_scene(&params, 7).unwrap();
//! assert_eq!(scene.image.dimensions(), (96, 72));
//! assert!(scene.car_pixels() >= 1);
//! // The visible mask is inside the amodal one.
//! assert!(scene.mask.iter().zip(&scene.amodal).all(|(&m, &a)| !m || a));
//! ```

mod blueprint;
mod error;
pub mod fixtures;
pub mod raster;
mod rng;
mod scene;
mod split;
mod turntable;

pub use blueprint::{BodyType, CarModel, CarParams, Part};
pub use error::{Error, Result};
pub use rng::Rng;
pub use scene::{
    mask_bbox, render_scene, render_scene_with, render_scenes, scene_geometry, CarSource, Scene,
    SceneGeometry, SceneOverrides, SceneParams, ViewpointTable, CAR_OBJECT,
};
pub use split::{split, VAL_SEED_BASE};
pub use turntable::{TurntableParams, ViewIndex};
