//! The three datasets together: where their files are, the paper's samples
//! (the join and its filter), the writer of the same layout, and a check
//! that lists every problem.

use std::path::{Path, PathBuf};

use geometry::Pose;
use image::RgbImage;

use crate::error::{format, write_atomic, Error, Result};
use crate::pascal3d::{P3dObject, P3dRecord, PoseConversion};
use crate::sbd;
use crate::voc::{self, LabelMap, VocAnnotation, VocObject, CAR};

/// Where the datasets are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DatasetRoots {
    /// `VOCdevkit/VOC2011` (with `JPEGImages`, `Annotations`, `ImageSets`).
    pub voc: PathBuf,
    /// SBD's `benchmark_RELEASE/dataset` (with `cls`, `inst`, `train.txt`).
    pub sbd: PathBuf,
    /// `PASCAL3D+_release1.1` (with `Annotations/car_pascal`).
    pub pascal3d: PathBuf,
}

impl DatasetRoots {
    /// The standard folder names under one root: `ROOT/VOCdevkit/VOC2011`,
    /// `ROOT/benchmark_RELEASE/dataset`, `ROOT/PASCAL3D+_release1.1`.
    pub fn under(root: &Path) -> DatasetRoots {
        DatasetRoots {
            voc: root.join("VOCdevkit").join("VOC2011"),
            sbd: root.join("benchmark_RELEASE").join("dataset"),
            pascal3d: root.join("PASCAL3D+_release1.1"),
        }
    }

    fn record(&self, id: &str) -> PathBuf {
        self.pascal3d.join("Annotations").join("car_pascal").join(format!("{id}.mat"))
    }

    fn cls(&self, id: &str) -> PathBuf {
        self.sbd.join("cls").join(format!("{id}.mat"))
    }

    /// The image of an id: `JPEGImages/<id>.jpg`, or `.png` if that is what
    /// is there.
    pub fn image(&self, id: &str) -> PathBuf {
        let dir = self.voc.join("JPEGImages");
        let jpg = dir.join(format!("{id}.jpg"));
        if jpg.exists() {
            jpg
        } else {
            let png = dir.join(format!("{id}.png"));
            if png.exists() {
                png
            } else {
                jpg
            }
        }
    }

    /// Reads the CAD model `CAD/car/NN.off` of a 1-based `cad_index`.
    ///
    /// # Errors
    /// [`Error::Missing`] if the file is not there, [`Error::Format`] if it
    /// does not parse as OFF.
    pub fn read_cad(&self, cad_index: usize) -> Result<geometry::TriMesh> {
        let path = self.pascal3d.join("CAD").join("car").join(format!("{cad_index:02}.off"));
        let bytes = crate::error::read(&path, "PASCAL3D+ CAD model")?;
        let text = String::from_utf8(bytes).map_err(|_| format(&path, "not UTF-8"))?;
        geometry::TriMesh::from_off_str(&text).map_err(|e| format(&path, e.to_string()))
    }

    fn require_dirs(&self) -> Result<()> {
        for (p, what) in [
            (self.voc.join("ImageSets").join("Main"), "VOC ImageSets/Main folder"),
            (self.voc.join("JPEGImages"), "VOC JPEGImages folder"),
            (self.sbd.join("cls"), "SBD cls folder"),
            (
                self.pascal3d.join("Annotations").join("car_pascal"),
                "PASCAL3D+ Annotations/car_pascal folder",
            ),
        ] {
            if !p.is_dir() {
                return Err(Error::Missing { path: p, what });
            }
        }
        Ok(())
    }
}

/// The paper's two splits (VOC 2011 train and val).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    /// `car_train.txt`.
    Train,
    /// `car_val.txt` (the paper's test set).
    Val,
}

impl Split {
    /// `train` or `val`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }
}

/// One image of the paper's experiments.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Image id (`2008_000027`).
    pub id: String,
    /// The image.
    pub image: RgbImage,
    /// Car pixels (row-major, the image's size), from SBD.
    pub mask: Vec<bool>,
    /// The car's pose in the paper's parametrisation.
    pub pose: Pose,
    /// `[x0, y0, x1, y1]`, 0-based inclusive pixels.
    pub bbox: [f64; 4],
    /// Truncated by the border.
    pub truncated: bool,
    /// Occluded.
    pub occluded: bool,
    /// Marked difficult.
    pub difficult: bool,
}

/// A sample found by the join, not yet decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRef {
    /// Image id.
    pub id: String,
    /// The image file.
    pub image_path: PathBuf,
    /// SBD's `cls/<id>.mat`.
    pub mask_path: PathBuf,
    /// The car of the PASCAL3D+ record.
    pub object: P3dObject,
    /// The record's image size.
    pub size: (u32, u32),
    /// Its pose.
    pub pose: Pose,
}

