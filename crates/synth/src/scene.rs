//! Car scenes: a car on a road in a cluttered street, rendered with the
//! paper's camera at a random pose, with the exact visible and amodal
//! masks, the pose, the visible box and truncation / occlusion flags.

use std::path::Path;
use std::sync::Arc;

use geometry::{Camera, Pose};
use glam::{DVec2, DVec3};
use image::{Rgb, RgbImage};

use crate::blueprint::{CarModel, CarParams, Part};
use crate::error::{check_range, Error, Result};
use crate::raster::{self, Lighting, Material, Road, Tri};
use crate::rng::Rng;

/// Object id of the car in [`raster::Frame::owner`].
pub const CAR_OBJECT: u32 = 1;

/// Where the scenes' cars come from.
#[derive(Clone, Debug)]
pub enum CarSource {
    /// A new random blueprint car (any body type) per scene.
    Blueprints,
    /// One of these models per scene (for example real meshes), each
    /// painted a random colour.
    Models(Arc<Vec<CarModel>>),
}

/// A table of (azimuth, elevation) viewpoints to draw from, in degrees as
/// PASCAL3D+ gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewpointTable {
    /// `(azimuth_deg, elevation_deg)` rows.
    pub rows: Vec<(f64, f64)>,
}

impl ViewpointTable {
    /// Reads a CSV file with a header naming `azimuth_deg` and
    /// `elevation_deg` columns (as `car_single_object_viewpoints.csv`).
    /// Rows whose azimuth, elevation and theta are all 0 (no fine
    /// viewpoint) are skipped.
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read, [`Error::Table`] for a
    /// missing column, a short row or a value that is not a number, and
    /// when no row is left.
    pub fn from_csv(path: &Path) -> Result<ViewpointTable> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::Io { path: name.clone(), source })?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
        let col = |n: &str| {
            header.iter().position(|h| *h == n).ok_or_else(|| Error::Table {
                path: name.clone(),
                line: 1,
                message: format!("no column {n:?}"),
            })
        };
        let (ca, ce) = (col("azimuth_deg")?, col("elevation_deg")?);
        let ct = header.iter().position(|h| *h == "theta_deg");
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let num = |c: usize| -> Result<f64> {
                let s = f.get(c).ok_or_else(|| Error::Table {
                    path: name.clone(),
                    line: k + 2,
                    message: format!("{} fields, column {} missing", f.len(), c + 1),
                })?;
                s.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| Error::Table {
                    path: name.clone(),
                    line: k + 2,
                    message: format!("{s:?} is not a number"),
                })
            };
            let (a, e) = (num(ca)?, num(ce)?);
            let t = match ct {
                Some(c) => num(c)?,
                None => 1.0,
            };
            if a == 0.0 && e == 0.0 && t == 0.0 {
                continue;
            }
            rows.push((a, e));
        }
        if rows.is_empty() {
            return Err(Error::Table { path: name, line: 1, message: "no viewpoint rows".into() });
        }
        Ok(ViewpointTable { rows })
    }
}

