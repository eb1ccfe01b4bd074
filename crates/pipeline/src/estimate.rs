//! The one entry point a user calls on an image: [`Estimator`], with one
//! set of defaults ([`EstimatorParams`]) shared by `infer`, `eval`'s joint
//! runs and the example.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use appearance::UnaryModel;
use detector::Detector;
use geometry::{Camera, Dim, Pose, PoseCell, PoseSpace};
use hog3d::Wireframe;
use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::boundary::{refine_boundary, refine_boundary_near, BoundaryParams, BoundaryStart};
use crate::boxprior::{box_prior, BoxPriorParams};
use crate::colour::{
    box_splits_image, fit_colour_from_unaries_in, fit_colour_in_box, grown_box, BoxUse,
    ColourStageParams,
};
use crate::energy::{energy, segment_given_pose, ModelKind, PoseTerms, Weights};
use crate::error::{invalid, Result};
use crate::frame::{Frame, FrameParams};
use crate::joint::{joint_from, JointMethod, JointParams, JointResult, JointStart};
use crate::labels::{PixelMask, SuperpixelLabels};
use crate::pose::{search_pose_models, PoseObjective, PoseParams};
use crate::shape::CarModel3d;

/// A trained model: how frames are prepared, the unaries, the 3-D car
/// model, the detector and the learnt weights of every model kind.
#[derive(Clone, Debug)]
pub struct Model {
    /// How frames are prepared.
    pub frame: FrameParams,
    /// The bottom-up unaries.
    pub unary: UnaryModel,
    /// The 3-D car model.
    pub wireframe: Wireframe,
    /// A mixture of 3-D car models searched together for the pose (the
    /// model index one more dimension of the search,
    /// [`crate::search_pose_models`]); empty: `wireframe` alone. Written as
    /// `mixture.json` ([`crate::MIXTURE_FILE`]).
    pub mixture: Vec<NamedWireframe>,
    /// A car detector: its best box restricts the pose searches to the box
    /// prior (`None`: the whole pose space).
    pub detector: Option<Detector>,
    /// The weights of each model, learnt given the true pose (the
    /// segmentation experiment; also what joint inference uses).
    pub weights: BTreeMap<ModelKind, Weights>,
    /// The pose terms' weights of the Shape and Volume models, learnt
    /// given the true segmentation (the pose experiment).
    pub pose_weights: BTreeMap<ModelKind, Weights>,
    /// After joint inference, search the pose once more given its
    /// segmentation with [`Model::pose_weights`] (\[DESIGN\]: the pose
    /// experiment's weights, learnt for a pose given a segmentation, on the
    /// joint segmentation; the alternation itself is unchanged and its
    /// energy is still the one it reached). `model.json`'s `repose`.
    pub repose: bool,
    /// What a leaf of the pose grid is worth when a kind's pose weights
    /// search (the pose experiment, [`Model::repose`]'s search, the pose
    /// given a mask): the leaf value of the loss-augmented searches those
    /// weights were learnt by, so that inference maximises the function
    /// learnt. A kind absent here searches with the estimator's
    /// [`crate::PoseParams::leaf_value`]. `model.json`'s `pose_leaf_values`.
    pub pose_leaf: BTreeMap<ModelKind, crate::LeafValue>,
    /// The kinds whose pose searches (the same searches as
    /// [`Model::pose_leaf`]'s) run once per 45° azimuth sector, each
    /// answer refined on the exact score ([`crate::PoseParams::refine`],
    /// with [`crate::RefineParams::default`]), whatever the estimator's
    /// setting. `model.json`'s `pose_refine`; empty: the estimator decides.
    pub pose_refine: BTreeSet<ModelKind>,
    /// The kinds whose pose searches run over [`Model::mixture`]; `None`:
    /// every pose search does, No-Seg's too. With `Some`, the kinds not
    /// listed, and No-Seg, search [`Model::wireframe`] alone
    /// (\[DESIGN\]: the mixture helps Volume and costs Shape its detections,
    /// docs/experiments.md). `model.json`'s `mixture_kinds`; without a
    /// mixture it does not matter.
    pub mixture_kinds: Option<BTreeSet<ModelKind>>,
    /// A viewpoint classifier of car boxes: with a box, its sector
    /// log-probabilities join the pose score ([`crate::ViewPrior`],
    /// weighed by [`EstimatorParams::view_weight`]). Written as
    /// `view.json` ([`crate::VIEW_FILE`]); `None`: the paper's pose terms.
    pub view: Option<detector::ViewClassifier>,
}

impl Model {
    /// The weights of a model kind.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] when the model has none.
    pub fn weights(&self, kind: ModelKind) -> Result<Weights> {
        self.weights
            .get(&kind)
            .copied()
            .ok_or_else(|| invalid("model", format!("no weights for {}", kind.name())))
    }

    /// The pose experiment's weights of a model kind (Shape or Volume).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] when the model has none.
    pub fn pose_weights(&self, kind: ModelKind) -> Result<Weights> {
        self.pose_weights
            .get(&kind)
            .copied()
            .ok_or_else(|| invalid("model", format!("no pose weights for {}", kind.name())))
    }

    /// The search settings `params` with the leaf value the pose weights
    /// of `kind` were learnt with ([`Model::pose_leaf`]), when the model
    /// records one, and refined by sectors when [`Model::pose_refine`]
    /// names `kind` (and `params` do not refine already).
    pub fn pose_search(&self, kind: ModelKind, params: &PoseParams) -> PoseParams {
        let mut p = match self.pose_leaf.get(&kind) {
            Some(&leaf_value) => PoseParams { leaf_value, ..params.clone() },
            None => params.clone(),
        };
        if p.refine.is_none() && self.pose_refine.contains(&kind) {
            p.refine = Some(crate::RefineParams::default());
        }
        p
    }

    /// Whether the pose searches of `kind` (`None`: No-Seg's) run over the
    /// mixture ([`Model::mixture_kinds`]): never without one.
    pub fn uses_mixture(&self, kind: Option<ModelKind>) -> bool {
        !self.mixture.is_empty() && Model::mixture_serves(self.mixture_kinds.as_ref(), kind)
    }

