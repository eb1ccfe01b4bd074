//! The two kinds of binary labelling the pipeline passes around, as
//! distinct types: a car/background label per superpixel of one frame,
//! and a car mask per pixel of one image (with its size).

use std::ops::Deref;

use serde::{Deserialize, Serialize};

use crate::error::{invalid, Result};

/// Car (`true`) or background for each superpixel of one frame, in the
/// frame's superpixel order. [`crate::Frame::paint`] turns it into a
/// [`PixelMask`], [`crate::Frame::majority`] makes one from a mask.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SuperpixelLabels(Vec<bool>);

impl SuperpixelLabels {
    /// Labels from one `bool` per superpixel.
    pub fn new(labels: Vec<bool>) -> SuperpixelLabels {
        SuperpixelLabels(labels)
    }

    /// Superpixels labelled car.
    pub fn car_count(&self) -> usize {
        self.0.iter().filter(|&&c| c).count()
    }

    /// The labels as a vector.
    pub fn into_vec(self) -> Vec<bool> {
        self.0
    }
}

impl Deref for SuperpixelLabels {
    type Target = [bool];
    fn deref(&self) -> &[bool] {
        &self.0
    }
}

impl<'a> IntoIterator for &'a SuperpixelLabels {
    type Item = &'a bool;
    type IntoIter = std::slice::Iter<'a, bool>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl FromIterator<bool> for SuperpixelLabels {
    fn from_iter<I: IntoIterator<Item = bool>>(it: I) -> Self {
        SuperpixelLabels(it.into_iter().collect())
    }
}

impl From<Vec<bool>> for SuperpixelLabels {
    fn from(v: Vec<bool>) -> Self {
        SuperpixelLabels(v)
    }
}

/// Car pixels of a `width × height` image, row-major (pixel `(x, y)` at
/// `y · width + x`); the length always matches the size.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct PixelMask {
    width: u32,
    height: u32,
    pixels: Vec<bool>,
}

impl PixelMask {
    /// A mask of an image's size.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if `pixels` is not `width ·
    /// height` long.
    pub fn new(width: u32, height: u32, pixels: Vec<bool>) -> Result<PixelMask> {
        if pixels.len() != (width as usize) * (height as usize) {
            return Err(invalid(
                "mask",
                format!("{} pixels for a {width}×{height} image", pixels.len()),
            ));
        }
        Ok(PixelMask { width, height, pixels })
    }

    /// An empty (all background) mask.
    pub fn empty(width: u32, height: u32) -> PixelMask {
        PixelMask { width, height, pixels: vec![false; (width as usize) * (height as usize)] }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Car pixels.
    pub fn car_pixels(&self) -> usize {
        self.pixels.iter().filter(|&&c| c).count()
    }

    /// The inclusive box `[x0, y0, x1, y1]` of the car pixels (`None` when
    /// there are none).
    pub fn bbox(&self) -> Option<[f64; 4]> {
        let w = self.width as usize;
        let mut b: Option<[usize; 4]> = None;
        for (i, _) in self.pixels.iter().enumerate().filter(|(_, &m)| m) {
            let (x, y) = (i % w, i / w);
            b = Some(match b {
                None => [x, y, x, y],
                Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
            });
        }
        b.map(|b| b.map(|v| v as f64))
    }

    /// The pixels as a vector.
    pub fn into_vec(self) -> Vec<bool> {
        self.pixels
    }
}

impl<'a> IntoIterator for &'a PixelMask {
    type Item = &'a bool;
    type IntoIter = std::slice::Iter<'a, bool>;
    fn into_iter(self) -> Self::IntoIter {
        self.pixels.iter()
    }
}

impl Deref for PixelMask {
    type Target = [bool];
    fn deref(&self) -> &[bool] {
        &self.pixels
    }
}
