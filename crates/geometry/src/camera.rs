//! The paper's pinhole camera: exact projection of points and edge
//! directions under a [`Pose`], and sound interval projection over a
//! [`PoseCell`].
//!
//! Frames (see `docs/conventions.md`): the object frame has x along the
//! car's length (front = +x), y to its left and z up, origin at the car's
//! centre. The camera sits at `C = (d·sin a, −d·cos a, b)` and looks at the
//! origin; its frame has x right, y down, z forward. With `ρ = √(d² + b²)`
//! and `s = pₓ·sin a − p_y·cos a`, a point `p` has camera coordinates
//! `X = pₓ·cos a + p_y·sin a`, `Y = (b·s − d·p_z)/ρ`, `Z = (ρ² − d·s − b·p_z)/ρ`;
//! the tilt `c` then turns `(X, Y)` by `c`. The image point is
//! `x = cₓ + fₓ·(X/Z + tan u)`, `y = c_y + f_y·(Y/Z + tan v)` for a pinhole
//! camera of focal lengths `fₓ, f_y` and principal point `(cₓ, c_y)` in
//! continuous pixel coordinates (pixel `(i, j)` covers `[i, i+1) × [j,
//! j+1)`, centre `(i + ½, j + ½)`). The paper's camera has
//! `fₓ = f_y = (W/2)/tan(hfov/2)` and the principal point at the image
//! centre `(W/2, H/2)`; a real camera (KITTI's, a phone's) may have any.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::interval::Interval;
use crate::pose::{Dim, Pose, PoseCell};

/// An image-plane rectangle `x × y` in continuous pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PixelRect {
    /// Horizontal extent.
    pub x: Interval,
    /// Vertical extent.
    pub y: Interval,
}

impl PixelRect {
    /// Whether the point lies in the closed rectangle.
    pub fn contains(&self, p: DVec2) -> bool {
        self.x.contains(p.x) && self.y.contains(p.y)
    }

    /// The smallest rectangle holding both.
    pub fn hull(&self, o: &PixelRect) -> PixelRect {
        PixelRect { x: self.x.hull(o.x), y: self.y.hull(o.y) }
    }

    /// The pixels `[x0, x1) × [y0, y1)` of a `width × height` image that the
    /// closed rectangle touches, or `None` if it misses the image.
    pub fn pixel_range(&self, width: u32, height: u32) -> Option<[u32; 4]> {
        let clip = |iv: Interval, n: u32| -> Option<(u32, u32)> {
            let lo = iv.lo().floor().max(0.0);
            let hi = (iv.hi().floor() + 1.0).min(n as f64);
            (lo < hi).then_some((lo as u32, hi as u32))
        };
        let (x0, x1) = clip(self.x, width)?;
        let (y0, y1) = clip(self.y, height)?;
        Some([x0, x1, y0, y1])
    }
}

/// A pinhole camera: an image size, focal lengths `fₓ, f_y` and a
/// principal point, in pixels. The paper's is given by a horizontal field
/// of view (55° by default, so that `u, v ∈ [−27.5°, 27.5°]` span the
/// image) with the principal point at the centre.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    width: u32,
    height: u32,
    focal: DVec2,
    principal: DVec2,
}

/// [`Camera::project`] at one pose with everything that does not depend
/// on the point computed once ([`Camera::at_pose`]).
#[derive(Clone, Copy, Debug)]
pub struct PoseProjection {
    sa: f64,
    ca: f64,
    b: f64,
    d: f64,
    rho2: f64,
    rho: f64,
    st: f64,
    ct: f64,
    tu: f64,
    tv: f64,
    focal: DVec2,
    principal: DVec2,
}

impl PoseProjection {
    fn new(camera: &Camera, pose: &Pose) -> PoseProjection {
        PoseProjection::with(pose, camera.focal, camera.principal)
    }

    fn with(pose: &Pose, focal: DVec2, principal: DVec2) -> PoseProjection {
        let (sa, ca) = pose.azimuth.sin_cos();
        let (b, d) = (pose.elevation, pose.depth);
        let rho2 = d * d + b * b;
        let (st, ct) = pose.tilt.sin_cos();
        PoseProjection {
            sa,
            ca,
            b,
            d,
            rho2,
            rho: rho2.sqrt(),
            st,
            ct,
            tu: pose.u.tan(),
            tv: pose.v.tan(),
            focal,
            principal,
        }
    }

    /// Camera-frame coordinates `(X, Y, Z)` of an object point.
    #[inline]
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        let s = p.x * self.sa - p.y * self.ca;
        let x = p.x * self.ca + p.y * self.sa;
        let y_rho = self.b * s - self.d * p.z;
        let z_rho = self.rho2 - self.d * s - self.b * p.z;
        let (y, z) = (y_rho / self.rho, z_rho / self.rho);
        DVec3::new(self.ct * x + self.st * y, -self.st * x + self.ct * y, z)
    }

    /// The image point of an object point, or `None` if it is not in front
    /// of the camera (`Z ≤ 0`).
    #[inline]
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        let c = self.to_camera(p);
        if c.z <= 0.0 {
            return None;
        }
        Some(DVec2::new(
            self.principal.x + self.focal.x * (c.x / c.z + self.tu),
            self.principal.y + self.focal.y * (c.y / c.z + self.tv),
        ))
    }
}

impl Camera {
    /// The paper's horizontal field of view, degrees.
    pub const DEFAULT_HFOV_DEG: f64 = 55.0;

    /// A camera with the paper's 55° horizontal field of view.
    ///
    /// # Errors
    /// [`Error::ZeroSizeCamera`] if a side is 0.
    pub fn new(width: u32, height: u32) -> Result<Camera> {
        Camera::with_hfov(width, height, Self::DEFAULT_HFOV_DEG.to_radians())
    }

    /// A camera with a given horizontal field of view (radians).
    ///
    /// # Errors
    /// [`Error::ZeroSizeCamera`] if a side is 0, [`Error::InvalidParameter`]
    /// if the field of view is not in `(0, π)`.
    pub fn with_hfov(width: u32, height: u32, hfov: f64) -> Result<Camera> {
        if width == 0 || height == 0 {
            return Err(Error::ZeroSizeCamera { width, height });
        }
        if !(hfov > 0.0 && hfov < std::f64::consts::PI) {
            return Err(Error::InvalidParameter {
                what: "horizontal field of view".into(),
                message: format!("must be in (0°, 180°), got {}°", hfov.to_degrees()),
            });
        }
        let f = (width as f64 / 2.0) / (hfov / 2.0).tan();
        let principal = DVec2::new(width as f64 / 2.0, height as f64 / 2.0);
        Ok(Camera { width, height, focal: DVec2::splat(f), principal })
    }