/// How scenes are drawn. The defaults follow the paper's pose ranges
/// (`geometry::PoseSpace::default()`), narrowed where a real photograph of
/// one car rarely goes.
#[derive(Clone, Debug)]
pub struct SceneParams {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Horizontal field of view, radians (the paper's 55°).
    pub hfov: f64,
    /// Cars.
    pub cars: CarSource,
    /// Azimuth range, radians (ignored with a viewpoint table).
    pub azimuth: (f64, f64),
    /// Camera height above the car's centre (`b`), metres.
    pub elevation: (f64, f64),
    /// Horizontal distance (`d`), metres.
    pub depth: (f64, f64),
    /// Image translation `u` and `v` of an untruncated scene, radians.
    pub translation: (f64, f64),
    /// Probability that the car is pushed over the image border.
    pub truncation_probability: f64,
    /// Probability of an occluder between the camera and the car.
    pub occluder_probability: f64,
    /// Number of clutter objects (buildings, trees, poles, boxes), a range.
    pub clutter: (u32, u32),
    /// Sensor noise standard deviation in 8-bit levels, a range.
    pub noise: (f64, f64),
    /// Strength of a slight blur (0 none, 1 a full 3×3 binomial), a range.
    pub blur: (f64, f64),
    /// Samples per pixel side (1, 3, 5 or 7).
    pub supersample: u32,
    /// Draw azimuth and elevation from this table instead of the ranges.
    pub viewpoints: Option<Arc<ViewpointTable>>,
    /// Added to a table's azimuth to get the paper's (degrees): +90° for
    /// PASCAL3D+ (its azimuth 0 is the frontal view, the paper's 90°; see
    /// `datasets::PoseConversion`).
    pub table_azimuth_offset_deg: f64,
    /// The fewest visible car pixels a scene may have (else the pose is
    /// redrawn).
    pub min_car_pixels: usize,
}

impl Default for SceneParams {
    fn default() -> Self {
        let deg = f64::to_radians;
        SceneParams {
            width: 500,
            height: 375,
            hfov: deg(55.0),
            cars: CarSource::Blueprints,
            azimuth: (-std::f64::consts::PI, std::f64::consts::PI),
            elevation: (0.3, 2.6),
            depth: (5.0, 14.0),
            translation: (deg(-6.0), deg(6.0)),
            truncation_probability: 0.1,
            occluder_probability: 0.2,
            clutter: (4, 12),
            noise: (1.0, 4.0),
            blur: (0.0, 0.7),
            supersample: 1,
            viewpoints: None,
            table_azimuth_offset_deg: 90.0,
            min_car_pixels: 1500,
        }
    }
}

impl SceneParams {
    /// Checks every range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<()> {
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            return Err(Error::InvalidParameter {
                what: "image size",
                message: format!("{}x{} (16 to 8192 pixels a side)", self.width, self.height),
            });
        }
        check_range("hfov", self.hfov, 0.1, 3.0)?;
        let pair = |what: &'static str, (lo, hi): (f64, f64), min: f64, max: f64| -> Result<()> {
            check_range(what, lo, min, max)?;
            check_range(what, hi, lo, max)
        };
        let pi = std::f64::consts::PI;
        pair("azimuth range", self.azimuth, -pi, pi)?;
        pair("elevation range", self.elevation, 0.0, 20.0)?;
        pair("depth range", self.depth, 2.0, 200.0)?;
        pair("translation range", self.translation, -1.2, 1.2)?;
        check_range("truncation probability", self.truncation_probability, 0.0, 1.0)?;
        check_range("occluder probability", self.occluder_probability, 0.0, 1.0)?;
        if self.clutter.0 > self.clutter.1 || self.clutter.1 > 200 {
            return Err(Error::InvalidParameter {
                what: "clutter range",
                message: format!("{:?} (lo ≤ hi ≤ 200)", self.clutter),
            });
        }
        pair("noise range", self.noise, 0.0, 50.0)?;
        pair("blur range", self.blur, 0.0, 1.0)?;
        if let CarSource::Models(m) = &self.cars {
            if m.is_empty() {
                return Err(Error::InvalidParameter {
                    what: "car models",
                    message: "none given".into(),
                });
            }
        }
        if self.supersample == 0 || self.supersample % 2 == 0 || self.supersample > 7 {
            return Err(Error::InvalidParameter {
                what: "supersample",
                message: format!("{} (1, 3, 5 or 7)", self.supersample),
            });
        }
        Ok(())
    }

    /// The camera of the scenes.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a bad size or field of view.
    pub fn camera(&self) -> Result<Camera> {
        Camera::with_hfov(self.width, self.height, self.hfov)
            .map_err(|e| Error::InvalidParameter { what: "camera", message: e.to_string() })
    }
}

/// What to fix in a scene instead of drawing it (the turntable set fixes
/// the car and the pose).
#[derive(Clone, Debug, Default)]
pub struct SceneOverrides {
    /// The car (its paint is still drawn from the seed unless `paint` is set).
    pub car: Option<(CarModel, Option<CarParams>)>,
    /// The paint colour (linear RGB).
    pub paint: Option<[f32; 3]>,
    /// The pose.
    pub pose: Option<Pose>,
    /// Seed of everything around the car (lighting, road, clutter), when
    /// it should stay the same across scenes of one car.
    pub surroundings_seed: Option<u64>,
}

