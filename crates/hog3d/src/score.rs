//! Projection of the wireframe's primitives, the detection score
//! `f_det(T) = Σ_m ν_m(T)·H(u_m(T), v_m(T), w_m(T))` (specs/01 §6) and its
//! sound upper bound over a pose cell (specs/01 §8).

use geometry::{
    AzimuthTrig, Camera, CellShift, Dim, EdgeWant, Interval, IntervalProjector, PolarXY, Pose,
    PoseCell,
};
use glam::DVec2;

use crate::error::{Error, Result};
use crate::matching::{MatchMap, BINS};
use crate::wireframe::{EdgePrimitive, Wireframe};

/// One primitive seen at a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectedPrimitive {
    /// Its image point (continuous pixel coordinates).
    pub pixel: DVec2,
    /// HOG cell `(u, v)` of the point (the DPM grid drops the border cells:
    /// `u = ⌊x/8⌋ − 1`).
    pub cell: (i64, i64),
    /// Orientation bin of the image gradient across the edge (edge + 90°,
    /// nearest multiple of 20°, mod 180°).
    pub bin: usize,
    /// Whether one of its two surfaces faces the camera.
    pub visible: bool,
}

/// The wireframe seen by a camera whose image gave the HOG map.
#[derive(Clone, Debug)]
pub struct ShapeModel {
    wireframe: Wireframe,
    camera: Camera,
    cell_size: f64,
    /// `1 / cell_size` when that is exact (a power of two: then `x ·
    /// inv_cell` and `x / cell_size` are the same number), else 0.
    inv_cell: f64,
    /// The primitives' points, ready for batch interval projection.
    projector: IntervalProjector,
    /// Each edge direction with the polar form of its horizontal part.
    dirs: Vec<(glam::DVec3, PolarXY)>,
    /// What the visibility test needs of the primitives' first and second
    /// normals (with their points), for the batch test.
    normals: [geometry::FacingNormals; 2],
    /// How far (pixels) towards the model's projected centre a primitive's
    /// pixel is moved before its segment label is read.
    inset: f64,
    /// This model's identity in a [`BoundCache`] (models built apart get
    /// different ones; a clone, or the model with another inset, keeps
    /// it: the cached parts do not depend on the inset).
    id: u64,
    /// The straight runs of primitives: consecutive primitives on one
    /// line, sharing one edge direction (see [`EdgeRuns`]).
    runs: EdgeRuns,
}

/// Consecutive primitives along one straight line with one edge direction
/// (the samples of one mesh edge, or of collinear neighbouring edges): at
/// every pose in front of the camera their image tangents point the same
/// way, so the orientation bins that one of them can reach in a cell hold
/// the bin of every other — up to the run's `offset`, the largest distance
/// of a member from the line through either end, which the bound covers by
/// widening the ends' tangent boxes.
#[derive(Clone, Debug, PartialEq)]
struct EdgeRuns {
    /// The run of every primitive (an index into `offset`).
    run_of: Vec<u32>,
    /// Per run, a bound of its members' distance from the line through
    /// its first or its last point along its direction (metres; 0 for a
    /// run of one).
    offset: Vec<f64>,
}

impl EdgeRuns {
    /// Members may lie this far (metres) off the line through an end.
    const MAX_OFFSET: f64 = 1e-9;

    /// At most this many primitives in a run (keeps the build linear).
    const MAX_LEN: usize = 256;

    fn new(prims: &[EdgePrimitive]) -> EdgeRuns {
        // Distance of `p` from the line through `a` along `e`, rounded up
        // (the cross product's rounding is below a few ulps of |p − a|·|e|).
        let off = |p: glam::DVec3, a: glam::DVec3, e: glam::DVec3| {
            let d = p - a;
            d.cross(e).length() / e.length() + 8.0 * f64::EPSILON * d.length()
        };
        let (mut run_of, mut offset) = (Vec::with_capacity(prims.len()), Vec::new());
        let mut start = 0;
        while start < prims.len() {
            let s = &prims[start];
            let mut end = start + 1;
            while end < prims.len()
                && end - start < Self::MAX_LEN
                && prims[end].e == s.e
                && off(prims[end].p, s.p, s.e) <= Self::MAX_OFFSET
            {
                end += 1;
            }
            let last = &prims[end - 1];
            let worst = if end - start == 1 {
                0.0
            } else {
                prims[start..end]
                    .iter()
                    .map(|m| off(m.p, s.p, s.e).max(off(m.p, last.p, s.e)))
                    .fold(0.0, f64::max)
            };
            run_of.extend(std::iter::repeat_n(offset.len() as u32, end - start));
            offset.push(worst);
            start = end;
        }
        EdgeRuns { run_of, offset }
    }

