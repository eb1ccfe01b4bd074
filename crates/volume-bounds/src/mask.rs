//! Bit masks and integral images.

use crate::error::{Error, Result};

/// A binary image, one bit per pixel, rows padded to whole `u64` words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    width: u32,
    height: u32,
    words: usize,
    bits: Vec<u64>,
}

impl Mask {
    /// An all-false mask.
    ///
    /// # Errors
    /// [`Error::EmptyImage`] if a side is 0.
    pub fn new(width: u32, height: u32) -> Result<Mask> {
        if width == 0 || height == 0 {
            return Err(Error::EmptyImage { width, height });
        }
        let words = (width as usize).div_ceil(64);
        Ok(Mask { width, height, words, bits: vec![0; words * height as usize] })
    }

    /// A mask from row-major booleans.
    ///
    /// # Errors
    /// [`Error::EmptyImage`], [`Error::BadLength`].
    pub fn from_bools(width: u32, height: u32, v: &[bool]) -> Result<Mask> {
        let mut m = Mask::new(width, height)?;
        let n = width as usize * height as usize;
        if v.len() != n {
            return Err(Error::BadLength { what: "mask pixels", got: v.len(), expected: n });
        }
        for (i, &b) in v.iter().enumerate() {
            if b {
                m.set((i % width as usize) as u32, (i / width as usize) as u32, true);
            }
        }
        Ok(m)
    }

    /// A mask from a predicate on pixels.
    ///
    /// # Errors
    /// [`Error::EmptyImage`].
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> bool) -> Result<Mask> {
        let mut m = Mask::new(width, height)?;
        for y in 0..height {
            for x in 0..width {
                if f(x, y) {
                    m.set(x, y, true);
                }
            }
        }
        Ok(m)
    }

    /// Width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Pixel `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the mask.
    pub fn get(&self, x: u32, y: u32) -> bool {
        let w = self.bits[y as usize * self.words + x as usize / 64];
        (w >> (x % 64)) & 1 == 1
    }

    /// Sets pixel `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the mask.
    pub fn set(&mut self, x: u32, y: u32, v: bool) {
        let w = &mut self.bits[y as usize * self.words + x as usize / 64];
        if v {
            *w |= 1 << (x % 64);
        } else {
            *w &= !(1 << (x % 64));
        }
    }

    /// Sets the pixels `x0..x1` of row `y` (clipped to the row).
    pub fn set_span(&mut self, y: u32, x0: u32, x1: u32) {
        let x1 = x1.min(self.width);
        if x0 >= x1 || y >= self.height {
            return;
        }
        let row = &mut self.bits[y as usize * self.words..(y as usize + 1) * self.words];
        let (w0, w1) = (x0 as usize / 64, (x1 as usize - 1) / 64);
        for (k, word) in row.iter_mut().enumerate().take(w1 + 1).skip(w0) {
            let lo = if k == w0 { x0 % 64 } else { 0 };
            let hi = if k == w1 { (x1 - 1) % 64 } else { 63 };
            let m = (u64::MAX >> (63 - hi)) & (u64::MAX << lo);
            *word |= m;
        }
    }

    /// Number of set pixels.
    pub fn count(&self) -> u64 {
        self.bits.iter().map(|w| w.count_ones() as u64).sum()
    }

    fn check_same(&self, o: &Mask, what: &'static str) -> Result<()> {
        if self.width != o.width || self.height != o.height {
            return Err(Error::SizeMismatch {
                what,
                got_w: o.width,
                got_h: o.height,
                want_w: self.width,
                want_h: self.height,
            });
        }
        Ok(())
    }

    /// `|self ∩ other|`.
    ///
    /// # Errors
    /// [`Error::SizeMismatch`].
    pub fn and_count(&self, other: &Mask) -> Result<u64> {
        self.check_same(other, "mask")?;
        Ok(self.bits.iter().zip(&other.bits).map(|(a, b)| (a & b).count_ones() as u64).sum())
    }

    /// The pixels as row-major booleans.
    pub fn to_bools(&self) -> Vec<bool> {
        let mut v = Vec::with_capacity(self.width as usize * self.height as usize);
        for y in 0..self.height {
            for x in 0..self.width {
                v.push(self.get(x, y));
            }
        }
        v
    }
}

/// Summed-area table of a mask: pixel counts in any rectangle in O(1).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IntegralImage {
    width: u32,
    height: u32,
    /// `(H+1) × (W+1)`, zero first row and column.
    sums: Vec<u32>,
}

impl IntegralImage {
    /// The table of `mask`.
    pub fn new(mask: &Mask) -> IntegralImage {
        let (w, h) = (mask.width as usize, mask.height as usize);
        let mut sums = vec![0u32; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut run = 0u32;
            for x in 0..w {
                run += mask.get(x as u32, y as u32) as u32;
                sums[(y + 1) * (w + 1) + x + 1] = sums[y * (w + 1) + x + 1] + run;
            }
        }
        IntegralImage { width: mask.width, height: mask.height, sums }
    }

    /// Width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Set pixels in all of the image.
    pub fn total(&self) -> u64 {
        *self.sums.last().expect("the table has (W+1)(H+1) ≥ 4 entries") as u64
    }

    /// Set pixels in `[x0, x1) × [y0, y1)`, clipped to the image (an empty
    /// or inverted rectangle counts 0).
    pub fn count(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> u64 {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x0, x1) = (x0.clamp(0, w), x1.clamp(0, w));
        let (y0, y1) = (y0.clamp(0, h), y1.clamp(0, h));
        if x0 >= x1 || y0 >= y1 {
            return 0;
        }
        let s = |x: i64, y: i64| self.sums[(y * (w + 1) + x) as usize] as i64;
        (s(x1, y1) - s(x1, y0) - s(x0, y1) + s(x0, y0)) as u64
    }
}
