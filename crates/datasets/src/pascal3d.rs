//! PASCAL3D+ (release 1.1): the `record` of `Annotations/car_pascal/*.mat`,
//! its writer, the toolkit's projection `project_3d`, and the conversion of
//! a viewpoint to the paper's pose and back (specs/07 §2–3).

use std::path::Path;

use geometry::Pose;
use glam::{DMat3, DVec2, DVec3};

use crate::error::{format, read, Error, Result};
use crate::mat::{read_mat, write_mat, MatValue};

/// `record.objects(k).viewpoint` (angles in degrees, as in the file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewpoint {
    /// Azimuth, degrees.
    pub azimuth: f64,
    /// Elevation, degrees.
    pub elevation: f64,
    /// In-plane rotation, degrees.
    pub theta: f64,
    /// Distance of the camera from the object's origin, CAD units; 0 when
    /// only the coarse angles were annotated.
    pub distance: f64,
    /// Focal length (usually 1).
    pub focal: f64,
    /// Image x of the object's origin (1-based pixels).
    pub px: f64,
    /// Image y of the object's origin.
    pub py: f64,
    /// Viewport: the focal length in pixels is `viewport · focal`.
    pub viewport: f64,
    /// Coarse azimuth, degrees.
    pub azimuth_coarse: f64,
    /// Coarse elevation, degrees.
    pub elevation_coarse: f64,
}

impl Viewpoint {
    /// Whether the fine viewpoint is there (`distance ≠ 0`).
    pub fn is_fine(&self) -> bool {
        self.distance != 0.0
    }
}

/// One `record.objects(k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct P3dObject {
    /// `class` (`car`, …).
    pub class: String,
    /// `bbox` `[x1, y1, x2, y2]`, 1-based inclusive.
    pub bbox: [f64; 4],
    /// `truncated`.
    pub truncated: bool,
    /// `occluded`.
    pub occluded: bool,
    /// `difficult`.
    pub difficult: bool,
    /// `viewpoint`, if annotated.
    pub viewpoint: Option<Viewpoint>,
    /// `cad_index` (1-based), if given.
    pub cad_index: Option<usize>,
}

/// A PASCAL3D+ annotation `record`.
#[derive(Clone, Debug, PartialEq)]
pub struct P3dRecord {
    /// `filename`.
    pub filename: String,
    /// `imgsize(1)`, the width.
    pub width: u32,
    /// `imgsize(2)`, the height.
    pub height: u32,
    /// `objects`.
    pub objects: Vec<P3dObject>,
}

fn num_field(v: &MatValue, k: usize, name: &str, path: &Path) -> Result<Option<f64>> {
    match v.field_of(k, name) {
        None => Ok(None),
        Some(x) if x.is_empty() => Ok(None),
        Some(x) => match x.as_scalar() {
            Some(s) if s.is_finite() => Ok(Some(s)),
            _ => Err(format(
                path,
                format!(
                    "objects({}).{name} is a {} of {:?}, expected a number",
                    k + 1,
                    x.kind(),
                    x.dims()
                ),
            )),
        },
    }
}