    fn len(&self) -> usize {
        self.offset.len()
    }
}

/// The next [`ShapeModel`]'s identity.
static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// The 9 bin directions `(cos 20k°, sin 20k°)`.
const DIRS: [(f64, f64); BINS] = [
    (1.0, 0.0),
    (0.939_692_620_785_908_4, 0.342_020_143_325_668_7),
    (0.766_044_443_118_978, 0.642_787_609_686_539_3),
    (0.5, 0.866_025_403_784_438_6),
    (0.173_648_177_666_930_4, 0.984_807_753_012_208),
    (-0.173_648_177_666_930_4, 0.984_807_753_012_208),
    (-0.5, 0.866_025_403_784_438_6),
    (-0.766_044_443_118_978, 0.642_787_609_686_539_3),
    (-0.939_692_620_785_908_4, 0.342_020_143_325_668_7),
];

/// Bin of the gradient across an edge with image tangent `t` (y down):
/// the gradient is `t` turned by 90°, and its bin the nearest of the nine
/// directions modulo 180° — the largest `|g·d_k|`, i.e. `round(θ/20°) mod 9`
/// without an `atan2`.
fn bin_of_tangent(t: DVec2) -> usize {
    let g = DVec2::new(-t.y, t.x);
    let (mut best, mut bin) = (-1.0, 0);
    for (k, &(c, s)) in DIRS.iter().enumerate() {
        let a = (g.x * c + g.y * s).abs();
        if a > best {
            best = a;
            bin = k;
        }
    }
    bin
}

/// Everything of a pose the projection of a primitive needs, once: the
/// rotation, the camera centre, the principal point and the translation.
struct PoseConstants {
    r: glam::DMat3,
    c: glam::DVec3,
    f: DVec2,
    origin: DVec2,
}

impl PoseConstants {
    fn new(camera: &Camera, pose: &Pose) -> PoseConstants {
        let f = camera.focal();
        let shift = DVec2::new(f.x * pose.u.tan(), f.y * pose.v.tan());
        PoseConstants {
            r: Camera::rotation(pose),
            c: Camera::centre(pose),
            f,
            origin: camera.principal_point() + shift,
        }
    }

    /// Whether one of the primitive's surfaces faces the camera.
    #[inline(always)]
    fn visible(&self, q: &EdgePrimitive) -> bool {
        let to_cam = self.c - q.p;
        q.n1.dot(to_cam) > 0.0 || q.n2.dot(to_cam) > 0.0
    }

    /// The pixel and the image tangent of a primitive (`None` behind the
    /// camera or for an edge along the viewing ray): the transform of
    /// `Camera::project` by the rotation matrix.
    #[inline(always)]
    fn project(&self, q: &EdgePrimitive) -> Option<(DVec2, DVec2)> {
        let x = self.r * (q.p - self.c);
        if x.z <= 0.0 {
            return None;
        }
        let ce = self.r * q.e;
        let t = DVec2::new(ce.x * x.z - x.x * ce.z, ce.y * x.z - x.y * ce.z);
        if t == DVec2::ZERO {
            return None;
        }
        Some((self.origin + self.f * DVec2::new(x.x / x.z, x.y / x.z), t))
    }
}

impl ShapeModel {
    /// A model for images of the camera's size, HOG cells of `cell_size`
    /// pixels (8 for the DPM).
    pub fn new(wireframe: Wireframe, camera: Camera, cell_size: usize) -> ShapeModel {
        let prims = &wireframe.primitives;
        let points: Vec<glam::DVec3> = prims.iter().map(|q| q.p).collect();
        let projector = IntervalProjector::new(camera, &points);
        let runs = EdgeRuns::new(prims);
        let dirs = prims.iter().map(|q| (q.e, PolarXY::new(q.e.x, q.e.y))).collect();
        let normals = [
            geometry::FacingNormals::new(prims.iter().map(|q| (q.n1, q.p))),
            geometry::FacingNormals::new(prims.iter().map(|q| (q.n2, q.p))),
        ];
        ShapeModel {
            wireframe,
            camera,
            cell_size: cell_size.max(1) as f64,
            inv_cell: if cell_size.max(1).is_power_of_two() {
                1.0 / cell_size.max(1) as f64
            } else {
                0.0
            },
            projector,
            dirs,
            normals,
            inset: 0.0,
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            runs,
        }
    }