    /// The rule of [`Model::uses_mixture`] given a mixture: with
    /// `mixture_kinds` of `None` every search (No-Seg's too) runs over it,
    /// else the searches of the kinds named.
    pub fn mixture_serves(
        mixture_kinds: Option<&BTreeSet<ModelKind>>,
        kind: Option<ModelKind>,
    ) -> bool {
        match (mixture_kinds, kind) {
            (None, _) => true,
            (Some(kinds), Some(k)) => kinds.contains(&k),
            (Some(_), None) => false,
        }
    }
}

/// The most cameras [`CarModels`] keeps models for.
const MAX_CACHED_CAMERAS: usize = 64;

/// A camera as a map key: its size and its intrinsics' bits.
type CameraKey = (u32, u32, [u64; 4]);

/// One model of a mixture: a wireframe and a name to report it by (the
/// mesh it was built from, say).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NamedWireframe {
    /// What the model is.
    pub name: String,
    /// Its primitives.
    pub wireframe: Wireframe,
}

/// The wireframe's shape and volume models, built once per camera
/// (building one computes the model's 3-D hull; a dataset has few sizes).
/// Shared between threads.
#[derive(Debug)]
pub struct CarModels {
    wireframe: Wireframe,
    frame: FrameParams,
    built: Mutex<HashMap<CameraKey, Arc<CarModel3d>>>,
    mixture: Vec<Wireframe>,
    built_mixture: Mutex<HashMap<CameraKey, Arc<Vec<Arc<CarModel3d>>>>>,
}

impl CarModels {
    /// An empty cache for a wireframe and the frame settings.
    pub fn new(wireframe: &Wireframe, frame: &FrameParams) -> CarModels {
        CarModels::with_mixture(wireframe, &[], frame)
    }

    /// An empty cache for a wireframe, a mixture (empty: none) and the
    /// frame settings.
    pub fn with_mixture(
        wireframe: &Wireframe,
        mixture: &[Wireframe],
        frame: &FrameParams,
    ) -> CarModels {
        CarModels {
            wireframe: wireframe.clone(),
            frame: frame.clone(),
            built: Mutex::default(),
            mixture: mixture.to_vec(),
            built_mixture: Mutex::default(),
        }
    }

    /// The models of a model file's wireframe and mixture, with its frame
    /// settings.
    pub fn of_model(model: &Model) -> CarModels {
        let mixture: Vec<Wireframe> = model.mixture.iter().map(|m| m.wireframe.clone()).collect();
        CarModels::with_mixture(&model.wireframe, &mixture, &model.frame)
    }

    /// Whether a mixture was given.
    pub fn has_mixture(&self) -> bool {
        !self.mixture.is_empty()
    }

    /// The models of the mixture for a camera, in the mixture's order (built
    /// on first use); without a mixture, the one model of [`CarModels::get`].
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn mixture(&self, camera: Camera) -> Result<Arc<Vec<Arc<CarModel3d>>>> {
        if self.mixture.is_empty() {
            return Ok(Arc::new(vec![self.get(camera)?]));
        }
        let key = camera_key(&camera);
        let mut built =
            self.built_mixture.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(m) = built.get(&key) {
            return Ok(m.clone());
        }
        let ms = self
            .mixture
            .iter()
            .map(|w| CarModel3d::for_frames(w, camera, &self.frame).map(Arc::new))
            .collect::<Result<Vec<_>>>()?;
        let ms = Arc::new(ms);
        if built.len() >= MAX_CACHED_CAMERAS {
            built.clear();
        }
        built.insert(key, ms.clone());
        Ok(ms)
    }

    /// The models for a camera (built on first use).
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn get(&self, camera: Camera) -> Result<Arc<CarModel3d>> {
        let key = camera_key(&camera);
        // A poisoned lock only means another thread panicked while
        // inserting; the map itself is still valid.
        let mut built = self.built.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(m) = built.get(&key) {
            return Ok(m.clone());
        }
        let m = Arc::new(CarModel3d::for_frames(&self.wireframe, camera, &self.frame)?);
        // Crops give each box its own camera: keep the cache bounded.
        if built.len() >= MAX_CACHED_CAMERAS {
            built.clear();
        }
        built.insert(key, m.clone());
        Ok(m)
    }
}

fn camera_key(camera: &Camera) -> CameraKey {
    let (f, c) = (camera.focal(), camera.principal_point());
    (camera.width(), camera.height(), [f.x, f.y, c.x, c.y].map(f64::to_bits))
}

/// How the [`Estimator`] searches: the one set of defaults of `infer`,
/// `eval`'s joint runs and the example.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorParams {
    /// The alternation and its pose searches.
    pub joint: JointParams,
    /// B1, B2 or the alternating minimisation.
    pub method: JointMethod,
    /// The model whose weights are used (Volume by default).
    pub kind: ModelKind,
    /// The pose space (the paper's by default).
    pub space: PoseSpace,
    /// How a detection box restricts the searches.
    pub box_prior: BoxPriorParams,
    /// With [`Given::Nothing`], search inside the box prior of the
    /// detector's best box (when the model has a detector); otherwise the
    /// whole pose space.
    pub use_detector: bool,
    /// Inside a car box (given, or the detector's), when the model's
    /// weights give the colour term a weight: the image's own colour
    /// model, the box as a constraint and the pixel-level boundary.
    #[serde(default)]
    pub colour: ColourStageParams,
    /// The weight of the viewpoint classifier's log-probabilities in the
    /// pose score, when the model has one and a box is known
    /// ([`Estimator::view_prior`]; 0: not used). \[DESIGN\].
    pub view_weight: f64,
    /// The last pose search of [`Model::repose`] only near the
    /// alternation's azimuth and its half turn: the azimuth range is cut by
    /// bisection into this many sectors (a power of two, at least 4), and
    /// one branch and bound searches the two sectors nearest the
    /// alternation's azimuth and the two nearest its half turn (`None`:
    /// the whole restriction; default 8, sectors of 45°). The sectors are
    /// cells of the search's own bisection, so their leaves are the whole
    /// search's. \[DESIGN\]: the
    /// alternation weighs how much of the segmentation a pose covers; the
    /// repose's weights, learnt on KITTI without the inside term, do not,
    /// and may turn a car whose mask misses a part (docs/experiments.md).
    #[serde(default)]
    pub repose_sectors: Option<u32>,
}

/// Joint inference inside a car box ([`Estimator::joint_in_box`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BoxJoint {
    /// The alternation's result (with the colour term: its labels and
    /// energy after the last re-fit).
    pub joint: JointResult,
    /// The car pixels: the boundary-refined mask, or the labels painted.
    pub mask: PixelMask,
    /// Whether the colour term was used.
    pub colour: bool,
}