/// One rendered scene and its exact ground truth.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The seed that made it.
    pub seed: u64,
    /// The image.
    pub image: RgbImage,
    /// Visible car pixels (row-major, the image's size): the pixels whose
    /// centre's nearest surface belongs to the car.
    pub mask: Vec<bool>,
    /// Every pixel the car would cover without occluders (the car rendered
    /// alone), a superset of `mask`.
    pub amodal: Vec<bool>,
    /// The pose, in the paper's parametrisation.
    pub pose: Pose,
    /// Bounding box of the visible mask `[x0, y0, x1, y1]`, inclusive,
    /// 0-based (`None` if no pixel is visible).
    pub bbox: Option<[u32; 4]>,
    /// The car crosses the image border.
    pub truncated: bool,
    /// Something in front hides more than 5 % of the car.
    pub occluded: bool,
    /// Visible / amodal car pixels.
    pub visible_fraction: f64,
    /// The blueprint, when the car came from one.
    pub car: Option<CarParams>,
    /// Index of the model when [`CarSource::Models`] gave the car.
    pub model_index: Option<usize>,
}

impl Scene {
    /// Number of visible car pixels.
    pub fn car_pixels(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }
}

/// Realistic car paints (linear RGB).
const PAINTS: [[f32; 3]; 12] = [
    [0.85, 0.85, 0.85],  // white
    [0.03, 0.03, 0.035], // black
    [0.45, 0.46, 0.48],  // silver
    [0.18, 0.19, 0.2],   // grey
    [0.55, 0.04, 0.03],  // red
    [0.04, 0.12, 0.45],  // blue
    [0.02, 0.04, 0.15],  // dark blue
    [0.05, 0.2, 0.08],   // green
    [0.7, 0.55, 0.05],   // yellow
    [0.55, 0.45, 0.32],  // beige
    [0.22, 0.1, 0.05],   // brown
    [0.35, 0.02, 0.05],  // wine
];

/// Renders the scene of a seed.
///
/// # Errors
/// [`Error::InvalidParameter`] for invalid parameters, or if no pose in 50
/// draws shows at least `min_car_pixels` of the car.
pub fn render_scene(params: &SceneParams, seed: u64) -> Result<Scene> {
    render_scene_with(params, seed, &SceneOverrides::default())
}

/// Renders many scenes, in parallel with the `parallel` feature; the
/// result is the same as rendering them one by one.
///
/// # Errors
/// The first error of [`render_scene`], in seed order.
pub fn render_scenes(params: &SceneParams, seeds: &[u64]) -> Result<Vec<Scene>> {
    params.validate()?;
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        seeds.par_iter().map(|&s| render_scene(params, s)).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        seeds.iter().map(|&s| render_scene(params, s)).collect()
    }
}

/// Everything a scene is made of, before rasterisation: what
/// [`render_scene`] hands to [`raster::render`].
#[derive(Clone, Debug)]
pub struct SceneGeometry {
    /// The camera.
    pub camera: Camera,
    /// The pose.
    pub pose: Pose,
    /// Every triangle; the car's have object id [`CAR_OBJECT`].
    pub tris: Vec<Tri>,
    /// Their materials.
    pub materials: Vec<Material>,
    /// The light.
    pub light: Lighting,
    /// The car alone, rasterised at pixel centres.
    pub amodal: Vec<bool>,
    /// The car model.
    pub model: CarModel,
    /// Its blueprint, if it came from one.
    pub blueprint: Option<CarParams>,
    /// Its index among [`CarSource::Models`].
    pub model_index: Option<usize>,
}

/// [`render_scene`] with some parts fixed.
///
/// # Errors
/// As [`render_scene`]; with a fixed pose, a car showing fewer than
/// `min_car_pixels` is not an error.
pub fn render_scene_with(params: &SceneParams, seed: u64, fixed: &SceneOverrides) -> Result<Scene> {
    // An occluder that hides more than 60 % of the car is dropped (the
    // scene is built again without it), so every scene shows its car.
    let mut geo = scene_geometry(params, seed, fixed)?;
    let mut frame = raster::render(
        &geo.camera,
        &geo.pose,
        &geo.tris,
        &geo.materials,
        &geo.light,
        params.supersample,
    )?;
    let seen = frame.owner.iter().filter(|&&o| o == CAR_OBJECT).count();
    let whole = geo.amodal.iter().filter(|&&m| m).count();
    if (seen as f64) < 0.4 * whole as f64 {
        geo = build_geometry(params, seed, fixed, false)?;
        frame = raster::render(
            &geo.camera,
            &geo.pose,
            &geo.tris,
            &geo.materials,
            &geo.light,
            params.supersample,
        )?;
    }
    let SceneGeometry { camera, pose, amodal, model, blueprint, model_index, .. } = geo;
    let mask: Vec<bool> = frame.owner.iter().map(|&o| o == CAR_OBJECT).collect();
    let amodal: Vec<bool> = amodal.iter().zip(&mask).map(|(&a, &m)| a || m).collect();
    let (w, h) = (params.width as usize, params.height as usize);
    let image = post_process(&frame.colour, w, h, params, &mut Rng::stream(seed, 4));
    let visible = mask.iter().filter(|&&m| m).count();
    let total = amodal.iter().filter(|&&m| m).count();
    let bbox = mask_bbox(&mask, w);
    let truncated = touches_border(&amodal, w, h)
        || model.mesh.vertices().iter().any(|&v| match camera.project(v, &pose) {
            Some(q) => q.x < 0.0 || q.y < 0.0 || q.x > w as f64 || q.y > h as f64,
            None => true,
        });
    let visible_fraction = if total == 0 { 0.0 } else { visible as f64 / total as f64 };
    Ok(Scene {
        seed,
        image,
        mask,
        amodal,
        pose,
        bbox,
        truncated,
        occluded: visible_fraction < 0.95,
        visible_fraction,
        car: blueprint,
        model_index,
    })
}