    /// A pinhole camera from its intrinsics (pixels): focal lengths `fx`,
    /// `fy` and principal point `(cx, cy)` in continuous pixel coordinates
    /// (KITTI's `P2` gives them; so does a phone's EXIF focal length).
    ///
    /// # Errors
    /// [`Error::ZeroSizeCamera`] if a side is 0, [`Error::InvalidParameter`]
    /// for a focal length that is not finite and positive or a principal
    /// point that is not finite.
    pub fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Camera> {
        if width == 0 || height == 0 {
            return Err(Error::ZeroSizeCamera { width, height });
        }
        if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
            return Err(Error::InvalidParameter {
                what: "focal length".into(),
                message: format!("must be finite and positive, got fx {fx}, fy {fy}"),
            });
        }
        if !(cx.is_finite() && cy.is_finite()) {
            return Err(Error::InvalidParameter {
                what: "principal point".into(),
                message: format!("must be finite, got ({cx}, {cy})"),
            });
        }
        Ok(Camera { width, height, focal: DVec2::new(fx, fy), principal: DVec2::new(cx, cy) })
    }

    /// The same camera for the image scaled by `s` (a supersampled render,
    /// a working resolution): sizes, focal lengths and principal point
    /// scaled alike.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a scale that is not finite and
    /// positive or that makes a side 0.
    pub fn scaled(&self, s: f64) -> Result<Camera> {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::InvalidParameter {
                what: "camera scale".into(),
                message: format!("must be finite and positive, got {s}"),
            });
        }
        let (w, h) =
            ((self.width as f64 * s).round() as u32, (self.height as f64 * s).round() as u32);
        Camera::pinhole(
            w,
            h,
            self.focal.x * s,
            self.focal.y * s,
            self.principal.x * s,
            self.principal.y * s,
        )
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The nominal horizontal field of view, radians: `2·atan(W/(2·fₓ))`
    /// (the field of view itself for a centred principal point).
    pub fn hfov(&self) -> f64 {
        2.0 * (self.width as f64 / (2.0 * self.focal.x)).atan()
    }

    /// The focal lengths `(fₓ, f_y)` in pixels (`(W/2)/tan(hfov/2)` both,
    /// for the paper's camera).
    pub fn focal(&self) -> DVec2 {
        self.focal
    }

    /// The larger focal length, pixels (for bounds of image motion).
    pub fn focal_max(&self) -> f64 {
        self.focal.x.max(self.focal.y)
    }

    /// The principal point `(cₓ, c_y)` in continuous pixel coordinates
    /// (`(W/2, H/2)` for the paper's camera).
    pub fn principal_point(&self) -> DVec2 {
        self.principal
    }

    /// The camera centre in the object frame, `(d·sin a, −d·cos a, b)`.
    pub fn centre(pose: &Pose) -> DVec3 {
        let (sa, ca) = pose.azimuth.sin_cos();
        DVec3::new(pose.depth * sa, -pose.depth * ca, pose.elevation)
    }

    /// The rotation from object to camera frame: its rows are the camera's
    /// x (right), y (down) and z (forward) axes in object coordinates.
    pub fn rotation(pose: &Pose) -> DMat3 {
        let (sa, ca) = pose.azimuth.sin_cos();
        let rho = pose.depth.hypot(pose.elevation);
        let (sb, cb) = (pose.elevation / rho, pose.depth / rho);
        let xc = DVec3::new(ca, sa, 0.0);
        let yc = DVec3::new(sb * sa, -sb * ca, -cb);
        let zc = DVec3::new(-cb * sa, cb * ca, -sb);
        let (st, ct) = pose.tilt.sin_cos();
        let xr = ct * xc + st * yc;
        let yr = -st * xc + ct * yc;
        DMat3::from_cols(xr, yr, zc).transpose()
    }

    /// Camera-frame coordinates `(X, Y, Z)` of an object point.
    pub fn to_camera(p: DVec3, pose: &Pose) -> DVec3 {
        PoseProjection::with(pose, DVec2::ZERO, DVec2::ZERO).to_camera(p)
    }

    /// The image point of an object point, or `None` if it is not in front
    /// of the camera (`Z ≤ 0`). For many points at one pose,
    /// [`Camera::at_pose`] computes the pose's trigonometry once.
    pub fn project(&self, p: DVec3, pose: &Pose) -> Option<DVec2> {
        self.at_pose(pose).project(p)
    }

    /// The projection at one pose, its sines, cosines and tangents
    /// computed once: the same numbers as [`Camera::project`], to the bit.
    ///
    /// # Example
    /// ```
    /// use geometry::{Camera, Pose};
    /// use glam::DVec3;
    ///
    /// let cam = Camera::new(500, 375)?;
    /// // Azimuth, elevation, tilt, depth, u, v.
    /// let pose = Pose::from_array([0.4, 1.5, 0.05, 8.0, 0.02, -0.01]);
    /// let at = cam.at_pose(&pose);
    /// let p = DVec3::new(1.0, 0.5, 0.7);
    /// assert_eq!(at.project(p), cam.project(p, &pose));
    /// # Ok::<(), geometry::Error>(())
    /// ```
    pub fn at_pose(&self, pose: &Pose) -> PoseProjection {
        PoseProjection::new(self, pose)
    }

    /// The image tangent of a 3-D edge direction `e` at the point `p`
    /// (not normalised; it is a positive multiple of the derivative of the
    /// projection of `p + t·e` at `t = 0`), or `None` if `p` is not in front
    /// of the camera or the edge points along the viewing ray.
    pub fn project_direction(&self, p: DVec3, e: DVec3, pose: &Pose) -> Option<DVec2> {
        let c = Self::to_camera(p, pose);
        if c.z <= 0.0 {
            return None;
        }
        let r = Self::rotation(pose);
        let ce = r * e;
        let t = DVec2::new(ce.x * c.z - c.x * ce.z, ce.y * c.z - c.y * ce.z);
        (t.length_squared() > 0.0).then_some(t)
    }

    /// `n · (C − p)`: positive iff a surface with normal `n` at `p` faces the
    /// camera (the visibility test of specs/01 §4).
    pub fn facing(n: DVec3, p: DVec3, pose: &Pose) -> f64 {
        n.dot(Self::centre(pose) - p)
    }

    /// A sound interval of `n · (C − p)` over every pose of the cell, from
    /// the closed form `d·(n_x sin a − n_y cos a) + n_z·b − n·p` (the
    /// sinusoid's range over the azimuth interval is exact: see
    /// [`AzimuthTrig::facing`]).
    pub fn facing_interval(n: DVec3, p: DVec3, cell: &PoseCell) -> Interval {
        AzimuthTrig::new(cell.get(Dim::Azimuth)).facing(n, &PolarXY::new(n.x, n.y), p, cell)
    }

    /// Applies the tilt rotation to an interval vector.
    fn tilt_interval(c: Interval, x: Interval, y: Interval) -> (Interval, Interval) {
        if c.lo() == 0.0 && c.hi() == 0.0 {
            return (x, y);
        }
        let (ct, st) = (c.cos(), c.sin());
        (ct.mul(x).add(st.mul(y)), st.neg().mul(x).add(ct.mul(y)))
    }

    /// A pixel rectangle that contains the projection of `p` for **every**
    /// pose of the cell (interval arithmetic with outward rounding, not
    /// corner sampling). `None` if the point may lie on or behind the camera
    /// plane somewhere in the cell, where no finite rectangle exists. (The
    /// same computation as [`IntervalProjector`], for one point.)
    pub fn project_interval(&self, p: DVec3, cell: &PoseCell) -> Option<PixelRect> {
        let (c, shift) = CellConstants::with_shift(self, cell)?;
        c.camera_intervals(p, p.x.hypot(p.y), p.y.atan2(p.x)).map(|ci| c.rect(&shift, &ci))
    }

    /// Sound intervals of the image tangent of edge direction `e` at `p`
    /// over every pose of the cell, up to a positive factor that may vary
    /// with the pose (so the *direction* is bounded: every pose's tangent is
    /// a positive multiple of a vector inside the returned box). `None` if
    /// the point may be on or behind the camera plane.
    pub fn direction_interval(&self, p: DVec3, e: DVec3, cell: &PoseCell) -> Option<[Interval; 2]> {
        let (c, _) = CellConstants::with_shift(self, cell)?;
        let ci = c.camera_intervals(p, p.x.hypot(p.y), p.y.atan2(p.x))?;
        Some(c.tangent(&ci, &c.dir_terms(e, &PolarXY::new(e.x, e.y))))
    }
}

