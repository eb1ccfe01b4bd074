//! Which chunks of a vector may be non-zero.
//!
//! Joint features are often sparse (a multiclass feature touches two of
//! its `k` rows), and so are the per-block iterates `w̃_i`, which are
//! convex combinations of a few of them. Vectors are split into chunks of
//! [`CHUNK`] entries and a bit per chunk says whether it may hold a
//! non-zero. Skipping chunks that are exactly zero changes no result: they
//! would only add `0.0` terms. `CHUNK` is a multiple of the kernels' lane
//! counts, so the summation order inside the kept chunks is the same as a
//! dense sweep's.

use std::ops::Range;

/// Entries per chunk.
pub(crate) const CHUNK: usize = 16;

/// Number of `u64` words of a mask for a vector of length `dim`.
pub(crate) fn words(dim: usize) -> usize {
    dim.div_ceil(CHUNK).div_ceil(64).max(1)
}

/// Sets `mask` to the chunks of `x` that hold a non-zero (NaN counts).
pub(crate) fn mask_of(x: &[f64], mask: &mut [u64]) {
    mask.fill(0);
    for (c, chunk) in x.chunks(CHUNK).enumerate() {
        // Branch-free: OR the bit patterns without the sign bit; only ±0.0
        // gives 0 (NaN and ∞ do not).
        let bits = chunk.iter().fold(0u64, |acc, v| acc | (v.to_bits() << 1));
        if bits != 0 {
            mask[c / 64] |= 1 << (c % 64);
        }
    }
}

/// The index ranges of the chunks set in `mask`, in increasing order.
pub(crate) fn ranges(mask: &[u64], dim: usize) -> impl Iterator<Item = Range<usize>> + '_ {
    mask.iter().enumerate().flat_map(move |(w, &bits)| {
        let mut b = bits;
        std::iter::from_fn(move || {
            if b == 0 {
                return None;
            }
            let t = b.trailing_zeros() as usize;
            b &= b - 1;
            let c = w * 64 + t;
            let lo = c * CHUNK;
            Some(lo..(lo + CHUNK).min(dim))
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_and_ranges() {
        let mut x = vec![0.0; 40];
        x[3] = 1.0;
        x[39] = f64::NAN;
        let mut m = vec![0u64; words(40)];
        mask_of(&x, &mut m);
        assert_eq!(m, vec![0b101]);
        let r: Vec<_> = ranges(&m, 40).collect();
        assert_eq!(r, vec![0..16, 32..40]);
        let big = 16 * 64 + 16;
        let mut x = vec![0.0; big];
        x[big - 1] = 2.0;
        let mut m = vec![0u64; words(big)];
        mask_of(&x, &mut m);
        assert_eq!(ranges(&m, big).collect::<Vec<_>>(), vec![1024..1040]);
    }
}
