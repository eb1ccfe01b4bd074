//! The six pose parameters of the paper, boxes of poses, and the search space.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::{finite, Error, Result};
use crate::interval::Interval;

/// One of the six pose parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Dim {
    /// Azimuth `a`, radians.
    Azimuth = 0,
    /// Elevation `b`: camera height above the car's centre, metres.
    Elevation = 1,
    /// Camera tilt `c` about the optical axis, radians.
    Tilt = 2,
    /// Depth `d`: horizontal camera distance to the car's centre, metres.
    Depth = 3,
    /// Horizontal image translation `u`, radians of view angle.
    U = 4,
    /// Vertical image translation `v`, radians of view angle.
    V = 5,
}

impl Dim {
    /// All six, in storage order.
    pub const ALL: [Dim; 6] = [Dim::Azimuth, Dim::Elevation, Dim::Tilt, Dim::Depth, Dim::U, Dim::V];

    /// Order in which equal width/resolution ratios are broken when a cell
    /// is bisected (specs/01 §7: a, d, u, v, b, then the tilt).
    pub const SPLIT_PRIORITY: [Dim; 6] =
        [Dim::Azimuth, Dim::Depth, Dim::U, Dim::V, Dim::Elevation, Dim::Tilt];

    /// A short lowercase name (`azimuth`, `elevation`, …).
    pub fn name(self) -> &'static str {
        match self {
            Dim::Azimuth => "azimuth",
            Dim::Elevation => "elevation",
            Dim::Tilt => "tilt",
            Dim::Depth => "depth",
            Dim::U => "u",
            Dim::V => "v",
        }
    }

    /// Whether the parameter is an angle (radians inside the code).
    pub fn is_angle(self) -> bool {
        matches!(self, Dim::Azimuth | Dim::Tilt | Dim::U | Dim::V)
    }
}

/// A pose of the car relative to the camera, as parametrised in the paper
/// (Mahendran & Vidal, §3 and Table 3; `docs/conventions.md`).
///
/// Angles are radians; `elevation` and `depth` are metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Azimuth `a`: 0 is a side view (camera on the car's right), ±π/2 the
    /// front and back views.
    pub azimuth: f64,
    /// Elevation `b`: height of the camera above the car's centre, metres.
    pub elevation: f64,
    /// Tilt `c`: rotation of the camera about its optical axis.
    pub tilt: f64,
    /// Depth `d`: horizontal distance from the camera to the car's centre, metres.
    pub depth: f64,
    /// Horizontal image translation `u`: the image is shifted by `f·tan u`.
    pub u: f64,
    /// Vertical image translation `v`: the image is shifted by `f·tan v`.
    pub v: f64,
}

impl Pose {
    /// The parameters as an array in [`Dim`] order.
    pub fn to_array(self) -> [f64; 6] {
        [self.azimuth, self.elevation, self.tilt, self.depth, self.u, self.v]
    }

    /// A pose from an array in [`Dim`] order.
    pub fn from_array(a: [f64; 6]) -> Pose {
        Pose { azimuth: a[0], elevation: a[1], tilt: a[2], depth: a[3], u: a[4], v: a[5] }
    }

    /// One parameter.
    pub fn get(&self, dim: Dim) -> f64 {
        self.to_array()[dim as usize]
    }

    /// Checks that every parameter is finite and the depth positive.
    ///
    /// # Errors
    /// [`Error::NotFinite`] or [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for d in Dim::ALL {
            finite(&format!("pose {}", d.name()), self.get(d))?;
        }
        if self.depth <= 0.0 {
            return Err(Error::InvalidParameter {
                what: "pose depth".into(),
                message: format!("must be positive, got {}", self.depth),
            });
        }
        Ok(())
    }

    /// Wraps an angle to `(−π, π]`.
    pub fn wrap_angle(a: f64) -> f64 {
        let mut x = a % (2.0 * PI);
        if x <= -PI {
            x += 2.0 * PI;
        } else if x > PI {
            x -= 2.0 * PI;
        }
        x
    }
}

/// A box of poses: one closed interval per parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseCell {
    /// The intervals in [`Dim`] order.
    pub dims: [Interval; 6],
}

impl PoseCell {
    /// A cell from its six intervals.
    pub fn new(
        azimuth: Interval,
        elevation: Interval,
        tilt: Interval,
        depth: Interval,
        u: Interval,
        v: Interval,
    ) -> PoseCell {
        PoseCell { dims: [azimuth, elevation, tilt, depth, u, v] }
    }

