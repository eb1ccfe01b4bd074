//! INRIA annotations for Graz-02 (IG02), cars: `cars/<id>.image.png`, one
//! palette mask per car `cars/<id>.mask.<k>.png` (red = the car's visible
//! pixels, green = its occluded parts, scored as void), `cars_info.txt`
//! (per image `training`/`notraining` `testing`/`notesting`, per car
//! `truncated`, `multiple`, `difficult`) and the split lists
//! `cars_train.txt`, `cars_val.txt`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};

use crate::error::{format, io, Error, Result};

/// The flags of one car mask in `cars_info.txt`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CarFlags {
    /// Cut by the image border.
    pub truncated: bool,
    /// Not separable from other cars.
    pub multiple: bool,
    /// Hard to notice or to segment.
    pub difficult: bool,
}

/// What `cars_info.txt` says of one image.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ImageInfo {
    /// Suitable for training (a car that is neither truncated nor multiple).
    pub training: bool,
    /// Suitable for testing (every car individually segmented).
    pub testing: bool,
    /// The image's car masks, by index `k` of `<id>.mask.<k>.png`.
    pub cars: BTreeMap<u32, CarFlags>,
}

/// Parses `cars_info.txt`: an image line `<id>.image.png: training
/// testing` followed by its mask lines `  <id>.mask.<k>.png: car [flags]`.
///
/// # Errors
/// A message naming the line: a mask line before any image or of another
/// image, an unknown flag, a line of neither kind.
pub fn parse_info(text: &str) -> std::result::Result<BTreeMap<String, ImageInfo>, String> {
    let mut out: BTreeMap<String, ImageInfo> = BTreeMap::new();
    let mut current: Option<String> = None;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let (name, rest) = raw
            .trim()
            .split_once(':')
            .ok_or_else(|| format!("line {line}: expected `NAME: words`"))?;
        let words: Vec<&str> = rest.split_whitespace().collect();
        if let Some(id) = name.strip_suffix(".image.png") {
            let mut info = ImageInfo::default();
            for w in &words {
                match *w {
                    "training" => info.training = true,
                    "testing" => info.testing = true,
                    "notraining" | "notesting" => {}
                    other => return Err(format!("line {line}: unknown image flag {other:?}")),
                }
            }
            out.insert(id.to_owned(), info);
            current = Some(id.to_owned());
        } else if let Some((id, kk)) = name.rsplit_once(".mask.") {
            let k: u32 = kk
                .strip_suffix(".png")
                .and_then(|n| n.parse().ok())
                .ok_or_else(|| format!("line {line}: bad mask name {name:?}"))?;
            if current.as_deref() != Some(id) {
                return Err(format!("line {line}: mask {name:?} outside its image's entry"));
            }
            let mut flags = CarFlags::default();
            for w in &words {
                match *w {
                    "car" => {}
                    "truncated" => flags.truncated = true,
                    "multiple" => flags.multiple = true,
                    "difficult" => flags.difficult = true,
                    other => return Err(format!("line {line}: unknown car flag {other:?}")),
                }
            }
            if let Some(info) = out.get_mut(id) {
                info.cars.insert(k, flags);
            }
        } else {
            return Err(format!("line {line}: {name:?} is neither an image nor a mask"));
        }
    }
    Ok(out)
}

/// Writes `cars_info.txt` (what [`parse_info`] reads).
pub fn write_info(info: &BTreeMap<String, ImageInfo>) -> String {
    let mut s = String::new();
    for (id, i) in info {
        s += &format!(
            "{id}.image.png: {} {}\n",
            if i.training { "training" } else { "notraining" },
            if i.testing { "testing" } else { "notesting" }
        );
        for (k, f) in &i.cars {
            s += &format!("  {id}.mask.{k}.png: car");
            for (on, w) in
                [(f.truncated, "truncated"), (f.multiple, "multiple"), (f.difficult, "difficult")]
            {
                if on {
                    s += " ";
                    s += w;
                }
            }
            s.push('\n');
        }
    }
    s
}

/// Which pixels of one car mask are the car (red) and which its occluded
/// parts (green, void); every other colour is background.
pub fn decode_mask(mask: &RgbImage) -> (Vec<bool>, Vec<bool>) {
    let red = |p: &Rgb<u8>| p[0] >= 128 && p[1] < 128 && p[2] < 128;
    let green = |p: &Rgb<u8>| p[1] >= 128 && p[0] < 128 && p[2] < 128;
    (mask.pixels().map(red).collect(), mask.pixels().map(green).collect())
}

/// One image: the photo, the union of its cars' visible pixels, the union
/// of their occluded parts (void: neither car nor background when
/// scoring), and each car's own masks and flags.
#[derive(Clone, Debug)]
pub struct Ig02Image {
    /// The id (`carsgraz_001`).
    pub id: String,
    /// The photo.
    pub image: RgbImage,
    /// Visible car pixels of every car (row-major).
    pub car: Vec<bool>,
    /// Occluded car parts of every car that are not another car's visible
    /// pixels: void.
    pub void: Vec<bool>,
    /// Each car: its mask index, visible pixels and flags.
    pub cars: Vec<(u32, Vec<bool>, CarFlags)>,
}