impl SampleRef {
    /// Decodes the image and the mask.
    ///
    /// # Errors
    /// Those of the readers, and [`Error::SizeMismatch`] if the mask or the
    /// record's `imgsize` differ from the image.
    pub fn load(&self) -> Result<Sample> {
        let image = voc::read_image(&self.image_path)?;
        let (w, h) = (image.width() as usize, image.height() as usize);
        let cls = sbd::read_cls(&self.mask_path)?;
        if (cls.width, cls.height) != (w, h) {
            return Err(Error::SizeMismatch {
                path: self.mask_path.clone(),
                what: "the mask",
                got_w: cls.width,
                got_h: cls.height,
                want_w: w,
                want_h: h,
            });
        }
        if (self.size.0 as usize, self.size.1 as usize) != (w, h) {
            return Err(Error::SizeMismatch {
                path: self.image_path.clone(),
                what: "the PASCAL3D+ imgsize",
                got_w: self.size.0 as usize,
                got_h: self.size.1 as usize,
                want_w: w,
                want_h: h,
            });
        }
        let b = self.object.bbox;
        Ok(Sample {
            id: self.id.clone(),
            image,
            mask: cls.labels.iter().map(|&l| l == CAR).collect(),
            pose: self.pose,
            bbox: [b[0] - 1.0, b[1] - 1.0, b[2] - 1.0, b[3] - 1.0],
            truncated: self.object.truncated,
            occluded: self.object.occluded,
            difficult: self.object.difficult,
        })
    }
}

/// How many ids each step of the join kept.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JoinCounts {
    /// Ids with flag 1 in `car_<split>.txt`.
    pub listed: usize,
    /// … with a PASCAL3D+ record.
    pub with_record: usize,
    /// … whose record has exactly one `car` object (difficult ones count).
    pub one_car: usize,
    /// … whose car has a fine viewpoint (`distance ≠ 0`).
    pub fine_viewpoint: usize,
    /// … with an SBD segmentation (`cls/<id>.mat` and the id in SBD's
    /// `train.txt` or `val.txt`): the samples.
    pub in_sbd: usize,
}

/// The paper's samples of a split (specs/07 §6): VOC 2011 `car_<split>`
/// ids with flag 1, whose PASCAL3D+ record holds exactly one car with a
/// fine viewpoint, and that SBD segments. The paper reports 504 train /
/// 166 val without stating its filter; this is ours (`docs/datasets.md`).
///
/// # Errors
/// [`Error::Missing`] for a missing folder or list, and the first
/// unreadable record or inconsistent viewpoint (use [`check`] for a list
/// of every problem).
pub fn paper_split(
    roots: &DatasetRoots,
    split: Split,
    conv: &PoseConversion,
) -> Result<(Vec<SampleRef>, JoinCounts)> {
    roots.require_dirs()?;
    let list = roots.voc.join("ImageSets").join("Main").join(format!("car_{}.txt", split.name()));
    let ids = voc::read_list(&list, true)?;
    let mut sbd_ids = std::collections::HashSet::new();
    for name in ["train.txt", "val.txt"] {
        let p = roots.sbd.join(name);
        if p.exists() {
            sbd_ids.extend(voc::read_list(&p, false)?.into_iter().map(|(id, _)| id));
        }
    }
    let mut counts = JoinCounts::default();
    let mut out = Vec::new();
    for (id, _) in ids.into_iter().filter(|(_, f)| *f == 1) {
        if let Some(r) = join_id(roots, id, conv, |id| sbd_ids.contains(id), &mut counts)? {
            out.push(r);
        }
    }
    Ok((out, counts))
}

/// One listed id through the filter of [`paper_split`] (counting the
/// steps it passes): `None` when a step drops it, an error when its record
/// does not read or its viewpoint does not convert.
fn join_id(
    roots: &DatasetRoots,
    id: String,
    conv: &PoseConversion,
    in_sbd_lists: impl Fn(&str) -> bool,
    counts: &mut JoinCounts,
) -> Result<Option<SampleRef>> {
    counts.listed += 1;
    let rp = roots.record(&id);
    if !rp.exists() {
        return Ok(None);
    }
    counts.with_record += 1;
    let rec = P3dRecord::read(&rp)?;
    let cars: Vec<&P3dObject> = rec.objects.iter().filter(|o| o.class == "car").collect();
    let [car] = cars.as_slice() else { return Ok(None) };
    counts.one_car += 1;
    let Some(vp) = car.viewpoint.filter(|v| v.is_fine()) else { return Ok(None) };
    counts.fine_viewpoint += 1;
    let mask_path = roots.cls(&id);
    if !mask_path.exists() || !in_sbd_lists(&id) {
        return Ok(None);
    }
    counts.in_sbd += 1;
    let pose = conv.to_pose(&vp, rec.width, rec.height).map_err(|e| format(&rp, e.to_string()))?;
    Ok(Some(SampleRef {
        image_path: roots.image(&id),
        mask_path,
        object: (*car).clone(),
        size: (rec.width, rec.height),
        pose,
        id,
    }))
}