/// A horizontal vector `(x, y)` with its polar form, for [`AzimuthTrig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolarXY {
    x: f64,
    y: f64,
    r: f64,
    phi: f64,
}

impl PolarXY {
    /// The vector `(x, y)`.
    pub fn new(x: f64, y: f64) -> PolarXY {
        PolarXY { x, y, r: x.hypot(y), phi: y.atan2(x) }
    }
}

/// What [`AzimuthTrig::can_face`] needs of many surfaces (a normal `n` at
/// a point `p` each), side by side for [`AzimuthTrig::can_face_each`]: the
/// polar form of `(n_x, n_y)`, `n_z` and `n · p`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FacingNormals {
    polar: Vec<PolarXY>,
    x: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    /// The polar angle plus π/2 (where `x sin a − y cos a` peaks).
    phi90: Vec<f64>,
    z: Vec<f64>,
    n_dot_p: Vec<f64>,
}

impl FacingNormals {
    /// The terms of the surfaces `(n, p)`, in order.
    pub fn new(surfaces: impl IntoIterator<Item = (DVec3, DVec3)>) -> FacingNormals {
        let mut out = FacingNormals::default();
        for (n, p) in surfaces {
            let polar = PolarXY::new(n.x, n.y);
            out.x.push(polar.x);
            out.y.push(polar.y);
            out.r.push(polar.r);
            out.phi90.push(polar.phi + std::f64::consts::FRAC_PI_2);
            out.polar.push(polar);
            out.z.push(n.z);
            out.n_dot_p.push(n.dot(p));
        }
        out
    }

    /// Number of surfaces.
    pub fn len(&self) -> usize {
        self.polar.len()
    }

    /// Whether there is no surface.
    pub fn is_empty(&self) -> bool {
        self.polar.is_empty()
    }
}

/// The trigonometry of a cell's azimuth interval, evaluated once: sound
/// ranges of the sinusoids `x·cos a + y·sin a` and `x·sin a − y·cos a` over
/// the interval for any vector `(x, y)` — the end values from the cell's
/// `cos`/`sin` with a few ulps of slack, and `±r` wherever the interval
/// passes an extremum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AzimuthTrig {
    a: Interval,
    full: bool,
    sl: f64,
    cl: f64,
    sh: f64,
    ch: f64,
}

impl AzimuthTrig {
    /// The trigonometry of the azimuth interval `a`.
    pub fn new(a: Interval) -> AzimuthTrig {
        let full = !a.lo().is_finite() || !a.hi().is_finite() || a.width() >= std::f64::consts::TAU;
        let (sl, cl) = if full { (0.0, 1.0) } else { a.lo().sin_cos() };
        let (sh, ch) = if full { (0.0, 1.0) } else { a.hi().sin_cos() };
        AzimuthTrig { a, full, sl, cl, sh, ch }
    }

    /// `(x·cos a + y·sin a, x·sin a − y·cos a)` over the interval.
    #[inline]
    pub fn ranges(&self, v: &PolarXY) -> (Interval, Interval) {
        self.ranges_of(v.x, v.y, v.r, v.phi)
    }

    /// `n · (C − p) = d·(n_x sin a − n_y cos a) + n_z·b − n·p` over the
    /// cell (`n_polar` is the polar form of `(n_x, n_y)`): whether a surface
    /// with normal `n` at `p` can face the camera.
    #[inline]
    pub fn facing(&self, n: DVec3, n_polar: &PolarXY, p: DVec3, cell: &PoseCell) -> Interval {
        let (_, s) = self.ranges(n_polar);
        cell.get(Dim::Depth)
            .mul_nonneg(s)
            .add(cell.get(Dim::Elevation).scale(n.z))
            .add_scalar(-n.dot(p))
    }

