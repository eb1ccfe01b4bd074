//! The volume terms `|X ∩ π(T)|` and `|Xᶜ ∩ πᶜ(T)|` at a pose, and their
//! upper bounds over a pose cell.

use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::{Arc, Mutex};

use geometry::{
    Camera, CellShift, Dim, Interval, IntervalProjector, OrientationCache, Pose, PoseCell,
};
use glam::{DVec2, DVec3};

use crate::alpha::{alpha_shape, AlphaParams, Hull};
use crate::error::{Error, Result};
use crate::hull3d;
use crate::mask::{IntegralImage, Mask};

/// A fixed segmentation `X` with what the bounds need precomputed.
#[derive(Clone, Debug)]
pub struct Segment {
    mask: Mask,
    integral: IntegralImage,
    fg: u64,
}

impl Segment {
    /// Wraps a foreground mask (true = car).
    pub fn new(mask: Mask) -> Segment {
        let integral = IntegralImage::new(&mask);
        let fg = integral.total();
        Segment { mask, integral, fg }
    }

    /// The mask.
    pub fn mask(&self) -> &Mask {
        &self.mask
    }

    /// Its integral image.
    pub fn integral(&self) -> &IntegralImage {
        &self.integral
    }

    /// `|X|`.
    pub fn foreground(&self) -> u64 {
        self.fg
    }

    /// `|Xᶜ|`.
    pub fn background(&self) -> u64 {
        self.pixels() - self.fg
    }

    /// `|I|`.
    pub fn pixels(&self) -> u64 {
        self.mask.width() as u64 * self.mask.height() as u64
    }
}

/// The two volume terms (exact values, or upper bounds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeTerms {
    /// `|X ∩ π|`: car pixels inside the projected volume.
    pub inside: f64,
    /// `|Xᶜ ∩ πᶜ|`: background pixels outside it.
    pub outside: f64,
}

/// Which upper bound to compute.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BoundKind {
    /// Provably ≥ the maximum of each term over the cell (see the crate
    /// documentation for the argument).
    #[default]
    Certified,
    /// The paper's recipe (specs/01 §9) with its soundness corrections;
    /// heuristic: it may fall below the true maximum.
    Paper,
}

/// The car's volume model: its 3-D points (all wireframe primitives, seen
/// or not), the camera, and the alpha-shape settings.
#[derive(Debug)]
pub struct VolumeModel {
    points: Vec<DVec3>,
    camera: Camera,
    alpha: AlphaParams,
    projector: IntervalProjector,
    /// The vertices of the model's (simplified) 3-D convex hull.
    hull: Vec<DVec3>,
    /// `max |p|` over the model (at least 1 mm), as in `hull3d`.
    radius: f64,
    /// Largest distance of a model point to the hull the bounds project.
    chord: f64,
    /// Masks of the paper's recipe at a few extreme poses repeat across
    /// cells (bisection produces few distinct interval ends): the value
    /// (unclipped area, or clipped pixel count) by pose.
    cache: Mutex<HashMap<([u64; 6], Quantity), f64>>,
    /// The hull vertices' normalised coordinates by the cell's azimuth,
    /// elevation, tilt and depth ([`IntervalProjector::project_normalised`]):
    /// a search splits `u` and `v` under each such box, and those cells need
    /// only the shift. At most [`NORMALISED_BOXES`] boxes are kept.
    normalised: OrientationCache<Normalised>,
}

/// What the bounds of one cell start from ([`VolumeModel::cell_rects`]).
struct CellRects {
    /// Pixel rectangles `[x0, x1, y0, y1]`, widened.
    rects: Vec<[f64; 4]>,
    shift: CellShift,
    /// How far (pixels) each rectangle was widened on every side.
    widen: f64,
    /// The box's normalised coordinates the rectangles came from.
    norm: Arc<Normalised>,
}

/// Normalised coordinates of the hull vertices over one box, and what is
/// derived from them alone.
#[derive(Debug)]
struct Normalised {
    rects: Vec<Option<(Interval, Interval)>>,
    /// [`VolumeModel::pixel_bound`], once asked for.
    pixels: std::sync::OnceLock<f64>,
}

/// Boxes of normalised coordinates a [`VolumeModel`] keeps (each about 33
/// bytes per hull vertex).
const NORMALISED_BOXES: usize = 4096;

