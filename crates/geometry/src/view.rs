//! A virtual camera turned from a real one to look along a chosen ray (a
//! perspective crop).
//!
//! The paper's camera looks *at* the object's origin and moves the image
//! by `(f tan u, f tan v)` where a real camera would turn; away from the
//! optical axis that stretches the object by about `tan²` of its angle off
//! the axis. Turning a virtual camera (same centre, same focal lengths,
//! upright: its x axis stays horizontal) until its axis passes through the
//! object brings the object back on the axis, where the paper's projection
//! is exact; an image is then resampled into the virtual camera by the
//! homography `K · M · K_v⁻¹` (`M` the rotation from the virtual frame to
//! the real one).

use glam::{DMat3, DVec2, DVec3};

use crate::{Camera, Error, Result};

/// A real camera and a virtual one at the same centre turned to look along
/// a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnedView {
    real: Camera,
    view: Camera,
    /// Columns: the virtual camera's x (right), y (down) and z (forward)
    /// axes in the real camera's frame.
    m: DMat3,
}

impl TurnedView {
    /// The virtual camera whose axis is the ray through `pixel` of `real`:
    /// the same image size and focal lengths, its principal point at the
    /// image's centre, its x axis horizontal (perpendicular to the real
    /// camera's y axis).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite pixel.
    pub fn towards_pixel(real: &Camera, pixel: DVec2) -> Result<TurnedView> {
        if !pixel.is_finite() {
            return Err(invalid("pixel", format!("{pixel:?} is not finite")));
        }
        let (f, c) = (real.focal(), real.principal_point());
        Self::towards(real, DVec3::new((pixel.x - c.x) / f.x, (pixel.y - c.y) / f.y, 1.0))
    }

    /// The virtual camera whose axis is the direction `dir` (in the real
    /// camera's frame, `z` forward), as [`TurnedView::towards_pixel`].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a direction that is not finite, not
    /// in front of the camera, or straight up or down.
    pub fn towards(real: &Camera, dir: DVec3) -> Result<TurnedView> {
        if !dir.is_finite() || dir.z <= 0.0 {
            return Err(invalid("direction", format!("{dir:?} is not finite and in front")));
        }
        let z = dir.normalize();
        let horizontal = DVec3::new(z.z, 0.0, -z.x);
        if horizontal.length() < 1e-9 {
            return Err(invalid("direction", "straight up or down".into()));
        }
        let x = horizontal.normalize();
        let y = z.cross(x);
        let (w, h) = (real.width(), real.height());
        let f = real.focal();
        let view = Camera::pinhole(w, h, f.x, f.y, f64::from(w) / 2.0, f64::from(h) / 2.0)?;
        Ok(TurnedView { real: *real, view, m: DMat3::from_cols(x, y, z) })
    }

    /// The same turn seen by a virtual camera of another image size (its
    /// principal point at that image's centre): a perspective crop.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an empty size.
    pub fn with_view_size(&self, width: u32, height: u32) -> Result<TurnedView> {
        let f = self.view.focal();
        let view = Camera::pinhole(
            width,
            height,
            f.x,
            f.y,
            f64::from(width) / 2.0,
            f64::from(height) / 2.0,
        )?;
        Ok(TurnedView { view, ..*self })
    }

    /// The real camera.
    pub fn real(&self) -> &Camera {
        &self.real
    }

    /// The virtual camera.
    pub fn view(&self) -> &Camera {
        &self.view
    }

    /// The rotation taking virtual-camera coordinates to real-camera ones.
    pub fn to_real_rotation(&self) -> DMat3 {
        self.m
    }

    /// The real image point of a virtual one (`None` when its ray points
    /// behind the real camera).
    pub fn to_real(&self, p: DVec2) -> Option<DVec2> {
        map(&self.view, &self.real, self.m, p)
    }

    /// The virtual image point of a real one (`None` when its ray points
    /// behind the virtual camera).
    pub fn to_view(&self, p: DVec2) -> Option<DVec2> {
        map(&self.real, &self.view, self.m.transpose(), p)
    }

    /// The extent in the virtual image of a real box `[x0, y0, x1, y1]`
    /// (its border sampled, 16 points a side), or `None` if part of it
    /// lies behind the virtual camera.
    pub fn box_to_view(&self, b: [f64; 4]) -> Option<[f64; 4]> {
        let mut out = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for k in 0..=16 {
            let t = f64::from(k) / 16.0;
            let (x, y) = (b[0] + t * (b[2] - b[0]), b[1] + t * (b[3] - b[1]));
            for p in [[x, b[1]], [x, b[3]], [b[0], y], [b[2], y]] {
                let q = self.to_view(DVec2::new(p[0], p[1]))?;
                out = [out[0].min(q.x), out[1].min(q.y), out[2].max(q.x), out[3].max(q.y)];
            }
        }
        Some(out)
    }
}