    /// The same model reading a primitive's segment label `px` pixels
    /// towards the projected centre of the model (the image of its
    /// origin) instead of at its own pixel; its `H` is still read at its
    /// own HOG cell. With `px = 0` (the default) this is the paper's
    /// `f_seg`. A positive inset keeps the silhouette's primitives, which
    /// lie on the segment's boundary at the true pose, from falling on the
    /// background side half the time (a bias towards smaller, farther
    /// poses whose silhouette sits inside the segment).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `px` is negative or not finite.
    pub fn with_inset(mut self, px: f64) -> Result<ShapeModel> {
        if !(px.is_finite() && px >= 0.0) {
            return Err(Error::InvalidParameter {
                what: "inset",
                message: format!("{px} pixels (need a finite number ≥ 0)"),
            });
        }
        self.inset = px;
        Ok(self)
    }

    /// The inset of [`ShapeModel::with_inset`] (pixels).
    pub fn inset(&self) -> f64 {
        self.inset
    }

    /// The matching map masked by a segmentation so that it bounds `f_seg`
    /// with this model's inset: a cell is kept if some car pixel lies
    /// within `⌈inset⌉` pixels (per axis) of it, since a primitive whose
    /// label is read there may have its own pixel in the cell. With no
    /// inset, [`MatchMap::masked`].
    ///
    /// # Errors
    /// As [`MatchMap::masked`].
    pub fn masked_map(&self, map: &MatchMap, mask: &[bool]) -> Result<MatchMap> {
        let (w, h) = (self.camera.width() as usize, self.camera.height() as usize);
        let r = self.inset.ceil() as usize;
        let cell = self.cell_size as usize;
        if r == 0 || mask.len() != w * h {
            return map.masked(mask, w, h, cell);
        }
        map.masked(&dilate(mask, w, h, r), w, h, cell)
    }

    /// The wireframe.
    pub fn wireframe(&self) -> &Wireframe {
        &self.wireframe
    }

    fn cell_of(&self, x: f64) -> i64 {
        // floor without a libm call (plain SSE2 has no rounding
        // instruction); exact for the image-sized values met here and
        // saturating for huge ones.
        // A multiplication where it is exact (a division costs several
        // times as much in the shape bound's inner loop).
        let q = if self.inv_cell > 0.0 { x * self.inv_cell } else { x / self.cell_size };
        let t = q as i64;
        (if (t as f64) > q { t - 1 } else { t }) - 1
    }

    /// Every primitive at a pose (`None` for one not in front of the camera
    /// or whose edge points along the viewing ray).
    pub fn project(&self, pose: &Pose) -> Vec<Option<ProjectedPrimitive>> {
        self.projected(pose).collect()
    }