    /// The degenerate cell holding exactly one pose.
    pub fn from_pose(p: &Pose) -> PoseCell {
        PoseCell { dims: p.to_array().map(Interval::point) }
    }

    /// The interval of one parameter.
    #[inline]
    pub fn get(&self, dim: Dim) -> Interval {
        self.dims[dim as usize]
    }

    /// Replaces the interval of one parameter.
    pub fn with(mut self, dim: Dim, iv: Interval) -> PoseCell {
        self.dims[dim as usize] = iv;
        self
    }

    /// The bits of the azimuth, elevation, tilt and depth intervals (low,
    /// high each): a key for what a projection computes before the cell's
    /// translation, shared by every cell that differs in `u`, `v` only.
    pub fn orientation_depth_bits(&self) -> [u64; 8] {
        let mut key = [0u64; 8];
        for (k, d) in [Dim::Azimuth, Dim::Elevation, Dim::Tilt, Dim::Depth].into_iter().enumerate()
        {
            let iv = self.get(d);
            key[2 * k] = iv.lo().to_bits();
            key[2 * k + 1] = iv.hi().to_bits();
        }
        key
    }

    /// The centre pose.
    pub fn centre(&self) -> Pose {
        Pose::from_array(self.dims.map(Interval::mid))
    }

    /// The widths in [`Dim`] order.
    pub fn widths(&self) -> [f64; 6] {
        self.dims.map(Interval::width)
    }

    /// Whether the pose lies in the closed box.
    pub fn contains(&self, p: &Pose) -> bool {
        let a = p.to_array();
        self.dims.iter().zip(a).all(|(iv, x)| iv.contains(x))
    }

    /// Whether `other` lies inside this cell.
    pub fn contains_cell(&self, other: &PoseCell) -> bool {
        self.dims.iter().zip(other.dims.iter()).all(|(a, b)| a.contains_interval(*b))
    }

    /// The intersection with another cell, or `None` if they are disjoint.
    pub fn intersect(&self, other: &PoseCell) -> Option<PoseCell> {
        let mut out = *self;
        for (k, iv) in out.dims.iter_mut().enumerate() {
            *iv = iv.intersect(other.dims[k])?;
        }
        Some(out)
    }

    /// The two halves along `dim`.
    pub fn split(&self, dim: Dim) -> (PoseCell, PoseCell) {
        let (a, b) = self.get(dim).bisect();
        (self.with(dim, a), self.with(dim, b))
    }

    /// The pose at fractions `t ∈ [0, 1]⁶` of each interval (0 = lower end).
    pub fn lerp(&self, t: [f64; 6]) -> Pose {
        let mut a = [0.0; 6];
        for k in 0..6 {
            let iv = self.dims[k];
            a[k] = (iv.lo() + t[k].clamp(0.0, 1.0) * iv.width()).clamp(iv.lo(), iv.hi());
        }
        Pose::from_array(a)
    }
}

/// Relative slack when comparing a width with a leaf resolution, so that the
/// paper's rounded resolutions (5.62° for 360°/64) still stop at the intended
/// power-of-two subdivision.
const LEAF_SLACK: f64 = 1e-9;

/// How many halvings take `width` within the resolution `r` (0 for a
/// width already within it, or one that no halving can bring there).
fn halvings(mut width: f64, r: f64) -> u32 {
    let mut k = 0;
    while width.is_finite() && r > 0.0 && width / r > 1.0 + LEAF_SLACK {
        width *= 0.5;
        k += 1;
    }
    k
}

/// The search space of the pose: the root cell and the leaf resolution per
/// parameter.
///
/// `Default` is the paper's (Table 3): azimuth [−180°, 180°] at 360°/64
/// (printed as 5.62°), elevation [0, 3] m at 0.75 m, tilt [0, 0], depth
/// [4, 50] m at 46/32 m (printed as 1.44 m), u and v [−27.5°, 27.5°] at
/// 55°/16 (printed as 3.44°). Every range is then an exact power-of-two
/// number of leaves (64, 4, 1, 32, 16, 16).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseSpace {
    root: PoseCell,
    resolution: [f64; 6],
}

impl Default for PoseSpace {
    fn default() -> Self {
        let deg = PI / 180.0;
        let iv = |a: f64, b: f64| Interval::new(a, b).expect("constant ranges are ordered");
        PoseSpace {
            root: PoseCell::new(
                iv(-PI, PI),
                iv(0.0, 3.0),
                iv(0.0, 0.0),
                iv(4.0, 50.0),
                iv(-27.5 * deg, 27.5 * deg),
                iv(-27.5 * deg, 27.5 * deg),
            ),
            resolution: [
                2.0 * PI / 64.0,
                0.75,
                2.0 * PI / 64.0,
                46.0 / 32.0,
                55.0 * deg / 16.0,
                55.0 * deg / 16.0,
            ],
        }
    }
}

