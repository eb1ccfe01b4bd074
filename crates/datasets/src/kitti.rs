//! The KITTI object benchmark: `label_2/*.txt` (one object a line, 15
//! fields, a 16th score in result files), `calib/*.txt` (`P0`–`P3`,
//! `R0_rect`, `Tr_velo_to_cam`, `Tr_imu_to_velo`), `image_2/*.png`, and the
//! devkit's Easy / Moderate / Hard rules.
//!
//! Parsers take text and name the line (and the field) that is wrong; the
//! file readers add the path. Writers give back what the parsers read.

use std::path::{Path, PathBuf};

use geometry::{Camera, Pose};
use glam::DVec3;
use image::RgbImage;

use crate::error::{io, Error, Result};

/// The `type` field of a KITTI object (serde writes the devkit's name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ObjectType {
    /// `Car`.
    Car,
    /// `Van`.
    Van,
    /// `Truck`.
    Truck,
    /// `Pedestrian`.
    Pedestrian,
    /// `Person_sitting`.
    #[serde(rename = "Person_sitting")]
    PersonSitting,
    /// `Cyclist`.
    Cyclist,
    /// `Tram`.
    Tram,
    /// `Misc`.
    Misc,
    /// `DontCare`: a region to ignore (its other fields are −1 / −10).
    DontCare,
}

impl ObjectType {
    /// Every type, in the devkit's order.
    pub const ALL: [ObjectType; 9] = [
        ObjectType::Car,
        ObjectType::Van,
        ObjectType::Truck,
        ObjectType::Pedestrian,
        ObjectType::PersonSitting,
        ObjectType::Cyclist,
        ObjectType::Tram,
        ObjectType::Misc,
        ObjectType::DontCare,
    ];

    /// The name in the files.
    pub fn name(self) -> &'static str {
        match self {
            ObjectType::Car => "Car",
            ObjectType::Van => "Van",
            ObjectType::Truck => "Truck",
            ObjectType::Pedestrian => "Pedestrian",
            ObjectType::PersonSitting => "Person_sitting",
            ObjectType::Cyclist => "Cyclist",
            ObjectType::Tram => "Tram",
            ObjectType::Misc => "Misc",
            ObjectType::DontCare => "DontCare",
        }
    }

    /// The type of a name.
    pub fn from_name(s: &str) -> Option<ObjectType> {
        ObjectType::ALL.into_iter().find(|t| t.name() == s)
    }
}

/// One line of a `label_2` file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KittiObject {
    /// The class.
    pub kind: ObjectType,
    /// Fraction of the object outside the image, 0–1.
    pub truncated: f64,
    /// 0 fully visible, 1 partly occluded, 2 largely occluded, 3 unknown.
    pub occluded: i32,
    /// The observation angle `α` in `[−π, π]`: the yaw seen along the
    /// viewing ray.
    pub alpha: f64,
    /// The 2-D box `[x1, y1, x2, y2]`, 0-based pixels.
    pub bbox: [f64; 4],
    /// Height, width, length of the 3-D box, metres.
    pub dimensions: [f64; 3],
    /// The bottom centre of the 3-D box in camera coordinates (x right, y
    /// down, z forward), metres.
    pub location: [f64; 3],
    /// Yaw about the camera's y axis in `[−π, π]`; 0 = the object's front
    /// along +x.
    pub rotation_y: f64,
    /// A detection's confidence (result files only).
    pub score: Option<f64>,
}

/// The devkit's difficulty classes (`evaluate_object.cpp`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Difficulty {
    /// Box height ≥ 40 px, fully visible, truncation ≤ 0.15.
    Easy,
    /// Box height ≥ 25 px, occlusion ≤ 1, truncation ≤ 0.30.
    Moderate,
    /// Box height ≥ 25 px, occlusion ≤ 2, truncation ≤ 0.50.
    Hard,
}

