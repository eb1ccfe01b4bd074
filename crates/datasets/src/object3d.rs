//! The 3DObject car set (Savarese & Fei-Fei 2007) as this project lays it
//! out. The real dataset's file names could not be checked here, so the
//! mapping is explicit and documented (`docs/datasets.md`):
//!
//! ```text
//! ROOT/car/car_<I>/car_A<a>_H<h>_S<s>.{png,jpg,bmp}   the image
//! ROOT/car/car_<I>/mask/car_A<a>_H<h>_S<s>.png        its car mask (0/255), optional
//! ```
//!
//! with 1-based instance `I` (1–10), azimuth step `a` (1–8, azimuth
//! `45°·(a − 1)` in the paper's convention: `A1` is a side view), height
//! `h` (1–2) and scale `s` (1–3, nearest first). The synthetic turntable
//! set is written in this layout; for the real data, rename the files
//! into it (the 8-way azimuth experiment needs only `a`).

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};

use crate::error::{format, io, write_atomic, Error, Result};

/// One view of the set.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ObjectView {
    /// Instance, 0-based.
    pub instance: usize,
    /// Azimuth step, 0-based (0–7).
    pub azimuth: usize,
    /// Height index, 0-based.
    pub elevation: usize,
    /// Scale index, 0-based.
    pub distance: usize,
    /// The image file.
    pub image: PathBuf,
    /// The mask file, if there is one.
    pub mask: Option<PathBuf>,
}

/// `(a, h, s)` (1-based, as written) of a file stem `car_A<a>_H<h>_S<s>`.
pub fn parse_name(stem: &str) -> Option<(usize, usize, usize)> {
    let rest = stem.strip_prefix("car_A")?;
    let (a, rest) = rest.split_once("_H")?;
    let (h, s) = rest.split_once("_S")?;
    let p = |x: &str| x.parse::<usize>().ok().filter(|&v| v >= 1);
    Some((p(a)?, p(h)?, p(s)?))
}

/// The file stem of a view (0-based indices in).
pub fn file_stem(azimuth: usize, elevation: usize, distance: usize) -> String {
    format!("car_A{}_H{}_S{}", azimuth + 1, elevation + 1, distance + 1)
}

/// The 8-way azimuth class of a paper azimuth (radians): the nearest of
/// `0°, 45°, …, 315°`.
pub fn azimuth_class(azimuth: f64) -> usize {
    ((azimuth.to_degrees() / 45.0).round() as i64).rem_euclid(8) as usize
}

/// Every view under `root`, sorted by instance, azimuth, height, scale.
///
/// # Errors
/// [`Error::Missing`] if `root/car` is not a folder, [`Error::Io`] if a
/// folder cannot be listed, [`Error::Format`] for an instance folder whose
/// name is not `car_<I>`.
pub fn list(root: &Path) -> Result<Vec<ObjectView>> {
    let cars = root.join("car");
    if !cars.is_dir() {
        return Err(Error::Missing { path: cars, what: "3DObject car folder" });
    }
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&cars).map_err(io(&cars))? {
        let dir = entry.map_err(io(&cars))?.path();
        if !dir.is_dir() {
            continue;
        }
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        let instance = name
            .strip_prefix("car_")
            .and_then(|n| n.parse::<usize>().ok())
            .filter(|&i| i >= 1)
            .ok_or_else(|| format(&dir, "an instance folder must be named car_<I>, I ≥ 1"))?;
        for f in std::fs::read_dir(&dir).map_err(io(&dir))? {
            let p = f.map_err(io(&dir))?.path();
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            if !matches!(ext.as_str(), "png" | "jpg" | "jpeg" | "bmp") {
                continue;
            }
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            let Some((a, h, s)) = parse_name(stem) else { continue };
            let mask = dir.join("mask").join(format!("{stem}.png"));
            out.push(ObjectView {
                instance: instance - 1,
                azimuth: a - 1,
                elevation: h - 1,
                distance: s - 1,
                image: p.clone(),
                mask: mask.exists().then_some(mask),
            });
        }
    }
    out.sort();
    Ok(out)
}

/// Writes one view (PNG image and mask) in the layout above.
///
/// # Errors
/// [`Error::Io`] / [`Error::Image`] naming the file;
/// [`Error::InvalidParameter`] for a mask of the wrong length.
pub fn write_view(
    root: &Path,
    view: (usize, usize, usize, usize),
    image: &RgbImage,
    mask: &[bool],
) -> Result<()> {
    let (i, a, h, s) = view;
    let (w, ht) = image.dimensions();
    if mask.len() != (w * ht) as usize {
        return Err(Error::InvalidParameter {
            what: "mask",
            message: format!("{} pixels for {w}x{ht}", mask.len()),
        });
    }
    let dir = root.join("car").join(format!("car_{}", i + 1));
    let stem = file_stem(a, h, s);
    let enc = |img: &dyn Fn(&mut Vec<u8>) -> image::ImageResult<()>, path: &Path| -> Result<()> {
        let mut bytes = Vec::new();
        img(&mut bytes)
            .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?;
        write_atomic(path, &bytes)
    };
    let ip = dir.join(format!("{stem}.png"));
    enc(&|b| image.write_to(&mut std::io::Cursor::new(b), image::ImageFormat::Png), &ip)?;
    let m = GrayImage::from_fn(w, ht, |x, y| {
        image::Luma([if mask[(y * w + x) as usize] { 255 } else { 0 }])
    });
    let mp = dir.join("mask").join(format!("{stem}.png"));
    enc(&|b| m.write_to(&mut std::io::Cursor::new(b), image::ImageFormat::Png), &mp)
}

/// Reads a view's mask (any grey value above 127 is car).
///
/// # Errors
/// [`Error::Missing`], [`Error::Image`].
pub fn read_mask(path: &Path) -> Result<(usize, usize, Vec<bool>)> {
    let bytes = crate::error::read(path, "3DObject mask")?;
    let g = image::load_from_memory(&bytes)
        .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?
        .to_luma8();
    let (w, h) = (g.width() as usize, g.height() as usize);
    Ok((w, h, g.pixels().map(|p| p[0] > 127).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_classes() {
        assert_eq!(parse_name("car_A3_H2_S1"), Some((3, 2, 1)));
        assert_eq!(parse_name(&file_stem(7, 1, 2)), Some((8, 2, 3)));
        assert_eq!(parse_name("car_A0_H1_S1"), None);
        assert_eq!(parse_name("bike_A1_H1_S1"), None);
        assert_eq!(azimuth_class(0.0), 0);
        assert_eq!(azimuth_class(100f64.to_radians()), 2);
        assert_eq!(azimuth_class(-44f64.to_radians()), 7);
        assert_eq!(azimuth_class(179f64.to_radians()), 4);
    }
}