impl Ig02Image {
    /// The inclusive box `[x0, y0, x1, y1]` of a car's visible pixels.
    pub fn car_box(&self, visible: &[bool]) -> Option<[f64; 4]> {
        let w = self.image.width() as usize;
        let mut b: Option<[usize; 4]> = None;
        for (i, _) in visible.iter().enumerate().filter(|(_, &m)| m) {
            let (x, y) = (i % w, i / w);
            b = Some(match b {
                None => [x, y, x, y],
                Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
            });
        }
        b.map(|b| b.map(|v| v as f64))
    }

    /// The inclusive box of every car's visible and occluded pixels (for a
    /// photo of one car, the box a user would draw around it; `None`
    /// without cars).
    pub fn full_box(&self) -> Option<[f64; 4]> {
        let all: Vec<bool> = self.car.iter().zip(&self.void).map(|(&c, &v)| c || v).collect();
        self.car_box(&all)
    }
}

/// The IG02 cars folder layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ig02Root {
    /// The folder holding `cars/`, `cars_info.txt` and the split lists.
    pub dir: PathBuf,
}

impl Ig02Root {
    /// The layout at `dir`.
    pub fn new(dir: &Path) -> Ig02Root {
        Ig02Root { dir: dir.to_path_buf() }
    }

    /// The ids of a split list (`cars_train.txt`, `cars_val.txt`), in order.
    ///
    /// # Errors
    /// [`Error::Missing`], [`Error::Format`] for a blank-free list with an
    /// id that has no image.
    pub fn split(&self, list: &str) -> Result<Vec<String>> {
        let path = self.dir.join(list);
        let text = String::from_utf8(crate::error::read(&path, "IG02 split list")?)
            .map_err(|_| format(&path, "not UTF-8 text"))?;
        let ids: Vec<String> =
            text.lines().map(str::trim).filter(|l| !l.is_empty()).map(str::to_owned).collect();
        for (k, id) in ids.iter().enumerate() {
            if !self.image_path(id).is_file() {
                return Err(format(&path, format!("line {}: {id} has no image", k + 1)));
            }
        }
        Ok(ids)
    }

    /// `cars_info.txt`.
    ///
    /// # Errors
    /// [`Error::Missing`], [`Error::Format`] naming the line.
    pub fn info(&self) -> Result<BTreeMap<String, ImageInfo>> {
        let path = self.dir.join("cars_info.txt");
        let text = String::from_utf8(crate::error::read(&path, "IG02 cars_info.txt")?)
            .map_err(|_| format(&path, "not UTF-8 text"))?;
        parse_info(&text).map_err(|m| format(&path, m))
    }

    /// The path of an image.
    pub fn image_path(&self, id: &str) -> PathBuf {
        self.dir.join("cars").join(format!("{id}.image.png"))
    }

    /// The mask files of an image, by index, sorted.
    ///
    /// # Errors
    /// [`Error::Io`] listing `cars/`.
    pub fn mask_paths(&self, id: &str) -> Result<Vec<(u32, PathBuf)>> {
        let dir = self.dir.join("cars");
        let prefix = format!("{id}.mask.");
        let mut out: Vec<(u32, PathBuf)> = std::fs::read_dir(&dir)
            .map_err(io(&dir))?
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                let k = n.strip_prefix(&prefix)?.strip_suffix(".png")?.parse().ok()?;
                Some((k, e.path()))
            })
            .collect();
        out.sort();
        Ok(out)
    }

    /// An image with its masks; `info` gives the cars' flags (from
    /// [`Ig02Root::info`]; cars it does not list get no flags).
    ///
    /// # Errors
    /// [`Error::Image`] for a file that does not decode,
    /// [`Error::SizeMismatch`] for a mask of another size than the photo,
    /// [`Error::Format`] for an image without a car mask.
    pub fn load(&self, id: &str, info: Option<&ImageInfo>) -> Result<Ig02Image> {
        let decode = |path: &Path, what| -> Result<RgbImage> {
            let bytes = crate::error::read(path, what)?;
            Ok(image::load_from_memory(&bytes)
                .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?
                .to_rgb8())
        };
        let ip = self.image_path(id);
        let image = decode(&ip, "IG02 image")?;
        let (w, h) = image.dimensions();
        let n = (w as usize) * (h as usize);
        let (mut car, mut occluded) = (vec![false; n], vec![false; n]);
        let mut cars = Vec::new();
        for (k, path) in self.mask_paths(id)? {
            let m = decode(&path, "IG02 mask")?;
            if m.dimensions() != (w, h) {
                return Err(Error::SizeMismatch {
                    path,
                    what: "mask",
                    got_w: m.width() as usize,
                    got_h: m.height() as usize,
                    want_w: w as usize,
                    want_h: h as usize,
                });
            }
            let (visible, occ) = decode_mask(&m);
            for i in 0..n {
                car[i] |= visible[i];
                occluded[i] |= occ[i];
            }
            let flags = info.and_then(|i| i.cars.get(&k)).copied().unwrap_or_default();
            cars.push((k, visible, flags));
        }
        if cars.is_empty() {
            return Err(format(&ip, "no car mask beside the image"));
        }
        let void = occluded.iter().zip(&car).map(|(&o, &c)| o && !c).collect();
        Ok(Ig02Image { id: id.to_owned(), image, car, void, cars })
    }
}