impl Difficulty {
    /// The three classes, easiest first.
    pub const ALL: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Moderate, Difficulty::Hard];

    /// `(minimum box height px, maximum occlusion, maximum truncation)`.
    pub fn limits(self) -> (f64, i32, f64) {
        match self {
            Difficulty::Easy => (40.0, 0, 0.15),
            Difficulty::Moderate => (25.0, 1, 0.30),
            Difficulty::Hard => (25.0, 2, 0.50),
        }
    }
}

impl KittiObject {
    /// Whether the object counts in a difficulty class (the devkit's rule:
    /// box height, occlusion and truncation within the class's limits).
    /// The classes nest: Easy objects are Moderate and Hard too.
    pub fn fits(&self, d: Difficulty) -> bool {
        let (h, occ, trunc) = d.limits();
        self.kind != ObjectType::DontCare
            && self.bbox[3] - self.bbox[1] >= h
            && self.occluded <= occ
            && self.truncated <= trunc
    }

    /// The easiest class the object fits, if any.
    pub fn difficulty(&self) -> Option<Difficulty> {
        Difficulty::ALL.into_iter().find(|&d| self.fits(d))
    }

    /// The 8 corners of the 3-D box in camera coordinates: the devkit's
    /// order (`computeBox3D`): the bottom face's four corners then the top
    /// face's, each face going (+l/2, +w/2), (+l/2, −w/2), (−l/2, −w/2),
    /// (−l/2, +w/2) in the object's frame before the yaw.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let [h, w, l] = self.dimensions;
        let (s, c) = self.rotation_y.sin_cos();
        let xs = [l / 2.0, l / 2.0, -l / 2.0, -l / 2.0];
        let zs = [w / 2.0, -w / 2.0, -w / 2.0, w / 2.0];
        std::array::from_fn(|k| {
            let (x, z) = (xs[k % 4], zs[k % 4]);
            let y = if k < 4 { 0.0 } else { -h };
            // R_y(θ) = [c 0 s; 0 1 0; −s 0 c].
            [
                c * x + s * z + self.location[0],
                y + self.location[1],
                -s * x + c * z + self.location[2],
            ]
        })
    }
}

/// A parse error at a line.
fn bad_line(line: usize, message: impl Into<String>) -> String {
    format!("line {line}: {}", message.into())
}

/// Parses a `label_2` text: 15 fields a line (16 with a score); blank
/// lines are skipped.
///
/// # Errors
/// A message naming the line and the field: an unknown type, a field that
/// is not a finite number, a wrong field count, an inverted box.
pub fn parse_labels(text: &str) -> std::result::Result<Vec<KittiObject>, String> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let f: Vec<&str> = raw.split_whitespace().collect();
        if f.is_empty() {
            continue;
        }
        if f.len() != 15 && f.len() != 16 {
            return Err(bad_line(line, format!("{} fields (15, or 16 with a score)", f.len())));
        }
        let kind = ObjectType::from_name(f[0])
            .ok_or_else(|| bad_line(line, format!("unknown type {:?}", f[0])))?;
        const NAMES: [&str; 16] = [
            "type",
            "truncated",
            "occluded",
            "alpha",
            "x1",
            "y1",
            "x2",
            "y2",
            "height",
            "width",
            "length",
            "x",
            "y",
            "z",
            "rotation_y",
            "score",
        ];
        let num = |i: usize| -> std::result::Result<f64, String> {
            f[i].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                bad_line(line, format!("{} {:?} is not a finite number", NAMES[i], f[i]))
            })
        };
        let occ = num(2)?;
        if occ.fract() != 0.0 || !(-1.0..=3.0).contains(&occ) {
            return Err(bad_line(line, format!("occluded {occ} (an integer −1…3)")));
        }
        let bbox = [num(4)?, num(5)?, num(6)?, num(7)?];
        if kind != ObjectType::DontCare && (bbox[2] < bbox[0] || bbox[3] < bbox[1]) {
            return Err(bad_line(line, format!("box {bbox:?} is inverted")));
        }
        out.push(KittiObject {
            kind,
            truncated: num(1)?,
            occluded: occ as i32,
            alpha: num(3)?,
            bbox,
            dimensions: [num(8)?, num(9)?, num(10)?],
            location: [num(11)?, num(12)?, num(13)?],
            rotation_y: num(14)?,
            score: if f.len() == 16 { Some(num(15)?) } else { None },
        });
    }
    Ok(out)
}