/// Builds the scene of a seed without rendering it (with its occluder, if
/// it draws one, even one [`render_scene_with`] would drop).
///
/// # Errors
/// As [`render_scene_with`].
pub fn scene_geometry(
    params: &SceneParams,
    seed: u64,
    fixed: &SceneOverrides,
) -> Result<SceneGeometry> {
    build_geometry(params, seed, fixed, true)
}

fn build_geometry(
    params: &SceneParams,
    seed: u64,
    fixed: &SceneOverrides,
    allow_occluder: bool,
) -> Result<SceneGeometry> {
    params.validate()?;
    let camera = params.camera()?;
    let mut car_rng = Rng::stream(seed, 1);
    let (model, blueprint, model_index) = match (&fixed.car, &params.cars) {
        (Some((m, p)), _) => (m.clone(), p.clone(), None),
        (None, CarSource::Blueprints) => {
            let p = CarParams::random_any(&mut car_rng);
            (p.build()?, Some(p), None)
        }
        (None, CarSource::Models(ms)) => {
            let k = car_rng.below(ms.len());
            (ms[k].clone(), None, Some(k))
        }
    };
    let paint = fixed.paint.unwrap_or_else(|| {
        let base = PAINTS[car_rng.below(PAINTS.len())];
        let j = 1.0 + 0.15 * (car_rng.f64() as f32 - 0.5);
        base.map(|c| (c * j).min(1.0))
    });
    let mut materials = vec![
        Material::Paint(paint),
        Material::Glass,
        Material::Rubber,
        Material::Chrome,
        Material::Lamp([0.95, 0.93, 0.85]),
        Material::Lamp([0.7, 0.03, 0.02]),
    ];
    let part_material = |p: Part| match p {
        Part::Body => 0u16,
        Part::Window => 1,
        Part::Tyre => 2,
        Part::Rim => 3,
        Part::Headlight => 4,
        Part::Taillight => 5,
    };
    let car_tris: Vec<Tri> = (0..model.parts.len())
        .map(|t| Tri {
            v: model.mesh.corners(t),
            material: part_material(model.parts[t]),
            object: CAR_OBJECT,
        })
        .collect();
    let (lo, hi) = model.mesh.bounding_box();
    let car_half = DVec2::new(hi.x.max(-lo.x), hi.y.max(-lo.y));

    // The pose: redrawn until enough of the car is visible.
    let mut pose_rng = Rng::stream(seed, 2);
    let mut tries = 0;
    let (pose, amodal) = loop {
        tries += 1;
        let pose = match fixed.pose {
            Some(p) => p,
            None => draw_pose(params, &mut pose_rng),
        };
        let amodal = raster::silhouette(&camera, &pose, &car_tris);
        let n = amodal.iter().filter(|&&m| m).count();
        if fixed.pose.is_some() || n >= params.min_car_pixels {
            break (pose, amodal);
        }
        if tries >= 50 {
            return Err(Error::InvalidParameter {
                what: "scene parameters",
                message: format!(
                    "no pose in {tries} draws shows {} car pixels (seed {seed})",
                    params.min_car_pixels
                ),
            });
        }
    };

    let mut env = Rng::stream(fixed.surroundings_seed.unwrap_or(seed), 3);
    let ground_z = model.ground_z;
    let light = draw_lighting(&mut env, ground_z, car_half);
    // The road runs along the car (±6°), the car in one of its lanes.
    let lanes = 2 + env.below(3) as u32;
    let lane_width = env.range(3.0, 3.8);
    let dir_angle = env.range(-0.1, 0.1);
    let direction = DVec2::new(dir_angle.cos(), dir_angle.sin());
    let lane = env.below(lanes as usize) as f64;
    let across = (lane + 0.5) * lane_width - lanes as f64 * lane_width / 2.0;
    let road = Road {
        origin: -across * DVec2::new(-direction.y, direction.x),
        direction,
        lane_width,
        lanes,
        grey: env.range(0.12, 0.3) as f32,
    };
    let road_half = lane_width * lanes as f64 / 2.0;
    let mut tris = car_tris.clone();
    let ground_mat = push(&mut materials, Material::Road(road));
    let grass_mat = push(&mut materials, Material::Grass);
    let g = 150.0;
    ground_quad(&mut tris, ground_z, g, ground_mat, 2);
    // Grass verges beyond the pavement, on both sides, slightly above
    // the road so they win the depth test.
    let verge = road_half + env.range(3.5, 6.0);
    let normal = DVec2::new(-direction.y, direction.x);
    for side in [-1.0, 1.0] {
        let a = road.origin + normal * side * verge;
        let b = road.origin + normal * side * (verge + 60.0);
        let c = |p: DVec2, t: f64| (p + direction * t).extend(ground_z + 0.005);
        push_quad(&mut tris, [c(a, -g), c(a, g), c(b, g), c(b, -g)], grass_mat, 3);
    }

    // Clutter: objects on the ground, kept off the road and away from the
    // car, and not in front of it (occluders are placed on purpose below).
    let cam_centre = Camera::centre(&pose);
    let car_box = mask_bbox(&amodal, params.width as usize);
    let count =
        params.clutter.0 + env.below((params.clutter.1 - params.clutter.0 + 1) as usize) as u32;
    let view_dir = (-cam_centre.truncate()).normalize_or_zero();
    let half_fov = 0.5 * params.hfov;
    let mut object = 10;
    // Buildings line the road on both sides.
    for side in [-1.0, 1.0] {
        let rows = env.below(4);
        for _ in 0..rows {
            let along = env.range(-70.0, 70.0);
            let set_back = verge + env.range(3.0, 12.0);
            let at = road.origin + direction * along + normal * side * (set_back + 5.0);
            let obj = clutter_object(
                0,
                at,
                ground_z,
                direction.y.atan2(direction.x),
                &mut env,
                &mut materials,
                object,
            );
            if !in_front_of_car(&obj, &camera, &pose, cam_centre, car_box) {
                tris.extend(obj);
                object += 1;
            }
        }
    }
    // Everything else mostly in the field of view behind the car, off the
    // road and away from the car.
    for _ in 0..count {
        for _attempt in 0..20 {
            let kind = 1 + env.below(5);
            let at = if env.chance(0.8) {
                let turn = env.range(-1.1, 1.1) * half_fov;
                let (c, s) = (turn.cos(), turn.sin());
                let ray =
                    DVec2::new(c * view_dir.x - s * view_dir.y, s * view_dir.x + c * view_dir.y);
                cam_centre.truncate() + ray * (pose.depth + env.range(3.0, 35.0))
            } else {
                let (r, t) = (env.range(6.0, 30.0), env.range(0.0, std::f64::consts::TAU));
                DVec2::new(r * t.cos(), r * t.sin())
            };
            let off_road = (at - road.origin).perp_dot(direction).abs();
            if off_road < road_half + 0.6 || at.length() < car_half.x + 2.0 {
                continue;
            }
            let yaw = env.range(0.0, std::f64::consts::PI);
            let obj = clutter_object(kind, at, ground_z, yaw, &mut env, &mut materials, object);
            if in_front_of_car(&obj, &camera, &pose, cam_centre, car_box) {
                continue;
            }
            tris.extend(obj);
            object += 1;
            break;
        }
    }
    // An occluder between the camera and the car, sometimes.
    if env.chance(params.occluder_probability) && allow_occluder {
        let t = env.range(0.35, 0.75);
        let to_car = -cam_centre.truncate();
        let side = DVec2::new(-to_car.y, to_car.x).normalize_or_zero();
        let at = cam_centre.truncate()
            + to_car * t
            + side * env.range(-0.8, 0.8) * car_half.x * (1.0 - t);
        let kind = 1 + env.below(5); // anything but a building
        let yaw = env.range(0.0, std::f64::consts::PI);
        tris.extend(clutter_object(kind, at, ground_z, yaw, &mut env, &mut materials, object));
    }

    Ok(SceneGeometry {
        camera,
        pose,
        tris,
        materials,
        light,
        amodal,
        model,
        blueprint,
        model_index,
    })
}

