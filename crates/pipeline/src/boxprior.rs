//! The box prior of the paper's "-DPM" rows: a detection box narrows the
//! pose search to the depths at which the projected model can overlap the
//! box, and to image-plane angles `(u, v)` around the box centre.

use geometry::{Dim, Interval, Pose, PoseCell, PoseSpace};
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};
use crate::metrics::voc_overlap;
use crate::shape::CarModel3d;

/// Settings of [`box_prior`]. `Default` is the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxPriorParams {
    /// A depth is kept when the model's projected box, centred on the
    /// detection, overlaps it with an I/U above this at some azimuth and
    /// elevation (the paper's 0.5).
    pub min_iou: f64,
    /// Half-width of the `u` and `v` ranges around the box centre, degrees
    /// (the paper's 5°).
    pub uv_half_width_deg: f64,
    /// Azimuths sampled per turn when testing a depth.
    pub azimuth_samples: usize,
}

impl Default for BoxPriorParams {
    fn default() -> Self {
        BoxPriorParams { min_iou: 0.5, uv_half_width_deg: 5.0, azimuth_samples: 32 }
    }
}

/// The axis-aligned box `[x0, y0, x1, y1]` of the model's points projected
/// at `pose` (pixels), or `None` if no point is in front of the camera.
/// Computed from the vertices of the points' 3-D hull (the same box, to
/// the hull's simplification tolerance of a few millimetres, when the car
/// is in front of the camera).
pub fn model_box(model: &CarModel3d, pose: &Pose) -> Option<[f64; 4]> {
    let cam = model.volume.camera();
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    let at = cam.at_pose(pose);
    for &p in model.volume.hull_vertices() {
        if let Some(q) = at.project(p) {
            b = [b[0].min(q.x), b[1].min(q.y), b[2].max(q.x), b[3].max(q.y)];
        }
    }
    (b[0] <= b[2]).then_some(b)
}

/// The cell a detection box `[x0, y0, x1, y1]` (pixels) restricts the search
/// to, inside `space`'s root: `u` and `v` within
/// [`BoxPriorParams::uv_half_width_deg`] of the box centre's angles, and
/// depth the union of the depth leaves at whose centre some sampled azimuth
/// and elevation gives a projected model box overlapping the detection (once
/// centred on it) above [`BoxPriorParams::min_iou`]. When no depth leaf
/// qualifies the one of largest overlap is kept, so a poor box still leaves
/// a search.
///
/// The restriction is a heuristic (the paper's): it may exclude the true
/// pose when the box is poor.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for a box with a non-finite or
/// inverted coordinate, parameters out of range, or a box whose centre
/// lies outside the space's `(u, v)` range.
pub fn box_prior(
    model: &CarModel3d,
    space: &PoseSpace,
    bbox: [f64; 4],
    params: &BoxPriorParams,
) -> Result<PoseCell> {
    if bbox.iter().any(|v| !v.is_finite()) || bbox[2] <= bbox[0] || bbox[3] <= bbox[1] {
        return Err(invalid("box", format!("{bbox:?} (need finite x0 < x1, y0 < y1)")));
    }
    if !(params.min_iou >= 0.0 && params.min_iou < 1.0) {
        return Err(invalid("min_iou", format!("{} (need 0 ≤ t < 1)", params.min_iou)));
    }
    if !(params.uv_half_width_deg.is_finite() && params.uv_half_width_deg > 0.0) {
        return Err(invalid("uv_half_width_deg", format!("{}", params.uv_half_width_deg)));
    }
    if params.azimuth_samples == 0 {
        return Err(invalid("azimuth_samples", "0 (at least 1)"));
    }
    let cam = model.volume.camera();
    let (f, pp) = (cam.focal(), cam.principal_point());
    let root = space.root();
    let centre = [0.5 * (bbox[0] + bbox[2]), 0.5 * (bbox[1] + bbox[3])];
    let half = params.uv_half_width_deg.to_radians();
    let mut cell = root;
    for (dim, c, p0, f) in [(Dim::U, centre[0], pp.x, f.x), (Dim::V, centre[1], pp.y, f.y)] {
        let a = ((c - p0) / f).atan();
        let r = root.get(dim);
        let lo = (a - half).max(r.lo());
        let hi = (a + half).min(r.hi());
        if lo >= hi {
            return Err(invalid(
                "box",
                format!("{bbox:?}: its centre is outside the search's {} range", dim.name()),
            ));
        }
        cell = cell.with(dim, Interval::new(lo, hi)?);
    }
    // Depth: test each depth leaf's centre over sampled views.
    let depths = space.leaf_counts()[Dim::Depth as usize];
    let el_leaves = space.leaf_counts()[Dim::Elevation as usize];
    let probe = root.centre();
    let (mut kept, mut best) = (None::<(u64, u64)>, (f64::NEG_INFINITY, 0u64));
    for k in 0..depths {
        let mut idx = [0u64; 6];
        idx[Dim::Depth as usize] = k;
        let dcell = space.leaf(idx).get(Dim::Depth);
        let mut top = f64::NEG_INFINITY;
        for e in 0..el_leaves {
            idx[Dim::Elevation as usize] = e;
            let b = space.leaf(idx).get(Dim::Elevation).mid();
            for s in 0..params.azimuth_samples {
                let a = root.get(Dim::Azimuth).lo()
                    + root.get(Dim::Azimuth).width() * (s as f64 + 0.5)
                        / params.azimuth_samples as f64;
                let pose =
                    Pose { azimuth: a, elevation: b, depth: dcell.mid(), u: 0.0, v: 0.0, ..probe };
                if let Some(m) = model_box(model, &pose) {
                    // Centre the model's box on the detection.
                    let (dx, dy) =
                        (centre[0] - 0.5 * (m[0] + m[2]), centre[1] - 0.5 * (m[1] + m[3]));
                    top = top.max(voc_overlap([m[0] + dx, m[1] + dy, m[2] + dx, m[3] + dy], bbox));
                }
            }
        }
        if top > best.0 {
            best = (top, k);
        }
        if top > params.min_iou {
            kept = Some(kept.map_or((k, k), |(a, _)| (a, k)));
        }
    }
    let (k0, k1) = kept.unwrap_or((best.1, best.1));
    let mut lo_idx = [0u64; 6];
    lo_idx[Dim::Depth as usize] = k0;
    let mut hi_idx = [0u64; 6];
    hi_idx[Dim::Depth as usize] = k1;
    let d = Interval::new(
        space.leaf(lo_idx).get(Dim::Depth).lo(),
        space.leaf(hi_idx).get(Dim::Depth).hi(),
    )?;
    Ok(cell.with(Dim::Depth, d))
}