/// Image encoding of a written dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageEncoding {
    /// PNG (exact), written as `JPEGImages/<id>.png`.
    Png,
    /// JPEG of this quality, as `JPEGImages/<id>.jpg` (lossy, like VOC).
    Jpeg(u8),
}

/// How [`write_dataset`] writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteParams {
    /// Image encoding.
    pub images: ImageEncoding,
    /// The pose ↔ viewpoint conversion.
    pub conversion: PoseConversion,
}

impl Default for WriteParams {
    fn default() -> Self {
        WriteParams { images: ImageEncoding::Png, conversion: PoseConversion::default() }
    }
}

/// Writes samples in the VOC / SBD / PASCAL3D+ layout under `root` (see
/// [`DatasetRoots::under`]): images, VOC XML annotations and palette
/// `SegmentationClass` PNGs, the `ImageSets` lists, SBD `cls`/`inst` MAT
/// files and lists, PASCAL3D+ records with viewpoints consistent with the
/// paper's camera (`viewport·focal` is the camera's focal length in pixels,
/// so that `project_3d` reproduces the pose exactly), and `cad` as
/// `CAD/car/01.off` when given. Every file is written to a temporary name
/// and renamed.
///
/// # Errors
/// [`Error::Io`] naming the file, [`Error::Image`] if an image does not
/// encode, [`Error::SizeMismatch`] for a mask of the wrong size,
/// [`Error::InvalidParameter`] for a duplicate id.
pub fn write_dataset(
    root: &Path,
    train: &[Sample],
    val: &[Sample],
    cad: Option<&geometry::TriMesh>,
    params: &WriteParams,
) -> Result<DatasetRoots> {
    let roots = DatasetRoots::under(root);
    let mut seen = std::collections::HashSet::new();
    for s in train.iter().chain(val) {
        if !seen.insert(s.id.as_str()) {
            return Err(Error::InvalidParameter {
                what: "sample ids",
                message: format!("{} appears twice", s.id),
            });
        }
    }
    for s in train.iter().chain(val) {
        write_sample(&roots, s, params)?;
    }
    let main = roots.voc.join("ImageSets").join("Main");
    let seg = roots.voc.join("ImageSets").join("Segmentation");
    for (split, samples) in [("train", train), ("val", val)] {
        let ids: Vec<String> = samples.iter().map(|s| s.id.clone()).collect();
        let flagged: Vec<(String, Option<i32>)> =
            ids.iter().map(|i| (i.clone(), Some(1))).collect();
        let plain: Vec<(String, Option<i32>)> = ids.iter().map(|i| (i.clone(), None)).collect();
        write_atomic(&main.join(format!("car_{split}.txt")), voc::list_text(&flagged).as_bytes())?;
        write_atomic(&main.join(format!("{split}.txt")), voc::list_text(&plain).as_bytes())?;
        write_atomic(&seg.join(format!("{split}.txt")), voc::list_text(&plain).as_bytes())?;
        write_atomic(&roots.sbd.join(format!("{split}.txt")), voc::list_text(&plain).as_bytes())?;
    }
    if let Some(mesh) = cad {
        write_atomic(
            &roots.pascal3d.join("CAD").join("car").join("01.off"),
            mesh.to_off_string().as_bytes(),
        )?;
    }
    Ok(roots)
}