fn push(materials: &mut Vec<Material>, m: Material) -> u16 {
    materials.push(m);
    (materials.len() - 1) as u16
}

fn draw_pose(params: &SceneParams, r: &mut Rng) -> Pose {
    let depth = r.range(params.depth.0, params.depth.1);
    let (azimuth, elevation) = match &params.viewpoints {
        Some(table) => {
            let (a, e) = table.rows[r.below(table.rows.len())];
            let a = geometry::Pose::wrap_angle((a + params.table_azimuth_offset_deg).to_radians());
            let b = (depth * e.to_radians().tan()).clamp(params.elevation.0, params.elevation.1);
            (a, b)
        }
        None => (
            r.range(params.azimuth.0, params.azimuth.1),
            r.range(params.elevation.0, params.elevation.1),
        ),
    };
    let (mut u, mut v) = (
        r.range(params.translation.0, params.translation.1),
        r.range(params.translation.0, params.translation.1) * 0.6,
    );
    if r.chance(params.truncation_probability) {
        // Push the car towards a border: a view angle of 14–24°.
        let s = if r.chance(0.5) { 1.0 } else { -1.0 };
        if r.chance(0.7) {
            u = s * r.range(14.0, 24.0).to_radians();
        } else {
            v = s * r.range(10.0, 16.0).to_radians();
        }
    }
    Pose { azimuth, elevation, tilt: 0.0, depth, u, v }
}