impl PoseSpace {
    /// The paper's space for a real camera: `u` and `v` span the image as
    /// seen from the camera's principal point (`tan u` from `−cₓ/fₓ` to
    /// `(W − cₓ)/fₓ`, likewise `v`), `depth` is the given range (metres;
    /// KITTI's cars are 4–60 m away, the paper's 4–50 m), and every other
    /// range and every resolution is the paper's (so a leaf covers the same
    /// angle of view as in the paper; a wider camera has more leaves).
    ///
    /// # Errors
    /// As [`PoseSpace::new`], for an inverted or non-positive depth range.
    pub fn for_camera(camera: &crate::Camera, depth: [f64; 2]) -> Result<PoseSpace> {
        let paper = PoseSpace::default();
        let (f, c) = (camera.focal(), camera.principal_point());
        let (w, h) = (f64::from(camera.width()), f64::from(camera.height()));
        let span = |lo: f64, hi: f64| Interval::new(lo.atan(), hi.atan());
        let root = paper
            .root
            .with(Dim::Depth, Interval::new(depth[0], depth[1])?)
            .with(Dim::U, span(-c.x / f.x, (w - c.x) / f.x)?)
            .with(Dim::V, span(-c.y / f.y, (h - c.y) / f.y)?);
        PoseSpace::new(root, paper.resolution)
    }