/// Writes objects in the `label_2` format (two decimals as the devkit
/// writes; a score when the object has one).
pub fn write_labels(objects: &[KittiObject]) -> String {
    let mut s = String::new();
    for o in objects {
        s += &format!(
            "{} {:.2} {} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2}",
            o.kind.name(),
            o.truncated,
            o.occluded,
            o.alpha,
            o.bbox[0],
            o.bbox[1],
            o.bbox[2],
            o.bbox[3],
            o.dimensions[0],
            o.dimensions[1],
            o.dimensions[2],
            o.location[0],
            o.location[1],
            o.location[2],
            o.rotation_y
        );
        if let Some(sc) = o.score {
            s += &format!(" {sc:.4}");
        }
        s.push('\n');
    }
    s
}

/// A frame's calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The 3×4 projections of cameras 0–3 (row-major); `P2` is the left
    /// colour camera of `image_2`.
    pub p: [[f64; 12]; 4],
    /// The 3×3 rectifying rotation.
    pub r0_rect: [f64; 9],
    /// The 3×4 velodyne → camera transform.
    pub tr_velo_to_cam: [f64; 12],
    /// The 3×4 IMU → velodyne transform, when the file has it.
    pub tr_imu_to_velo: Option<[f64; 12]>,
}

/// The pinhole intrinsics of a 3×4 projection `[fx 0 cx tx; 0 fy cy ty; 0
/// 0 1 tz]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Calibration {
    /// The intrinsics of camera `k` (2: the left colour camera).
    ///
    /// # Panics
    /// If `k > 3`.
    pub fn intrinsics(&self, k: usize) -> Intrinsics {
        let p = &self.p[k];
        Intrinsics { fx: p[0], fy: p[5], cx: p[2], cy: p[6] }
    }

    /// The projection of a point in rectified camera-0 coordinates (the
    /// frame of the labels) by camera `k`'s matrix: pixel `(u, v)`, or
    /// `None` behind the camera.
    pub fn project(&self, k: usize, x: [f64; 3]) -> Option<[f64; 2]> {
        let p = &self.p[k];
        let r =
            |i: usize| p[4 * i] * x[0] + p[4 * i + 1] * x[1] + p[4 * i + 2] * x[2] + p[4 * i + 3];
        let w = r(2);
        (w > 1e-9).then(|| [r(0) / w, r(1) / w])
    }
}

impl Calibration {
    /// Camera `k`'s centre offset: the translation `K⁻¹·(tx, ty, tz)` of
    /// its `P = K·[I | t]`, so that a point `x` of the labels' frame
    /// (rectified camera 0) is at `x + t` in camera `k`'s own frame (camera
    /// 2 sits about 6 cm to the left of camera 0).
    ///
    /// # Panics
    /// If `k > 3`.
    pub fn offset(&self, k: usize) -> [f64; 3] {
        let p = &self.p[k];
        let (fx, fy, cx, cy) = (p[0], p[5], p[2], p[6]);
        let tz = p[11];
        let ty = (p[7] - cy * tz) / fy;
        let tx = (p[3] - p[1] * ty - cx * tz) / fx;
        [tx, ty, tz]
    }

    /// Camera `k` as a pinhole [`Camera`] of a `width × height` image.
    ///
    /// # Errors
    /// The camera's (a zero size, a non-positive focal length).
    ///
    /// # Panics
    /// If `k > 3`.
    pub fn camera(&self, k: usize, width: u32, height: u32) -> geometry::Result<Camera> {
        let i = self.intrinsics(k);
        Camera::pinhole(width, height, i.fx, i.fy, i.cx, i.cy)
    }
}