fn draw_lighting(r: &mut Rng, ground_z: f64, car_half: DVec2) -> Lighting {
    let el = r.range(15.0, 75.0).to_radians();
    let az = r.range(0.0, std::f64::consts::TAU);
    let sun = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let overcast = r.chance(0.3);
    let s = r.range(0.75, 1.05) as f32;
    let warm = r.range(0.0, 0.12) as f32;
    let (sun_colour, ambient, sky_top, sky_horizon) = if overcast {
        let a = r.range(0.45, 0.6) as f32;
        ([0.35 * s; 3], [a, a, a * 1.02], [0.62, 0.64, 0.68], [0.8, 0.8, 0.82])
    } else {
        let a = r.range(0.22, 0.35) as f32;
        (
            [s, s * (1.0 - warm * 0.5), s * (1.0 - warm)],
            [a * 0.9, a, a * 1.15],
            [0.18, 0.38, 0.78],
            [0.72, 0.8, 0.9],
        )
    };
    // The car's soft shadow: under it, pushed away from the sun.
    let push = DVec2::new(-sun.x, -sun.y) * (0.6 / el.tan()).min(1.5);
    Lighting {
        sun,
        sun_colour,
        ambient,
        sky_top,
        sky_horizon,
        haze: r.range(250.0, 900.0),
        ground_shadow: Some((
            push,
            car_half + DVec2::splat(0.25),
            if overcast { 0.5 } else { 0.75 },
        )),
        ground_z,
    }
}

fn ground_quad(tris: &mut Vec<Tri>, z: f64, half: f64, material: u16, object: u32) {
    let c = |x: f64, y: f64| DVec3::new(x, y, z);
    push_quad(
        tris,
        [c(-half, -half), c(half, -half), c(half, half), c(-half, half)],
        material,
        object,
    );
}

fn push_quad(tris: &mut Vec<Tri>, q: [DVec3; 4], material: u16, object: u32) {
    tris.push(Tri { v: [q[0], q[1], q[2]], material, object });
    tris.push(Tri { v: [q[0], q[2], q[3]], material, object });
}

/// An axis-aligned box (rotated by `yaw` about z) standing on the ground.
fn push_box(
    tris: &mut Vec<Tri>,
    at: DVec2,
    z0: f64,
    size: DVec3,
    yaw: f64,
    material: u16,
    object: u32,
) {
    let (c, s) = (yaw.cos(), yaw.sin());
    let corner = |i: usize| {
        let x = if i & 1 == 0 { -0.5 } else { 0.5 } * size.x;
        let y = if i & 2 == 0 { -0.5 } else { 0.5 } * size.y;
        let z = if i & 4 == 0 { 0.0 } else { size.z };
        DVec3::new(at.x + c * x - s * y, at.y + s * x + c * y, z0 + z)
    };
    for f in [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]] {
        push_quad(tris, f.map(corner), material, object);
    }
}

