//! The image-specific colour term inside a car box: how it is initialised
//! (GrabCut's EM on superpixels) and its settings.

use appearance::ColourParams;
use serde::{Deserialize, Serialize};

use crate::boundary::BoundaryParams;
use crate::energy::{segment_given_pose, ModelKind, Weights};
use crate::error::Result;
use crate::frame::Frame;
use crate::labels::PixelMask;

/// What a car box is to the colour term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxUse {
    /// As in GrabCut: the colour model starts from the box, and pixels
    /// outside it are background.
    Constraint,
    /// The colour model starts from the unaries' segmentation; the box
    /// only restricts the pose (for a detector's box, which may cut the
    /// car or hold another one).
    ColourOnly,
}

/// How the colour term, the box constraint and the boundary refinement
/// are used inside a car box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourStageParams {
    /// The mixtures.
    pub fit: ColourParams,
    /// Re-fits before the alternation: each after a Unary+Pairwise cut
    /// with the colour term (GrabCut's EM on superpixels).
    pub rounds: usize,
    /// Pixel-level refinement of the final segmentation (`None`: the
    /// superpixels' boundary).
    pub boundary: Option<BoundaryParams>,
    /// What a given box (`infer --box`, the true box) is.
    #[serde(default = "constraint")]
    pub given_box: BoxUse,
    /// What the detector's box is (\[DESIGN\], chosen by measurement on
    /// IG02 validation, docs/experiments.md).
    #[serde(default = "colour_only")]
    pub detector_box: BoxUse,
    /// With [`BoxUse::ColourOnly`], superpixels mostly outside the box
    /// grown by this fraction of its width and height on every side are
    /// background, and the colour model's car samples come from inside it
    /// (`None`: nothing is forbidden, the whole image). \[DESIGN\]: a
    /// detector's box may cut the car, but the car does not reach far
    /// beyond it; on a street frame the unaries call road and hedges car.
    #[serde(default)]
    pub detector_reach: Option<f64>,
    /// With a box that is a constraint, prepare only the box and a margin
    /// around it ([`crate::Estimator::car_in_box`]; `None`: the whole image).
    #[serde(default = "default_crop")]
    pub crop: Option<BoxCrop>,
}

/// The part of an image prepared for a box that is a constraint: the box
/// grown by `margin` times its longer side on every side (at least
/// `min_margin` pixels), clamped to the image. Pixels outside the box are
/// background in every labelling either way; what the crop changes is
/// where the colour model's background samples come from (the margin, not
/// the whole image) and that superpixels, unaries and HOG are computed on
/// fewer pixels. The pose is the same pose in the whole image: the crop's
/// camera is the image's with its principal point moved by the crop's
/// origin. \[DESIGN\]: the margin was chosen by measurement on IG02
/// validation (docs/experiments.md).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxCrop {
    /// The margin on each side, a fraction of the box's longer side.
    pub margin: f64,
    /// The least margin on each side, pixels.
    pub min_margin: u32,
}

impl Default for BoxCrop {
    fn default() -> Self {
        BoxCrop { margin: 0.5, min_margin: 32 }
    }
}

impl BoxCrop {
    /// The crop `[x0, y0, width, height]` (pixels) of a `width × height`
    /// image for the box `bbox` (`[x0, y0, x1, y1]`, inclusive), or `None`
    /// when the box does not meet the image or the parameters are not
    /// usable (a negative or non-finite margin).
    pub fn rect(&self, bbox: [f64; 4], width: u32, height: u32) -> Option<[u32; 4]> {
        if !(self.margin.is_finite() && self.margin >= 0.0)
            || bbox.iter().any(|v| !v.is_finite())
            || bbox[2] < bbox[0]
            || bbox[3] < bbox[1]
        {
            return None;
        }
        let side = (bbox[2] - bbox[0]).max(bbox[3] - bbox[1]) + 1.0;
        let m = (self.margin * side).max(f64::from(self.min_margin));
        let (w, h) = (f64::from(width), f64::from(height));
        let x0 = (bbox[0] - m).floor().max(0.0);
        let y0 = (bbox[1] - m).floor().max(0.0);
        let x1 = (bbox[2] + m).ceil().min(w - 1.0);
        let y1 = (bbox[3] + m).ceil().min(h - 1.0);
        (x1 >= x0 && y1 >= y0)
            .then(|| [x0 as u32, y0 as u32, (x1 - x0) as u32 + 1, (y1 - y0) as u32 + 1])
    }
}

fn default_crop() -> Option<BoxCrop> {
    Some(BoxCrop::default())
}

fn constraint() -> BoxUse {
    BoxUse::Constraint
}

fn colour_only() -> BoxUse {
    BoxUse::ColourOnly
}

impl Default for ColourStageParams {
    fn default() -> Self {
        ColourStageParams {
            fit: ColourParams::default(),
            rounds: 2,
            boundary: Some(BoundaryParams::default()),
            given_box: BoxUse::Constraint,
            detector_box: BoxUse::ColourOnly,
            detector_reach: None,
            crop: default_crop(),
        }
    }
}

