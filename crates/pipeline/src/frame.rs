//! Everything computed once per image: superpixels and their graph, the
//! unaries, the pairwise weights, the HOG matching map.

use std::time::Instant;

use appearance::{ColourModel, ColourParams, UnaryModel};
use geometry::Camera;
use hog3d::{hog, HogParams, MatchMap, MatchNorm};
use image::RgbImage;
use serde::{Deserialize, Serialize};
use superpixel::{Algorithm, QuickshiftParams, RegionGraph, Segmentation};

use crate::error::{invalid, Result};
use crate::labels::{PixelMask, SuperpixelLabels};

/// How a frame is prepared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameParams {
    /// Quick shift `ratio` (colour against position).
    pub quickshift_ratio: f64,
    /// Quick shift kernel size σ.
    pub quickshift_kernel: f64,
    /// Quick shift maximum link distance τ.
    pub quickshift_max_dist: f64,
    /// `γ` of the pairwise term `ψ_ij = L_ij / (1 + γ‖I_i − I_j‖)` (LUV,
    /// 0–100 units; specs/03 §5 leaves it open, \[DESIGN\]).
    pub gamma: f64,
    /// HOG cell size (the DPM's 8).
    pub cell_size: usize,
    /// Horizontal field of view, radians (the paper's 55°).
    pub hfov: f64,
    /// Pixels towards the model's projected centre at which a primitive's
    /// segment label is read (`hog3d::ShapeModel::with_inset`; 0, the
    /// paper's `f_seg`, by default). \[DESIGN\]: 3 px removes the shape
    /// term's pull towards too-far poses, see docs/experiments.md.
    #[serde(default)]
    pub segment_inset: f64,
    /// How HOG becomes the matching map `H` (`hog3d::MatchNorm`; the
    /// paper's rescaled channels, `Plain`, by default).
    #[serde(default)]
    pub match_norm: MatchNorm,
    /// Quantise `H` to this many levels (`None`: not quantised).
    #[serde(default)]
    pub match_levels: Option<u32>,
    /// What the projected volume `π` is (the paper's alpha shape by
    /// default, which is not written, so model files from before stay the
    /// same bytes).
    #[serde(default, skip_serializing_if = "VolumeHull::is_alpha_shape")]
    pub volume_hull: VolumeHull,
}

/// The projected volume `π(T)` of the volume terms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeHull {
    /// The paper's: the alpha shape of the projected model points, alpha
    /// the 95th percentile of the Delaunay edge lengths. The outside
    /// term's certified bound is then the constant `|Xᶜ|`.
    #[default]
    AlphaShape,
    /// \[DESIGN\] The convex hull of the projected points: it covers the
    /// concavities (under the body, between bonnet and windscreen), and
    /// the outside term gets a real certified bound (the background that
    /// every pose of a cell covers), so a search can rule out cells of
    /// hulls far larger than the segment.
    Convex,
}

impl VolumeHull {
    /// Whether this is the paper's alpha shape (the default).
    pub fn is_alpha_shape(&self) -> bool {
        *self == VolumeHull::AlphaShape
    }

    /// The alpha-shape settings of this volume.
    pub fn alpha(self) -> volume_bounds::AlphaParams {
        match self {
            VolumeHull::AlphaShape => volume_bounds::AlphaParams::default(),
            VolumeHull::Convex => volume_bounds::AlphaParams {
                alpha: Some(f64::INFINITY),
                ..volume_bounds::AlphaParams::default()
            },
        }
    }
}

impl Default for FrameParams {
    fn default() -> Self {
        let q = QuickshiftParams::default();
        FrameParams {
            quickshift_ratio: q.ratio,
            quickshift_kernel: q.kernel_size,
            quickshift_max_dist: q.max_dist,
            gamma: 0.03,
            cell_size: 8,
            hfov: 55f64.to_radians(),
            segment_inset: 0.0,
            match_norm: MatchNorm::Plain,
            match_levels: None,
            volume_hull: VolumeHull::AlphaShape,
        }
    }
}

/// Wall time of each step of [`Frame::new`], seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTimings {
    /// Superpixels and their graph.
    pub superpixels: f64,
    /// The unaries.
    pub unaries: f64,
    /// HOG and the matching map.
    pub hog: f64,
}