/// What the cache holds for a pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Quantity {
    /// The unclipped area of the hull.
    Area,
    /// The number of pixels of the hull inside the image.
    Pixels,
}

/// Chord tolerance of the simplification before the hull, relative to the
/// model radius (5 mm on a 2.5 m half-length car; about 0.25 px at 10 m).
const HULL_TOLERANCE: f64 = 2e-3;

/// Directions of the polygon that encloses the interval rectangles.
const DIRS: usize = 16;

/// Inward slack of the certainly covered polygon (pixels): far above the
/// rounding of the fill's crossings and of the projections, far below a
/// pixel.
const COVER_SLACK: f64 = 1e-6;

/// A cell's depth is cut into parts of at most this ratio of width to
/// nearest depth, and at most [`COVER_DEPTH_SPLITS`] of them.
const COVER_DEPTH_RATIO: f64 = 0.04;

/// The least length of a hull edge of the certain region, in sums of its
/// ends' rectangle diagonals: the corner-to-corner lines of a short edge
/// between wide rectangles tilt far and cut deep, while long edges cut off
/// the hull's curves. (Measured on the default search: the best of 0.5, 1
/// and 2 saves 5 % of the cells for three times the work.)
const COVER_EDGE_RATIO: f64 = 1.0;

/// The most hull vertices the certain region is clipped with (clipping
/// costs their square).
const COVER_MAX_VERTICES: usize = 24;

/// The most parts a cell's depth is cut into.
const COVER_DEPTH_SPLITS: usize = 4;

/// Clips `poly` (the image points' `f⁻¹ ∘ (c − pp)`) to the points that
/// the hull of the vertices with normalised rectangles `norm` covers at
/// every translation of `shift`, using hull vertices [`COVER_EDGE_RATIO`]
/// sums of rectangle diagonals apart at least; `false` when nothing is
/// left.
fn clip_to_certain(
    norm: &[(Interval, Interval)],
    shift: &CellShift,
    poly: &mut Vec<DVec2>,
    scratch: &mut Vec<DVec2>,
) -> bool {
    let centres: Vec<DVec2> = norm.iter().map(|(x, y)| DVec2::new(x.mid(), y.mid())).collect();
    // Any subsequence of the vertices bounds a part of the hull: keep,
    // along the hull's order, only vertices whose rectangle is apart from
    // the last kept one's (two overlapping rectangles leave no point
    // certainly on the left of their edge).
    let diag = |i: usize| norm[i].0.width().hypot(norm[i].1.width());
    let apart = |i: usize, j: usize| {
        centres[i].distance(centres[j]) > COVER_EDGE_RATIO * (diag(i) + diag(j))
    };
    let mut order: Vec<usize> = Vec::new();
    for i in convex_hull_2d(&centres) {
        if order.last().is_none_or(|&l| apart(l, i)) {
            order.push(i);
        }
    }
    while order.len() > 2 && !apart(order[order.len() - 1], order[0]) {
        order.pop();
    }
    // Clipping costs the square of the vertices: keep evenly spaced ones
    // (still a subsequence, so still a part of the hull).
    if order.len() > COVER_MAX_VERTICES {
        let n = order.len();
        order = (0..COVER_MAX_VERTICES).map(|k| order[k * n / COVER_MAX_VERTICES]).collect();
    }
    if order.len() < 3 {
        return false;
    }
    let (f, _) = shift.focal_and_centre();
    let (tu, tv) = (shift.tan_u(), shift.tan_v());
    let corners = |(x, y): &(Interval, Interval)| {
        [
            DVec2::new(x.lo(), y.lo()),
            DVec2::new(x.hi(), y.lo()),
            DVec2::new(x.hi(), y.hi()),
            DVec2::new(x.lo(), y.hi()),
        ]
    };
    // Normalised units per pixel, for the slack.
    let slack = COVER_SLACK / f.x.max(f.y);
    for (k, &i) in order.iter().enumerate() {
        let j = order[(k + 1) % order.len()];
        for a in corners(&norm[i]) {
            for b in corners(&norm[j]) {
                let d = b - a;
                let len = d.length();
                if len.is_nan() || len <= 0.0 {
                    return false;
                }
                // d × (n − a) = m·n − d × a with m = (−d.y, d.x): keep
                // {c : m·(c − t) ≥ d × a + slack·|d| for every t}, that is
                // m·c ≥ d × a + slack·|d| + max_t m·t.
                let m = DVec2::new(-d.y, d.x);
                let support =
                    (m.x * tu.lo()).max(m.x * tu.hi()) + (m.y * tv.lo()).max(m.y * tv.hi());
                let rhs = d.perp_dot(a) + slack * len + support;
                clip_half_plane(poly, scratch, |c| m.dot(c) - rhs);
                std::mem::swap(poly, scratch);
                if poly.len() < 3 {
                    return false;
                }
            }
        }
    }
    true
}