/// `b` grown by `reach` times its width and height on every side and
/// clamped to a `width × height` image (`None` for a box or reach that is
/// not finite, an inverted box or a negative reach).
pub fn grown_box(b: [f64; 4], reach: f64, width: u32, height: u32) -> Option<[f64; 4]> {
    if b.iter().any(|v| !v.is_finite()) || b[2] < b[0] || b[3] < b[1] {
        return None;
    }
    if !(reach.is_finite() && reach >= 0.0) {
        return None;
    }
    let (dx, dy) = (reach * (b[2] - b[0] + 1.0), reach * (b[3] - b[1] + 1.0));
    Some([
        (b[0] - dx).max(0.0),
        (b[1] - dy).max(0.0),
        (b[2] + dx).min(f64::from(width) - 1.0),
        (b[3] + dy).min(f64::from(height) - 1.0),
    ])
}

/// Whether a box leaves pixels on both sides in a `width × height` image
/// (a colour model needs both).
pub fn box_splits_image(b: &[f64; 4], width: u32, height: u32) -> bool {
    let (w, h) = (f64::from(width) - 1.0, f64::from(height) - 1.0);
    let inside =
        b[2] >= 0.0 && b[3] >= 0.0 && b[0] <= w && b[1] <= h && b[0] <= b[2] && b[1] <= b[3];
    let covers = b[0] <= 0.0 && b[1] <= 0.0 && b[2] >= w && b[3] >= h;
    inside && !covers
}

/// Fits the frame's colour model for a car box: on the box (car inside,
/// background outside), then `rounds` times on the car superpixels of a
/// graph cut with `w` restricted to Unary+Pairwise (the colour term and
/// the box constraint included). A cut with no car pixel ends the rounds.
///
/// # Errors
/// [`Frame::fit_colour`]'s and the cuts' errors.
pub fn fit_colour_in_box(
    frame: &mut Frame,
    bbox: [f64; 4],
    w: &Weights,
    params: &ColourStageParams,
) -> Result<()> {
    frame.fit_colour(bbox, None, &params.fit)?;
    let up = w.restricted(ModelKind::UnaryPairwise);
    for _ in 0..params.rounds {
        let (x, _) = segment_given_pose(frame, None, &up, None)?;
        if !x.iter().any(|&c| c) {
            break;
        }
        let mask = frame.paint(&x)?;
        frame.fit_colour(bbox, Some(&mask), &params.fit)?;
    }
    Ok(())
}

/// Fits the frame's colour model without a box: on the car superpixels of
/// a Unary+Pairwise cut without the colour term, then `rounds` times on
/// those of a cut with it. Nothing is forbidden. A first cut with no car
/// (or no background) pixel leaves the frame without a colour model.
///
/// # Errors
/// [`Frame::fit_colour`]'s and the cuts' errors.
pub fn fit_colour_from_unaries(
    frame: &mut Frame,
    w: &Weights,
    params: &ColourStageParams,
) -> Result<()> {
    let (iw, ih) = frame.image.dimensions();
    let whole = [0.0, 0.0, f64::from(iw) - 1.0, f64::from(ih) - 1.0];
    fit_colour_from_unaries_in(frame, whole, w, params)
}

/// [`fit_colour_from_unaries`] inside a box `within` (`[x0, y0, x1, y1]`,
/// pixels, inclusive): the car samples are the cut's car pixels inside it,
/// and superpixels mostly outside it are background in the cuts that use
/// the colour model. With the whole image, `fit_colour_from_unaries`.
///
/// # Errors
/// As [`fit_colour_from_unaries`]; a box that is not finite or inverted.
pub fn fit_colour_from_unaries_in(
    frame: &mut Frame,
    within: [f64; 4],
    w: &Weights,
    params: &ColourStageParams,
) -> Result<()> {
    frame.colour = None;
    // The car pixels of a cut inside the box, when it has some (and is
    // not all car).
    let samples = |frame: &Frame, x: &crate::SuperpixelLabels| -> Result<Option<PixelMask>> {
        if x.iter().all(|&c| c) {
            return Ok(None);
        }
        let m = frame.paint(x)?;
        let wd = m.width() as usize;
        let inside = m
            .iter()
            .enumerate()
            .any(|(i, &c)| c && crate::frame::in_box(&within, (i % wd) as u32, (i / wd) as u32));
        Ok(inside.then_some(m))
    };
    let up = w.restricted(ModelKind::UnaryPairwise);
    let without = Weights { colour: 0.0, ..up };
    let (x, _) = segment_given_pose(frame, None, &without, None)?;
    let Some(mask) = samples(frame, &x)? else { return Ok(()) };
    frame.fit_colour(within, Some(&mask), &params.fit)?;
    for _ in 0..params.rounds {
        let (x, _) = segment_given_pose(frame, None, &up, None)?;
        let Some(mask) = samples(frame, &x)? else { break };
        frame.fit_colour(within, Some(&mask), &params.fit)?;
    }
    Ok(())
}