    /// [`ShapeModel::project`] as an iterator (no allocation).
    fn projected(&self, pose: &Pose) -> impl Iterator<Item = Option<ProjectedPrimitive>> + '_ {
        let k = PoseConstants::new(&self.camera, pose);
        self.wireframe.primitives.iter().map(move |q| {
            let (px, t) = k.project(q)?;
            Some(ProjectedPrimitive {
                pixel: px,
                cell: (self.cell_of(px.x), self.cell_of(px.y)),
                bin: bin_of_tangent(t),
                visible: k.visible(q),
            })
        })
    }

    /// `f_det(T)`.
    pub fn f_det(&self, map: &MatchMap, pose: &Pose) -> f64 {
        // Visibility first: a hidden primitive costs two dot products.
        let k = PoseConstants::new(&self.camera, pose);
        let mut total = 0.0;
        for q in self.wireframe.primitives.iter().filter(|q| k.visible(q)) {
            if let Some((px, t)) = k.project(q) {
                total +=
                    map.value(self.cell_of(px.x), self.cell_of(px.y), bin_of_tangent(t)) as f64;
            }
        }
        total
    }

    /// `f_seg(X, T)`: the detection score counting only primitives whose
    /// pixel (`⌊x⌋, ⌊y⌋`) lies in a superpixel labelled car. `labels` is the
    /// superpixel of every pixel (row-major, the camera's size) and
    /// `car[i]` the label of superpixel `i`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the label map does not match the
    /// camera or refers to a superpixel without a label.
    pub fn f_seg(&self, map: &MatchMap, pose: &Pose, labels: &[u32], car: &[bool]) -> Result<f64> {
        Ok(self
            .h2(map, pose, labels, car.len())?
            .iter()
            .zip(car)
            .filter(|(_, &c)| c)
            .map(|(h, _)| h)
            .sum())
    }

    /// `H2(i) = Σ_{m visible, pixel ∈ S_i} H(r_m)` for every superpixel `i`
    /// of `count` (paper Eq. 8–11): at a fixed pose the shape term becomes
    /// the unary `−w3·H2(i)` of label car.
    ///
    /// # Errors
    /// As [`ShapeModel::f_seg`].
    pub fn h2(
        &self,
        map: &MatchMap,
        pose: &Pose,
        labels: &[u32],
        count: usize,
    ) -> Result<Vec<f64>> {
        let (w, h) = (self.camera.width() as usize, self.camera.height() as usize);
        if labels.len() != w * h {
            return Err(Error::InvalidParameter {
                what: "label map",
                message: format!("{} pixels, the camera has {w}x{h}", labels.len()),
            });
        }
        let mut out = vec![0.0; count];
        let centre = PoseConstants::new(&self.camera, pose).origin;
        for p in self.projected(pose).flatten().filter(|p| p.visible) {
            let at = if self.inset > 0.0 {
                let to = centre - p.pixel;
                let len = to.length();
                if len > 0.0 {
                    p.pixel + to * (self.inset.min(len) / len)
                } else {
                    p.pixel
                }
            } else {
                p.pixel
            };
            let (x, y) = (at.x.floor(), at.y.floor());
            if x < 0.0 || y < 0.0 || x >= w as f64 || y >= h as f64 {
                continue;
            }
            let s = labels[y as usize * w + x as usize] as usize;
            let slot = out.get_mut(s).ok_or_else(|| Error::InvalidParameter {
                what: "label map",
                message: format!("superpixel {s} has no label (count {count})"),
            })?;
            *slot += map.value(p.cell.0, p.cell.1, p.bin) as f64;
        }
        Ok(out)
    }

    /// An upper bound of `f_det` over every pose of the cell: per
    /// primitive, 0 if neither surface can face the camera in the cell,
    /// else the maximum of `H` over the cells its interval rectangle
    /// touches and the bins its interval tangent can fall in. With a map
    /// masked by a segmentation ([`MatchMap::masked`]) it bounds `f_seg`.
    pub fn bound_det(&self, map: &MatchMap, cell: &PoseCell) -> f64 {
        let everything = map.max_in(0, 0, map.width() as i64, map.height() as i64, 0x1ff) as f64;
        self.sum_parts(
            map,
            CellShift::new(&self.camera, cell).as_ref(),
            &self.facing_parts(cell),
            everything,
        )
    }

    /// [`ShapeModel::bound_det`] with the part of the work that does not
    /// depend on the cell's `u`, `v` (visibility, normalised rectangles,
    /// orientation bins) kept in `cache`, keyed by the cell's azimuth,
    /// elevation, tilt and depth — a search splits `u` and `v` under each
    /// of those boxes, so most cells find it there. The same value as
    /// `bound_det`, to the bit.
    pub fn bound_det_cached(&self, map: &MatchMap, cell: &PoseCell, cache: &BoundCache) -> f64 {
        let everything = map.max_in(0, 0, map.width() as i64, map.height() as i64, 0x1ff) as f64;
        let parts = cache.get_or_insert(self.id, cell, || self.facing_parts(cell));
        self.sum_parts(map, CellShift::new(&self.camera, cell).as_ref(), &parts, everything)
    }

    /// `Σ` over the facing primitives' parts, in order: `everything` for
    /// one that may be behind the camera (or for all, without a finite
    /// shift), else the best `H` over its rectangle's cells and bins.
    fn sum_parts(
        &self,
        map: &MatchMap,
        shift: Option<&CellShift>,
        parts: &Parts,
        everything: f64,
    ) -> f64 {
        let Some(shift) = shift else {
            return parts.bins.iter().fold(0.0, |t, _| t + everything);
        };
        // First every rectangle's cells (independent of one another, so
        // the translations overlap in the pipeline), then the maxima.
        let cells: Vec<[i64; 4]> = parts
            .rects
            .iter()
            .map(|&(xn, yn)| {
                let r = shift.rect(xn, yn);
                let (u0, u1) = (self.cell_of(r.x.lo()), self.cell_of(r.x.hi()));
                let (v0, v1) = (self.cell_of(r.y.lo()), self.cell_of(r.y.hi()));
                [u0, v0, u1 + 1, v1 + 1]
            })
            .collect();
        let mut total = 0.0;
        // Neighbouring primitives of one edge often ask for the same cells
        // and bins (always on large cells): the last answer is reused.
        let mut last: Option<([i64; 4], u16, f32)> = None;
        for (q, &bins) in cells.iter().zip(&parts.bins) {
            if bins == Parts::BEHIND {
                total += everything;
                continue;
            }
            let m = match last {
                Some((lq, lb, m)) if lq == *q && lb == bins => m,
                _ => {
                    let m = map.max_in(q[0], q[1], q[2], q[3], bins);
                    last = Some((*q, bins, m));
                    m
                }
            };
            total += m as f64;
        }
        total
    }

    /// The facing primitives of the cell, in order, each with its
    /// normalised rectangle and reachable bins ([`Parts::BEHIND`]: may be
    /// behind the camera). The bins of a straight run's facing members are
    /// those of the intersection of its first and its last facing member's
    /// tangent boxes (widened by the run's offset): at each pose the
    /// members' tangents are one vector, in both boxes, so every member's
    /// bin at every pose of the cell is among them.
    fn facing_parts(&self, cell: &PoseCell) -> Parts {
        let trig = AzimuthTrig::new(cell.get(Dim::Azimuth));
        // Visibility first (cheap), then the projection of the primitives
        // that may be seen, each added as it comes.
        let (mut first, mut second) = (Vec::new(), Vec::new());
        trig.can_face_each(&self.normals[0], cell, &mut first);
        trig.can_face_each(&self.normals[1], cell, &mut second);
        let facing = |i: usize| first[i] || second[i];
        let n = first.len();
        // The first and last facing member of every run.
        const NONE: u32 = u32::MAX;
        let mut ends = vec![(NONE, NONE); self.runs.len()];
        for i in (0..n).filter(|&i| facing(i)) {
            let e = &mut ends[self.runs.run_of[i] as usize];
            if e.0 == NONE {
                e.0 = i as u32;
            }
            e.1 = i as u32;
        }
        // A tangent box widened by `w` on both axes (outward rounded).
        let widen = |t: [Interval; 2], w: f64| {
            if w > 0.0 {
                let pad = Interval::hull_of(-w, w);
                [t[0].add(pad), t[1].add(pad)]
            } else {
                t
            }
        };
        // How far a member's tangent may stray from an end's: the tangent
        // depends on the point only through its offset from the line, with
        // a gain of at most 2ρ² per axis before the tilt (|Xe|, |Yeρ|/ρ,
        // |Zeρ|/ρ ≤ |e| and the point's terms move by ≤ ρ·|δ|) and 2√2·ρ²
        // after it; two members' offsets differ by ≤ 2·offset, so 5.7·ρ²·
        // offset per axis, and the boxes are widened by 8·ρ²·offset.
        let rho2 = {
            let m = |i: Interval| i.lo().abs().max(i.hi().abs());
            let (b, d) = (m(cell.get(Dim::Elevation)), m(cell.get(Dim::Depth)));
            b * b + d * d
        };
        // Each run's tangent boxes, intersected: at every pose its
        // members' tangents are one vector (the point's part cancels along
        // the line), inside every member's box.
        let mut run_box: Vec<Option<[Interval; 2]>> = vec![None; self.runs.len()];
        let mut behind = false;
        let mut parts = Parts { rects: Vec::with_capacity(n), bins: Vec::with_capacity(n) };
        let mut runs_of_parts = Vec::with_capacity(n);
        let want = |i: usize| {
            if !facing(i) {
                EdgeWant::Skip
            } else {
                let (a, b) = ends[self.runs.run_of[i] as usize];
                if a == i as u32 || b == i as u32 {
                    EdgeWant::RectAndTangent
                } else {
                    EdgeWant::Rect
                }
            }
        };
        self.projector.visit_edges_as_wanted(cell, &self.dirs, want, |i, edge| {
            let r = self.runs.run_of[i] as usize;
            match edge {
                Some((xn_yn, t)) => {
                    if let Some(t) = t {
                        let t = widen(t, 8.0 * rho2 * self.runs.offset[r]);
                        run_box[r] = Some(match run_box[r] {
                            // Both hold the true tangent; rounding alone
                            // could part them, and then either will do.
                            Some(b) => match (b[0].intersect(t[0]), b[1].intersect(t[1])) {
                                (Some(x), Some(y)) => [x, y],
                                _ => t,
                            },
                            None => t,
                        });
                    }
                    parts.rects.push(xn_yn);
                    parts.bins.push(0);
                }
                None => {
                    behind = true;
                    parts.rects.push((Interval::point(0.0), Interval::point(0.0)));
                    parts.bins.push(Parts::BEHIND);
                }
            }
            runs_of_parts.push(r as u32);
        });
        if behind {
            // A run with a member that may be behind the camera has no
            // common tangent: every member on its own.
            return self.facing_parts_each(cell, facing);
        }
        let run_bins: Vec<u16> = run_box.iter().map(|b| b.map_or(0, bins_of)).collect();
        for (b, &r) in parts.bins.iter_mut().zip(&runs_of_parts) {
            *b = run_bins[r as usize];
        }
        // Kept in the cache: give back the room of the hidden primitives.
        parts.rects.shrink_to_fit();
        parts.bins.shrink_to_fit();
        parts
    }

    /// [`ShapeModel::facing_parts`] with every facing primitive's bins from
    /// its own tangent box.
    fn facing_parts_each(&self, cell: &PoseCell, facing: impl Fn(usize) -> bool) -> Parts {
        let mut parts = Parts { rects: Vec::new(), bins: Vec::new() };
        self.projector.visit_edges_normalised(cell, &self.dirs, facing, |_, edge| {
            let (rect, bins) = match edge {
                Some((xn_yn, t)) => (xn_yn, bins_of(t)),
                None => ((Interval::point(0.0), Interval::point(0.0)), Parts::BEHIND),
            };
            parts.rects.push(rect);
            parts.bins.push(bins);
        });
        parts.rects.shrink_to_fit();
        parts.bins.shrink_to_fit();
        parts
    }
}