/// One image, prepared.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image.
    pub image: RgbImage,
    /// The camera (the image's size, the paper's field of view).
    pub camera: Camera,
    /// Superpixels.
    pub segmentation: Segmentation,
    /// Their graph.
    pub graph: RegionGraph,
    /// `[φ_i(bg), φ_i(car)]` per superpixel.
    pub unaries: Vec<[f64; 2]>,
    /// `(i, j, ψ_ij)` for every adjacent pair.
    pub pairs: Vec<(u32, u32, f64)>,
    /// The HOG matching map `H`.
    pub map: MatchMap,
    /// The image's own colour model inside a car box, when one was fitted
    /// ([`Frame::fit_colour`]): the colour term and the box constraint.
    pub colour: Option<FrameColour>,
    /// Timings.
    pub timings: FrameTimings,
    /// `|I|`, the pixels the energies are normalised by: the image's own,
    /// or the whole photo's when the frame is a crop of it
    /// ([`Frame::normalised_as`]), so a crop's energies weigh the terms as
    /// the whole photo's do.
    pub norm_pixels: usize,
    /// The shape bound's cell parts of the searches on this frame that ask
    /// for it ([`crate::PoseObjective::sharing`]: the joint inference's),
    /// by model and box (they depend on neither the matching map nor the
    /// segmentation). At most 2 048 boxes, some tens of MB; clones of the
    /// frame share it.
    pub parts: std::sync::Arc<hog3d::BoundCache>,
    /// What the car box's appearance says of the azimuth, when the model
    /// has a viewpoint classifier and a box is known
    /// ([`crate::Estimator::view_prior`]): added to every pose score and
    /// energy on this frame. `None`: the paper's pose terms alone.
    pub view: Option<crate::pose::ViewPrior>,
}

/// A colour model fitted on a frame's image inside a car box, and what the
/// energy reads from it.
#[derive(Clone, Debug)]
pub struct FrameColour {
    /// The box `[x0, y0, x1, y1]` (pixels, inclusive), clamped to the image.
    pub bbox: [f64; 4],
    /// The mixtures.
    pub model: ColourModel,
    /// `[−ln p(z|bg), −ln p(z|car)]` per pixel (row-major), the smaller
    /// subtracted; `[0, 0]` in superpixels that may not be car.
    pub pixel: Vec<[f32; 2]>,
    /// Their sums over each superpixel.
    pub costs: Vec<[f64; 2]>,
    /// Whether a superpixel may be car: at least half its pixels inside
    /// the box.
    pub allowed: Vec<bool>,
}

/// Whether pixel `(x, y)` is inside an inclusive box.
pub fn in_box(b: &[f64; 4], x: u32, y: u32) -> bool {
    let (x, y) = (f64::from(x), f64::from(y));
    x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
}

impl Frame {
    /// Prepares an image: Quick shift superpixels, their graph, the unaries
    /// of `unary`, the pairwise weights and the HOG map.
    ///
    /// The camera is the paper's: the image's size with the field of view
    /// `params.hfov` and the principal point at the centre
    /// ([`Frame::with_camera`] takes a real one).
    ///
    /// # Errors
    /// The stages' errors (an image under 16 pixels a side is refused).
    pub fn new(image: RgbImage, unary: &UnaryModel, params: &FrameParams) -> Result<Frame> {
        let camera = Camera::with_hfov(image.width(), image.height(), params.hfov)?;
        Frame::with_camera(image, camera, unary, params)
    }

    /// [`Frame::new`] with a given camera (KITTI's calibration, a photo's
    /// focal length).
    ///
    /// # Errors
    /// As [`Frame::new`]; [`crate::Error::InvalidParameter`] for a camera
    /// of another size than the image.
    pub fn with_camera(
        image: RgbImage,
        camera: Camera,
        unary: &UnaryModel,
        params: &FrameParams,
    ) -> Result<Frame> {
        if (camera.width(), camera.height()) != image.dimensions() {
            return Err(invalid(
                "camera",
                format!(
                    "{}×{} for a {}×{} image",
                    camera.width(),
                    camera.height(),
                    image.width(),
                    image.height()
                ),
            ));
        }
        if image.width() < 16 || image.height() < 16 {
            return Err(invalid(
                "image",
                format!("{}x{} (at least 16x16)", image.width(), image.height()),
            ));
        }
        let t = Instant::now();
        let (segmentation, graph) = superpixels(&image, params)?;
        let superpixels = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let unaries = unary.unaries(&image, &segmentation, &graph)?;
        let unaries_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let features = hog(&image, &HogParams { cell_size: params.cell_size })?;
        let map = MatchMap::with_norm(&features, params.match_norm, params.match_levels);
        let hog_s = t.elapsed().as_secs_f64();
        let pairs = pairwise(&graph, params.gamma);
        let norm_pixels = (image.width() as usize) * (image.height() as usize);
        Ok(Frame {
            image,
            camera,
            segmentation,
            graph,
            unaries,
            pairs,
            map,
            colour: None,
            timings: FrameTimings { superpixels, unaries: unaries_s, hog: hog_s },
            norm_pixels,
            parts: Default::default(),
            view: None,
        })
    }