/// The points of `pts` on their convex hull, in order with a positive turn
/// (`(b − a) × (c − b) > 0`), collinear points left out (Andrew's monotone
/// chain). Fewer than 3 when the points are collinear.
fn convex_hull_2d(pts: &[DVec2]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    // Ties by index, so the first of equal points is kept, as a stable
    // sort would.
    idx.sort_unstable_by(|&a, &b| {
        pts[a].x.total_cmp(&pts[b].x).then(pts[a].y.total_cmp(&pts[b].y)).then(a.cmp(&b))
    });
    idx.dedup_by(|a, b| pts[*a] == pts[*b]);
    if idx.len() < 3 {
        return idx;
    }
    let turn = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let n = idx.len();
    let mut hull: Vec<usize> = Vec::with_capacity(2 * n);
    // The lower chain left to right, then the upper one right to left.
    for pass in 0..2 {
        let start = hull.len();
        for k in 0..n {
            let i = if pass == 0 { idx[k] } else { idx[n - 1 - k] };
            while hull.len() >= start + 2
                && turn(pts[hull[hull.len() - 2]], pts[hull[hull.len() - 1]], pts[i]) <= 0.0
            {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

/// `out` = the part of the convex polygon `poly` where `f ≥ 0` (`f` affine;
/// Sutherland–Hodgman against one half-plane).
fn clip_half_plane(poly: &[DVec2], out: &mut Vec<DVec2>, f: impl Fn(DVec2) -> f64) {
    out.clear();
    let n = poly.len();
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let (fp, fq) = (f(p), f(q));
        if fp >= 0.0 {
            out.push(p);
        }
        if (fp >= 0.0) != (fq >= 0.0) {
            let t = fp / (fp - fq);
            out.push(p + (q - p) * t);
        }
    }
}

impl VolumeModel {
    /// A model from its points.
    ///
    /// # Errors
    /// [`Error::EmptyModel`], [`Error::NotFinite`].
    pub fn new(points: Vec<DVec3>, camera: Camera, alpha: AlphaParams) -> Result<VolumeModel> {
        if points.is_empty() {
            return Err(Error::EmptyModel);
        }
        if let Some(p) = points.iter().find(|p| !p.is_finite()) {
            return Err(Error::NotFinite {
                what: "model point",
                value: if p.x.is_finite() {
                    if p.y.is_finite() {
                        p.z
                    } else {
                        p.y
                    }
                } else {
                    p.x
                },
            });
        }
        // Only the vertices of the model's convex hull can be extreme in a
        // projection (a projection maps the hull to the hull of the image
        // points), so the bounds project those.
        // Dense samples of curved edges are all hull vertices; a chord walk
        // along the input order first drops the points within
        // `HULL_TOLERANCE` of a chord between kept points (the measured
        // distance is added to the rectangles' widening, so this stays exact).
        let radius = points.iter().map(|p| p.length()).fold(0.0f64, f64::max).max(1e-3);
        let (kept, chord) = hull3d::simplify(&points, HULL_TOLERANCE * radius);
        let coarse: Vec<DVec3> = kept.iter().map(|&i| points[i]).collect();
        let vertices: Vec<DVec3> =
            hull3d::hull_vertices(&coarse).into_iter().map(|i| coarse[i]).collect();
        let projector = IntervalProjector::new(camera, &vertices);
        Ok(VolumeModel {
            points,
            camera,
            alpha,
            projector,
            hull: vertices,
            radius,
            chord,
            cache: Mutex::new(HashMap::new()),
            normalised: OrientationCache::new(NORMALISED_BOXES),
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The model points.
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// The vertices of the 3-D convex hull of the points (after dropping
    /// points within 0.2 % of the model radius of a chord between kept
    /// ones): in front of the camera their projections span the same box
    /// as all points', to within that tolerance.
    pub fn hull_vertices(&self) -> &[DVec3] {
        &self.hull
    }

    fn check(&self, seg: &Segment) -> Result<()> {
        let (w, h) = (self.camera.width(), self.camera.height());
        if seg.mask.width() != w || seg.mask.height() != h {
            return Err(Error::SizeMismatch {
                what: "segmentation",
                got_w: seg.mask.width(),
                got_h: seg.mask.height(),
                want_w: w,
                want_h: h,
            });
        }
        Ok(())
    }

    /// `π(T)`: the alpha shape of the projected points (those in front of
    /// the camera).
    ///
    /// # Errors
    /// [`Error::NotFinite`] for a non-finite pose.
    pub fn hull(&self, pose: &Pose) -> Result<Hull> {
        let at = self.camera.at_pose(pose);
        let pts: Vec<DVec2> = self.points.iter().filter_map(|&p| at.project(p)).collect();
        alpha_shape(&pts, self.camera.width(), self.camera.height(), &self.alpha)
    }

    /// The exact terms at a pose.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`] if the segmentation is not the camera's size.
    pub fn terms(&self, seg: &Segment, pose: &Pose) -> Result<VolumeTerms> {
        self.check(seg)?;
        let hull = self.hull(pose)?;
        let inter = seg.mask.and_count(&hull.mask)?;
        let pi = hull.mask.count();
        // |Xᶜ ∩ πᶜ| = |I| − |X ∪ π| = |I| + |X ∩ π| − |X| − |π|, summed in
        // that order so that no partial sum goes below 0 (|I| − |X| − |π|
        // can, when the car and its hull cover most of the image).
        let outside = seg.pixels() + inter - seg.fg - pi;
        Ok(VolumeTerms { inside: inter as f64, outside: outside as f64 })
    }

    /// Upper bounds of both terms over every pose of the cell.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`].
    pub fn bound(&self, seg: &Segment, cell: &PoseCell, kind: BoundKind) -> Result<VolumeTerms> {
        self.check(seg)?;
        let trivial = VolumeTerms { inside: seg.fg as f64, outside: seg.background() as f64 };
        let Some(CellRects { rects, shift, widen, norm }) = self.cell_rects(cell) else {
            return Ok(trivial);
        };
        Ok(match kind {
            BoundKind::Certified => {
                let mut t = self.certified(seg, &rects);
                t.inside = t.inside.min(self.pixel_bound(&norm, widen));
                if self.is_convex() {
                    let covered = self.covered_background(seg, cell, &shift);
                    t.outside = (seg.background() - covered) as f64;
                }
                t
            }
            BoundKind::Paper => self.paper(seg, cell, &rects)?,
        })
    }

    /// Whether `π` is the convex hull of the projected points (a fixed
    /// alpha of `+∞`): then the pixels that every pose of a cell covers
    /// can be certified, and the outside term has a real bound.
    pub fn is_convex(&self) -> bool {
        self.alpha.alpha == Some(f64::INFINITY)
    }

    /// The background pixels that `π(T)` covers at every pose `T` of the
    /// cell, for a convex `π`.
    ///
    /// For a part of the cell, let `R_i` be the rectangles of the hull
    /// vertices' normalised coordinates over its azimuth, elevation, tilt
    /// and depth. The vertices `q_1 … q_k` (in the order of the convex hull
    /// of the rectangles' centres) are model points, so `conv{q_i} ⊆ π(T)`.
    /// A point `c` strictly left of every directed edge `q_i → q_{i+1}` of a
    /// closed polygon is swept around with a positive winding number, hence
    /// lies in `conv{q_i}`. `cross(q_{i+1} − q_i, c − q_i)` is affine in each
    /// of `q_i`, `q_{i+1}` alone, so its least value over the two rectangles
    /// is at a pair of corners: `c` is certainly covered when it is left of
    /// all 16 corner-to-corner lines of every edge. The translation `t =
    /// (tan u, tan v)` moves every point alike (the image point is `f ∘ (n +
    /// t) + pp`), so it is not put into the rectangles: a half-plane
    /// `a·n ≥ h` of normalised coordinates holds at every `t` of the cell's
    /// box `B` for the image points with `a·(f⁻¹ ∘ (c − pp)) ≥ h + max_B a·t`.
    /// Depth scales the points' images about the same centre, which
    /// independent rectangles cannot say, so the cell's depth range is cut
    /// into parts ([`COVER_DEPTH_RATIO`], at most [`COVER_DEPTH_SPLITS`]),
    /// and a pixel counts when it is certain in every part (each pose of
    /// the cell lies in one). What is left is a convex polygon (with an inward
    /// slack); the count is of the pixels of `Xᶜ` whose centre lies in it.
    fn covered_background(&self, seg: &Segment, cell: &PoseCell, shift: &CellShift) -> u64 {
        let (w, h) = (self.camera.width() as f64, self.camera.height() as f64);
        let (f, pp) = shift.focal_and_centre();
        // The image, one pixel wider on each side, in normalised
        // coordinates; listed with a positive turn (cross > 0 at every
        // corner), as the hull's order.
        let lo = (DVec2::new(-1.0, -1.0) - pp) / f;
        let hi = (DVec2::new(w + 1.0, h + 1.0) - pp) / f;
        let image = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
        // Depth scales the points' images, which independent rectangles
        // cannot say: the depth range is cut into parts, and a pixel counts
        // when it is certain in every part.
        let depth = cell.get(Dim::Depth);
        let parts = if depth.width() > 0.0 {
            let ratio = depth.width() / depth.lo().max(1e-3);
            ((ratio / COVER_DEPTH_RATIO).ceil() as usize).clamp(1, COVER_DEPTH_SPLITS)
        } else {
            1
        };
        let mut poly = image.to_vec();
        let mut scratch = Vec::with_capacity(16);
        for k in 0..parts {
            let a = depth.lo() + depth.width() * k as f64 / parts as f64;
            let b = if k + 1 == parts {
                depth.hi()
            } else {
                depth.lo() + depth.width() * (k + 1) as f64 / parts as f64
            };
            // The parts' projections are kept with the cells' own
            // (`normalised`): cells that differ in `u`, `v` share them, and a
            // part that is the whole cell is already there.
            let part = cell.with(Dim::Depth, Interval::new(a, b).unwrap_or(depth));
            let Some(rects) =
                self.normalised(&part).rects.iter().copied().collect::<Option<Vec<_>>>()
            else {
                return 0;
            };
            if !clip_to_certain(&rects, shift, &mut poly, &mut scratch) {
                return 0;
            }
        }
        self.count_background_in(seg, &mut poly, shift)
    }

    /// The pixels of `Xᶜ` whose centre lies in the convex polygon `poly`
    /// (normalised coordinates; turned into pixels here).
    fn count_background_in(&self, seg: &Segment, poly: &mut [DVec2], shift: &CellShift) -> u64 {
        let (w, h) = (self.camera.width() as f64, self.camera.height() as f64);
        let (f, pp) = shift.focal_and_centre();
        // To pixels (a positive diagonal scale and a shift: still convex,
        // the same turn).
        for p in poly.iter_mut() {
            *p = *p * f + pp;
        }
        let (ylo, yhi) = poly
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, u), p| (l.min(p.y), u.max(p.y)));
        let y0 = (ylo - 0.5 + COVER_SLACK).ceil().max(0.0);
        let y1 = (yhi - 0.5 - COVER_SLACK).floor().min(h - 1.0);
        if y0.partial_cmp(&y1).is_none_or(|o| o.is_gt()) {
            return 0;
        }
        let mut covered = 0u64;
        for y in y0 as i64..=y1 as i64 {
            let yc = y as f64 + 0.5;
            let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
            for (k, &p) in poly.iter().enumerate() {
                let q = poly[(k + 1) % poly.len()];
                if (p.y <= yc && yc <= q.y) || (q.y <= yc && yc <= p.y) {
                    let (xa, xb) = if p.y == q.y {
                        (p.x, q.x)
                    } else {
                        let x = p.x + (yc - p.y) * (q.x - p.x) / (q.y - p.y);
                        (x, x)
                    };
                    xl = xl.min(xa.min(xb));
                    xr = xr.max(xa.max(xb));
                }
            }
            if xl.partial_cmp(&xr).is_none_or(|o| o.is_gt()) {
                continue;
            }
            let x0 = (xl - 0.5 + COVER_SLACK).ceil().max(0.0) as i64;
            let x1 = ((xr - 0.5 - COVER_SLACK).floor().min(w - 1.0) as i64) + 1;
            if x0 < x1 {
                covered += (x1 - x0) as u64 - seg.integral.count(x0, y, x1, y + 1);
            }
        }
        covered.min(seg.background())
    }

    /// The interval rectangle of every hull vertex over the cell, widened
    /// so that their hull holds every model point, with the cell's shift,
    /// or `None` if some point may be behind the camera.
    fn cell_rects(&self, cell: &PoseCell) -> Option<CellRects> {
        // Every model point is within δ = chord + 2·JITTER·R of the hull of
        // the projected vertices (the chord walk, then the moved points of
        // the hull construction). A point at
        // camera depth Z ≥ Z_min moved by δ moves in the image by at most
        // f·δ·(Z + |X|)/Z² ≤ f·δ·(Z_min + R)/Z_min², with Z ≥ ρ − R (Cauchy–
        // Schwarz on the closed form of Z) and |X| ≤ R.
        let d = cell.get(Dim::Depth);
        let b = cell.get(Dim::Elevation);
        let b_min = if b.contains(0.0) { 0.0 } else { b.lo().abs().min(b.hi().abs()) };
        let z_min = (d.lo().max(0.0).hypot(b_min) - self.radius) * (1.0 - 1e-12);
        if z_min.is_nan() || z_min <= 0.0 {
            return None;
        }
        let delta = self.chord + 2.0 * hull3d::JITTER * self.radius;
        let m =
            self.camera.focal_max() * delta * (z_min + self.radius) / (z_min * z_min) * 2.0 + 1e-9;
        let shift = CellShift::new(&self.camera, cell)?;
        let norm = self.normalised(cell);
        let rects = norm
            .rects
            .iter()
            .map(|n| {
                n.map(|(xn, yn)| {
                    let r = shift.rect(xn, yn);
                    [r.x.lo() - m, r.x.hi() + m, r.y.lo() - m, r.y.hi() + m]
                })
            })
            .collect::<Option<Vec<_>>>()?;
        Some(CellRects { rects, shift, widen: m, norm })
    }

    /// An upper bound of `|π(T)|`, the pixels of the projected volume, over
    /// every pose `T` of the cell, whatever its `u`, `v`: the most pixel
    /// centres a convex polygon `Q` of the image can hold, with `Q` the
    /// convex hull of the hull vertices' rectangles before the translation
    /// (normalised coordinates scaled by the focal lengths, each rectangle
    /// widened by `widen` as [`VolumeModel::cell_rects`] widens them).
    ///
    /// Why it holds: at a pose `T`, `π(T)` lies in the convex hull of the
    /// projected model points (see the crate documentation), which is `Q`'s
    /// subset moved by the pose's translation `f ∘ (tan u, tan v) + pp`. A
    /// translate of a subset of `Q` has at most the area `A` and perimeter
    /// `L` of `Q` (both grow with convex sets), and a convex set of area `A`
    /// and perimeter `L` holds at most `A + L/2 + 1` points of a unit
    /// lattice (Nosarzewski's inequality; the pixel centres are one). The
    /// polygon is grown by a micro-pixel for the rounding of its corners
    /// and of the rasteriser, and the bound rounded up.
    ///
    /// A cell of far, small cars is bounded by it however wide its
    /// translation, where the polygon of every rectangle covers the whole
    /// segment. The value depends on the azimuth, elevation, tilt and
    /// depth only (as `widen` does), and is kept with the box's normalised
    /// coordinates `norm`.
    fn pixel_bound(&self, norm: &Normalised, widen: f64) -> f64 {
        let everything = (self.camera.width() as f64) * (self.camera.height() as f64);
        *norm.pixels.get_or_init(|| {
            let f = self.camera.focal();
            let m = widen + COVER_SLACK;
            let mut corners = Vec::with_capacity(4 * norm.rects.len());
            for n in norm.rects.iter() {
                let Some((x, y)) = n else {
                    return everything;
                };
                let (x0, x1) = (x.lo() * f.x - m, x.hi() * f.x + m);
                let (y0, y1) = (y.lo() * f.y - m, y.hi() * f.y + m);
                corners.extend([
                    DVec2::new(x0, y0),
                    DVec2::new(x1, y0),
                    DVec2::new(x1, y1),
                    DVec2::new(x0, y1),
                ]);
            }
            let hull = convex_hull_2d(&corners);
            if corners.iter().any(|c| !c.is_finite()) {
                return everything;
            }
            let (mut area2, mut perimeter) = (0.0, 0.0);
            for (k, &i) in hull.iter().enumerate() {
                let (a, b) = (corners[i], corners[hull[(k + 1) % hull.len()]]);
                area2 += a.perp_dot(b);
                perimeter += a.distance(b);
            }
            // Relative rounding of the sums (far below the micro-pixel the
            // polygon was grown by, which is also what covers the corners'
            // own rounding), then up to the next whole pixel.
            let bound = 0.5 * area2.abs() + 0.5 * perimeter + 1.0;
            (bound * (1.0 + 1e-9) + 1e-6).ceil().min(everything)
        })
    }

    /// The hull vertices' normalised coordinates over the cell, from the
    /// cache when its azimuth, elevation, tilt and depth were seen.
    fn normalised(&self, cell: &PoseCell) -> Arc<Normalised> {
        self.normalised.get_or_insert(0, cell, || {
            let mut rects = Vec::with_capacity(self.projector.len());
            self.projector.project_normalised(cell, &mut rects);
            Normalised { rects, pixels: std::sync::OnceLock::new() }
        })
    }

    /// The certified bounds:
    /// `|X ∩ π(T)| ≤ |X ∩ P|` with `P` a polygon containing every rectangle,
    /// and `|Xᶜ ∩ πᶜ(T)| ≤ |Xᶜ|`.
    fn certified(&self, seg: &Segment, rects: &[[f64; 4]]) -> VolumeTerms {
        // Support of the union of the rectangles in DIRS directions: the
        // polygon {q : n_k·q ≤ h_k} contains conv(∪ R_m).
        let dirs = support_directions();
        let mut h = [f64::NEG_INFINITY; DIRS];
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for r in rects {
            let c = DVec2::new(0.5 * (r[0] + r[1]), 0.5 * (r[2] + r[3]));
            let e = DVec2::new(0.5 * (r[1] - r[0]), 0.5 * (r[3] - r[2]));
            for (hk, n) in h.iter_mut().zip(dirs.iter()) {
                *hk = hk.max(n.dot(c) + n.x.abs() * e.x + n.y.abs() * e.y);
            }
            ylo = ylo.min(r[2]);
            yhi = yhi.max(r[3]);
        }
        // Outward slack for the rounding of the support values and of the
        // row intersections below (pixel units).
        let slack = 1e-7 * (1.0 + h.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        let hgt = self.camera.height() as f64;
        let y0 = (ylo - 0.5 - slack).ceil().max(0.0);
        let y1 = (yhi - 0.5 + slack).floor().min(hgt - 1.0);
        let mut inside = 0u64;
        if y0 <= y1 {
            for y in y0 as i64..=y1 as i64 {
                let yc = y as f64 + 0.5;
                let (mut xl, mut xr) = (f64::NEG_INFINITY, f64::INFINITY);
                for (n, &hk) in dirs.iter().zip(&h) {
                    let rhs = hk + slack - n.y * yc;
                    if n.x.abs() < 1e-12 {
                        if rhs < 0.0 {
                            xl = f64::INFINITY;
                        }
                    } else if n.x > 0.0 {
                        xr = xr.min(rhs / n.x + slack);
                    } else {
                        xl = xl.max(rhs / n.x - slack);
                    }
                }
                if xl <= xr {
                    let x0 = (xl - 0.5).ceil().max(-1.0) as i64;
                    let x1 = ((xr - 0.5).floor().min(1e9) as i64) + 1;
                    inside += seg.integral.count(x0, y, x1, y + 1);
                }
            }
        }
        VolumeTerms { inside: inside.min(seg.fg) as f64, outside: seg.background() as f64 }
    }

    /// The paper's recipe with the corrections of specs/01 §9.
    fn paper(&self, seg: &Segment, cell: &PoseCell, rects: &[[f64; 4]]) -> Result<VolumeTerms> {
        // G: the pixels whose centre can be covered, from the union of the
        // rectangles (sound, unlike the paper's four-corner construction).
        let (mut xlo, mut xhi, mut ylo, mut yhi) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for r in rects {
            xlo = xlo.min(r[0]);
            xhi = xhi.max(r[1]);
            ylo = ylo.min(r[2]);
            yhi = yhi.max(r[3]);
        }
        let gx0 = (xlo - 0.5).ceil().clamp(-1.0, 1e9) as i64;
        let gx1 = (xhi - 0.5).floor().clamp(-2.0, 1e9) as i64 + 1;
        let gy0 = (ylo - 0.5).ceil().clamp(-1.0, 1e9) as i64;
        let gy1 = (yhi - 0.5).floor().clamp(-2.0, 1e9) as i64 + 1;
        let s1 = seg.integral.count(gx0, gy0, gx1, gy1) as f64;
        let a = cell.get(Dim::Azimuth);
        let (b, c, d) = (cell.get(Dim::Elevation), cell.get(Dim::Tilt), cell.get(Dim::Depth));
        // The largest car: side view, highest camera, nearest, at (u, v) = 0.
        let big = Pose {
            azimuth: nearest_multiple(a, 0.0, PI),
            elevation: b.hi(),
            tilt: c.lo(),
            depth: d.lo(),
            u: 0.0,
            v: 0.0,
        };
        let s2 = self.cached(&big, Quantity::Area)?;
        // The smallest car: front/back view, lowest camera, farthest, the
        // least in-image area over the four (u, v) corners.
        let (u, v) = (cell.get(Dim::U), cell.get(Dim::V));
        let mut s5 = f64::INFINITY;
        for (uu, vv) in [(u.lo(), v.lo()), (u.lo(), v.hi()), (u.hi(), v.lo()), (u.hi(), v.hi())] {
            let small = Pose {
                azimuth: nearest_multiple(a, FRAC_PI_2, PI),
                elevation: b.lo(),
                tilt: c.lo(),
                depth: d.hi(),
                u: uu,
                v: vv,
            };
            s5 = s5.min(self.cached(&small, Quantity::Pixels)?);
        }
        let (fg, all) = (seg.fg as f64, seg.pixels() as f64);
        let s3 = fg - s1;
        Ok(VolumeTerms { inside: s1.min(s2), outside: all - (s3 + s1.max(s5)) })
    }

    /// A value of the hull at a pose, through the cache.
    fn cached(&self, pose: &Pose, q: Quantity) -> Result<f64> {
        let key = (pose.to_array().map(f64::to_bits), q);
        if let Some(&v) = self.cache.lock().map_err(|_| poisoned())?.get(&key) {
            return Ok(v);
        }
        let hull = self.hull(pose)?;
        let v = match q {
            Quantity::Area => hull.area.ceil(),
            Quantity::Pixels => hull.mask.count() as f64,
        };
        self.cache.lock().map_err(|_| poisoned())?.insert(key, v);
        Ok(v)
    }
}

/// The `DIRS` unit directions of the certified bound's polygon, evenly
/// spaced from angle 0 (computed once).
fn support_directions() -> &'static [DVec2; DIRS] {
    static DIRECTIONS: std::sync::OnceLock<[DVec2; DIRS]> = std::sync::OnceLock::new();
    DIRECTIONS.get_or_init(|| {
        std::array::from_fn(|k| {
            let t = PI * 2.0 * k as f64 / DIRS as f64;
            DVec2::new(t.cos(), t.sin())
        })
    })
}

fn poisoned() -> Error {
    Error::InvalidParameter {
        what: "cache",
        message: "a thread panicked while holding the cache".into(),
    }
}

/// The point of the interval closest to `base + k·period` for some integer
/// `k` (the interval itself if it contains one).
fn nearest_multiple(iv: Interval, base: f64, period: f64) -> f64 {
    let k = ((iv.lo() - base) / period).ceil();
    let m = base + k * period;
    if m <= iv.hi() {
        return m;
    }
    // No multiple inside: the nearer end (distance to the nearest multiple).
    let dist = |x: f64| {
        let r = (x - base).rem_euclid(period);
        r.min(period - r)
    };
    if dist(iv.lo()) <= dist(iv.hi()) {
        iv.lo()
    } else {
        iv.hi()
    }
}