fn write_sample(roots: &DatasetRoots, s: &Sample, params: &WriteParams) -> Result<()> {
    let (w, h) = s.image.dimensions();
    let img_dir = roots.voc.join("JPEGImages");
    if s.mask.len() != (w * h) as usize {
        return Err(Error::SizeMismatch {
            path: img_dir.join(&s.id),
            what: "the mask",
            got_w: s.mask.len(),
            got_h: 1,
            want_w: w as usize,
            want_h: h as usize,
        });
    }
    let mut bytes = Vec::new();
    let (name, fmt) = match params.images {
        ImageEncoding::Png => (format!("{}.png", s.id), image::ImageFormat::Png),
        ImageEncoding::Jpeg(_) => (format!("{}.jpg", s.id), image::ImageFormat::Jpeg),
    };
    let path = img_dir.join(&name);
    let enc = match params.images {
        ImageEncoding::Jpeg(q) => {
            let e = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, q.clamp(1, 100));
            s.image.write_with_encoder(e)
        }
        ImageEncoding::Png => s.image.write_to(&mut std::io::Cursor::new(&mut bytes), fmt),
    };
    enc.map_err(|e| Error::Image { path: path.clone(), message: e.to_string() })?;
    write_atomic(&path, &bytes)?;
    // Masks: VOC palette PNG and SBD cls/inst.
    let labels = LabelMap {
        width: w as usize,
        height: h as usize,
        labels: s.mask.iter().map(|&m| if m { CAR } else { 0 }).collect(),
    };
    write_atomic(
        &roots.voc.join("SegmentationClass").join(format!("{}.png", s.id)),
        &labels.to_png(),
    )?;
    write_atomic(&roots.sbd.join("cls").join(format!("{}.mat", s.id)), &sbd::cls_mat(&labels))?;
    let inst = LabelMap { labels: s.mask.iter().map(|&m| u8::from(m)).collect(), ..labels };
    write_atomic(
        &roots.sbd.join("inst").join(format!("{}.mat", s.id)),
        &sbd::inst_mat(&inst, &[CAR]),
    )?;
    // Annotations.
    let bbox = [s.bbox[0] + 1.0, s.bbox[1] + 1.0, s.bbox[2] + 1.0, s.bbox[3] + 1.0];
    let ann = VocAnnotation {
        filename: name,
        width: w,
        height: h,
        segmented: true,
        objects: vec![VocObject {
            name: "car".into(),
            pose: "Unspecified".into(),
            truncated: s.truncated,
            occluded: s.occluded,
            difficult: s.difficult,
            bbox,
        }],
    };
    write_atomic(
        &roots.voc.join("Annotations").join(format!("{}.xml", s.id)),
        ann.to_xml().as_bytes(),
    )?;
    let conv = &params.conversion;
    let vp = conv.to_viewpoint(&s.pose, w, h, 1.0, conv.exact_viewport(w));
    let rec = P3dRecord {
        filename: format!("{}.jpg", s.id),
        width: w,
        height: h,
        objects: vec![P3dObject {
            class: "car".into(),
            bbox,
            truncated: s.truncated,
            occluded: s.occluded,
            difficult: s.difficult,
            viewpoint: Some(vp),
            cad_index: Some(1),
        }],
    };
    write_atomic(&roots.record(&s.id), &rec.to_mat())
}

/// One problem found by [`check`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// The file or folder.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

/// Checks a whole dataset and lists every problem instead of stopping at
/// the first: missing folders and lists, ids listed without an image,
/// records or masks that do not read, masks or records of another size
/// than their image. An empty list means every sample of both splits
/// loads.
pub fn check(roots: &DatasetRoots, conv: &PoseConversion) -> Vec<Problem> {
    let mut problems = Vec::new();
    let mut push = |e: Error| {
        let (path, message) = match &e {
            Error::Io { path, .. }
            | Error::Missing { path, .. }
            | Error::Mat { path, .. }
            | Error::Format { path, .. }
            | Error::Image { path, .. }
            | Error::SizeMismatch { path, .. } => (path.clone(), e.to_string()),
            Error::InvalidParameter { .. } => (PathBuf::new(), e.to_string()),
        };
        problems.push(Problem { path, message });
    };
    if let Err(e) = roots.require_dirs() {
        push(e);
        return problems;
    }
    for split in [Split::Train, Split::Val] {
        let list =
            roots.voc.join("ImageSets").join("Main").join(format!("car_{}.txt", split.name()));
        let ids = match voc::read_list(&list, true) {
            Ok(ids) => ids,
            Err(e) => {
                push(e);
                continue;
            }
        };
        for (id, _) in ids.into_iter().filter(|(_, f)| *f == 1) {
            let img = roots.image(&id);
            if !img.exists() {
                push(Error::Missing { path: img, what: "image of a listed id" });
                continue;
            }
            // The same filter as the join (the SBD lists aside: a mask file
            // is enough to be checked).
            let r = match join_id(roots, id, conv, |_| true, &mut JoinCounts::default()) {
                Ok(Some(r)) => r,
                Ok(None) => continue,
                Err(e) => {
                    push(e);
                    continue;
                }
            };
            if let Err(e) = r.load() {
                push(e);
            }
        }
    }
    problems
}