impl KittiObject {
    /// The centre of the 3-D box in camera `k`'s frame (x right, y down,
    /// z forward).
    pub fn centre_in(&self, calib: &Calibration, k: usize) -> DVec3 {
        let t = calib.offset(k);
        DVec3::new(
            self.location[0] + t[0],
            self.location[1] - self.dimensions[0] / 2.0 + t[1],
            self.location[2] + t[2],
        )
    }

    /// The object's pose in the paper's parametrisation for camera `k`
    /// (the object frame's origin at the 3-D box's centre, x along its
    /// length, z up; the camera upright, as KITTI's is): depth `d` the
    /// horizontal distance from the camera to the centre, elevation `b` the
    /// camera's height above the centre, azimuth `a = rotation_y −
    /// atan2(X, Z)` of the centre — KITTI's `α` —, tilt 0, and `(u, v)` the
    /// angles whose tangents are the centre's `X/Z` and `Y/Z`, so that the
    /// centre projects where KITTI's camera projects it. (The paper's `u, v`
    /// shift the image where a real camera turns: away from the optical
    /// axis the other points of the car differ by a few per cent of its
    /// size; `docs/datasets.md` gives the measured figures.)
    pub fn pose(&self, calib: &Calibration, k: usize) -> Pose {
        let c = self.centre_in(calib, k);
        let theta = c.x.atan2(c.z);
        let a = wrap(self.rotation_y - theta);
        Pose {
            azimuth: a,
            elevation: c.y,
            tilt: 0.0,
            depth: c.x.hypot(c.z),
            u: (c.x / c.z).atan(),
            v: (c.y / c.z).atan(),
        }
    }

    /// The object seen through a virtual camera turned from camera `k`
    /// (an image `width × height`) to look at its centre, and its pose for
    /// that camera: [`KittiObject::pose`] with `u = v = 0`. There the
    /// paper's projection is exact: the 3-D box's corners, projected by the
    /// virtual camera and mapped back by [`geometry::TurnedView::to_real`],
    /// land where `P_k` projects them.
    ///
    /// # Errors
    /// [`geometry::Error::InvalidParameter`] for a centre behind the
    /// camera or an empty image.
    pub fn turned_view(
        &self,
        calib: &Calibration,
        k: usize,
        width: u32,
        height: u32,
    ) -> geometry::Result<(geometry::TurnedView, Pose)> {
        let camera = calib.camera(k, width, height)?;
        let view = geometry::TurnedView::towards(&camera, self.centre_in(calib, k))?;
        Ok((view, Pose { u: 0.0, v: 0.0, ..self.pose(calib, k) }))
    }