/// Through the ray of `p` in `from`, rotated by `r` into `to`'s frame.
fn map(from: &Camera, to: &Camera, r: DMat3, p: DVec2) -> Option<DVec2> {
    let (f, c) = (from.focal(), from.principal_point());
    let d = r * DVec3::new((p.x - c.x) / f.x, (p.y - c.y) / f.y, 1.0);
    if d.z <= 0.0 {
        return None;
    }
    let (g, e) = (to.focal(), to.principal_point());
    Some(DVec2::new(e.x + g.x * d.x / d.z, e.y + g.y * d.y / d.z))
}

fn invalid(what: &str, message: String) -> Error {
    Error::InvalidParameter { what: what.into(), message }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose;

    fn kitti_like() -> Camera {
        Camera::pinhole(1242, 375, 721.5, 721.5, 609.6, 172.9).unwrap()
    }

    #[test]
    fn the_ray_of_the_chosen_pixel_becomes_the_axis_and_maps_round_trip() {
        let real = kitti_like();
        let v = TurnedView::towards_pixel(&real, DVec2::new(1100.0, 250.0)).unwrap();
        let centre = v.view().principal_point();
        assert!((v.to_real(centre).unwrap() - DVec2::new(1100.0, 250.0)).length() < 1e-9);
        for p in [[0.0, 0.0], [600.0, 180.0], [1241.0, 374.0]] {
            let p = DVec2::new(p[0], p[1]);
            let q = v.to_real(v.to_view(p).unwrap()).unwrap();
            assert!((q - p).length() < 1e-9, "{p} → {q}");
        }
        // Upright: the virtual x axis has no vertical component.
        assert!(v.to_real_rotation().x_axis.y.abs() < 1e-15);
        // Facing the principal point, the view is the real camera's
        // (up to where the principal point sits).
        let same = TurnedView::towards_pixel(&real, real.principal_point()).unwrap();
        let d = same.to_view(DVec2::new(100.0, 50.0)).unwrap() - DVec2::new(100.0, 50.0);
        assert!((d - (centre - real.principal_point())).length() < 1e-9);
    }

    #[test]
    fn an_object_on_the_turned_axis_projects_as_the_real_camera_sees_it() {
        // A point set around an object centre far off the real axis: seen
        // by the virtual camera turned towards that centre with the paper's
        // pose (u = v = 0), every point lands, mapped back, exactly where
        // the real camera sees it.
        let real = kitti_like();
        let centre = DVec3::new(-9.0, 0.9, 14.0); // 33° left, below the axis
        let v = TurnedView::towards(&real, centre).unwrap();
        let (yaw, depth) = (3.0f64, centre.x.hypot(centre.z));
        let pose = Pose { azimuth: yaw, elevation: centre.y, tilt: 0.0, depth, u: 0.0, v: 0.0 };
        // The object frame: x along the car, y left, z up; yaw measured as
        // in `Pose`: the camera at azimuth `a` sees the object's frame
        // turned by `a` about the vertical.
        let rot = Camera::rotation(&pose); // object → virtual camera
        for p in [[2.0, 0.8, 0.6], [-2.1, -0.9, -0.7], [0.0, 0.0, 0.0], [1.0, -0.5, 0.7]] {
            let p = DVec3::new(p[0], p[1], p[2]);
            let in_view = v.view().project(p, &pose).unwrap();
            // The same point in the real camera's frame.
            let cv = rot * p + DVec3::new(0.0, 0.0, centre.length());
            let cr = v.to_real_rotation() * cv;
            let f = real.focal();
            let pp = real.principal_point();
            let expect = DVec2::new(pp.x + f.x * cr.x / cr.z, pp.y + f.y * cr.y / cr.z);
            let got = v.to_real(in_view).unwrap();
            assert!((got - expect).length() < 1e-6, "{p}: {got} vs {expect}");
        }
    }

    #[test]
    fn boxes_map_to_their_extent_and_bad_rays_are_errors() {
        let real = kitti_like();
        let v = TurnedView::towards_pixel(&real, DVec2::new(1000.0, 200.0)).unwrap();
        let b = v.box_to_view([950.0, 150.0, 1050.0, 250.0]).unwrap();
        let c = v.view().principal_point();
        assert!(b[0] < c.x && c.x < b[2] && b[1] < c.y && c.y < b[3], "{b:?}");
        // A smaller view of the same turn: the box, at the same scale, still
        // around the new centre.
        let small = v.with_view_size(300, 200).unwrap();
        let bs = small.box_to_view([950.0, 150.0, 1050.0, 250.0]).unwrap();
        assert!((bs[2] - bs[0] - (b[2] - b[0])).abs() < 1e-9);
        assert!(bs[0] < 150.0 && 150.0 < bs[2] && bs[1] < 100.0 && 100.0 < bs[3], "{bs:?}");
        assert!(v.with_view_size(0, 10).is_err());
        assert!(TurnedView::towards_pixel(&real, DVec2::new(f64::NAN, 0.0)).is_err());
        assert!(TurnedView::towards(&real, DVec3::new(0.0, 0.0, -1.0)).is_err());
        assert!(TurnedView::towards(&real, DVec3::new(0.0, 1.0, 1e-12)).is_err());
    }
}