/// The facing primitives' shares of the bound that do not depend on the
/// cell's translation, in order: normalised rectangles and reachable bins
/// ([`Parts::BEHIND`] for a primitive that may be behind the camera, whose
/// rectangle is a placeholder).
#[derive(Debug)]
struct Parts {
    rects: Vec<(Interval, Interval)>,
    bins: Vec<u16>,
}

impl Parts {
    /// The bins of a primitive that may be behind the camera (a real set
    /// of bins has at most the nine low bits).
    const BEHIND: u16 = u16::MAX;
}

/// The `u`, `v`-independent parts of [`ShapeModel::bound_det`] (see
/// [`ShapeModel::bound_det_cached`]), by model and box: safe to share
/// between threads, between the searches of one image (the parts do not
/// depend on the matching map or the segmentation) and between models
/// (each model's parts are kept under its own identity). Holds at most
/// `capacity` boxes; beyond that, parts are computed and not kept.
#[derive(Debug)]
pub struct BoundCache {
    parts: geometry::OrientationCache<Parts>,
}

impl Default for BoundCache {
    /// Room for 2 048 boxes (about 40 kB each for a 1 500-primitive model).
    fn default() -> Self {
        BoundCache::new(2048)
    }
}

impl BoundCache {
    /// An empty cache for at most `capacity` boxes.
    pub fn new(capacity: usize) -> BoundCache {
        BoundCache { parts: geometry::OrientationCache::new(capacity) }
    }