    /// An object of `kind` and `dimensions` (h, w, l) at a pose for camera
    /// `k`: the inverse of [`KittiObject::pose`] through the depth, the
    /// elevation and `u` (which fix the centre; `v` follows from them),
    /// with `α` and `rotation_y` from the azimuth. The 2-D box is the
    /// extent of the projected 3-D box (clipped to nothing).
    pub fn from_pose(
        kind: ObjectType,
        dimensions: [f64; 3],
        pose: &Pose,
        calib: &Calibration,
        k: usize,
    ) -> KittiObject {
        let t = calib.offset(k);
        let (x, z) = (pose.depth * pose.u.sin(), pose.depth * pose.u.cos());
        let y = pose.elevation;
        let theta = x.atan2(z);
        let mut o = KittiObject {
            kind,
            truncated: 0.0,
            occluded: 0,
            alpha: wrap(pose.azimuth),
            bbox: [0.0; 4],
            dimensions,
            location: [x - t[0], y + dimensions[0] / 2.0 - t[1], z - t[2]],
            rotation_y: wrap(pose.azimuth + theta),
            score: None,
        };
        let px: Vec<[f64; 2]> = o.corners().iter().filter_map(|&c| calib.project(k, c)).collect();
        if !px.is_empty() {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in &px {
                for i in 0..2 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
            o.bbox = [lo[0], lo[1], hi[0], hi[1]];
        }
        o
    }

    /// The 8 corners of the 3-D box in the object frame of
    /// [`KittiObject::pose`] (x along the length, y to the left, z up,
    /// origin at the centre), in the order of [`KittiObject::corners`].
    pub fn model_corners(&self) -> [DVec3; 8] {
        let [h, w, l] = self.dimensions;
        let xs = [l / 2.0, l / 2.0, -l / 2.0, -l / 2.0];
        // KITTI's local z (before the yaw) is the object's left: R_y maps it
        // to (sin θ, 0, cos θ) = up × front.
        let ys = [w / 2.0, -w / 2.0, -w / 2.0, w / 2.0];
        std::array::from_fn(|k| {
            DVec3::new(xs[k % 4], ys[k % 4], if k < 4 { -h / 2.0 } else { h / 2.0 })
        })
    }
}

/// An angle in `(−π, π]`.
pub(crate) fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

/// Parses a `calib` text (`KEY: v1 v2 …` lines; unknown keys ignored).
///
/// # Errors
/// A message naming the line: a missing key (`P0`–`P3`, `R0_rect`,
/// `Tr_velo_to_cam`), a wrong count, a value that is not a finite number.
pub fn parse_calibration(text: &str) -> std::result::Result<Calibration, String> {
    let mut p: [Option<[f64; 12]>; 4] = [None; 4];
    let (mut r0, mut velo, mut imu) = (None, None, None);
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let Some((key, rest)) = raw.split_once(':') else {
            if raw.trim().is_empty() {
                continue;
            }
            return Err(bad_line(line, "expected `KEY: values`"));
        };
        let vals: std::result::Result<Vec<f64>, String> =
            rest.split_whitespace()
                .map(|v| {
                    v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        bad_line(line, format!("{key}: {v:?} is not a finite number"))
                    })
                })
                .collect();
        let vals = vals?;
        let want = |n: usize| -> std::result::Result<Vec<f64>, String> {
            if vals.len() == n {
                Ok(vals.clone())
            } else {
                Err(bad_line(line, format!("{key}: {} values, expected {n}", vals.len())))
            }
        };
        let arr12 = |v: Vec<f64>| -> [f64; 12] { std::array::from_fn(|i| v[i]) };
        match key.trim() {
            "P0" => p[0] = Some(arr12(want(12)?)),
            "P1" => p[1] = Some(arr12(want(12)?)),
            "P2" => p[2] = Some(arr12(want(12)?)),
            "P3" => p[3] = Some(arr12(want(12)?)),
            "R0_rect" => {
                let v = want(9)?;
                r0 = Some(std::array::from_fn(|i| v[i]));
            }
            "Tr_velo_to_cam" => velo = Some(arr12(want(12)?)),
            "Tr_imu_to_velo" => imu = Some(arr12(want(12)?)),
            _ => {}
        }
    }
    let missing = |what: &str| format!("no {what} line");
    let p = [
        p[0].ok_or_else(|| missing("P0"))?,
        p[1].ok_or_else(|| missing("P1"))?,
        p[2].ok_or_else(|| missing("P2"))?,
        p[3].ok_or_else(|| missing("P3"))?,
    ];
    Ok(Calibration {
        p,
        r0_rect: r0.ok_or_else(|| missing("R0_rect"))?,
        tr_velo_to_cam: velo.ok_or_else(|| missing("Tr_velo_to_cam"))?,
        tr_imu_to_velo: imu,
    })
}