/// The cells of `base` whose azimuth is one of its `n` sectors by
/// bisection (`n` a power of two from 4 to 1024): the two nearest azimuth `a`
/// (the one holding it and its neighbour on the nearer side) and the two
/// nearest `a + π` (modulo a turn), without repeats, in order of azimuth.
/// A sector past either end of the range has no neighbour there. These
/// are the cells of [`EstimatorParams::repose_sectors`]; every azimuth
/// within half a sector of `a` or `a + π` is in one of them.
///
/// ```
/// use geometry::{Dim, PoseSpace};
/// let root = PoseSpace::default().root(); // azimuth [−180°, 180°]
/// let cells = pipeline::repose_cells(root, 10f64.to_radians(), 8).unwrap();
/// let deg: Vec<[f64; 2]> = cells
///     .iter()
///     .map(|c| c.get(Dim::Azimuth))
///     .map(|i| [i.lo().to_degrees().round(), i.hi().to_degrees().round()])
///     .collect();
/// // 10° is in [0°, 45°], below its middle: [−45°, 0°] is the neighbour;
/// // 190° is −170°, in [−180°, −135°], whose lower neighbour wraps round.
/// assert_eq!(deg, [[-180.0, -135.0], [-45.0, 0.0], [0.0, 45.0], [135.0, 180.0]]);
/// ```
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for `n` not a power of two from 4
/// to 1024, or a non-finite azimuth.
pub fn repose_cells(base: PoseCell, a: f64, n: u32) -> Result<Vec<PoseCell>> {
    use std::f64::consts::{PI, TAU};
    if !(4..=1024).contains(&n) || !n.is_power_of_two() {
        return Err(invalid("repose sectors", format!("{n} (need a power of two from 4 to 1024)")));
    }
    if !a.is_finite() {
        return Err(invalid("azimuth", format!("{a} (need a finite angle)")));
    }
    let mut sectors = vec![base.get(Dim::Azimuth)];
    while sectors.len() < n as usize {
        sectors = sectors
            .iter()
            .flat_map(|s| {
                let (l, r) = s.bisect();
                [l, r]
            })
            .collect();
    }
    let n = sectors.len();
    let whole = sectors[0].lo() + TAU <= sectors[n - 1].hi() + 1e-9;
    // `c` moved by whole turns to lie within half a turn of `x`.
    let near = |c: f64, x: f64| x + (c - x + PI).rem_euclid(TAU) - PI;
    let mut keep = vec![false; n];
    for c in [a, a + PI] {
        // How far `c` is from each sector, modulo a turn (a sector is
        // shorter than a turn, so its middle's nearest turn is the one).
        let d: Vec<f64> = sectors
            .iter()
            .map(|s| {
                let c = near(c, s.mid());
                (s.lo() - c).max(c - s.hi()).max(0.0)
            })
            .collect();
        // The nearest sector (the first on a tie), then its neighbour on
        // the side of that sector's middle that `c` lies on.
        let j = (0..n).fold(0, |b, k| if d[k] < d[b] { k } else { b });
        keep[j] = true;
        let left = if j > 0 { Some(j - 1) } else { whole.then_some(n - 1) };
        let right = if j + 1 < n { Some(j + 1) } else { whole.then_some(0) };
        let mid = sectors[j].mid();
        let up = near(c, mid) > mid;
        if let Some(k) = if up { right.or(left) } else { left.or(right) } {
            keep[k] = true;
        }
    }
    Ok(sectors
        .into_iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(s, _)| base.with(Dim::Azimuth, s))
        .collect())
}

/// A crop's mask placed in a `width × height` image (background outside
/// the crop `[x0, y0, cw, ch]`).
fn paste(mask: &PixelMask, crop: [u32; 4], width: u32, height: u32) -> Result<PixelMask> {
    let [x0, y0, cw, _] = crop.map(|v| v as usize);
    let mut pixels = vec![false; (width as usize) * (height as usize)];
    for (i, &c) in mask.iter().enumerate() {
        if c {
            let (x, y) = (i % cw, i / cw);
            pixels[(y + y0) * width as usize + x + x0] = true;
        }
    }
    PixelMask::new(width, height, pixels)
}

/// The result of [`Estimator::car_in_box`].
#[derive(Clone, Debug, PartialEq)]
pub struct CarInBox {
    /// The joint result on the crop's frame; its `mask` is of the whole
    /// image (the car pixels inside the crop, background elsewhere), its
    /// labels are the crop frame's superpixels.
    pub joint: BoxJoint,
    /// The car superpixels painted (the whole image's size): the
    /// segmentation before the pixel-level boundary.
    pub superpixels: PixelMask,
    /// The crop `[x0, y0, width, height]` the frame was prepared on.
    pub crop: [u32; 4],
    /// The whole image's camera (the pose is in it).
    pub camera: Camera,
    /// The box prior the searches stayed in.
    pub restrict: PoseCell,
    /// The crop frame's preparation times.
    pub timings: crate::frame::FrameTimings,
    /// The view prior's sector probabilities ([`Estimate::view`]).
    pub view: Option<Vec<f64>>,
}

impl Default for EstimatorParams {
    /// Alternating minimisation with the Volume model, at most 5 steps,
    /// each pose search stopped at 3 000 cells, inside the detector's box
    /// prior: the settings of the evaluation's tables.
    fn default() -> Self {
        EstimatorParams {
            joint: JointParams {
                pose: PoseParams { max_expansions: Some(3000), ..PoseParams::default() },
                max_iterations: 5,
                ..JointParams::default()
            },
            method: JointMethod::Alternating,
            kind: ModelKind::Volume,
            space: PoseSpace::default(),
            box_prior: BoxPriorParams::default(),
            use_detector: true,
            colour: ColourStageParams::default(),
            view_weight: 1.0,
            repose_sectors: Some(8),
        }
    }
}

/// What is known about the image besides its pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Given<'a> {
    /// Nothing: joint inference (inside the detector's box prior, when
    /// [`EstimatorParams::use_detector`] and the model has a detector).
    Nothing,
    /// A car box `[x0, y0, x1, y1]` (pixels, inclusive): joint inference
    /// inside its box prior.
    Box([f64; 4]),
    /// The car's pixel mask (the image's size): the pose given the
    /// segmentation, with the pose experiment's weights, inside the box
    /// prior of the mask's box.
    Mask(&'a PixelMask),
    /// The pose: the segmentation given it (one graph cut).
    Pose(Pose),
}

