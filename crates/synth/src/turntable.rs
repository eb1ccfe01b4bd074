//! A turntable set in the shape of the 3DObject car class (Savarese &
//! Fei-Fei 2007): instances × azimuths × elevations × distances, each car
//! seen against the same surroundings in all its views.

use geometry::Pose;

use crate::blueprint::CarParams;
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::scene::{render_scene_with, Scene, SceneOverrides, SceneParams};

/// The grid of views.
#[derive(Clone, Debug)]
pub struct TurntableParams {
    /// Number of car instances.
    pub instances: usize,
    /// Number of azimuths, evenly spaced from 0 (a side view).
    pub azimuths: usize,
    /// Camera heights `b` above the car's centre, metres.
    pub elevations: Vec<f64>,
    /// Distances `d`, metres.
    pub depths: Vec<f64>,
    /// Seed of the instances and their surroundings.
    pub seed: u64,
    /// Image size, camera and rendering settings (the pose ranges, the
    /// occluder and truncation settings are not used). With
    /// [`crate::CarSource::Models`] instance `k` is model `k mod n`;
    /// otherwise a random blueprint car.
    pub scene: SceneParams,
}

impl Default for TurntableParams {
    /// 10 cars × 8 azimuths × 2 heights × 3 distances = 480 views, the
    /// size of the 3DObject car set.
    fn default() -> Self {
        TurntableParams {
            instances: 10,
            azimuths: 8,
            elevations: vec![0.6, 1.8],
            depths: vec![6.0, 9.0, 12.0],
            seed: 3,
            scene: SceneParams { occluder_probability: 0.0, ..SceneParams::default() },
        }
    }
}

/// Where a view sits in the grid (0-based indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ViewIndex {
    /// Car instance.
    pub instance: usize,
    /// Azimuth step: the azimuth is `360°·k / azimuths`.
    pub azimuth: usize,
    /// Index into [`TurntableParams::elevations`].
    pub elevation: usize,
    /// Index into [`TurntableParams::depths`].
    pub distance: usize,
}

impl TurntableParams {
    /// Every view, instance-major then azimuth, elevation, distance.
    pub fn views(&self) -> Vec<ViewIndex> {
        let mut v = Vec::with_capacity(self.len());
        for instance in 0..self.instances {
            for azimuth in 0..self.azimuths {
                for elevation in 0..self.elevations.len() {
                    for distance in 0..self.depths.len() {
                        v.push(ViewIndex { instance, azimuth, elevation, distance });
                    }
                }
            }
        }
        v
    }

    /// Number of views.
    pub fn len(&self) -> usize {
        self.instances * self.azimuths * self.elevations.len() * self.depths.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The pose of a view.
    pub fn pose(&self, v: ViewIndex) -> Pose {
        let a = std::f64::consts::TAU * v.azimuth as f64 / self.azimuths.max(1) as f64;
        Pose {
            azimuth: Pose::wrap_angle(a),
            elevation: self.elevations[v.elevation],
            tilt: 0.0,
            depth: self.depths[v.distance],
            u: 0.0,
            v: 0.0,
        }
    }

    /// Renders one view.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an index outside the grid or bad
    /// scene parameters.
    pub fn render(&self, v: ViewIndex) -> Result<Scene> {
        if v.instance >= self.instances
            || v.azimuth >= self.azimuths
            || v.elevation >= self.elevations.len()
            || v.distance >= self.depths.len()
        {
            return Err(Error::InvalidParameter {
                what: "view index",
                message: format!("{v:?} outside the grid"),
            });
        }
        let instance_seed = self.seed.wrapping_mul(1_000_003).wrapping_add(v.instance as u64);
        let (car, params) = match &self.scene.cars {
            crate::CarSource::Models(models) if !models.is_empty() => {
                (models[v.instance % models.len()].clone(), None)
            }
            _ => {
                let mut r = Rng::stream(instance_seed, 9);
                let params = CarParams::random_any(&mut r);
                (params.build()?, Some(params))
            }
        };
        let paint = {
            let mut p = Rng::stream(instance_seed, 10);
            [p.range(0.02, 0.8) as f32, p.range(0.02, 0.8) as f32, p.range(0.02, 0.8) as f32]
        };
        let fixed = SceneOverrides {
            car: Some((car, params)),
            paint: Some(paint),
            pose: Some(self.pose(v)),
            surroundings_seed: Some(instance_seed),
        };
        let view_seed =
            instance_seed ^ ((v.azimuth * 100 + v.elevation * 10 + v.distance) as u64) << 32;
        render_scene_with(&self.scene, view_seed, &fixed)
    }
}