    /// Whether `n · (C − p) > 0` is possible in the cell: the upper end of
    /// [`AzimuthTrig::facing`], computed alone (a third of the work).
    /// `n_dot_p` is `n · p`.
    #[inline]
    pub fn can_face(&self, n_z: f64, n_polar: &PolarXY, n_dot_p: f64, cell: &PoseCell) -> bool {
        use std::f64::consts::FRAC_PI_2;
        let (x, y, r) = (n_polar.x, n_polar.y, n_polar.r);
        // Upper end of s = x·sin a − y·cos a over the azimuth interval.
        let s_hi = if self.full || passes(self.a.lo(), self.a.hi(), n_polar.phi + FRAC_PI_2) {
            r
        } else {
            let slack = 8.0 * f64::EPSILON * (x.abs() + y.abs()) + f64::MIN_POSITIVE;
            (x * self.sl - y * self.cl).max(x * self.sh - y * self.ch) + slack
        };
        let (d, b) = (cell.get(Dim::Depth), cell.get(Dim::Elevation));
        if d.lo() < 0.0 {
            // Not a valid depth; the general interval form stays sound.
            return self.facing(DVec3::new(x, y, n_z), n_polar, DVec3::ZERO, cell).hi() > n_dot_p;
        }
        let ds = if s_hi >= 0.0 { d.hi() * s_hi } else { d.lo() * s_hi };
        let bz = if n_z >= 0.0 { b.hi() * n_z } else { b.lo() * n_z };
        // A few roundings of relative size ε on terms bounded by the
        // magnitudes below (here and in a pose's own evaluation of
        // `n · (C − p)`): 16ε times their sum covers them.
        let total = ds + bz - n_dot_p;
        let slack = 16.0 * f64::EPSILON * (ds.abs() + bz.abs() + n_dot_p.abs() + r * d.hi())
            + f64::MIN_POSITIVE;
        total + slack > 0.0
    }

    /// [`AzimuthTrig::can_face`] of every surface of `normals`, into `out`
    /// (cleared first; one answer per surface, in order): the same answers,
    /// computed as one branch-free loop over the surfaces that the compiler
    /// vectorises (the ceiling in the azimuth test by the exact
    /// round-to-nearest of adding and removing 1.5·2⁵², where the angles
    /// are below 10⁶ rad; elsewhere, and for a negative depth, one surface
    /// at a time).
    ///
    /// # Example
    /// ```
    /// use geometry::{AzimuthTrig, FacingNormals, PoseSpace};
    /// use glam::DVec3;
    ///
    /// let cell = PoseSpace::default().root();
    /// let surfaces = [(DVec3::X, DVec3::new(2.0, 0.0, 0.5)), (DVec3::Z, DVec3::ZERO)];
    /// let normals = FacingNormals::new(surfaces);
    /// let trig = AzimuthTrig::new(cell.get(geometry::Dim::Azimuth));
    /// let mut out = Vec::new();
    /// trig.can_face_each(&normals, &cell, &mut out);
    /// assert_eq!(out, [true, true]);
    /// # Ok::<(), geometry::Error>(())
    /// ```
    pub fn can_face_each(&self, normals: &FacingNormals, cell: &PoseCell, out: &mut Vec<bool>) {
        use std::f64::consts::TAU;
        let FacingNormals { polar, x, y, r, phi90, z, n_dot_p } = normals;
        let (d, b) = (cell.get(Dim::Depth), cell.get(Dim::Elevation));
        let (lo, hi) = (self.a.lo(), self.a.hi());
        out.clear();
        // (Angles of a cell that is not the full circle are finite.)
        let modest = |v: f64| v.abs() < 1e6;
        let vectorised = self.full || (modest(lo) && modest(hi));
        if d.lo() < 0.0 || !vectorised {
            out.extend(
                polar
                    .iter()
                    .zip(z)
                    .zip(n_dot_p)
                    .map(|((p, &z), &np)| self.can_face(z, p, np, cell)),
            );
            return;
        }
        // The same operations as `can_face` and `passes`, as selects.
        const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
        let hi_tol = hi + 1e-12 * (1.0 + hi.abs());
        let (dlo, dhi, blo, bhi) = (d.lo(), d.hi(), b.lo(), b.hi());
        let (full, sl, cl, sh, ch) = (self.full, self.sl, self.cl, self.sh, self.ch);
        let n = polar.len();
        out.resize(n, false);
        let (x, y, r, phi90, z, n_dot_p) =
            (&x[..n], &y[..n], &r[..n], &phi90[..n], &z[..n], &n_dot_p[..n]);
        for (i, o) in out.iter_mut().enumerate() {
            let (x, y, r, c) = (x[i], y[i], r[i], phi90[i]);
            let q = (lo - c) * (1.0 / TAU) - 1e-12;
            let near = (q + ROUND) - ROUND;
            let k = if near < q { near + 1.0 } else { near };
            let passes = c + k * TAU <= hi_tol;
            let slack = 8.0 * f64::EPSILON * (x.abs() + y.abs()) + f64::MIN_POSITIVE;
            let ends = (x * sl - y * cl).max(x * sh - y * ch) + slack;
            let s_hi = if full || passes { r } else { ends };
            let ds = if s_hi >= 0.0 { dhi * s_hi } else { dlo * s_hi };
            let bz = if z[i] >= 0.0 { bhi * z[i] } else { blo * z[i] };
            let np = n_dot_p[i];
            let total = ds + bz - np;
            let slack = 16.0 * f64::EPSILON * (ds.abs() + bz.abs() + np.abs() + r * dhi)
                + f64::MIN_POSITIVE;
            *o = total + slack > 0.0;
        }
    }

    /// [`AzimuthTrig::ranges`] from the parts of the polar form.
    #[inline(always)]
    fn ranges_of(&self, x: f64, y: f64, r: f64, phi: f64) -> (Interval, Interval) {
        use std::f64::consts::FRAC_PI_2;
        if self.full {
            let iv = Interval::hull_of(-r, r);
            return (iv, iv);
        }
        // Rounding of the cell's sin/cos (≤ 1 ulp each) and of the two
        // products and the sum.
        let slack = 8.0 * f64::EPSILON * (x.abs() + y.abs()) + f64::MIN_POSITIVE;
        let (x0, x1) = (x * self.cl + y * self.sl, x * self.ch + y * self.sh);
        let (s0, s1) = (x * self.sl - y * self.cl, x * self.sh - y * self.ch);
        let (mut xlo, mut xhi) = (x0.min(x1) - slack, x0.max(x1) + slack);
        let (mut slo, mut shi) = (s0.min(s1) - slack, s0.max(s1) + slack);
        // The first is r·cos(a − φ), the second r·sin(a − φ): their
        // extrema are at a = φ + k·π/2 (k mod 4 = 0: max of the first, 1:
        // max of the second, 2: min of the first, 3: min of the second).
        // Walk the quarter turns inside [lo, hi] from the first one at or
        // after lo (erring towards "inside" by a relative 1e-12).
        let (lo, hi) = (self.a.lo(), self.a.hi());
        let q = (lo - phi) * (1.0 / FRAC_PI_2) - 4e-12;
        // ceil without a libm call: |q| is small for angles.
        let t = q as i64;
        let first = if (t as f64) < q { t + 1 } else { t };
        let end = hi + 1e-12 * (1.0 + hi.abs());
        for k in first..first + 4 {
            if phi + k as f64 * FRAC_PI_2 > end {
                break;
            }
            match k.rem_euclid(4) {
                0 => xhi = r,
                1 => shi = r,
                2 => xlo = -r,
                _ => slo = -r,
            }
        }
        // Never beyond the amplitude (which is itself rounded up).
        let rr = r.next_up();
        (Interval::hull_of(xlo.max(-rr), xhi.min(rr)), Interval::hull_of(slo.max(-rr), shi.min(rr)))
    }
}