/// A low-poly sphere (8 × 6 facets).
fn push_blob(tris: &mut Vec<Tri>, c: DVec3, r: DVec3, material: u16, object: u32) {
    let (na, nb) = (8, 6);
    let p = |i: usize, j: usize| {
        let a = std::f64::consts::TAU * i as f64 / na as f64;
        let b = std::f64::consts::PI * j as f64 / nb as f64;
        c + DVec3::new(b.sin() * a.cos() * r.x, b.sin() * a.sin() * r.y, b.cos() * r.z)
    };
    for i in 0..na {
        for j in 0..nb {
            push_quad(tris, [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)], material, object);
        }
    }
}

fn clutter_object(
    kind: usize,
    at: DVec2,
    z0: f64,
    yaw: f64,
    r: &mut Rng,
    materials: &mut Vec<Material>,
    object: u32,
) -> Vec<Tri> {
    let mut t = Vec::new();
    match kind {
        0 => {
            // A building.
            let c =
                [r.range(0.35, 0.8) as f32, r.range(0.3, 0.7) as f32, r.range(0.25, 0.6) as f32];
            let m = push(materials, Material::Wall(c));
            let size = DVec3::new(r.range(6.0, 20.0), r.range(6.0, 14.0), r.range(5.0, 18.0));
            push_box(&mut t, at, z0, size, yaw, m, object);
        }
        1 => {
            // A tree: trunk and crown.
            let bark = push(materials, Material::Bark);
            let g = r.range(0.6, 1.0) as f32;
            let leaves = push(materials, Material::Foliage([0.08 * g, 0.22 * g, 0.06 * g]));
            let h = r.range(1.6, 3.0);
            push_box(&mut t, at, z0, DVec3::new(0.3, 0.3, h), yaw, bark, object);
            let rad = r.range(1.0, 2.4);
            push_blob(
                &mut t,
                at.extend(z0 + h + rad * 0.7),
                DVec3::new(rad, rad, rad * 1.1),
                leaves,
                object,
            );
        }
        2 => {
            // A pole with a sign.
            let m = push(materials, Material::Plain([0.35, 0.36, 0.38]));
            let h = r.range(2.5, 6.0);
            push_box(&mut t, at, z0, DVec3::new(0.1, 0.1, h), yaw, m, object);
            if r.chance(0.6) {
                let c = [[0.6, 0.05, 0.05], [0.05, 0.15, 0.6], [0.8, 0.8, 0.8]][r.below(3)];
                let sign = push(materials, Material::Plain(c));
                push_box(&mut t, at, z0 + h - 0.8, DVec3::new(0.6, 0.04, 0.6), yaw, sign, object);
            }
        }
        3 => {
            // A low wall or hedge.
            let m = if r.chance(0.5) {
                push(materials, Material::Foliage([0.07, 0.2, 0.06]))
            } else {
                push(materials, Material::Wall([0.6, 0.58, 0.55]))
            };
            let size = DVec3::new(r.range(2.0, 8.0), r.range(0.3, 0.8), r.range(0.6, 1.4));
            push_box(&mut t, at, z0, size, yaw, m, object);
        }
        4 => {
            // Boxes, bins, bollards.
            let c = [r.range(0.1, 0.8) as f32, r.range(0.1, 0.8) as f32, r.range(0.1, 0.8) as f32];
            let m = push(materials, Material::Plain(c));
            let n = 1 + r.below(3);
            for k in 0..n {
                let s = DVec3::new(r.range(0.3, 1.2), r.range(0.3, 1.2), r.range(0.4, 1.3));
                let off = DVec2::new(k as f64 * 1.3, 0.0);
                push_box(&mut t, at + off, z0, s, yaw, m, object);
            }
        }
        _ => {
            // A bush.
            let m = push(materials, Material::Foliage([0.1, 0.25, 0.07]));
            let rad = r.range(0.5, 1.3);
            push_blob(
                &mut t,
                at.extend(z0 + rad * 0.6),
                DVec3::new(rad * 1.3, rad, rad * 0.8),
                m,
                object,
            );
        }
    }
    t
}