/// Writes a calibration in the `calib` format (12 significant digits as
/// the benchmark's files).
pub fn write_calibration(c: &Calibration) -> String {
    let row = |key: &str, v: &[f64]| {
        let vals: Vec<String> = v.iter().map(|x| format!("{x:.12e}")).collect();
        format!("{key}: {}\n", vals.join(" "))
    };
    let mut s = String::new();
    for (k, p) in c.p.iter().enumerate() {
        s += &row(&format!("P{k}"), p);
    }
    s += &row("R0_rect", &c.r0_rect);
    s += &row("Tr_velo_to_cam", &c.tr_velo_to_cam);
    if let Some(t) = &c.tr_imu_to_velo {
        s += &row("Tr_imu_to_velo", t);
    }
    s
}

/// One frame of the object benchmark.
#[derive(Clone, Debug)]
pub struct KittiFrame {
    /// The frame's id (`000000`).
    pub id: String,
    /// `image_2/<id>.png`.
    pub image: RgbImage,
    /// `label_2/<id>.txt`.
    pub objects: Vec<KittiObject>,
    /// `calib/<id>.txt`.
    pub calibration: Calibration,
}

/// The folders of a split (`training/` or `testing/`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KittiRoot {
    /// The split's folder, holding `image_2/`, `label_2/`, `calib/`.
    pub dir: PathBuf,
}

impl KittiRoot {
    /// The split under a KITTI folder: `dir/training` if it exists, else
    /// `dir` itself.
    pub fn under(dir: &Path) -> KittiRoot {
        let t = dir.join("training");
        KittiRoot { dir: if t.is_dir() { t } else { dir.to_path_buf() } }
    }

    /// The frame ids with a label file, sorted.
    ///
    /// # Errors
    /// [`Error::Missing`] without `label_2/`; [`Error::Io`].
    pub fn ids(&self) -> Result<Vec<String>> {
        let dir = self.dir.join("label_2");
        if !dir.is_dir() {
            return Err(Error::Missing { path: dir, what: "KITTI label_2 folder" });
        }
        let mut ids: Vec<String> = std::fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.strip_suffix(".txt").map(str::to_owned)
            })
            .collect();
        ids.sort();
        Ok(ids)
    }

    /// The labels of a frame.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Format`] naming the file and line.
    pub fn labels(&self, id: &str) -> Result<Vec<KittiObject>> {
        let path = self.dir.join("label_2").join(format!("{id}.txt"));
        let text = read_text(&path, "KITTI label file")?;
        parse_labels(&text).map_err(|message| Error::Format { path, message })
    }

    /// The calibration of a frame.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Format`] naming the file and line.
    pub fn calibration(&self, id: &str) -> Result<Calibration> {
        let path = self.dir.join("calib").join(format!("{id}.txt"));
        let text = read_text(&path, "KITTI calib file")?;
        parse_calibration(&text).map_err(|message| Error::Format { path, message })
    }

    /// The path of a frame's image.
    pub fn image_path(&self, id: &str) -> PathBuf {
        self.dir.join("image_2").join(format!("{id}.png"))
    }

    /// A whole frame: image, labels, calibration.
    ///
    /// # Errors
    /// As [`KittiRoot::labels`] and [`KittiRoot::calibration`];
    /// [`Error::Image`] for an image that does not decode.
    pub fn frame(&self, id: &str) -> Result<KittiFrame> {
        let path = self.image_path(id);
        let bytes = crate::error::read(&path, "KITTI image")?;
        let image = image::load_from_memory(&bytes)
            .map_err(|e| Error::Image { path: path.clone(), message: e.to_string() })?
            .to_rgb8();
        Ok(KittiFrame {
            id: id.to_owned(),
            image,
            objects: self.labels(id)?,
            calibration: self.calibration(id)?,
        })
    }
}

fn read_text(path: &Path, what: &'static str) -> Result<String> {
    let bytes = crate::error::read(path, what)?;
    String::from_utf8(bytes)
        .map_err(|_| Error::Format { path: path.to_path_buf(), message: "not UTF-8 text".into() })
}
