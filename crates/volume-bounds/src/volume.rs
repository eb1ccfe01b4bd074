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

/// Normalised coordinates of the hull vertices over one box.
type Normalised = Vec<Option<(Interval, Interval)>>;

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
        let Some(rects) = self.rects(cell) else { return Ok(trivial) };
        Ok(match kind {
            BoundKind::Certified => self.certified(seg, &rects),
            BoundKind::Paper => self.paper(seg, cell, &rects)?,
        })
    }

    /// The interval rectangle of every point over the cell, or `None` if
    /// some point may be behind the camera.
    fn rects(&self, cell: &PoseCell) -> Option<Vec<[f64; 4]>> {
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
        let normalised = self.normalised(cell);
        normalised
            .iter()
            .map(|n| {
                n.map(|(xn, yn)| {
                    let r = shift.rect(xn, yn);
                    [r.x.lo() - m, r.x.hi() + m, r.y.lo() - m, r.y.hi() + m]
                })
            })
            .collect()
    }

    /// The hull vertices' normalised coordinates over the cell, from the
    /// cache when its azimuth, elevation, tilt and depth were seen.
    fn normalised(&self, cell: &PoseCell) -> Arc<Normalised> {
        self.normalised.get_or_insert(0, cell, || {
            let mut out = Vec::with_capacity(self.projector.len());
            self.projector.project_normalised(cell, &mut out);
            out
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