    /// The view prior's score at an azimuth (0 without one).
    pub fn view_score(&self, azimuth: f64) -> f64 {
        self.view.as_ref().map_or(0.0, |v| v.score(azimuth))
    }

    /// The view prior's bound over an azimuth range (0 without one).
    pub fn view_bound(&self, azimuth: geometry::Interval) -> f64 {
        self.view.as_ref().map_or(0.0, |v| v.bound(azimuth))
    }

    /// The frame with its energies normalised by `pixels` (the whole
    /// photo's `|I|` for a crop of it) instead of its own pixel count.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for fewer pixels than the frame
    /// has.
    pub fn normalised_as(mut self, pixels: usize) -> Result<Frame> {
        let own = (self.image.width() as usize) * (self.image.height() as usize);
        if pixels < own {
            return Err(invalid(
                "normaliser",
                format!("{pixels} pixels for a frame of {own} (at least its own)"),
            ));
        }
        self.norm_pixels = pixels;
        Ok(self)
    }

    /// Fits the image's colour model for a car box: the car's mixture on
    /// the pixels inside the box (all of them, or those of `car` when a
    /// segmentation is given, as in GrabCut's later iterations), the
    /// background's on the others. Replaces any earlier fit.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a box that is not finite or
    /// is inverted, or that leaves no pixel inside or outside it; a mask
    /// of another size; the mixtures' errors.
    pub fn fit_colour(
        &mut self,
        bbox: [f64; 4],
        car: Option<&PixelMask>,
        params: &ColourParams,
    ) -> Result<()> {
        let (w, h) = self.image.dimensions();
        if bbox.iter().any(|v| !v.is_finite()) || bbox[2] < bbox[0] || bbox[3] < bbox[1] {
            return Err(invalid("car box", format!("{bbox:?} (finite, x0 ≤ x1, y0 ≤ y1)")));
        }
        let b = [
            bbox[0].max(0.0),
            bbox[1].max(0.0),
            bbox[2].min(f64::from(w) - 1.0),
            bbox[3].min(f64::from(h) - 1.0),
        ];
        if let Some(m) = car {
            if (m.width(), m.height()) != (w, h) {
                return Err(invalid(
                    "mask",
                    format!("{}×{} for a {w}×{h} image", m.width(), m.height()),
                ));
            }
        }
        let inside: Vec<bool> =
            (0..h).flat_map(|y| (0..w).map(move |x| in_box(&b, x, y))).collect();
        let fg: Vec<bool> = match car {
            Some(m) => inside.iter().zip(m.iter()).map(|(&i, &c)| i && c).collect(),
            None => inside.clone(),
        };
        let model = ColourModel::fit(&self.image, &fg, None, params)
            .map_err(|e| invalid("car box", format!("{bbox:?}: {e}")))?;
        let n = self.len();
        let labels = self.segmentation.labels();
        let mut in_count = vec![0u32; n];
        for (&l, &i) in labels.iter().zip(&inside) {
            in_count[l as usize] += u32::from(i);
        }
        let allowed: Vec<bool> =
            in_count.iter().zip(&self.graph.area).map(|(&i, &a)| 2 * i >= a).collect();
        // The costs of pixels in superpixels that may be car (the others
        // are background in every labelling the cut considers, so their
        // colour costs are a constant; they are left at 0).
        let needed: Vec<bool> = labels.iter().map(|&l| allowed[l as usize]).collect();
        let pixel = model.costs_within(&self.image, Some(&needed))?;
        let mut costs = vec![[0.0f64; 2]; n];
        for (&l, c) in labels.iter().zip(&pixel) {
            let s = &mut costs[l as usize];
            s[0] += f64::from(c[0]);
            s[1] += f64::from(c[1]);
        }
        self.colour = Some(FrameColour { bbox: b, model, pixel, costs, allowed });
        Ok(())
    }

    /// The colour costs `[bg, car]` of superpixel `i` (0 without a fitted
    /// colour model).
    pub fn colour_cost(&self, i: usize) -> [f64; 2] {
        self.colour.as_ref().map_or([0.0; 2], |c| c.costs[i])
    }

    /// Whether superpixel `i` may be car (always, without a car box).
    pub fn may_be_car(&self, i: usize) -> bool {
        self.colour.as_ref().is_none_or(|c| c.allowed[i])
    }

    /// Number of superpixels.
    pub fn len(&self) -> usize {
        self.graph.len()
    }