/// Whether an object stands nearer to the camera than the car and its
/// projection meets the car's box.
fn in_front_of_car(
    obj: &[Tri],
    camera: &Camera,
    pose: &Pose,
    cam_centre: DVec3,
    car_box: Option<[u32; 4]>,
) -> bool {
    let Some([x0, y0, x1, y1]) = car_box else { return false };
    let car_dist = cam_centre.length();
    let near = obj.iter().flat_map(|t| t.v).any(|v| (v - cam_centre).length() < car_dist + 1.0);
    if !near {
        return false;
    }
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for v in obj.iter().flat_map(|t| t.v) {
        match camera.project(v, pose) {
            Some(q) => {
                lo = lo.min(q);
                hi = hi.max(q);
            }
            None => return true,
        }
    }
    !(hi.x < x0 as f64 || lo.x > x1 as f64 + 1.0 || hi.y < y0 as f64 || lo.y > y1 as f64 + 1.0)
}

/// The box `[x0, y0, x1, y1]` (inclusive, 0-based) of the true pixels of a
/// row-major mask `w` pixels wide; `None` if there are none.
pub fn mask_bbox(mask: &[bool], w: usize) -> Option<[u32; 4]> {
    let mut b: Option<[u32; 4]> = None;
    for (i, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        b = Some(match b {
            None => [x, y, x, y],
            Some([a, c, d, e]) => [a.min(x), c.min(y), d.max(x), e.max(y)],
        });
    }
    b
}

fn touches_border(mask: &[bool], w: usize, h: usize) -> bool {
    (0..w).any(|x| mask[x] || mask[(h - 1) * w + x])
        || (0..h).any(|y| mask[y * w] || mask[y * w + w - 1])
}

/// Linear colour → 8-bit sRGB-like (gamma 2.2, by a table), a slight blur
/// and sensor noise.
fn post_process(
    colour: &[[f32; 3]],
    w: usize,
    h: usize,
    params: &SceneParams,
    r: &mut Rng,
) -> RgbImage {
    const STEPS: usize = 1024;
    static GAMMA: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    let table = GAMMA.get_or_init(|| {
        (0..=STEPS + 1)
            .map(|i| 255.0 * (i.min(STEPS) as f32 / STEPS as f32).powf(1.0 / 2.2))
            .collect()
    });
    let gamma = |v: f32| {
        let x = v.clamp(0.0, 1.0) * STEPS as f32;
        let i = x as usize;
        table[i] + (table[i + 1] - table[i]) * (x - i as f32)
    };
    let img: Vec<[f32; 3]> = colour.iter().map(|c| c.map(gamma)).collect();
    let alpha = r.range(params.blur.0, params.blur.1) as f32;
    let sigma = r.range(params.noise.0, params.noise.1) as f32;
    // Separable [1 2 1]/4, clamped at the borders, mixed in by alpha.
    let blur = |src: &[[f32; 3]], dx: usize, dy: usize| -> Vec<[f32; 3]> {
        let mut out = src.to_vec();
        for y in 0..h {
            for x in 0..w {
                let (xa, ya) = (x.saturating_sub(dx), y.saturating_sub(dy));
                let (xb, yb) = ((x + dx).min(w - 1), (y + dy).min(h - 1));
                let (a, c, b) = (src[ya * w + xa], src[y * w + x], src[yb * w + xb]);
                out[y * w + x] = [0, 1, 2].map(|k| 0.25 * a[k] + 0.5 * c[k] + 0.25 * b[k]);
            }
        }
        out
    };
    let img = if alpha > 0.0 {
        let b = blur(&blur(&img, 1, 0), 0, 1);
        img.iter().zip(&b).map(|(a, b)| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * alpha)).collect()
    } else {
        img
    };
    // Sensor noise: the sum of four uniforms (Irwin–Hall, variance 1/3),
    // rescaled to unit variance: near-Gaussian and cheap, four 16-bit
    // draws from one 64-bit number.
    let k = sigma * 3f32.sqrt() / 32768.0;
    let mut out = RgbImage::new(w as u32, h as u32);
    for (i, px) in out.pixels_mut().enumerate() {
        let c = img[i];
        *px = Rgb([0, 1, 2].map(|ch| {
            let b = r.next_u64();
            let sum = (b & 0xffff) + (b >> 16 & 0xffff) + (b >> 32 & 0xffff) + (b >> 48);
            let n = (sum as f32 - 2.0 * 65535.0) * k * 0.5;
            (c[ch] + n).round().clamp(0.0, 255.0) as u8
        }));
    }
    out
}