    /// Boxes held.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Whether no box is held.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    fn get_or_insert(
        &self,
        model: u64,
        cell: &PoseCell,
        make: impl FnOnce() -> Parts,
    ) -> std::sync::Arc<Parts> {
        self.parts.get_or_insert(model, cell, make)
    }
}

/// `mask` dilated by a `(2r + 1)²` square: a pixel is set if some set pixel
/// lies within `r` of it along both axes (two passes of running counts).
fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let run = |get: &dyn Fn(usize) -> bool, n: usize, put: &mut dyn FnMut(usize, bool)| {
        // Sliding count of set entries in [i − r, i + r].
        let mut count = (0..r.min(n)).filter(|&j| get(j)).count();
        for i in 0..n {
            if i + r < n && get(i + r) {
                count += 1;
            }
            if i > r && get(i - r - 1) {
                count -= 1;
            }
            put(i, count > 0);
        }
    };
    let mut rows = vec![false; w * h];
    for y in 0..h {
        let line = &mask[y * w..(y + 1) * w];
        run(&|x| line[x], w, &mut |x, v| rows[y * w + x] = v);
    }
    let mut out = vec![false; w * h];
    for x in 0..w {
        run(&|y| rows[y * w + x], h, &mut |y, v| out[y * w + x] = v);
    }
    out
}