/// Many points projected over many cells: [`Camera::project_interval`]
/// with the per-point constants precomputed and the azimuth trigonometry
/// evaluated once per cell.
///
/// For a point `p`, `X = pₓ·cos a + p_y·sin a` and `s = pₓ·sin a − p_y·cos a`
/// are sinusoids in `a` of amplitude `r = |p_xy|` and phase `φ`; over an
/// azimuth interval their range is spanned by the two end values — computed
/// from the cell's `cos`/`sin` of the ends, with a few ulps of slack for the
/// rounding — and `±r` wherever the interval passes a maximum or minimum
/// (at `a ≡ φ`, `φ + π`, `φ ± π/2`). Everything after that is the same
/// outward-rounded interval arithmetic as [`Camera::project_interval`], so
/// the rectangles are sound, and as tight.
#[derive(Clone, Debug)]
pub struct IntervalProjector {
    camera: Camera,
    /// `(p, r, φ)` per point: the polar form of its horizontal part.
    points: Vec<(DVec3, f64, f64)>,
}

/// Whether some `c + k·2π` lies in `[lo, hi]` (answering yes when unsure).
#[inline]
fn passes(lo: f64, hi: f64, c: f64) -> bool {
    use std::f64::consts::TAU;
    let q = (lo - c) * (1.0 / TAU) - 1e-12;
    // ceil without a libm call: |q| is small for angles.
    let t = q as i64 as f64;
    let k = if t < q { t + 1.0 } else { t };
    c + k * TAU <= hi + 1e-12 * (1.0 + hi.abs())
}