/// Wall time of each stage, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Superpixels and their graph.
    pub superpixels: f64,
    /// The unaries.
    pub unaries: f64,
    /// HOG.
    pub hog: f64,
    /// The detector (0 without one).
    pub detection: f64,
    /// Segmentation steps.
    pub segmentation: f64,
    /// Pose searches.
    pub pose: f64,
    /// Everything.
    pub total: f64,
}

/// The result of [`Estimator::estimate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Car superpixels of the frame (of the crop's frame when `crop` is
    /// set).
    pub labels: SuperpixelLabels,
    /// Car pixels (the image's size).
    pub mask: PixelMask,
    /// The pose.
    pub pose: Pose,
    /// The pose's score `S(T)` given the mask ([`Given::Mask`] only).
    pub score: Option<f64>,
    /// `E(X, T)` (not for [`Given::Mask`]).
    pub energy: Option<f64>,
    /// Alternation steps (1 for the single-step cases).
    pub iterations: usize,
    /// B&B cells expanded in all.
    pub expanded: u64,
    /// The box the searches were restricted by (the detector's best box,
    /// or the given box, or the mask's box) and the detector's score when
    /// the detector gave it.
    pub bbox: Option<([f64; 4], Option<f64>)>,
    /// The pose cell searched (`None`: the whole space).
    pub restrict: Option<PoseCell>,
    /// The frame's camera.
    pub camera: Camera,
    /// Whether there is a car: `false` only when the detector (asked with
    /// [`Given::Nothing`]) scores its best box below its threshold. Then
    /// the mask is empty, `energy` is `None` and `pose` is the No-Seg pose
    /// inside that box's prior (what the car would be, were it one).
    pub car: bool,
    /// The part `[x0, y0, width, height]` of the image the frame was
    /// prepared on, when a given box that is a constraint let it be cut
    /// down ([`Estimator::car_in_box`]); `None`: the whole image.
    pub crop: Option<[u32; 4]>,
    /// Per-stage timings.
    pub times: StageTimes,
    /// The viewpoint classifier's probability of each azimuth sector
    /// (sector `k` centred on `k·360°/K`) for the box the pose was searched
    /// in ([`crate::ViewPrior::probabilities`]); `None` without a
    /// classifier, a box or a view weight.
    pub view: Option<Vec<f64>>,
    /// The model of the mixture the pose belongs to
    /// ([`Estimator::pose_model`]); `None`: the model's own wireframe (no
    /// mixture, or a pose the alternation answered).
    pub model: Option<usize>,
}

/// A pose found given a segmentation ([`Estimator::pose_given`]).
struct Found {
    pose: Pose,
    score: f64,
    expanded: u64,
    /// The mixture model it belongs to (`None`: the model's wireframe).
    mixture: Option<usize>,
}

/// Segmentation and pose of a car in an image with a trained [`Model`].
///
/// # Example
/// The committed model folder, read by the caller (the crate does no
/// file I/O), on a photo:
/// ```no_run
/// use pipeline::{Estimator, EstimatorParams, Given, Model, MODEL_FILES};
/// let dir = std::path::Path::new("fixtures/models/default");
/// let read = |f: &str| std::fs::read_to_string(dir.join(f));
/// let [m, w, u, d] = MODEL_FILES;
/// let (model, _) = Model::from_files(&read(m)?, &read(w)?, &read(u)?, Some(&read(d)?))?;
/// let est = Estimator::new(model, EstimatorParams::default())?;
/// let image = image::open("photo.jpg")?.to_rgb8();
/// let e = est.estimate(&image, Given::Nothing)?;
/// println!("azimuth {:.1}°", e.pose.azimuth.to_degrees());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Estimator {
    model: Arc<Model>,
    params: EstimatorParams,
    /// Shared with the estimators [`Estimator::with_params`] makes: the
    /// 3-D models depend on the model and the camera only.
    models: Arc<CarModels>,
}

impl Estimator {
    /// An estimator of a model with settings.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] when the model lacks the weights
    /// of `params.kind` or has negative ones.
    pub fn new(model: Model, params: EstimatorParams) -> Result<Estimator> {
        model.weights(params.kind)?.validate()?;
        if !(params.view_weight.is_finite() && params.view_weight >= 0.0) {
            return Err(invalid(
                "view_weight",
                format!("{} (need finite ≥ 0)", params.view_weight),
            ));
        }
        let models = Arc::new(CarModels::of_model(&model));
        Ok(Estimator { model: Arc::new(model), params, models })
    }

