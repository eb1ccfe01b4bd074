//! The files committed under `fixtures/synth/` for the tests of crates that
//! may not depend on this one (hog3d, volume-bounds, appearance): made
//! here, checked here (`fixtures_are_current`), read there.

use image::ImageEncoder;

use crate::blueprint::CarParams;
use crate::error::{Error, Result};
use crate::scene::{render_scene, SceneParams};

/// Seed of the fixture scene.
pub const SCENE_SEED: u64 = 7;

/// The fixture scene's parameters: 320×240, otherwise the defaults.
pub fn scene_params() -> SceneParams {
    SceneParams { width: 320, height: 240, min_car_pixels: 3000, ..SceneParams::default() }
}

fn png(w: u32, h: u32, color: image::ExtendedColorType, data: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(data, w, h, color)
        .map_err(|e| Error::InvalidParameter { what: "png", message: e.to_string() })?;
    Ok(out)
}

/// Every fixture as (file name, bytes):
/// - `mean_sedan.obj`: [`CarParams::mean_sedan`]'s mesh (metres, x front,
///   y left, z up);
/// - `scene.png`, `scene_mask.png` (0/255): the scene of [`SCENE_SEED`];
/// - `scene_pose.txt`: its pose as `azimuth elevation tilt depth u v`
///   (radians and metres, 17 significant digits).
///
/// # Errors
/// Those of building the car or rendering the scene.
pub fn all() -> Result<Vec<(&'static str, Vec<u8>)>> {
    let car = CarParams::mean_sedan().build()?;
    let scene = render_scene(&scene_params(), SCENE_SEED)?;
    let (w, h) = scene.image.dimensions();
    let mask: Vec<u8> = scene.mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    let p = scene.pose.to_array();
    let pose = format!(
        "{:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}\n",
        p[0], p[1], p[2], p[3], p[4], p[5]
    );
    Ok(vec![
        ("mean_sedan.obj", car.mesh.to_obj_string().into_bytes()),
        ("scene.png", png(w, h, image::ExtendedColorType::Rgb8, scene.image.as_raw())?),
        ("scene_mask.png", png(w, h, image::ExtendedColorType::L8, &mask)?),
        ("scene_pose.txt", pose.into_bytes()),
    ])
}