impl IntervalProjector {
    /// Prepares the points for projection by `camera`.
    pub fn new(camera: Camera, points: &[DVec3]) -> IntervalProjector {
        let points = points.iter().map(|&p| (p, p.x.hypot(p.y), p.y.atan2(p.x))).collect();
        IntervalProjector { camera, points }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Writes into `out` the rectangle of every point over the cell (as
    /// [`Camera::project_interval`]: `None` where the point may be on or
    /// behind the camera plane).
    pub fn project(&self, cell: &PoseCell, out: &mut Vec<Option<PixelRect>>) {
        out.clear();
        let Some((c, shift)) = CellConstants::with_shift(&self.camera, cell) else {
            out.resize(self.points.len(), None);
            return;
        };
        for &(p, r, phi) in &self.points {
            out.push(c.camera_intervals(p, r, phi).map(|ci| c.rect(&shift, &ci)));
        }
    }

    /// [`IntervalProjector::project`] before the cell's translation: the
    /// normalised coordinates `(xn, yn)` of every point over the cell
    /// ([`CellShift::rect`] of them is the rectangle `project` gives, to the
    /// bit), `None` where the point may be on or behind the camera plane.
    /// They depend on the cell's azimuth, elevation, tilt and depth only,
    /// so one call serves every cell that differs in `u`, `v` alone.
    ///
    /// # Example
    /// ```
    /// use geometry::{Camera, CellShift, IntervalProjector, PoseSpace};
    /// use glam::DVec3;
    ///
    /// let camera = Camera::new(640, 480)?;
    /// let points = [DVec3::new(1.0, 0.5, 0.2), DVec3::new(-2.0, 0.7, 1.3)];
    /// let projector = IntervalProjector::new(camera, &points);
    /// let cell = PoseSpace::default().root().split(geometry::Dim::Depth).1;
    /// let (mut rects, mut normalised) = (Vec::new(), Vec::new());
    /// projector.project(&cell, &mut rects);
    /// projector.project_normalised(&cell, &mut normalised);
    /// let shift = CellShift::new(&camera, &cell).expect("a finite shift");
    /// for (r, n) in rects.iter().zip(&normalised) {
    ///     assert_eq!(*r, n.map(|(xn, yn)| shift.rect(xn, yn)));
    /// }
    /// # Ok::<(), geometry::Error>(())
    /// ```
    pub fn project_normalised(&self, cell: &PoseCell, out: &mut Vec<Option<(Interval, Interval)>>) {
        out.clear();
        let c = CellConstants::new(cell);
        for &(p, r, phi) in &self.points {
            out.push(c.camera_intervals(p, r, phi).map(|ci| c.normalised(&ci)));
        }
    }

    /// As [`IntervalProjector::project`], plus the box of the image tangent
    /// of the edge direction `dirs[i]` at point `i` (scaled as
    /// [`Camera::direction_interval`]: every pose's tangent is a positive
    /// multiple of a vector in the box). `dirs` holds one direction per
    /// point, in polar form.
    ///
    /// # Panics
    /// If `dirs` is shorter than the point list.
    pub fn project_edges(
        &self,
        cell: &PoseCell,
        dirs: &[(DVec3, PolarXY)],
        out: &mut Vec<Option<(PixelRect, [Interval; 2])>>,
    ) {
        self.project_edges_where(cell, dirs, |_| true, out);
    }

    /// [`IntervalProjector::project_edges`] for the points `i` with
    /// `wanted(i)` only; the others get `None` without any arithmetic (the
    /// caller, having excluded them, must not read their entries as "may
    /// be behind the camera").
    ///
    /// # Panics
    /// If `dirs` is shorter than the point list.
    pub fn project_edges_where(
        &self,
        cell: &PoseCell,
        dirs: &[(DVec3, PolarXY)],
        wanted: impl Fn(usize) -> bool,
        out: &mut Vec<Option<(PixelRect, [Interval; 2])>>,
    ) {
        out.clear();
        out.resize(self.points.len(), None);
        let Some(shift) = CellShift::new(&self.camera, cell) else {
            // No finite rectangle for any point.
            assert!(dirs.len() >= self.points.len(), "one direction per point");
            return;
        };
        self.visit_edges_normalised(cell, dirs, wanted, |i, e| {
            out[i] = e.map(|((xn, yn), t)| (shift.rect(xn, yn), t));
        });
    }

    /// [`IntervalProjector::project_edges_where`] without a buffer and
    /// before the cell's translation: calls `visit(i, ((xn, yn), tangent))`
    /// for every point `i` with `wanted(i)`, in order, with the point's
    /// normalised coordinates ([`CellShift::rect`] of them is the
    /// rectangle `project_edges_where` gives) —
    /// everything here depends on the azimuth, elevation, tilt and depth of
    /// the cell only, so it may be reused for every cell that differs in
    /// `u`, `v` alone. `None` where the point may be on or behind the
    /// camera plane.
    ///
    /// # Panics
    /// If `dirs` is shorter than the point list.
    pub fn visit_edges_normalised(
        &self,
        cell: &PoseCell,
        dirs: &[(DVec3, PolarXY)],
        mut wanted: impl FnMut(usize) -> bool,
        mut visit: impl FnMut(usize, Option<((Interval, Interval), [Interval; 2])>),
    ) {
        self.visit_edges_as_wanted(
            cell,
            dirs,
            |i| if wanted(i) { EdgeWant::RectAndTangent } else { EdgeWant::Skip },
            |i, e| visit(i, e.map(|(n, t)| (n, t.expect("the tangent was asked for")))),
        );
    }

    /// [`IntervalProjector::visit_edges_normalised`] with the work chosen
    /// per point by `want(i)`: nothing, the normalised coordinates alone
    /// (`Some((xn_yn, None))`), or those and the tangent box
    /// (`Some((xn_yn, Some(tangent)))`) — the same numbers, to the bit, as
    /// `visit_edges_normalised` gives. Points along one straight edge share
    /// their tangent's direction at every pose, so a caller may ask for it
    /// at a few of them only. `None` where the point may be on or behind
    /// the camera plane.
    ///
    /// # Panics
    /// If `dirs` is shorter than the point list.
    ///
    /// # Example
    /// ```
    /// use geometry::{Camera, EdgeWant, IntervalProjector, PolarXY, PoseSpace};
    /// use glam::DVec3;
    ///
    /// let camera = Camera::new(640, 480)?;
    /// let points = [DVec3::new(1.0, 0.5, 0.2), DVec3::new(1.5, 0.5, 0.2)];
    /// let e = DVec3::X;
    /// let dirs = [(e, PolarXY::new(e.x, e.y)); 2];
    /// let projector = IntervalProjector::new(camera, &points);
    /// let cell = PoseSpace::default().root().split(geometry::Dim::Depth).1;
    /// let mut got = Vec::new();
    /// let want = |i: usize| if i == 0 { EdgeWant::RectAndTangent } else { EdgeWant::Rect };
    /// projector.visit_edges_as_wanted(&cell, &dirs, want, |i, e| {
    ///     got.push((i, e.map(|(_, t)| t.is_some())));
    /// });
    /// assert_eq!(got, [(0, Some(true)), (1, Some(false))]);
    /// # Ok::<(), geometry::Error>(())
    /// ```
    pub fn visit_edges_as_wanted(
        &self,
        cell: &PoseCell,
        dirs: &[(DVec3, PolarXY)],
        mut want: impl FnMut(usize) -> EdgeWant,
        mut visit: impl FnMut(usize, Option<NormalisedEdge>),
    ) {
        assert!(dirs.len() >= self.points.len(), "one direction per point");
        let c = CellConstants::new(cell);
        let mut last: Option<(DVec3, DirTerms)> = None;
        for (i, (&(p, r, phi), (e, epolar))) in self.points.iter().zip(dirs).enumerate() {
            let w = want(i);
            if w == EdgeWant::Skip {
                continue;
            }
            let Some(ci) = c.camera_intervals(p, r, phi) else {
                visit(i, None);
                continue;
            };
            if w == EdgeWant::Rect {
                visit(i, Some((c.normalised(&ci), None)));
                continue;
            }
            let dt = match last {
                Some((le, dt)) if le == *e => dt,
                _ => {
                    let dt = c.dir_terms(*e, epolar);
                    last = Some((*e, dt));
                    dt
                }
            };
            visit(i, Some((c.normalised(&ci), Some(c.tangent(&ci, &dt)))));
        }
    }
}

/// What [`IntervalProjector::visit_edges_as_wanted`] computes for a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeWant {
    /// Nothing: the point is not visited.
    Skip,
    /// Its normalised coordinates.
    Rect,
    /// Its normalised coordinates and its edge's tangent box.
    RectAndTangent,
}

/// A point's normalised coordinates `(xn, yn)` over a cell and, where asked
/// for, the box of its edge's image tangent (see
/// [`IntervalProjector::visit_edges_as_wanted`]).
pub type NormalisedEdge = ((Interval, Interval), Option<[Interval; 2]>);

/// The per-cell constants of a batch projection.
struct CellConstants {
    trig: AzimuthTrig,
    b: Interval,
    d: Interval,
    tilt: Interval,
    rho2: Interval,
    rho: Interval,
}

/// The image translation of a cell, `f·tan u` and `f·tan v` over it, and
/// the principal point: what turns a point's normalised coordinates
/// (`X/Z`, `Y/Z` after the tilt, which do not depend on `u`, `v`) into its
/// pixel rectangle. Cells that differ only in `u`, `v` share everything
/// else of the projection (see [`IntervalProjector::visit_edges_normalised`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellShift {
    tu: Interval,
    tv: Interval,
    f: DVec2,
    pp: DVec2,
}

impl CellShift {
    /// The shift of `cell` for `camera`, or `None` if `tan u` or `tan v`
    /// has no finite range over it.
    pub fn new(camera: &Camera, cell: &PoseCell) -> Option<CellShift> {
        Some(CellShift {
            tu: cell.get(Dim::U).tan()?,
            tv: cell.get(Dim::V).tan()?,
            f: camera.focal,
            pp: camera.principal_point(),
        })
    }

