//! Stanford-Cars-3D: Stanford Cars photos cropped to the car's box
//! (`cars_train/<fname>.jpg`), their 3-D poses (`Anno3D/StanfordCars/
//! train_anno_v2.pkl`, a Python pickle of a dict `fname → {azimuth,
//! elevation, theta, distance, f, u, v, model_id}`, angles in radians) and
//! the devkit's boxes and classes (`devkit/cars_train_annos.mat`).
//!
//! The pickle is read by `serde-pickle` (a maintained serde format for
//! Python's pickle protocols 0–5; the file holds only dicts, floats and
//! strings, which it maps to Rust types directly, so an own reader would
//! only repeat it); the devkit's MAT file by this crate's own MAT reader.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{format, Error, Result};
use crate::mat::{read_mat, MatValue};

/// The 3-D pose annotation of one photo.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CarPose3d {
    /// Azimuth, radians: ≈ 0 is a side view with the car's front towards
    /// the image's left, ≈ π/2 a frontal view.
    pub azimuth: f64,
    /// Elevation of the camera, radians.
    pub elevation: f64,
    /// In-plane rotation, radians.
    pub theta: f64,
    /// Camera distance (ShapeNet model units).
    pub distance: f64,
    /// Focal length for the uncropped photo resized to width 300.
    pub f: f64,
    /// Principal offset x, same frame as `f`.
    pub u: f64,
    /// Principal offset y, same frame as `f`.
    pub v: f64,
    /// The ShapeNet model aligned to the photo.
    pub model_id: String,
}

impl CarPose3d {
    /// The azimuth in the paper's convention, radians in `(−π, π]`:
    /// `π − azimuth`. Determined on the crops (docs/datasets.md): the
    /// annotation's 0 is a side view with the car's front to the image's
    /// left, 90° a frontal view, 180° a side view with the front to the
    /// right, 270° a rear view; the paper's 0 is a side view with the front
    /// to the right and 90° a frontal view.
    pub fn paper_azimuth(&self) -> f64 {
        crate::kitti::wrap(std::f64::consts::PI - self.azimuth)
    }
}

/// Parses the annotation pickle.
///
/// # Errors
/// The pickle decoder's message (a file that is not a pickle, or holds
/// something other than `fname → pose` dicts), or a non-finite angle.
pub fn parse_poses(bytes: &[u8]) -> std::result::Result<BTreeMap<String, CarPose3d>, String> {
    let opts = serde_pickle::DeOptions::new().decode_strings();
    let map: BTreeMap<String, CarPose3d> =
        serde_pickle::from_slice(bytes, opts).map_err(|e| e.to_string())?;
    for (k, p) in &map {
        for (name, v) in [
            ("azimuth", p.azimuth),
            ("elevation", p.elevation),
            ("theta", p.theta),
            ("distance", p.distance),
        ] {
            if !v.is_finite() {
                return Err(format!("{k}: {name} is {v}"));
            }
        }
    }
    Ok(map)
}

/// Writes poses as a pickle (protocol 3) that [`parse_poses`] reads.
///
/// # Errors
/// The encoder's message.
pub fn write_poses(poses: &BTreeMap<String, CarPose3d>) -> std::result::Result<Vec<u8>, String> {
    serde_pickle::to_vec(poses, serde_pickle::SerOptions::new()).map_err(|e| e.to_string())
}

/// One photo of the devkit's list: its box in the uncropped photo and its
/// class.
#[derive(Clone, Debug, PartialEq)]
pub struct DevkitBox {
    /// `[x1, y1, x2, y2]`, 1-based pixels as the devkit gives them.
    pub bbox: [f64; 4],
    /// The class (1-based, 196 classes).
    pub class: u32,
}

/// Reads the devkit's `cars_train_annos.mat` (a struct array
/// `annotations` with `bbox_x1 … bbox_y2`, `class`, `fname`).
///
/// # Errors
/// A message for a file that does not decode or lacks a field.
pub fn parse_devkit(bytes: &[u8]) -> std::result::Result<BTreeMap<String, DevkitBox>, String> {
    let vars = read_mat(bytes).map_err(|e| e.to_string())?;
    let (_, annos) =
        vars.iter().find(|(n, _)| n == "annotations").ok_or("no `annotations` variable")?;
    let mut out = BTreeMap::new();
    for k in 0..annos.len() {
        let num = |f: &str| -> std::result::Result<f64, String> {
            annos
                .field_of(k, f)
                .and_then(MatValue::as_scalar)
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("annotation {}: no number `{f}`", k + 1))
        };
        let fname = annos
            .field_of(k, "fname")
            .and_then(MatValue::as_str)
            .ok_or_else(|| format!("annotation {}: no `fname`", k + 1))?;
        let bbox = [num("bbox_x1")?, num("bbox_y1")?, num("bbox_x2")?, num("bbox_y2")?];
        if bbox[2] < bbox[0] || bbox[3] < bbox[1] {
            return Err(format!("annotation {} ({fname}): inverted box {bbox:?}", k + 1));
        }
        let class = num("class")?;
        out.insert(fname.to_owned(), DevkitBox { bbox, class: class as u32 });
    }
    Ok(out)
}

/// The layout of the Stanford-Cars-3D folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stanford3dRoot {
    /// The folder holding `cars_train/`, `Anno3D/`, `devkit/`.
    pub dir: PathBuf,
}

impl Stanford3dRoot {
    /// The layout at `dir`.
    pub fn new(dir: &Path) -> Stanford3dRoot {
        Stanford3dRoot { dir: dir.to_path_buf() }
    }

    /// The training poses (`Anno3D/StanfordCars/train_anno_v2.pkl`).
    ///
    /// # Errors
    /// [`Error::Missing`], [`Error::Format`].
    pub fn poses(&self) -> Result<BTreeMap<String, CarPose3d>> {
        let path = self.dir.join("Anno3D").join("StanfordCars").join("train_anno_v2.pkl");
        let bytes = crate::error::read(&path, "Stanford-Cars-3D pose pickle")?;
        parse_poses(&bytes).map_err(|m| format(&path, m))
    }

    /// The devkit's training boxes (`devkit/cars_train_annos.mat`).
    ///
    /// # Errors
    /// [`Error::Missing`], [`Error::Format`].
    pub fn devkit(&self) -> Result<BTreeMap<String, DevkitBox>> {
        let path = self.dir.join("devkit").join("cars_train_annos.mat");
        let bytes = crate::error::read(&path, "Stanford Cars devkit annotations")?;
        parse_devkit(&bytes).map_err(|m| format(&path, m))
    }

    /// The crops present, sorted by file name.
    ///
    /// # Errors
    /// [`Error::Missing`] without `cars_train/`.
    pub fn crops(&self) -> Result<Vec<String>> {
        let dir = self.dir.join("cars_train");
        if !dir.is_dir() {
            return Err(Error::Missing { path: dir, what: "Stanford-Cars-3D cars_train folder" });
        }
        let mut v: Vec<String> = std::fs::read_dir(&dir)
            .map_err(crate::error::io(&dir))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".jpg"))
            .collect();
        v.sort();
        Ok(v)
    }

    /// The path of a crop.
    pub fn crop_path(&self, fname: &str) -> PathBuf {
        self.dir.join("cars_train").join(fname)
    }
}