    /// The same model with other settings (a real camera's pose space,
    /// say); the model and the cache of 3-D models per camera are shared,
    /// not copied or rebuilt.
    ///
    /// # Errors
    /// As [`Estimator::new`].
    pub fn with_params(&self, params: EstimatorParams) -> Result<Estimator> {
        self.model.weights(params.kind)?.validate()?;
        Ok(Estimator { model: self.model.clone(), params, models: self.models.clone() })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The settings.
    pub fn params(&self) -> &EstimatorParams {
        &self.params
    }

    /// The cache of 3-D car models per camera.
    pub fn car_models(&self) -> &CarModels {
        &self.models
    }

    /// The 3-D car models for a camera (cached).
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn car_model(&self, camera: Camera) -> Result<Arc<CarModel3d>> {
        self.models.get(camera)
    }

    /// The 3-D car models of the model's mixture for a camera (cached; the
    /// one model of [`Estimator::car_model`] without a mixture).
    ///
    /// # Errors
    /// The shape and volume models' errors.
    pub fn mixture_models(&self, camera: Camera) -> Result<Arc<Vec<Arc<CarModel3d>>>> {
        self.models.mixture(camera)
    }

    /// The 3-D car models the pose searches of `kind` (`None`: No-Seg's)
    /// run over for a camera: the mixture's when the model says so
    /// ([`Model::uses_mixture`]), else the one model of
    /// [`Estimator::car_model`].
    ///
    /// # Errors
    /// The models' errors.
    pub fn search_models(
        &self,
        camera: Camera,
        kind: Option<ModelKind>,
    ) -> Result<Arc<Vec<Arc<CarModel3d>>>> {
        if self.model.uses_mixture(kind) {
            self.mixture_models(camera)
        } else {
            Ok(Arc::new(vec![self.car_model(camera)?]))
        }
    }

    /// Prepares an image (superpixels, unaries, HOG) with the model's
    /// default camera, or `camera`.
    ///
    /// # Errors
    /// The frame's errors.
    pub fn frame_with(&self, image: RgbImage, camera: Option<Camera>) -> Result<Frame> {
        match camera {
            Some(c) => Frame::with_camera(image, c, &self.model.unary, &self.model.frame),
            None => Frame::new(image, &self.model.unary, &self.model.frame),
        }
    }

    /// The model's default camera for a `width × height` image (its
    /// horizontal field of view, the principal point at the centre).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an empty image.
    pub fn default_camera(&self, width: u32, height: u32) -> Result<Camera> {
        Ok(Camera::with_hfov(width, height, self.model.frame.hfov)?)
    }

    /// Prepares an image with the model's default camera.
    ///
    /// # Errors
    /// The frame's errors.
    pub fn frame(&self, image: RgbImage) -> Result<Frame> {
        self.frame_with(image, None)
    }

    /// The detector's best box and its score (`None` without a detector
    /// or without a detection).
    ///
    /// # Errors
    /// The detector's errors.
    pub fn detect(&self, image: &RgbImage) -> Result<Option<([f64; 4], f64)>> {
        match &self.model.detector {
            Some(d) => Ok(d.best(image)?.map(|d| (d.bbox, d.score))),
            None => Ok(None),
        }
    }

    /// Every detection of the model's detector, best first after its
    /// non-maximum suppression (none without a detector).
    ///
    /// # Errors
    /// The detector's errors.
    pub fn detections(&self, image: &RgbImage) -> Result<Vec<detector::Detection>> {
        match &self.model.detector {
            Some(d) => Ok(d.detect(image)?),
            None => Ok(Vec::new()),
        }
    }

    /// The box prior of a box in a frame.
    ///
    /// # Errors
    /// [`box_prior`]'s errors.
    pub fn prior(&self, frame: &Frame, bbox: [f64; 4]) -> Result<PoseCell> {
        let cm = self.car_model(frame.camera)?;
        box_prior(&cm, &self.params.space, bbox, &self.params.box_prior)
    }

    /// Joint inference on a prepared frame with the weights of `kind` by
    /// `method` inside `restrict`, reusing `start` as `T⁰` when given (see
    /// [`crate::no_seg_start`]). The experiments' joint runs call this.
    ///
    /// # Errors
    /// The stages' errors.
    pub fn joint_on(
        &self,
        frame: &Frame,
        kind: ModelKind,
        method: JointMethod,
        restrict: Option<PoseCell>,
        start: Option<&JointStart>,
    ) -> Result<JointResult> {
        let r = self.alternate_on(frame, kind, method, restrict, start)?;
        self.reposed(frame, kind, restrict, r)
    }

    /// The alternation of [`Estimator::joint_on`], without the model's
    /// final pose search ([`Model::repose`]).
    fn alternate_on(
        &self,
        frame: &Frame,
        kind: ModelKind,
        method: JointMethod,
        restrict: Option<PoseCell>,
        start: Option<&JointStart>,
    ) -> Result<JointResult> {
        let cm = self.car_model(frame.camera)?;
        let w = self.model.weights(kind)?;
        joint_from(frame, &cm, &w, method, &self.params.space, restrict, &self.params.joint, start)
    }

    /// With [`Model::repose`] (and a Shape or Volume `kind`), `r` with its
    /// pose searched again given its segmentation with the pose
    /// experiment's weights, inside `restrict` (its cells and seconds
    /// added); otherwise `r`. A segmentation with no car keeps its pose.
    fn reposed(
        &self,
        frame: &Frame,
        kind: ModelKind,
        restrict: Option<PoseCell>,
        mut r: JointResult,
    ) -> Result<JointResult> {
        if !self.model.repose
            || !matches!(kind, ModelKind::Shape | ModelKind::Volume)
            || !r.labels.iter().any(|&c| c)
        {
            return Ok(r);
        }
        let t = Instant::now();
        let cells = match self.params.repose_sectors {
            None => vec![restrict],
            Some(n) => {
                let base = crate::pose::sectors_base(&self.params.space, restrict)?;
                repose_cells(base, r.pose.azimuth, n)?.into_iter().map(Some).collect()
            }
        };
        let found = self.pose_given_in(frame, kind, &r.labels, &cells)?;
        r.pose = found.pose;
        r.model = found.mixture;
        r.expanded += found.expanded;
        r.seconds[1] += t.elapsed().as_secs_f64();
        Ok(r)
    }

    /// The pose given a segmentation `labels` with the pose experiment's
    /// weights of `kind` and the leaf value they were learnt with
    /// ([`Model::pose_search`]), inside `restrict`: one branch and bound
    /// over (model, cell) of the model's mixture, every model inside
    /// `restrict` (without a mixture, over its wireframe alone, which is
    /// the plain search).
    fn pose_given(
        &self,
        frame: &Frame,
        kind: ModelKind,
        labels: &SuperpixelLabels,
        restrict: Option<PoseCell>,
    ) -> Result<Found> {
        self.pose_given_in(frame, kind, labels, &[restrict])
    }

    /// [`Estimator::pose_given`] over the union of `cells` (each inside
    /// the space; `None`: the whole space): one branch and bound over
    /// (model, cell).
    fn pose_given_in(
        &self,
        frame: &Frame,
        kind: ModelKind,
        labels: &SuperpixelLabels,
        cells: &[Option<PoseCell>],
    ) -> Result<Found> {
        if cells.is_empty() {
            return Err(invalid("pose cells", "none to search"));
        }
        let wp = self.model.pose_weights(kind)?;
        let pp = &self.model.pose_search(kind, &self.params.joint.pose);
        let models = self.search_models(frame.camera, Some(kind))?;
        let objs = models
            .iter()
            .map(|m| {
                PoseObjective::new(frame, m, &wp, Some(labels), pp).map(PoseObjective::sharing)
            })
            .collect::<Result<Vec<_>>>()?;
        // Model-major: entry `k · cells + c` is model `k` in cell `c`.
        let refs: Vec<&PoseObjective<'_>> =
            objs.iter().flat_map(|o| std::iter::repeat_n(o, cells.len())).collect();
        let restricts: Vec<Option<PoseCell>> =
            (0..objs.len()).flat_map(|_| cells.iter().copied()).collect();
        let m = search_pose_models(&refs, &restricts, &self.params.space, pp)?;
        let model = m.model / cells.len();
        let mixture = self.model.uses_mixture(Some(kind)).then_some(model);
        Ok(Found { pose: m.pose, score: m.score, expanded: m.expanded, mixture })
    }

    /// The 3-D car model a result's pose belongs to: model `mixture` of the
    /// model's mixture ([`JointResult::model`], [`Estimate::model`]), or
    /// the model's own wireframe for `None`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an index past the mixture;
    /// the models' errors.
    pub fn pose_model(&self, camera: Camera, mixture: Option<usize>) -> Result<Arc<CarModel3d>> {
        let Some(k) = mixture else { return self.car_model(camera) };
        let n = self.model.mixture.len();
        if k >= n {
            return Err(invalid("mixture model", format!("{k} (the mixture has {n})")));
        }
        Ok(self.mixture_models(camera)?[k].clone())
    }

    /// [`Estimator::joint_on`] inside a car box `bbox` (the box whose
    /// prior `restrict` is, with what it is to the colour term; or none). When the weights of `kind` give the
    /// colour term a weight, the image's colour model is used: with
    /// [`BoxUse::Constraint`] (and a box that leaves pixels on both sides)
    /// it is fitted in the box ([`crate::colour::fit_colour_in_box`]) and
    /// superpixels mostly outside the box are background; with
    /// [`BoxUse::ColourOnly`] it is fitted on the unaries' segmentation
    /// ([`crate::colour::fit_colour_from_unaries`]) and nothing is
    /// forbidden. After the alternation the colour model is re-fitted on
    /// its segmentation, the segmentation re-cut given its pose, and the
    /// boundary refined at pixel level (from the box, or from the
    /// segmentation with `ColourOnly`). Otherwise this is `joint_on` with
    /// its labels painted.
    ///
    /// # Errors
    /// The stages' errors.
    pub fn joint_in_box(
        &self,
        frame: &mut Frame,
        kind: ModelKind,
        method: JointMethod,
        bbox: Option<([f64; 4], BoxUse)>,
        restrict: Option<PoseCell>,
        start: Option<&JointStart>,
    ) -> Result<BoxJoint> {
        let w = self.model.weights(kind)?;
        let (iw, ih) = frame.image.dimensions();
        let use_box = bbox.map_or(BoxUse::ColourOnly, |(_, u)| u);
        let b = match bbox {
            Some((b, BoxUse::Constraint)) => Some(b).filter(|b| box_splits_image(b, iw, ih)),
            Some((d, BoxUse::ColourOnly)) => {
                let whole = [0.0, 0.0, f64::from(iw) - 1.0, f64::from(ih) - 1.0];
                let reach = self.params.colour.detector_reach;
                match reach.map(|r| grown_box(d, r, iw, ih)) {
                    Some(None) => {
                        return Err(invalid(
                            "detector reach",
                            format!("{reach:?} around {d:?} (need a finite reach ≥ 0, a box)"),
                        ))
                    }
                    Some(Some(g)) if box_splits_image(&g, iw, ih) => Some(g),
                    _ => Some(whole),
                }
            }
            None => None,
        };
        let b = b.filter(|_| w.colour > 0.0);
        let Some(b) = b else {
            frame.colour = None;
            let joint = self.joint_on(frame, kind, method, restrict, start)?;
            let mask = frame.paint(&joint.labels)?;
            return Ok(BoxJoint { joint, mask, colour: false });
        };
        let p = &self.params.colour;
        let t = Instant::now();
        match use_box {
            BoxUse::Constraint => fit_colour_in_box(frame, b, &w, p)?,
            BoxUse::ColourOnly => fit_colour_from_unaries_in(frame, b, &w, p)?,
        }
        let fit_s = t.elapsed().as_secs_f64();
        let mut joint = self.alternate_on(frame, kind, method, restrict, start)?;
        let t = Instant::now();
        let cm = self.car_model(frame.camera)?;
        let terms = PoseTerms::new(frame, &cm, &joint.pose)?;
        if joint.labels.iter().any(|&c| c) {
            let mask = frame.paint(&joint.labels)?;
            frame.fit_colour(b, Some(&mask), &p.fit)?;
            let (x, _) = segment_given_pose(frame, Some(&terms), &w, None)?;
            joint.energy = energy(frame, &x, Some(&terms), &w)?;
            joint.labels = x;
        }
        let boundary = p.boundary.as_ref().filter(|_| frame.colour.is_some());
        let mask = match (boundary, use_box) {
            (Some(bp), BoxUse::Constraint) => {
                refine_boundary(frame, &joint.labels, Some(&terms), &w, &p.fit, bp)?
            }
            (Some(bp), BoxUse::ColourOnly) => {
                let bp = BoundaryParams { start: BoundaryStart::Segmentation, ..bp.clone() };
                let near = bbox.map(|(b, _)| b);
                refine_boundary_near(frame, &joint.labels, Some(&terms), &w, &p.fit, &bp, near)?
            }
            (None, _) => frame.paint(&joint.labels)?,
        };
        joint.seconds[0] += fit_s + t.elapsed().as_secs_f64();
        let joint = self.reposed(frame, kind, restrict, joint)?;
        Ok(BoxJoint { joint, mask, colour: true })
    }

    /// Joint inference of the car inside `bbox` (`[x0, y0, x1, y1]`,
    /// pixels, inclusive), the box a constraint ([`BoxUse::Constraint`]:
    /// pixels outside it are background), from the image itself: the frame
    /// is prepared on the box and a margin around it
    /// ([`ColourStageParams::crop`]; the whole image when that is `None`),
    /// its camera the image's (`camera`, or the model's default for the
    /// image's size) with the principal point moved by the crop's origin,
    /// and its energies normalised by the whole image's pixels, so the pose
    /// is the car's pose in the whole image and the terms weigh as they do
    /// there. The searches stay inside the box's prior. `infer --box`,
    /// `infer --all-cars` and the evaluation's true-box runs call this.
    /// With weights that give the colour term no weight (the synthetic
    /// default model) [`Estimator::joint_in_box`] fits no colour model and
    /// applies no box constraint: only the pixels outside the crop are
    /// background then.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a box that is not finite,
    /// inverted or outside the image; the frame's and the stages' errors.
    pub fn car_in_box(
        &self,
        image: &RgbImage,
        camera: Option<Camera>,
        bbox: [f64; 4],
        kind: ModelKind,
        method: JointMethod,
    ) -> Result<CarInBox> {
        let (w, h) = image.dimensions();
        if bbox.iter().any(|v| !v.is_finite()) || bbox[2] < bbox[0] || bbox[3] < bbox[1] {
            return Err(invalid("car box", format!("{bbox:?} (need finite x0 ≤ x1, y0 ≤ y1)")));
        }
        let (wf, hf) = (f64::from(w), f64::from(h));
        if bbox[2] < 0.0 || bbox[3] < 0.0 || bbox[0] > wf - 1.0 || bbox[1] > hf - 1.0 {
            return Err(invalid("car box", format!("{bbox:?} is outside the {w}×{h} image")));
        }
        let camera = match camera {
            Some(c) => c,
            None => self.default_camera(w, h)?,
        };
        let crop = match &self.params.colour.crop {
            Some(c) => c.rect(bbox, w, h).ok_or_else(|| {
                invalid("crop", format!("{c:?} gives no crop of the {w}×{h} image for {bbox:?}"))
            })?,
            None => [0, 0, w, h],
        };
        let [x0, y0, cw, ch] = crop;
        let whole = crop == [0, 0, w, h];
        let (sub, sub_camera) = if whole {
            (image.clone(), camera)
        } else {
            let (f, c) = (camera.focal(), camera.principal_point());
            let cam = Camera::pinhole(cw, ch, f.x, f.y, c.x - f64::from(x0), c.y - f64::from(y0))?;
            (image::imageops::crop_imm(image, x0, y0, cw, ch).to_image(), cam)
        };
        let mut frame =
            self.frame_with(sub, Some(sub_camera))?.normalised_as((w as usize) * (h as usize))?;
        let (ox, oy) = (f64::from(x0), f64::from(y0));
        let b = [bbox[0] - ox, bbox[1] - oy, bbox[2] - ox, bbox[3] - oy];
        let restrict = self.prior(&frame, b)?;
        self.view_prior(&mut frame, b)?;
        let mut joint = self.joint_in_box(
            &mut frame,
            kind,
            method,
            Some((b, BoxUse::Constraint)),
            Some(restrict),
            None,
        )?;
        let mut superpixels = frame.paint(&joint.joint.labels)?;
        if !whole {
            joint.mask = paste(&joint.mask, crop, w, h)?;
            superpixels = paste(&superpixels, crop, w, h)?;
        }
        let view = frame.view.as_ref().map(|v| v.probabilities().to_vec());
        Ok(CarInBox { joint, superpixels, crop, camera, restrict, timings: frame.timings, view })
    }

    /// Sets the frame's view prior ([`Frame::view`]) from the model's
    /// viewpoint classifier on the car box `bbox` of the frame's image
    /// (none without a classifier or at weight 0).
    ///
    /// # Errors
    /// The classifier's errors (a box outside the image, say).
    pub fn view_prior(&self, frame: &mut Frame, bbox: [f64; 4]) -> Result<()> {
        frame.view = match &self.model.view {
            Some(v) if self.params.view_weight > 0.0 => {
                let lp = v.log_probs(&frame.image, bbox)?;
                Some(crate::pose::ViewPrior::new(&lp, self.params.view_weight)?)
            }
            _ => None,
        };
        Ok(())
    }

    /// `T⁰` on a prepared frame inside `restrict`: the No-Seg search that
    /// B2 and the alternation start from.
    ///
    /// # Errors
    /// The search's errors.
    pub fn start_on(&self, frame: &Frame, restrict: Option<PoseCell>) -> Result<JointStart> {
        let cm = self.car_model(frame.camera)?;
        crate::joint::no_seg_start(frame, &cm, &self.params.space, restrict, &self.params.joint)
    }

    /// Segmentation and pose of the car in `image`, given what is known.
    ///
    /// # Errors
    /// Every stage's error; [`crate::Error::InvalidParameter`] for a mask
    /// of another size than the image or an empty one, or an invalid pose.
    pub fn estimate(&self, image: &RgbImage, given: Given<'_>) -> Result<Estimate> {
        self.estimate_with(image, None, given)
    }

    /// [`Estimator::estimate`] with the image's own camera (`None`: the
    /// model's default, the paper's field of view).
    ///
    /// # Errors
    /// As [`Estimator::estimate`]; a camera of another size than the image.
    pub fn estimate_with(
        &self,
        image: &RgbImage,
        camera: Option<Camera>,
        given: Given<'_>,
    ) -> Result<Estimate> {
        let start = Instant::now();
        let (w, h) = image.dimensions();
        if let Given::Mask(m) = given {
            if m.len() != (w as usize) * (h as usize) {
                return Err(invalid("mask", format!("{} pixels for a {w}×{h} image", m.len())));
            }
        }
        if let Given::Pose(p) = given {
            p.validate()?;
        }
        if let Given::Box(b) = given {
            let kind = self.params.kind;
            let cropped = self.params.colour.crop.is_some()
                && self.params.colour.given_box == BoxUse::Constraint
                && self.model.weights(kind)?.colour > 0.0;
            if cropped {
                let r = self.car_in_box(image, camera, b, kind, self.params.method)?;
                let j = &r.joint.joint;
                let t = r.timings;
                let times = StageTimes {
                    superpixels: t.superpixels,
                    unaries: t.unaries,
                    hog: t.hog,
                    detection: 0.0,
                    segmentation: j.seconds[0],
                    pose: j.seconds[1],
                    total: start.elapsed().as_secs_f64(),
                };
                return Ok(Estimate {
                    labels: j.labels.clone(),
                    mask: r.joint.mask,
                    pose: j.pose,
                    score: None,
                    energy: Some(j.energy),
                    iterations: j.iterations,
                    expanded: j.expanded,
                    bbox: Some((b, None)),
                    restrict: Some(r.restrict),
                    camera: r.camera,
                    car: true,
                    crop: Some(r.crop),
                    times,
                    view: r.view,
                    model: j.model,
                });
            }
        }
        let mut frame = self.frame_with(image.clone(), camera)?;
        let cm = self.car_model(frame.camera)?;
        let t_det = Instant::now();
        let mut det_s = 0.0;
        let bbox: Option<([f64; 4], Option<f64>)> = match given {
            Given::Box(b) => Some((b, None)),
            Given::Nothing if self.params.use_detector && self.model.detector.is_some() => {
                let d = self.detect(image)?.map(|(b, s)| (b, Some(s)));
                det_s = t_det.elapsed().as_secs_f64();
                d
            }
            Given::Mask(m) => m.bbox().map(|b| (b, None)),
            _ => None,
        };
        let restrict = bbox.map(|(b, _)| self.prior(&frame, b)).transpose()?;
        if let Some((b, _)) = bbox {
            self.view_prior(&mut frame, b)?;
        }
        // With a threshold, no car when the best box scores below it or
        // when there is no box at all.
        let threshold = self.model.detector.as_ref().and_then(|d| d.threshold);
        let best_score = bbox.and_then(|(_, s)| s);
        let no_car = matches!(given, Given::Nothing)
            && self.params.use_detector
            && threshold.is_some_and(|t| best_score.is_none_or(|s| s < t));
        let t = frame.timings;
        let mut times = StageTimes {
            superpixels: t.superpixels,
            unaries: t.unaries,
            hog: t.hog,
            detection: det_s,
            ..StageTimes::default()
        };
        let kind = self.params.kind;
        let mut refined = None;
        let mut model = None;
        let (labels, pose, score, energy, iterations, expanded) = match given {
            Given::Pose(pose) => {
                let ts = Instant::now();
                let terms = PoseTerms::new(&frame, &cm, &pose)?;
                let (x, e) =
                    segment_given_pose(&frame, Some(&terms), &self.model.weights(kind)?, None)?;
                times.segmentation = ts.elapsed().as_secs_f64();
                (x, pose, None, Some(e), 1, 0)
            }
            Given::Mask(m) => {
                let tp = Instant::now();
                let labels = frame.majority(m)?;
                if !labels.iter().any(|&l| l) {
                    return Err(invalid("mask", "no car pixels"));
                }
                let found = self.pose_given(&frame, kind, &labels, restrict)?;
                times.pose = tp.elapsed().as_secs_f64();
                model = found.mixture;
                (labels, found.pose, Some(found.score), None, 1, found.expanded)
            }
            Given::Nothing if no_car => {
                let tp = Instant::now();
                let start = self.start_on(&frame, restrict)?;
                times.pose = tp.elapsed().as_secs_f64();
                let none = SuperpixelLabels::new(vec![false; frame.graph.area.len()]);
                (none, start.pose, None, None, 0, start.expanded)
            }
            Given::Nothing | Given::Box(_) => {
                let use_box = match given {
                    Given::Box(_) => self.params.colour.given_box,
                    _ => self.params.colour.detector_box,
                };
                let b = bbox.map(|(b, _)| (b, use_box));
                let bj =
                    self.joint_in_box(&mut frame, kind, self.params.method, b, restrict, None)?;
                let r = bj.joint;
                times.segmentation = r.seconds[0];
                times.pose = r.seconds[1];
                refined = Some(bj.mask);
                model = r.model;
                (r.labels, r.pose, None, Some(r.energy), r.iterations, r.expanded)
            }
        };
        let mask = match refined {
            Some(m) => m,
            None => frame.paint(&labels)?,
        };
        times.total = start.elapsed().as_secs_f64();
        Ok(Estimate {
            labels,
            mask,
            pose,
            score,
            energy,
            iterations,
            expanded,
            bbox,
            restrict,
            camera: frame.camera,
            car: !no_car,
            crop: None,
            times,
            view: frame.view.as_ref().map(|v| v.probabilities().to_vec()),
            model,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Interval;
    use std::f64::consts::{FRAC_PI_4, PI};

    fn root() -> PoseCell {
        PoseSpace::default().root()
    }

    /// Every cell bisection reaches from the root's azimuth range, down to
    /// `n` sectors.
    fn tree_sectors(n: usize) -> Vec<Interval> {
        let mut s = vec![root().get(Dim::Azimuth)];
        while s.len() < n {
            s = s.iter().flat_map(|i| <[Interval; 2]>::from(i.bisect())).collect();
        }
        s
    }

    #[test]
    fn the_repose_sectors_are_bisection_cells_near_the_azimuth_and_its_half_turn() {
        for n in [8u32, 16, 32] {
            let tree = tree_sectors(n as usize);
            for k in 0..200 {
                let a = -PI + 2.0 * PI * f64::from(k) / 199.0;
                let cells = repose_cells(root(), a, n).unwrap();
                assert_eq!(cells.len(), 4, "n {n}, a {a}");
                for c in &cells {
                    // Only the azimuth is cut, at the bisection's points.
                    assert!(tree.contains(&c.get(Dim::Azimuth)));
                    for d in [Dim::Elevation, Dim::Tilt, Dim::Depth, Dim::U, Dim::V] {
                        assert_eq!(c.get(d), root().get(d));
                    }
                }
                // Everything within half a sector of either angle is kept.
                let w = 2.0 * PI / f64::from(n);
                for t in [a, a + PI] {
                    let held = |t: f64| {
                        cells.iter().any(|c| {
                            (-1..=1)
                                .any(|j| c.get(Dim::Azimuth).contains(t + f64::from(j) * 2.0 * PI))
                        })
                    };
                    for x in [t, t - 0.499 * w, t + 0.499 * w] {
                        assert!(held(x), "n {n}, a {a}: {x} not kept");
                    }
                }
            }
        }
        // Four sectors: the whole turn.
        assert_eq!(repose_cells(root(), 0.3, 4).unwrap().len(), 4);
        for bad in [0, 2, 3, 6, 12, 2048, 1 << 31] {
            assert!(repose_cells(root(), 0.3, bad).is_err(), "{bad}");
        }
        assert!(repose_cells(root(), f64::NAN, 8).is_err());
    }

    #[test]
    fn a_range_narrower_than_a_turn_keeps_the_nearest_sectors() {
        let base = root().with(Dim::Azimuth, Interval::new(0.0, PI).unwrap());
        // a = π/8 (in the first of 8 sectors of π/8): that one and the next;
        // a + π = 9π/8 lies past the end: the last sector and its neighbour.
        let cells = repose_cells(base, PI / 8.0 - 0.01, 8).unwrap();
        let az: Vec<_> = cells.iter().map(|c| c.get(Dim::Azimuth)).collect();
        assert_eq!(az.len(), 4);
        assert!(az[0].contains(PI / 16.0) && az[1].contains(3.0 * PI / 16.0));
        assert!(az[3].contains(PI - 0.01) && az[2].contains(PI - FRAC_PI_4 / 2.0 - 0.01));
    }
}