    /// `tan u` over the cell (outward rounded).
    pub fn tan_u(&self) -> Interval {
        self.tu
    }

    /// `tan v` over the cell (outward rounded).
    pub fn tan_v(&self) -> Interval {
        self.tv
    }

    /// The focal lengths `f_x`, `f_y` (pixels) and the principal point:
    /// a point of normalised coordinates `n` at translation `t = (tan u,
    /// tan v)` is seen at `f ∘ (n + t) + pp`, a translation common to every
    /// point.
    pub fn focal_and_centre(&self) -> (DVec2, DVec2) {
        (self.f, self.pp)
    }

    /// The pixel rectangle of normalised coordinates `(xn, yn)` (the same
    /// outward-rounded operations as every projection of this module).
    #[inline(always)]
    pub fn rect(&self, xn: Interval, yn: Interval) -> PixelRect {
        PixelRect {
            x: xn.add(self.tu).scale(self.f.x).add_scalar(self.pp.x),
            y: yn.add(self.tv).scale(self.f.y).add_scalar(self.pp.y),
        }
    }
}

/// The terms of an edge direction over a cell: `Xe`, `Ye·ρ`, `Ze·ρ`.
#[derive(Clone, Copy)]
struct DirTerms {
    xe: Interval,
    ye_rho: Interval,
    ze_rho: Interval,
}

/// Interval camera quantities of one point.
struct CamIntervals {
    x: Interval,
    y_rho: Interval,
    z_rho: Interval,
    inv: Interval,
}

impl CellConstants {
    /// The constants and the cell's shift, or `None` where the shift is
    /// not finite (no finite rectangle exists then).
    fn with_shift(camera: &Camera, cell: &PoseCell) -> Option<(CellConstants, CellShift)> {
        let shift = CellShift::new(camera, cell)?;
        Some((CellConstants::new(cell), shift))
    }

    /// The constants of everything but the translation.
    fn new(cell: &PoseCell) -> CellConstants {
        let (b, d) = (cell.get(Dim::Elevation), cell.get(Dim::Depth));
        let rho2 = d.sqr().add(b.sqr());
        CellConstants {
            trig: AzimuthTrig::new(cell.get(Dim::Azimuth)),
            b,
            d,
            tilt: cell.get(Dim::Tilt),
            rho2,
            rho: rho2.sqrt(),
        }
    }

    /// `X`, `Y·ρ`, `Z·ρ` and `1/(Z·ρ)` over the cell, or `None` if the
    /// point may be on or behind the camera plane.
    #[inline(always)]
    fn camera_intervals(&self, p: DVec3, r: f64, phi: f64) -> Option<CamIntervals> {
        let (x, s) = self.trig.ranges_of(p.x, p.y, r, phi);
        // d > 0, b ≥ 0 (usually), ρ > 0 and 1/(Zρ) > 0: `mul_nonneg` takes
        // two products where it can (and falls back otherwise).
        let y_rho = self.b.mul_nonneg(s).sub(self.d.scale(p.z));
        let z1 = self.rho2.sub(self.d.mul_nonneg(s)).sub(self.b.scale(p.z));
        let z2 = self.d.mul_nonneg(self.d.sub(s)).add(self.b.mul_nonneg(self.b.add_scalar(-p.z)));
        let z_rho = z1.intersect(z2).unwrap_or(z1);
        if z_rho.lo() <= 0.0 {
            return None;
        }
        // One reciprocal instead of two divisions.
        let inv = z_rho.recip()?;
        Some(CamIntervals { x, y_rho, z_rho, inv })
    }

    /// The camera terms of edge direction `e` (a direction: no
    /// translation).
    #[inline(always)]
    fn dir_terms(&self, e: DVec3, e_polar: &PolarXY) -> DirTerms {
        let (xe, se) = self.trig.ranges(e_polar);
        let ye_rho = self.b.mul_nonneg(se).sub(self.d.scale(e.z));
        let ze_rho = self.d.mul_nonneg(se).add(self.b.scale(e.z)).neg();
        DirTerms { xe, ye_rho, ze_rho }
    }

    /// The tangent box of an edge direction with terms `dt` at a point with
    /// camera intervals `ci`: `t ∝ (ρ·(Xe·Zρ − X·Zeρ), Yeρ·Zρ − Yρ·Zeρ)`,
    /// factor ρ² > 0.
    #[inline(always)]
    fn tangent(&self, ci: &CamIntervals, dt: &DirTerms) -> [Interval; 2] {
        let DirTerms { xe, ye_rho, ze_rho } = *dt;
        // Zρ > 0 (checked by `camera_intervals`): two products, not four.
        let tx = self.rho.mul_nonneg(ci.z_rho.mul_nonneg(xe).sub(ci.x.mul(ze_rho)));
        let ty = ci.z_rho.mul_nonneg(ye_rho).sub(ci.y_rho.mul(ze_rho));
        let (tx, ty) = Camera::tilt_interval(self.tilt, tx, ty);
        [tx, ty]
    }

    /// The normalised image coordinates `(X/Z, Y/Z)` after the tilt.
    #[inline(always)]
    fn normalised(&self, c: &CamIntervals) -> (Interval, Interval) {
        let (xn, yn) = (c.inv.mul_nonneg(self.rho.mul_nonneg(c.x)), c.inv.mul_nonneg(c.y_rho));
        Camera::tilt_interval(self.tilt, xn, yn)
    }