impl P3dRecord {
    /// Decodes a record from the bytes of its `.mat` file.
    ///
    /// # Errors
    /// [`Error::Mat`] if the file does not decode, [`Error::Format`] for a
    /// missing `record`, `objects` or `imgsize`, or a field of the wrong
    /// type.
    pub fn from_mat(bytes: &[u8], path: &Path) -> Result<P3dRecord> {
        let vars =
            read_mat(bytes).map_err(|error| Error::Mat { path: path.to_path_buf(), error })?;
        let rec = vars
            .iter()
            .find(|(n, _)| n == "record")
            .map(|(_, v)| v)
            .ok_or_else(|| format(path, "no variable `record`"))?;
        if !matches!(rec, MatValue::Struct { .. }) {
            return Err(format(path, format!("`record` is a {}, expected a struct", rec.kind())));
        }
        let size = rec
            .field("imgsize")
            .and_then(MatValue::numbers)
            .ok_or_else(|| format(path, "record.imgsize missing"))?;
        if size.len() < 2 || size.iter().take(2).any(|s| !(1.0..1e6).contains(s)) {
            return Err(format(path, format!("record.imgsize {size:?}")));
        }
        let objs = rec.field("objects").ok_or_else(|| format(path, "record.objects missing"))?;
        let n = match objs {
            MatValue::Struct { .. } => objs.len(),
            o if o.is_empty() => 0,
            o => return Err(format(path, format!("record.objects is a {}", o.kind()))),
        };
        let mut objects = Vec::with_capacity(n);
        for k in 0..n {
            let class = objs
                .field_of(k, "class")
                .and_then(MatValue::as_str)
                .ok_or_else(|| format(path, format!("objects({}).class is not text", k + 1)))?
                .to_string();
            let bbox = objs.field_of(k, "bbox").and_then(MatValue::numbers).unwrap_or(&[]);
            let bbox: [f64; 4] = bbox.try_into().map_err(|_| {
                format(path, format!("objects({}).bbox has {} numbers", k + 1, bbox.len()))
            })?;
            let flag = |name: &str| -> Result<bool> {
                Ok(num_field(objs, k, name, path)?.unwrap_or(0.0) != 0.0)
            };
            let viewpoint = match objs.field_of(k, "viewpoint") {
                Some(vp @ MatValue::Struct { .. }) if !vp.is_empty() => {
                    let g = |name: &str, default: f64| -> Result<f64> {
                        Ok(num_field(vp, 0, name, path)
                            .map_err(|_| {
                                format(
                                    path,
                                    format!("objects({}).viewpoint.{name} is not a number", k + 1),
                                )
                            })?
                            .unwrap_or(default))
                    };
                    Some(Viewpoint {
                        azimuth: g("azimuth", 0.0)?,
                        elevation: g("elevation", 0.0)?,
                        theta: g("theta", 0.0)?,
                        distance: g("distance", 0.0)?,
                        focal: g("focal", 1.0)?,
                        px: g("px", 0.5 * (bbox[0] + bbox[2]))?,
                        py: g("py", 0.5 * (bbox[1] + bbox[3]))?,
                        viewport: g("viewport", 2000.0)?,
                        azimuth_coarse: g("azimuth_coarse", 0.0)?,
                        elevation_coarse: g("elevation_coarse", 0.0)?,
                    })
                }
                _ => None,
            };
            let cad_index = num_field(objs, k, "cad_index", path)?
                .map(|c| {
                    if c >= 1.0 && c.fract() == 0.0 {
                        Ok(c as usize)
                    } else {
                        Err(format(path, format!("objects({}).cad_index {c}", k + 1)))
                    }
                })
                .transpose()?;
            objects.push(P3dObject {
                class,
                bbox,
                truncated: flag("truncated")?,
                occluded: flag("occluded")?,
                difficult: flag("difficult")?,
                viewpoint,
                cad_index,
            });
        }
        Ok(P3dRecord {
            filename: rec.field("filename").and_then(MatValue::as_str).unwrap_or("").to_string(),
            width: size[0] as u32,
            height: size[1] as u32,
            objects,
        })
    }

    /// Reads a record file.
    ///
    /// # Errors
    /// [`Error::Missing`], or those of [`P3dRecord::from_mat`].
    pub fn read(path: &Path) -> Result<P3dRecord> {
        P3dRecord::from_mat(&read(path, "PASCAL3D+ annotation")?, path)
    }

    /// The `.mat` bytes of the record (variable `record`, compressed).
    pub fn to_mat(&self) -> Vec<u8> {
        let objects: Vec<Vec<(&str, MatValue)>> = self
            .objects
            .iter()
            .map(|o| {
                let vp = match &o.viewpoint {
                    Some(v) => MatValue::record(vec![
                        ("azimuth_coarse", MatValue::scalar(v.azimuth_coarse)),
                        ("elevation_coarse", MatValue::scalar(v.elevation_coarse)),
                        ("azimuth", MatValue::scalar(v.azimuth)),
                        ("elevation", MatValue::scalar(v.elevation)),
                        ("distance", MatValue::scalar(v.distance)),
                        ("focal", MatValue::scalar(v.focal)),
                        ("px", MatValue::scalar(v.px)),
                        ("py", MatValue::scalar(v.py)),
                        ("theta", MatValue::scalar(v.theta)),
                        ("viewport", MatValue::scalar(v.viewport)),
                    ]),
                    None => MatValue::doubles(vec![0, 0], vec![]),
                };
                vec![
                    ("class", MatValue::text(&o.class)),
                    ("bbox", MatValue::doubles(vec![1, 4], o.bbox.to_vec())),
                    ("truncated", MatValue::scalar(f64::from(u8::from(o.truncated)))),
                    ("occluded", MatValue::scalar(f64::from(u8::from(o.occluded)))),
                    ("difficult", MatValue::scalar(f64::from(u8::from(o.difficult)))),
                    ("viewpoint", vp),
                    (
                        "cad_index",
                        o.cad_index.map_or_else(
                            || MatValue::doubles(vec![0, 0], vec![]),
                            |c| MatValue::scalar(c as f64),
                        ),
                    ),
                ]
            })
            .collect();
        let objects = if objects.is_empty() {
            MatValue::doubles(vec![0, 0], vec![])
        } else {
            MatValue::struct_row(objects)
        };
        let rec = MatValue::record(vec![
            ("filename", MatValue::text(&self.filename)),
            (
                "imgsize",
                MatValue::doubles(vec![1, 3], vec![self.width as f64, self.height as f64, 3.0]),
            ),
            ("database", MatValue::text("PASCAL VOC2011 (synthetic)")),
            ("objects", objects),
        ]);
        write_mat(&[("record", &rec)], true)
    }
}