    /// A space from its root cell and leaf resolutions (in [`Dim`] order).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if a range is not finite, a resolution is
    /// not positive and finite, the depth range is not positive, or `u`/`v`
    /// reach ±90° (where the translation `f·tan u` is undefined).
    pub fn new(root: PoseCell, resolution: [f64; 6]) -> Result<PoseSpace> {
        for d in Dim::ALL {
            let iv = root.get(d);
            if !iv.lo().is_finite() || !iv.hi().is_finite() {
                return Err(Error::InvalidParameter {
                    what: format!("{} range", d.name()),
                    message: format!("must be finite, got [{}, {}]", iv.lo(), iv.hi()),
                });
            }
            let r = resolution[d as usize];
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::InvalidParameter {
                    what: format!("{} resolution", d.name()),
                    message: format!("must be positive and finite, got {r}"),
                });
            }
        }
        if root.get(Dim::Depth).lo() <= 0.0 {
            return Err(Error::InvalidParameter {
                what: "depth range".into(),
                message: format!("must be positive, got lower end {}", root.get(Dim::Depth).lo()),
            });
        }
        for d in [Dim::U, Dim::V] {
            let iv = root.get(d);
            if iv.lo() <= -PI / 2.0 || iv.hi() >= PI / 2.0 {
                return Err(Error::InvalidParameter {
                    what: format!("{} range", d.name()),
                    message: "must lie strictly inside (-90°, 90°)".into(),
                });
            }
        }
        Ok(PoseSpace { root, resolution })
    }

    /// The same resolutions on a smaller root cell (a box prior, say).
    ///
    /// # Errors
    /// As [`PoseSpace::new`].
    pub fn with_root(&self, root: PoseCell) -> Result<PoseSpace> {
        PoseSpace::new(root, self.resolution)
    }

    /// The whole space as one cell.
    pub fn root(&self) -> PoseCell {
        self.root
    }

    /// The leaf resolution of every parameter in [`Dim`] order.
    pub fn resolution(&self) -> [f64; 6] {
        self.resolution
    }

    /// Whether every width of the cell is at most its leaf resolution.
    pub fn is_leaf(&self, cell: &PoseCell) -> bool {
        Dim::ALL.iter().all(|&d| self.ratio(cell, d) <= 1.0 + LEAF_SLACK)
    }

    fn ratio(&self, cell: &PoseCell, d: Dim) -> f64 {
        cell.get(d).width() / self.resolution[d as usize]
    }

    /// The dimension a non-leaf cell is bisected along: the largest
    /// width/resolution ratio, ties broken in [`Dim::SPLIT_PRIORITY`] order.
    /// `None` for a leaf.
    pub fn split_dim(&self, cell: &PoseCell) -> Option<Dim> {
        if self.is_leaf(cell) {
            return None;
        }
        let mut best = Dim::SPLIT_PRIORITY[0];
        let mut best_r = self.ratio(cell, best);
        for &d in &Dim::SPLIT_PRIORITY[1..] {
            let r = self.ratio(cell, d);
            if r > best_r {
                best = d;
                best_r = r;
            }
        }
        Some(best)
    }

    /// Bisects a non-leaf cell ([`PoseSpace::split_dim`]); `None` for a leaf.
    pub fn bisect(&self, cell: &PoseCell) -> Option<(Dim, PoseCell, PoseCell)> {
        let d = self.split_dim(cell)?;
        let (a, b) = cell.split(d);
        Some((d, a, b))
    }

    /// The smallest box holding the centre of every leaf that bisecting
    /// `cell` can reach: each side moved in by half the narrowest leaf
    /// width of its parameter (the width halved until it is within the
    /// resolution, as bisection stops there), less a relative 10⁻⁹ so
    /// that the centres computed by bisection stay inside. A leaf gives
    /// (about) its centre. An objective whose leaves are worth a function
    /// of their centre alone may bound a cell over this box.
    ///
    /// ```
    /// use geometry::{Dim, PoseSpace};
    ///
    /// let space = PoseSpace::default();
    /// let root = space.root();
    /// let hull = space.centre_hull(&root);
    /// // 64 azimuth leaves: their centres span all but half a leaf each side.
    /// let a = hull.get(Dim::Azimuth);
    /// let leaf = root.get(Dim::Azimuth).width() / 64.0;
    /// assert!((a.lo() - (root.get(Dim::Azimuth).lo() + leaf / 2.0)).abs() < 1e-9);
    /// assert!(a.lo() < a.hi());
    /// ```
    pub fn centre_hull(&self, cell: &PoseCell) -> PoseCell {
        let mut out = *cell;
        for d in Dim::ALL {
            let iv = cell.get(d);
            let r = self.resolution[d as usize];
            if !(iv.width().is_finite() && r > 0.0) {
                continue;
            }
            let leaf = iv.width() * 0.5f64.powi(halvings(iv.width(), r) as i32);
            let inset = 0.5 * leaf * (1.0 - 1e-9);
            if let Ok(shrunk) = Interval::new(iv.lo() + inset, iv.hi() - inset) {
                out = out.with(d, shrunk);
            }
        }
        out
    }

    /// How many halvings each parameter of the root needs to reach its
    /// resolution.
    pub fn leaf_depths(&self) -> [u32; 6] {
        self.halvings_of(&self.root)
    }

    /// How many halvings each parameter of `cell` needs to reach its
    /// resolution (as bisection stops there).
    pub fn halvings_of(&self, cell: &PoseCell) -> [u32; 6] {
        Dim::ALL.map(|d| halvings(cell.get(d).width(), self.resolution[d as usize]))
    }

    /// Number of leaf cells per parameter (`2^depth`).
    pub fn leaf_counts(&self) -> [u64; 6] {
        self.leaf_depths().map(|k| 1u64 << k.min(63))
    }

    /// Total number of leaf cells.
    pub fn leaf_count(&self) -> u64 {
        self.leaf_counts().iter().fold(1u64, |a, &b| a.saturating_mul(b))
    }

    /// The leaf cell with grid index `idx` (per parameter, `< leaf_counts`;
    /// larger indices are clamped). Each interval is found by the same
    /// midpoint bisections branch and bound performs (the bits of the index
    /// choose the halves, most significant first), so the cell is bitwise
    /// identical to the one the search reaches.
    pub fn leaf(&self, idx: [u64; 6]) -> PoseCell {
        let depths = self.leaf_depths();
        let mut cell = self.root;
        for d in Dim::ALL {
            let k = d as usize;
            let depth = depths[k];
            let i = idx[k].min((1u64 << depth) - 1);
            let mut iv = self.root.get(d);
            for bit in (0..depth).rev() {
                let (lo, hi) = iv.bisect();
                iv = if (i >> bit) & 1 == 0 { lo } else { hi };
            }
            cell.dims[k] = iv;
        }
        cell
    }

    /// The leaf cell that holds `pose` (the lower half on a shared face),
    /// found by the search's own bisections; `None` if the pose is outside
    /// the root (azimuths are taken modulo a turn into the root's range
    /// first when the root spans one).
    pub fn leaf_containing(&self, pose: &Pose) -> Option<PoseCell> {
        let depths = self.leaf_depths();
        let mut cell = self.root;
        for d in Dim::ALL {
            let k = d as usize;
            let mut iv = self.root.get(d);
            let mut x = pose.get(d);
            if d == Dim::Azimuth && iv.width() >= std::f64::consts::TAU * (1.0 - 1e-12) {
                x = iv.lo() + (x - iv.lo()).rem_euclid(std::f64::consts::TAU);
            }
            if !(x >= iv.lo() && x <= iv.hi()) {
                return None;
            }
            for _ in 0..depths[k] {
                let (lo, hi) = iv.bisect();
                iv = if x <= lo.hi() { lo } else { hi };
            }
            cell.dims[k] = iv;
        }
        Some(cell)
    }

    /// The leaf with flat index `i` (`< leaf_count`), parameters in [`Dim`]
    /// order with the last one varying fastest.
    pub fn leaf_at(&self, mut i: u64) -> PoseCell {
        let counts = self.leaf_counts();
        let mut idx = [0u64; 6];
        for k in (0..6).rev() {
            idx[k] = i % counts[k];
            i /= counts[k];
        }
        self.leaf(idx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_leaf_grid_is_the_papers() {
        let s = PoseSpace::default();
        assert_eq!(s.leaf_counts(), [64, 4, 1, 32, 16, 16]);
        assert_eq!(s.leaf_count(), 64 * 4 * 32 * 16 * 16);
    }

    #[test]
    fn bisection_reaches_the_leaf_grid() {
        let s = PoseSpace::default();
        let mut cell = s.root();
        let mut n = 0;
        while let Some((_, a, _)) = s.bisect(&cell) {
            cell = a;
            n += 1;
        }
        assert_eq!(n, 6 + 2 + 5 + 4 + 4);
        assert_eq!(cell, s.leaf([0; 6]));
        // The last leaf too, through the upper halves.
        let mut cell = s.root();
        while let Some((_, _, b)) = s.bisect(&cell) {
            cell = b;
        }
        assert_eq!(cell, s.leaf([63, 3, 0, 31, 15, 15]));
        assert_eq!(cell, s.leaf_at(s.leaf_count() - 1));
    }

    #[test]
    fn leaf_containing_finds_the_grid_leaf() {
        let s = PoseSpace::default();
        for i in (0..s.leaf_count()).step_by(9973) {
            let leaf = s.leaf_at(i);
            // The centre and a point near a corner both land in the leaf.
            let c = leaf.centre();
            assert_eq!(s.leaf_containing(&c), Some(leaf));
            let near = leaf.lerp([0.01, 0.99, 0.5, 0.02, 0.98, 0.03]);
            assert_eq!(s.leaf_containing(&near), Some(leaf));
            // An azimuth a whole turn away is the same leaf.
            let turned = Pose { azimuth: c.azimuth + 2.0 * PI, ..c };
            assert_eq!(s.leaf_containing(&turned), Some(leaf));
        }
        let far = Pose { depth: 1e3, ..s.root().centre() };
        assert_eq!(s.leaf_containing(&far), None);
    }

    #[test]
    fn split_prefers_largest_ratio_then_priority() {
        let s = PoseSpace::default();
        // Root ratios: a 64, b 4, d 32, u 16, v 16 → azimuth first.
        assert_eq!(s.split_dim(&s.root()), Some(Dim::Azimuth));
        let (a, _) = s.root().split(Dim::Azimuth);
        // Now a and d tie at 32: azimuth wins by priority.
        assert_eq!(s.split_dim(&a), Some(Dim::Azimuth));
        let (a2, _) = a.split(Dim::Azimuth);
        assert_eq!(s.split_dim(&a2), Some(Dim::Depth));
    }

    #[test]
    fn rejects_bad_spaces() {
        let root = PoseSpace::default().root();
        let mut res = PoseSpace::default().resolution();
        res[0] = 0.0;
        assert!(PoseSpace::new(root, res).is_err());
        let bad = root.with(Dim::Depth, Interval::new(-1.0, 3.0).unwrap());
        assert!(PoseSpace::new(bad, PoseSpace::default().resolution()).is_err());
        let bad = root.with(Dim::U, Interval::new(-1.0, 1.6).unwrap());
        assert!(PoseSpace::new(bad, PoseSpace::default().resolution()).is_err());
    }

    #[test]
    fn wrap_angle_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = Pose::wrap_angle(a);
            assert!(w > -PI && w <= PI);
            assert!(((a - w) / (2.0 * PI)).round() * 2.0 * PI - (a - w) < 1e-9);
        }
    }
}
