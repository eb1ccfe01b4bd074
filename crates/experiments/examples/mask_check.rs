//! Checks masks written by `cargo xtask infer` against IG02's ground
//! truth: prints each photo's car I/U (occluded parts void) and the car
//! pixels it covers, and fails unless the mean I/U and the count of photos
//! above a floor reach the given figures (`.ci/run` runs it on the first
//! validation photos when the real data are there).
//!
//! ```sh
//! cargo run --release -p experiments --example mask_check -- \
//!     ../shared/data/real/ig02 0.4 0.3 3 carsgraz_002=target/ci/infer-002/mask.png …
//! ```
//! (arguments: the IG02 folder, the least mean I/U, the floor, how many
//! photos must reach it, then `ID=MASK.png` pairs).
#![allow(clippy::print_stdout)]

use datasets::ig02::Ig02Root;
use std::path::{Path, PathBuf};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn number(s: Option<String>, what: &str) -> Result<f64, String> {
    let s = s.ok_or_else(|| format!("missing {what}"))?;
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{what}: {s:?} is not a number"))
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or("usage: IG02_DIR MEAN FLOOR COUNT ID=MASK…")?);
    let mean_min = number(args.next(), "the least mean I/U")?;
    let floor = number(args.next(), "the floor")?;
    let count = number(args.next(), "the count")? as usize;
    let pairs: Vec<(String, PathBuf)> = args
        .map(|a| {
            let (id, p) =
                a.split_once('=').ok_or_else(|| format!("{a:?}: expected ID=MASK.png"))?;
            Ok((id.to_string(), PathBuf::from(p)))
        })
        .collect::<Result<_, String>>()?;
    if pairs.is_empty() {
        return Err("no ID=MASK.png pairs".into());
    }
    let root = Ig02Root::new(&dir);
    let info = root.info().map_err(|e| e.to_string())?;
    let mut ious = Vec::new();
    for (id, path) in &pairs {
        let img = root.load(id, info.get(id)).map_err(|e| e.to_string())?;
        let mask = read_mask(path, img.image.width(), img.image.height())?;
        let (mut inter, mut union, mut car) = (0u64, 0u64, 0u64);
        for ((&m, &t), &v) in mask.iter().zip(&img.car).zip(&img.void) {
            if v {
                continue;
            }
            inter += u64::from(m && t);
            union += u64::from(m || t);
            car += u64::from(t);
        }
        let iou = if union == 0 { 0.0 } else { inter as f64 / union as f64 };
        let covered = if car == 0 { 0.0 } else { inter as f64 / car as f64 };
        println!("{id}: car I/U {iou:.3}, covers {:.1} % of the car", 100.0 * covered);
        ious.push(iou);
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let above = ious.iter().filter(|&&v| v >= floor).count();
    println!("photos={} mean_iou={mean:.3} at_least_{floor}={above}", ious.len());
    if mean < mean_min || above < count {
        return Err(format!(
            "mean I/U {mean:.3} (least {mean_min}), {above} photos at or above {floor} (least {count})"
        ));
    }
    Ok(())
}

fn read_mask(path: &Path, w: u32, h: u32) -> Result<Vec<bool>, String> {
    let g = image::open(path).map_err(|e| format!("{}: {e}", path.display()))?.to_luma8();
    if g.dimensions() != (w, h) {
        return Err(format!(
            "{}: {}×{}, the photo is {w}×{h}",
            path.display(),
            g.width(),
            g.height()
        ));
    }
    Ok(g.pixels().map(|p| p[0] > 127).collect())
}