/// The toolkit's `project_3d(x3d, object)`: CAD points to 1-based image
/// coordinates (`None` if `distance == 0`).
pub fn project_3d(points: &[DVec3], vp: &Viewpoint) -> Option<Vec<DVec2>> {
    if vp.distance == 0.0 {
        return None;
    }
    let (a, e, t) = (vp.azimuth.to_radians(), vp.elevation.to_radians(), vp.theta.to_radians());
    let d = vp.distance;
    let c = DVec3::new(d * e.cos() * a.sin(), -d * e.cos() * a.cos(), d * e.sin());
    let (a2, e2) = (-a, -(std::f64::consts::FRAC_PI_2 - e));
    // glam matrices are column-major: from_cols of the rows' transposes.
    let rz = DMat3::from_cols(
        DVec3::new(a2.cos(), a2.sin(), 0.0),
        DVec3::new(-a2.sin(), a2.cos(), 0.0),
        DVec3::Z,
    );
    let rx = DMat3::from_cols(
        DVec3::X,
        DVec3::new(0.0, e2.cos(), e2.sin()),
        DVec3::new(0.0, -e2.sin(), e2.cos()),
    );
    let r = rx * rz;
    let mf = vp.viewport * vp.focal;
    Some(
        points
            .iter()
            .map(|&p| {
                let q = r * (p - c);
                let (x, y, w) = (mf * q.x, mf * q.y, -q.z);
                let (x, y) = (x / w, y / w);
                let (s, co) = t.sin_cos();
                let (x, y) = (co * x - s * y, s * x + co * y);
                DVec2::new(x + vp.px, -y + vp.py)
            })
            .collect(),
    )
}

/// How PASCAL3D+ viewpoints map to the paper's poses.
///
/// The camera-centre formula is the same in both (`C = (d cos e sin a,
/// −d cos e cos a, d sin e)` against `(d sin a, −d cos a, b)`), so the
/// conversion is a change of object frame and of focal length:
///
/// - PASCAL3D+'s CAD cars face −y (azimuth 0 is the frontal view, 90° the
///   car's right side… as the dataset's coarse bins name them), ours face
///   +x (`docs/conventions.md`): the frames differ by a quarter turn about
///   z, `p = (−q_y, q_x, q_z)·s`, and the paper's azimuth is
///   `a_p3d + azimuth_offset_deg` with offset **+90°** (tested by
///   projecting the same points both ways).
/// - `s` = `metres_per_cad_unit` turns CAD units into metres.
/// - The paper's camera has the fixed field of view `hfov` (55°):
///   `f = (W/2)/tan(hfov/2)` pixels, while PASCAL3D+'s is
///   `viewport·focal`. The distance is rescaled so that the object keeps
///   its image size: slant distance `D = f·s·distance/(viewport·focal)`,
///   depth `d = D cos e`, height `b = D sin e`. When `viewport·focal = f`
///   the two projections coincide exactly.
/// - `u = atan((px − ½ − W/2)/f)`, `v = atan((py − ½ − H/2)/f)` (1-based
///   pixel centres at integers, ours at `i + ½`), and tilt `c = θ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseConversion {
    /// Metres per CAD unit.
    pub metres_per_cad_unit: f64,
    /// Added to PASCAL3D+'s azimuth to give the paper's, degrees.
    pub azimuth_offset_deg: f64,
    /// The paper's horizontal field of view, radians.
    pub hfov: f64,
}

impl Default for PoseConversion {
    fn default() -> Self {
        PoseConversion {
            metres_per_cad_unit: 1.0,
            azimuth_offset_deg: 90.0,
            hfov: 55f64.to_radians(),
        }
    }
}

