//! Compact codes of the cells that bisection of a root cell produces.
//!
//! A cell reached by repeated midpoint bisection is fixed by, per
//! dimension, how many times it was halved (`depth`) and which piece it is
//! (`index < 2^depth`). Queued cells are stored this way (40 bytes instead
//! of 96 for six `f64` intervals) and decoded by replaying the same
//! bisections, so a decoded cell is bitwise identical to the one obtained by
//! splitting, and to `PoseSpace::leaf`.

use geometry::{Dim, PoseCell};
use std::cmp::Ordering;

/// Depth and index of a bisection cell, per dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct CellCode {
    index: [u32; 6],
    depth: [u8; 6],
}

/// Deepest bisection per dimension the code can express.
pub(crate) const MAX_DEPTH: u8 = 32;

impl CellCode {
    /// The root cell.
    pub(crate) const ROOT: CellCode = CellCode { index: [0; 6], depth: [0; 6] };

    /// The two halves along `dim`.
    pub(crate) fn split(&self, dim: Dim) -> (CellCode, CellCode) {
        let k = dim as usize;
        let mut a = *self;
        a.depth[k] += 1;
        a.index[k] <<= 1;
        let mut b = a;
        b.index[k] |= 1;
        (a, b)
    }

    /// Whether `dim` may be halved again.
    pub(crate) fn can_split(&self, dim: Dim) -> bool {
        self.depth[dim as usize] < MAX_DEPTH
    }

    /// The cell of `root` this code names.
    pub(crate) fn decode(&self, root: &PoseCell) -> PoseCell {
        let mut cell = *root;
        for d in Dim::ALL {
            let k = d as usize;
            let mut iv = root.get(d);
            for bit in (0..self.depth[k]).rev() {
                let (lo, hi) = iv.bisect();
                iv = if (self.index[k] >> bit) & 1 == 0 { lo } else { hi };
            }
            cell.dims[k] = iv;
        }
        cell
    }

    /// A code from per-dimension depths and indices.
    pub(crate) fn from_parts(depth: [u8; 6], index: [u32; 6]) -> CellCode {
        CellCode { index, depth }
    }

    /// Canonical order, independent of how the cell was reached: per
    /// dimension in [`Dim`] order, the position of the lower end (as a
    /// fraction of the root with 32 fractional bits), then the depth (the
    /// larger cell first). A cell that contains leaf `L1` orders before every
    /// leaf `L2 > L1`, so ties in bound resolve to the same leaf as the
    /// exhaustive search.
    pub(crate) fn canonical_cmp(&self, other: &CellCode) -> Ordering {
        for k in 0..6 {
            let pa = (self.index[k] as u64) << (MAX_DEPTH - self.depth[k]);
            let pb = (other.index[k] as u64) << (MAX_DEPTH - other.depth[k]);
            let o = pa.cmp(&pb).then(self.depth[k].cmp(&other.depth[k]));
            if o != Ordering::Equal {
                return o;
            }
        }
        Ordering::Equal
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::PoseSpace;

    #[test]
    fn decode_matches_splitting() {
        let space = PoseSpace::default();
        let root = space.root();
        let mut cell = root;
        let mut code = CellCode::ROOT;
        let mut k = 0u32;
        while let Some(d) = space.split_dim(&cell) {
            let (a, b) = cell.split(d);
            let (ca, cb) = code.split(d);
            // Alternate halves deterministically.
            if k % 3 == 1 {
                cell = b;
                code = cb;
            } else {
                cell = a;
                code = ca;
            }
            assert_eq!(code.decode(&root), cell);
            k += 1;
        }
    }

    #[test]
    fn canonical_order_puts_containers_first() {
        let (a, b) = CellCode::ROOT.split(Dim::Azimuth);
        let (a0, a1) = a.split(Dim::Depth);
        assert_eq!(a.canonical_cmp(&b), Ordering::Less);
        assert_eq!(a.canonical_cmp(&a0), Ordering::Less);
        assert_eq!(a0.canonical_cmp(&a1), Ordering::Less);
        assert_eq!(a1.canonical_cmp(&b), Ordering::Less);
    }
}