    /// Whether there are no superpixels (never, for a valid frame).
    pub fn is_empty(&self) -> bool {
        self.graph.is_empty()
    }

    /// `|I|`, the energies' normaliser: the image's pixels, unless the
    /// frame is a crop normalised as its photo ([`Frame::normalised_as`]).
    pub fn pixels(&self) -> usize {
        self.norm_pixels
    }

    /// A superpixel labelling painted back to pixels.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if `labels` does not have one
    /// entry per superpixel.
    pub fn paint(&self, labels: &SuperpixelLabels) -> Result<PixelMask> {
        if labels.len() != self.len() {
            return Err(invalid(
                "labelling",
                format!("{} labels for {} superpixels", labels.len(), self.len()),
            ));
        }
        let pixels = self.segmentation.labels().iter().map(|&l| labels[l as usize]).collect();
        PixelMask::new(self.image.width(), self.image.height(), pixels)
    }

    /// A row-major pixel mask of this frame's image size.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for another length.
    pub fn pixel_mask(&self, pixels: Vec<bool>) -> Result<PixelMask> {
        PixelMask::new(self.image.width(), self.image.height(), pixels)
    }

    /// The majority label of every superpixel under a pixel mask (ties to
    /// car).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if the mask is not of the image's
    /// size.
    pub fn majority(&self, mask: &PixelMask) -> Result<SuperpixelLabels> {
        let (w, h) = self.image.dimensions();
        if (mask.width(), mask.height()) != (w, h) {
            return Err(invalid(
                "mask",
                format!("{}×{} for a {w}×{h} image", mask.width(), mask.height()),
            ));
        }
        let car = self.segmentation.counts_in_mask(mask)?;
        Ok(car.iter().zip(&self.graph.area).map(|(&c, &a)| 2 * c >= a).collect::<Vec<_>>().into())
    }
}

/// Quick shift superpixels of an image and their graph.
///
/// # Errors
/// [`crate::Error::Superpixel`].
pub fn superpixels(image: &RgbImage, params: &FrameParams) -> Result<(Segmentation, RegionGraph)> {
    let q = QuickshiftParams {
        ratio: params.quickshift_ratio,
        kernel_size: params.quickshift_kernel,
        max_dist: params.quickshift_max_dist,
        ..QuickshiftParams::default()
    };
    let segmentation = superpixel::segment(image, &Algorithm::Quickshift(q))?;
    let graph = RegionGraph::build(&segmentation, image)?;
    Ok((segmentation, graph))
}

/// `ψ_ij = L_ij / (1 + γ‖I_i − I_j‖)` on the mean LUV colours.
pub fn pairwise(graph: &RegionGraph, gamma: f64) -> Vec<(u32, u32, f64)> {
    graph
        .edges
        .iter()
        .map(|e| {
            let (a, b) = (graph.mean_luv[e.a as usize], graph.mean_luv[e.b as usize]);
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            (e.a, e.b, e.length as f64 / (1.0 + gamma * d))
        })
        .collect()
}

/// Trains the unary model on images with their car masks (and, when
/// given, masks of void pixels left out of training): Quick shift
/// superpixels of every image (in parallel; `tick` is called once per
/// image, for progress bars), then `appearance::UnaryModel::train`.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] if the lists differ in length; the
/// superpixels' and the training's errors.
pub fn train_unaries(
    images: &[&RgbImage],
    masks: &[&[bool]],
    voids: Option<&[&[bool]]>,
    frame: &FrameParams,
    params: &appearance::UnaryParams,
    tick: impl Fn() + Sync,
) -> Result<(UnaryModel, appearance::TrainInfo)> {
    if images.len() != masks.len() || voids.is_some_and(|v| v.len() != images.len()) {
        return Err(invalid(
            "training data",
            format!(
                "{} images, {} masks and {} void masks",
                images.len(),
                masks.len(),
                voids.map_or(0, <[_]>::len)
            ),
        ));
    }
    let job = |img: &&RgbImage| {
        let r = superpixels(img, frame);
        tick();
        r
    };
    #[cfg(feature = "parallel")]
    let sp: Result<Vec<_>> = {
        use rayon::prelude::*;
        images.par_iter().map(job).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let sp: Result<Vec<_>> = images.iter().map(job).collect();
    let sp = sp?;
    let data: Vec<appearance::TrainingImage<'_>> = images
        .iter()
        .zip(masks)
        .zip(&sp)
        .enumerate()
        .map(|(k, ((img, mask), (seg, graph)))| appearance::TrainingImage {
            image: img,
            segmentation: seg,
            graph,
            mask,
            void: voids.map(|v| v[k]),
        })
        .collect();
    Ok(UnaryModel::train(&data, params)?)
}