impl PoseConversion {
    /// The scale for a CAD model whose real car is `car_length_m` long.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a mesh without length or a bad length.
    pub fn for_cad(mesh: &geometry::TriMesh, car_length_m: f64) -> Result<PoseConversion> {
        let (lo, hi) = mesh.bounding_box();
        // The CAD car's length is along y (it faces −y).
        let l = hi.y - lo.y;
        if !(l > 0.0 && car_length_m > 0.0 && car_length_m.is_finite()) {
            return Err(Error::InvalidParameter {
                what: "CAD scale",
                message: format!("CAD length {l}, car length {car_length_m}"),
            });
        }
        Ok(PoseConversion { metres_per_cad_unit: car_length_m / l, ..PoseConversion::default() })
    }

    fn focal(&self, width: u32) -> f64 {
        (width as f64 / 2.0) / (self.hfov / 2.0).tan()
    }

    /// A CAD point in the paper's object frame (metres).
    pub fn cad_to_object(&self, q: DVec3) -> DVec3 {
        let o = self.azimuth_offset_deg.to_radians();
        // Rotation about z by the offset, then the scale.
        let (s, c) = o.sin_cos();
        DVec3::new(c * q.x - s * q.y, s * q.x + c * q.y, q.z) * self.metres_per_cad_unit
    }

    /// The paper's pose of a fine viewpoint in a `width × height` image.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a coarse-only viewpoint
    /// (`distance == 0`) or non-finite values.
    pub fn to_pose(&self, vp: &Viewpoint, width: u32, height: u32) -> Result<Pose> {
        if !vp.is_fine() {
            return Err(Error::InvalidParameter {
                what: "viewpoint",
                message: "coarse only (distance 0)".into(),
            });
        }
        let f = self.focal(width);
        let slant = f * self.metres_per_cad_unit * vp.distance / (vp.viewport * vp.focal);
        let e = vp.elevation.to_radians();
        let pose = Pose {
            azimuth: Pose::wrap_angle((vp.azimuth + self.azimuth_offset_deg).to_radians()),
            elevation: slant * e.sin(),
            tilt: vp.theta.to_radians(),
            depth: slant * e.cos(),
            u: ((vp.px - 0.5 - width as f64 / 2.0) / f).atan(),
            v: ((vp.py - 0.5 - height as f64 / 2.0) / f).atan(),
        };
        if !pose.to_array().iter().all(|x| x.is_finite()) || pose.depth <= 0.0 {
            return Err(Error::InvalidParameter {
                what: "viewpoint",
                message: format!("{vp:?} gives {pose:?}"),
            });
        }
        Ok(pose)
    }

    /// The viewpoint of a pose (inverse of [`PoseConversion::to_pose`]),
    /// with the given `focal` and `viewport` (write `viewport·focal =
    /// (W/2)/tan(hfov/2)` to make `project_3d` agree exactly with the
    /// paper's camera). The coarse angles are the fine ones.
    pub fn to_viewpoint(
        &self,
        pose: &Pose,
        width: u32,
        height: u32,
        focal: f64,
        viewport: f64,
    ) -> Viewpoint {
        let f = self.focal(width);
        let slant = pose.depth.hypot(pose.elevation);
        let az = (pose.azimuth.to_degrees() - self.azimuth_offset_deg).rem_euclid(360.0);
        let el = pose.elevation.atan2(pose.depth).to_degrees();
        Viewpoint {
            azimuth: az,
            elevation: el,
            theta: pose.tilt.to_degrees(),
            distance: slant * viewport * focal / (f * self.metres_per_cad_unit),
            focal,
            px: f * pose.u.tan() + width as f64 / 2.0 + 0.5,
            py: f * pose.v.tan() + height as f64 / 2.0 + 0.5,
            viewport,
            azimuth_coarse: az,
            elevation_coarse: el,
        }
    }