    /// The pixel rectangle, translated by the cell's `shift`.
    #[inline(always)]
    fn rect(&self, shift: &CellShift, c: &CamIntervals) -> PixelRect {
        let (xn, yn) = self.normalised(c);
        shift.rect(xn, yn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(a_deg: f64, b: f64, d: f64) -> Pose {
        Pose { azimuth: a_deg.to_radians(), elevation: b, tilt: 0.0, depth: d, u: 0.0, v: 0.0 }
    }

    #[test]
    fn closed_form_matches_rotation() {
        for (k, &a) in [-170.0, -90.0, -33.0, 0.0, 45.0, 90.0, 179.0].iter().enumerate() {
            let mut ps = pose(a, 0.3 * k as f64, 5.0 + k as f64);
            ps.tilt = 0.05 * k as f64 - 0.1;
            let r = Camera::rotation(&ps);
            // Proper rotation.
            assert!((r * r.transpose() - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, 1e-12));
            assert!((r.determinant() - 1.0).abs() < 1e-12);
            let p = DVec3::new(1.2, -0.7, 0.4);
            let c1 = r * (p - Camera::centre(&ps));
            let c2 = Camera::to_camera(p, &ps);
            assert!((c1 - c2).length() < 1e-12, "{c1} vs {c2}");
            // The origin projects to the principal point.
            let cam = Camera::new(500, 375).unwrap();
            let o = cam.project(DVec3::ZERO, &ps).unwrap();
            assert!((o - cam.principal_point()).length() < 1e-9);
        }
    }

    #[test]
    fn side_view_front_goes_right_and_up_is_up() {
        // a = 0: camera on the car's right (−y), looking along +y. The car's
        // front (+x) appears on the right of the image, its roof (+z) above.
        let cam = Camera::new(500, 375).unwrap();
        let ps = pose(0.0, 0.0, 10.0);
        let front = cam.project(DVec3::new(2.0, 0.0, 0.0), &ps).unwrap();
        let roof = cam.project(DVec3::new(0.0, 0.0, 1.0), &ps).unwrap();
        assert!(front.x > 250.0);
        assert!(roof.y < 187.5);
    }

    #[test]
    fn translation_shifts_by_f_tan() {
        let cam = Camera::new(640, 480).unwrap();
        let mut ps = pose(30.0, 1.0, 8.0);
        let p = DVec3::new(0.5, 0.2, 0.1);
        let a = cam.project(p, &ps).unwrap();
        ps.u = 0.2;
        ps.v = -0.1;
        let b = cam.project(p, &ps).unwrap();
        let f = cam.focal();
        assert!((b.x - a.x - f.x * 0.2f64.tan()).abs() < 1e-9);
        assert!((b.y - a.y - f.y * (-0.1f64).tan()).abs() < 1e-9);
    }

    /// The space of a camera spans its image from the principal point: the
    /// paper's camera gets the paper's `u` range, KITTI's an asymmetric one
    /// (its principal point is not the centre); the image's corners are the
    /// ends of the ranges.
    #[test]
    fn a_cameras_pose_space_spans_its_image() {
        use crate::pose::{Dim, PoseSpace};
        let paper = Camera::new(500, 375).unwrap();
        let s = PoseSpace::for_camera(&paper, [4.0, 50.0]).unwrap();
        let u = s.root().get(Dim::U);
        assert!(
            (u.lo() + 27.5f64.to_radians()).abs() < 1e-12
                && (u.hi() - 27.5f64.to_radians()).abs() < 1e-12
        );
        assert_eq!(s.resolution(), PoseSpace::default().resolution());
        let kitti = Camera::pinhole(1242, 375, 707.0493, 707.0493, 604.0814, 180.5066).unwrap();
        let s = PoseSpace::for_camera(&kitti, [4.0, 60.0]).unwrap();
        let (u, v) = (s.root().get(Dim::U), s.root().get(Dim::V));
        let at = |tu: f64, tv: f64| {
            let ps = Pose { azimuth: 0.0, elevation: 0.0, tilt: 0.0, depth: 10.0, u: tu, v: tv };
            kitti.project(DVec3::ZERO, &ps).unwrap()
        };
        let tl = at(u.lo(), v.lo());
        let br = at(u.hi(), v.hi());
        assert!(
            tl.length() < 1e-9 && (br - DVec2::new(1242.0, 375.0)).length() < 1e-9,
            "{tl} {br}"
        );
        assert!(u.hi() + u.lo() > 0.0, "cx = 604 < W/2: more of the image lies right of it");
        assert!(
            s.leaf_counts()[Dim::U as usize] > PoseSpace::default().leaf_counts()[Dim::U as usize]
        );
        assert!(PoseSpace::for_camera(&kitti, [0.0, 60.0]).is_err());
        assert!(PoseSpace::for_camera(&kitti, [60.0, 4.0]).is_err());
    }

    /// A pinhole camera with its own focal lengths and principal point
    /// projects by them; the paper's camera is the pinhole camera of its
    /// field of view; scaling the image scales the projection.
    #[test]
    fn pinhole_cameras_project_by_their_intrinsics() {
        let p = DVec3::new(0.5, 0.2, 0.1);
        let ps = Pose { u: 0.05, v: -0.02, ..pose(30.0, 1.0, 8.0) };
        let paper = Camera::new(640, 480).unwrap();
        let f = paper.focal().x;
        let same = Camera::pinhole(640, 480, f, f, 320.0, 240.0).unwrap();
        assert_eq!(paper.project(p, &ps), same.project(p, &ps));
        let kitti = Camera::pinhole(1242, 375, 707.0493, 700.0, 604.0814, 180.5066).unwrap();
        let c = Camera::to_camera(p, &ps);
        let q = kitti.project(p, &ps).unwrap();
        assert!((q.x - (604.0814 + 707.0493 * (c.x / c.z + ps.u.tan()))).abs() < 1e-9);
        assert!((q.y - (180.5066 + 700.0 * (c.y / c.z + ps.v.tan()))).abs() < 1e-9);
        let big = kitti.scaled(2.0).unwrap();
        assert_eq!((big.width(), big.height()), (2484, 750));
        assert!((big.project(p, &ps).unwrap() - 2.0 * q).length() < 1e-9);
        assert!(Camera::pinhole(10, 10, 0.0, 1.0, 5.0, 5.0).is_err());
        assert!(Camera::pinhole(10, 10, 1.0, f64::NAN, 5.0, 5.0).is_err());
        assert!(Camera::pinhole(10, 10, 1.0, 1.0, f64::INFINITY, 5.0).is_err());
        assert!(kitti.scaled(0.0).is_err());
    }

    #[test]
    fn direction_matches_finite_difference() {
        let cam = Camera::new(500, 375).unwrap();
        let mut ps = pose(37.0, 1.5, 7.0);
        ps.tilt = 0.1;
        let p = DVec3::new(1.0, 0.5, -0.3);
        let e = DVec3::new(0.3, -0.8, 0.5).normalize();
        let t = cam.project_direction(p, e, &ps).unwrap().normalize();
        let h = 1e-6;
        let fd = (cam.project(p + h * e, &ps).unwrap() - cam.project(p - h * e, &ps).unwrap())
            .normalize();
        assert!((t - fd).length() < 1e-6, "{t} vs {fd}");
    }

    #[test]
    fn zero_size_is_an_error() {
        assert!(matches!(Camera::new(0, 10), Err(Error::ZeroSizeCamera { .. })));
        assert!(Camera::with_hfov(10, 10, 0.0).is_err());
    }
}