/// The "diamond angle" of a non-zero vector: in `[0, 4)`, increasing with
/// its true angle (0 at +x, 1 at +y, 2 at −x, 3 at −y; y down as in the
/// image), without trigonometry. A rotation by 90° adds exactly 1.
fn diamond(x: f64, y: f64) -> f64 {
    if y >= 0.0 {
        if x >= 0.0 {
            y / (x + y)
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// Diamond angles of the bin sectors' edges: bin `o` holds the gradients
/// within ±10° of `20°·o` (mod 180°).
fn sector_edges() -> &'static [(f64, f64); BINS] {
    static EDGES: std::sync::OnceLock<[(f64, f64); BINS]> = std::sync::OnceLock::new();
    EDGES.get_or_init(|| {
        std::array::from_fn(|o| {
            let at = |deg: f64| {
                let (s, c) = deg.to_radians().sin_cos();
                diamond(c, s)
            };
            let lo = at((20.0 * o as f64 - 10.0).rem_euclid(360.0));
            let hi = at(20.0 * o as f64 + 10.0);
            (lo, if hi < lo { hi + 4.0 } else { hi })
        })
    })
}

/// The bins a gradient can fall in when the edge tangent lies (up to a
/// positive factor) in the box `t`: all nine if the box holds the origin,
/// else those whose ±10° sector meets the arc of the box's directions turned
/// by 90°. Diamond angles replace `atan2` (they order directions the same
/// way); a small margin keeps the answer sound under rounding.
fn bins_of(t: [Interval; 2]) -> u16 {
    let [tx, ty] = t;
    if tx.contains(0.0) && ty.contains(0.0) {
        return 0x1ff;
    }
    // Gradient = tangent turned by 90°: (x, y) → (−y, x).
    let g = |x: f64, y: f64| diamond(-y, x);
    let base = g(tx.mid(), ty.mid());
    let rel = |x: f64, y: f64| {
        // Relative diamond angle in (−2, 2]: the box spans less than 180°.
        let mut a = g(x, y) - base;
        if a <= -2.0 {
            a += 4.0;
        } else if a > 2.0 {
            a -= 4.0;
        }
        a
    };
    let corners = [(tx.lo(), ty.lo()), (tx.lo(), ty.hi()), (tx.hi(), ty.lo()), (tx.hi(), ty.hi())];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in corners {
        let a = rel(x, y);
        lo = lo.min(a);
        hi = hi.max(a);
    }
    const MARGIN: f64 = 1e-9;
    arc_bins(base + lo - MARGIN, base + hi + MARGIN)
}

/// The bins whose sector meets the arc `[glo, ghi]` of diamond angles
/// (shorter than 2 units, i.e. 180°).
fn arc_bins(glo: f64, ghi: f64) -> u16 {
    // The sectors repeat every 180° (2 units). Move the arc's start into
    // [0, 2) (floor without a libm call); the arc is shorter than 2 units
    // and every sector starts in [0, 2) and is shorter than 2, so a sector
    // meets the arc at most as itself or shifted by ±2.
    let q = glo * 0.5;
    let t = q as i64 as f64;
    let g0 = glo - 2.0 * (if t > q { t - 1.0 } else { t });
    let g1 = g0 + (ghi - glo);
    let mut mask = 0u16;
    for (o, &(a, b)) in sectors_mod_half_turn().iter().enumerate() {
        let hit = (a <= g1 && b >= g0) | (a + 2.0 <= g1) | (a - 2.0 <= g1 && b - 2.0 >= g0);
        mask |= (hit as u16) << o;
    }
    mask
}

/// [`sector_edges`] with every start moved into `[0, 2)` (half a turn).
fn sectors_mod_half_turn() -> &'static [(f64, f64); BINS] {
    static EDGES: std::sync::OnceLock<[(f64, f64); BINS]> = std::sync::OnceLock::new();
    EDGES.get_or_init(|| {
        sector_edges().map(|(lo, hi)| {
            let k = (lo / 2.0).floor();
            (lo - 2.0 * k, hi - 2.0 * k)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marsaglia's xorshift64: numbers in `[0, 1)`.
    fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The reachable bins contain the bin of every tangent in the box.
    #[test]
    fn bins_of_a_box_contain_every_tangents_bin() {
        let mut u = xorshift(3);
        let mut r = move || u() * 2.0 - 1.0;
        for _ in 0..20_000 {
            let (x0, y0) = (r() * 3.0, r() * 3.0);
            let (w, h) = (r().abs() * r().abs(), r().abs() * r().abs());
            let t = [Interval::new(x0, x0 + w).unwrap(), Interval::new(y0, y0 + h).unwrap()];
            let mask = bins_of(t);
            for k in 0..=20 {
                for j in 0..=20 {
                    let v = DVec2::new(x0 + w * k as f64 / 20.0, y0 + h * j as f64 / 20.0);
                    if v == DVec2::ZERO {
                        continue;
                    }
                    let b = bin_of_tangent(v);
                    assert!(mask & (1 << b) != 0, "{t:?}: bin {b} of {v} not in {mask:09b}");
                }
            }
            // Not everything, for small boxes away from the origin.
            if !(t[0].contains(0.0) && t[1].contains(0.0))
                && w + h < 1e-3
                && x0.abs() + y0.abs() > 0.5
            {
                assert!(mask.count_ones() <= 2, "{t:?}: {mask:09b}");
            }
        }
    }

    /// The same for boxes of every scale and thinness around every
    /// direction (the diamond angles' seam and the bins' edges included),
    /// and boxes that nearly reach the origin: sound, and no more than
    /// the bins a narrow box's few degrees can reach.
    #[test]
    fn bins_of_thin_and_far_boxes_contain_every_tangents_bin() {
        let mut u = xorshift(17);
        for i in 0..40_000 {
            let theta = if i % 4 == 0 {
                // On a bin's edge or on the seam (multiples of 10°, 45°).
                (10.0 * (u() * 36.0).floor()).to_radians()
            } else {
                u() * std::f64::consts::TAU
            };
            let r = 10f64.powf(-3.0 + 6.0 * u());
            let (w, h) = (r * 10f64.powf(-12.0 + 11.0 * u()), r * 10f64.powf(-12.0 + 11.0 * u()));
            let (cx, cy) = (r * theta.cos(), r * theta.sin());
            // Every fifth box stretched to nearly reach the origin.
            let (x0, y0) =
                if i % 5 == 0 { (cx.min(cx * 1e-9), cy.min(cy * 1e-9)) } else { (cx, cy) };
            let (x1, y1) =
                if i % 5 == 0 { (cx.max(cx * 1e-9), cy.max(cy * 1e-9)) } else { (cx + w, cy + h) };
            let t = [Interval::new(x0, x1).unwrap(), Interval::new(y0, y1).unwrap()];
            let mask = bins_of(t);
            for k in 0..=8 {
                for j in 0..=8 {
                    let v = DVec2::new(
                        x0 + (x1 - x0) * k as f64 / 8.0,
                        y0 + (y1 - y0) * j as f64 / 8.0,
                    );
                    if v == DVec2::ZERO {
                        continue;
                    }
                    let b = bin_of_tangent(v);
                    assert!(mask & (1 << b) != 0, "{t:?}: bin {b} of {v} not in {mask:09b}");
                }
            }
            if i % 5 != 0 && w.max(h) < 1e-3 * r {
                assert!(mask.count_ones() <= 2, "{t:?}: {mask:09b}");
            }
        }
    }

    /// The shifted-sector test equals the direct one: is there a `k` with
    /// `[slo + 2k, shi + 2k]` meeting the arc?
    #[test]
    fn arc_bins_match_the_direct_rule() {
        let mut r = xorshift(11);
        for _ in 0..200_000 {
            let glo = -2.0 + 8.0 * r();
            let ghi = glo + 1.999 * r() * r();
            let mut direct = 0u16;
            for (o, &(slo, shi)) in sector_edges().iter().enumerate() {
                let k = ((glo - shi) / 2.0).ceil();
                if slo + 2.0 * k <= ghi {
                    direct |= 1 << o;
                }
            }
            assert_eq!(arc_bins(glo, ghi), direct, "[{glo}, {ghi}]");
        }
    }

    #[test]
    fn tangent_bins_match_the_angle_rule() {
        for k in 0..3600 {
            let theta_e = (k as f64 * 0.1 + 0.05).to_radians();
            let t = DVec2::new(theta_e.cos(), theta_e.sin());
            let g = (k as f64 * 0.1 + 0.05 + 90.0) / 20.0;
            let expect = (g.round() as i64).rem_euclid(9) as usize;
            assert_eq!(bin_of_tangent(t), expect, "edge at {}°", k as f64 * 0.1 + 0.05);
            assert_eq!(bin_of_tangent(-3.0 * t), expect, "sign and scale do not matter");
        }
    }

    /// Runs: consecutive samples of one straight edge, split where the
    /// direction changes, where a point leaves the line by more than
    /// `MAX_OFFSET`, and at `MAX_LEN`; offsets bound every member's
    /// distance from the line through either end.
    #[test]
    fn runs_group_the_samples_of_straight_edges() {
        use glam::DVec3;
        let q = |p: DVec3, e: DVec3| EdgePrimitive { p, e, n1: DVec3::Z, n2: DVec3::Z };
        let mut prims: Vec<EdgePrimitive> =
            (0..5).map(|k| q(DVec3::new(0.1 * k as f64, 0.0, 0.0), DVec3::X)).collect();
        // A turn: a new run.
        prims.extend((0..3).map(|k| q(DVec3::new(0.4, 0.1 * k as f64, 0.0), DVec3::Y)));
        // Same direction, 1 µm off the line: a new run; then 1e-10 m off: joins.
        prims.push(q(DVec3::new(0.4, 0.3, 1e-6), DVec3::Y));
        prims.push(q(DVec3::new(0.4, 0.4, 1e-6 + 1e-10), DVec3::Y));
        // A long straight edge: cut at MAX_LEN.
        let long = EdgeRuns::MAX_LEN + 10;
        prims.extend((0..long).map(|k| q(DVec3::new(1.0, 0.0, 0.001 * k as f64), DVec3::Z)));
        let runs = EdgeRuns::new(&prims);
        let mut expect = vec![0, 0, 0, 0, 0, 1, 1, 1, 2, 2];
        expect.extend(std::iter::repeat_n(3, EdgeRuns::MAX_LEN));
        expect.extend(std::iter::repeat_n(4, 10));
        assert_eq!(runs.run_of, expect);
        assert_eq!(runs.len(), 5);
        assert!(runs.offset[2] >= 1e-10 && runs.offset[2] <= 2e-10, "{}", runs.offset[2]);
        assert!(runs.offset.iter().all(|&o| o <= EdgeRuns::MAX_OFFSET));
        assert!(runs.offset[0] > 0.0 && runs.offset[0] < 1e-14, "{}", runs.offset[0]);
    }
}