    /// The viewport for which `project_3d` and the paper's camera agree
    /// exactly (with focal 1).
    pub fn exact_viewport(&self, width: u32) -> f64 {
        self.focal(width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Camera;

    fn rng(seed: &mut u64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The azimuth offset, the tilt sign and the (u, v) mapping, determined
    /// by projecting the same CAD points with the toolkit's `project_3d`
    /// and with the paper's camera at the converted pose: with
    /// `viewport·focal = f` the two agree to 1e-6 px; with any other offset
    /// they do not.
    #[test]
    fn the_cad_front_becomes_our_front() {
        let conv = PoseConversion::default();
        let front = conv.cad_to_object(DVec3::new(0.0, -1.0, 0.0));
        assert!((front - DVec3::X).length() < 1e-12, "{front}");
        let right = conv.cad_to_object(DVec3::new(-1.0, 0.0, 0.0));
        assert!((right + DVec3::Y).length() < 1e-12, "{right}");
        // PASCAL3D+'s frontal view (azimuth 0) is the paper's a = 90°.
        let vp = Viewpoint {
            azimuth: 0.0,
            elevation: 10.0,
            theta: 0.0,
            distance: 5.0,
            focal: 1.0,
            px: 250.0,
            py: 180.0,
            viewport: 2000.0,
            azimuth_coarse: 0.0,
            elevation_coarse: 0.0,
        };
        assert!((conv.to_pose(&vp, 500, 375).unwrap().azimuth.to_degrees() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn project_3d_and_the_paper_camera_agree_at_the_converted_pose() {
        let (w, h) = (500u32, 375u32);
        let cam = Camera::new(w, h).unwrap();
        let mut s = 42u64;
        for round in 0..300 {
            let conv = PoseConversion {
                metres_per_cad_unit: 0.5 + 4.0 * rng(&mut s),
                ..PoseConversion::default()
            };
            let vp = Viewpoint {
                azimuth: 360.0 * rng(&mut s),
                elevation: 40.0 * rng(&mut s) - 5.0,
                theta: 20.0 * rng(&mut s) - 10.0,
                distance: 3.0 + 10.0 * rng(&mut s),
                focal: 1.0,
                px: 100.0 + 300.0 * rng(&mut s),
                py: 80.0 + 200.0 * rng(&mut s),
                viewport: conv.exact_viewport(w),
                azimuth_coarse: 0.0,
                elevation_coarse: 0.0,
            };
            let pts: Vec<DVec3> = (0..20)
                .map(|_| DVec3::new(rng(&mut s) - 0.5, rng(&mut s) - 0.5, 0.4 * rng(&mut s) - 0.2))
                .collect();
            let theirs = project_3d(&pts, &vp).unwrap();
            let pose = conv.to_pose(&vp, w, h).unwrap();
            for (q, t) in pts.iter().zip(&theirs) {
                let ours = cam.project(conv.cad_to_object(*q), &pose).unwrap();
                // 1-based pixel centres at integers, ours at i + ½.
                let diff = (ours - (*t - DVec2::splat(0.5))).length();
                assert!(diff < 1e-6, "round {round}: {ours} vs {t} ({diff} px)");
            }
            // The CAD car faces −y; with its front mapped to our +x, any
            // other azimuth offset breaks the agreement.
            for offset in [-90.0, 0.0, 180.0] {
                let wrong = PoseConversion { azimuth_offset_deg: offset, ..conv };
                let pose = wrong.to_pose(&vp, w, h).unwrap();
                let worst = pts
                    .iter()
                    .zip(&theirs)
                    .map(|(q, t)| {
                        (cam.project(conv.cad_to_object(*q), &pose).unwrap()
                            - (*t - DVec2::splat(0.5)))
                        .length()
                    })
                    .fold(0.0, f64::max);
                assert!(worst > 1.0, "round {round}: offset {offset}° also agrees ({worst} px)");
            }
        }
    }

    #[test]
    fn viewpoints_and_poses_round_trip() {
        let conv = PoseConversion { metres_per_cad_unit: 2.0, ..PoseConversion::default() };
        let mut s = 7u64;
        for _ in 0..500 {
            let pose = Pose {
                azimuth: Pose::wrap_angle(7.0 * rng(&mut s) - 3.5),
                elevation: 3.0 * rng(&mut s),
                tilt: 0.2 * rng(&mut s) - 0.1,
                depth: 4.0 + 46.0 * rng(&mut s),
                u: 0.9 * rng(&mut s) - 0.45,
                v: 0.9 * rng(&mut s) - 0.45,
            };
            for viewport in [2000.0, conv.exact_viewport(640)] {
                let vp = conv.to_viewpoint(&pose, 640, 480, 1.0, viewport);
                let back = conv.to_pose(&vp, 640, 480).unwrap();
                // The azimuth compared on the circle (±π are one angle),
                // every other parameter as a number: all within 1e-9.
                let da = Pose::wrap_angle(back.azimuth - pose.azimuth).abs();
                let d = (back.to_array().iter().zip(pose.to_array()))
                    .skip(1)
                    .map(|(a, b)| (a - b).abs())
                    .fold(da, f64::max);
                assert!(d < 1e-9, "{pose:?} → {vp:?} → {back:?}");
            }
        }
        let coarse = Viewpoint {
            distance: 0.0,
            ..conv.to_viewpoint(
                &Pose { azimuth: 0.0, elevation: 1.0, tilt: 0.0, depth: 5.0, u: 0.0, v: 0.0 },
                10,
                10,
                1.0,
                2000.0,
            )
        };
        assert!(conv.to_pose(&coarse, 10, 10).is_err());
    }
}
