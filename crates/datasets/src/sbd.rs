//! SBD (Hariharan et al. 2011), `benchmark_RELEASE/dataset/`:
//! `cls/<id>.mat` (`GTcls.Segmentation`, uint8 class per pixel) and
//! `inst/<id>.mat` (`GTinst`), and their writers.

use std::path::Path;

use crate::error::{format, read, Error, Result};
use crate::mat::{read_mat, write_mat, MatValue, NumClass};
use crate::voc::LabelMap;

/// The class map of `cls/<id>.mat` (`GTcls.Segmentation`, made row-major).
///
/// # Errors
/// [`Error::Missing`], [`Error::Mat`], or [`Error::Format`] if `GTcls` or
/// its `Segmentation` is missing or not a 2-D array of class indices.
pub fn read_cls(path: &Path) -> Result<LabelMap> {
    read_segmentation(path, "GTcls", "SBD class segmentation")
}

/// The instance map of `inst/<id>.mat` (`GTinst.Segmentation`).
///
/// # Errors
/// As [`read_cls`].
pub fn read_inst(path: &Path) -> Result<LabelMap> {
    read_segmentation(path, "GTinst", "SBD instance segmentation")
}

fn read_segmentation(path: &Path, var: &str, what: &'static str) -> Result<LabelMap> {
    let bytes = read(path, what)?;
    let vars = read_mat(&bytes).map_err(|error| Error::Mat { path: path.to_path_buf(), error })?;
    let gt = vars
        .iter()
        .find(|(n, _)| n == var)
        .map(|(_, v)| v)
        .ok_or_else(|| format(path, format!("no variable `{var}`")))?;
    let seg = gt
        .field("Segmentation")
        .ok_or_else(|| format(path, format!("{var}.Segmentation missing")))?;
    let (dims, data) = match seg {
        MatValue::Numeric { dims, data, .. } if dims.len() == 2 => (dims, data),
        v => {
            return Err(format(
                path,
                format!(
                    "{var}.Segmentation is a {} of {:?}, expected an H×W array",
                    v.kind(),
                    v.dims()
                ),
            ))
        }
    };
    let (h, w) = (dims[0], dims[1]);
    if data.iter().any(|&x| !(0.0..=255.0).contains(&x) || x.fract() != 0.0) {
        return Err(format(
            path,
            format!("{var}.Segmentation holds values that are not class indices"),
        ));
    }
    // Column-major → row-major.
    let mut labels = vec![0u8; w * h];
    for x in 0..w {
        for y in 0..h {
            labels[y * w + x] = data[x * h + y] as u8;
        }
    }
    Ok(LabelMap { width: w, height: h, labels })
}

/// Column-major uint8 array of a label map.
fn column_major(m: &LabelMap) -> MatValue {
    let mut data = vec![0.0; m.width * m.height];
    for x in 0..m.width {
        for y in 0..m.height {
            data[x * m.height + y] = m.labels[y * m.width + x] as f64;
        }
    }
    MatValue::Numeric {
        class: NumClass::Uint8,
        dims: vec![m.height, m.width],
        data,
        logical: false,
    }
}

/// The boundary pixels of the pixels where `inside` holds (4-neighbours
/// differ), as an H×W sparse logical array.
fn boundary(m: &LabelMap, inside: impl Fn(u8) -> bool) -> MatValue {
    let (w, h) = (m.width, m.height);
    let at = |x: usize, y: usize| inside(m.labels[y * w + x]);
    let (mut rows, mut col_starts) = (Vec::new(), vec![0i32]);
    for x in 0..w {
        for y in 0..h {
            if at(x, y) {
                let edge = (x > 0 && !at(x - 1, y))
                    || (x + 1 < w && !at(x + 1, y))
                    || (y > 0 && !at(x, y - 1))
                    || (y + 1 < h && !at(x, y + 1));
                if edge {
                    rows.push(y as i32);
                }
            }
        }
        col_starts.push(rows.len() as i32);
    }
    let values = vec![1.0; rows.len()];
    MatValue::Sparse { dims: vec![h, w], rows, col_starts, values, logical: true }
}

/// `cls/<id>.mat` bytes: `GTcls` with `Boundaries` (20 cells of sparse
/// logical boundary maps), `Segmentation` (uint8) and `CategoriesPresent`.
pub fn cls_mat(m: &LabelMap) -> Vec<u8> {
    let present: Vec<f64> = (1..=20u8).filter(|c| m.labels.contains(c)).map(f64::from).collect();
    let gt = MatValue::record(vec![
        (
            "Boundaries",
            MatValue::Cell {
                dims: vec![20, 1],
                items: (1..=20u8).map(|c| boundary(m, |l| l == c)).collect(),
            },
        ),
        ("Segmentation", column_major(m)),
        (
            "CategoriesPresent",
            MatValue::Numeric {
                class: NumClass::Uint8,
                dims: vec![present.len(), 1],
                data: present,
                logical: false,
            },
        ),
    ]);
    write_mat(&[("GTcls", &gt)], true)
}

/// `inst/<id>.mat` bytes for an instance map (0 background, 1..n
/// instances) whose instance `k` has class `categories[k−1]`.
pub fn inst_mat(m: &LabelMap, categories: &[u8]) -> Vec<u8> {
    let n = categories.len();
    let gt = MatValue::record(vec![
        ("Segmentation", column_major(m)),
        (
            "Boundaries",
            MatValue::Cell {
                dims: vec![n, 1],
                items: (1..=n as u8).map(|k| boundary(m, |l| l == k)).collect(),
            },
        ),
        (
            "Categories",
            MatValue::Numeric {
                class: NumClass::Uint8,
                dims: vec![n, 1],
                data: categories.iter().map(|&c| f64::from(c)).collect(),
                logical: false,
            },
        ),
    ]);
    write_mat(&[("GTinst", &gt)], true)
}
