//! Quick shift (Vedaldi & Soatto 2008) as VLFeat's `vl_quickseg`.

use image::RgbImage;

use crate::color::{rgb_to_xyz_vlfeat, xyz_to_lab_e};
use crate::error::{positive, Error, Result};
use crate::fastexp::exp_neg;
use crate::segmentation::{connected_components, Segmentation};

/// Settings of [`quickshift`]. `Default` is the VLFeat demo's
/// (`vl_demo_quickshift.m`: ratio 0.5, kernel size 2, max distance 10),
/// which the paper's "Quickshift … using VLFeat" most likely used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuickshiftParams {
    /// Weight of colour against position: the Lab channels are multiplied
    /// by it.
    pub ratio: f64,
    /// σ of the Parzen window, pixels; the window radius is ⌈3σ⌉.
    pub kernel_size: f64,
    /// τ: largest distance of a link; trees are cut there.
    pub max_dist: f64,
    /// Seed of the tie-breaking noise (`U[0,1)/2550` per channel, as
    /// `vl_quickseg` adds with `rand`).
    pub seed: u64,
    /// Split segments that are not 4-connected into their components, so
    /// that every superpixel is one region. Off by default, as in VLFeat:
    /// on textured areas links often skip a pixel, so trees interleave and
    /// the split yields many small pieces.
    pub split_disconnected: bool,
    /// Where a pixel looks for its parent.
    pub link: LinkRule,
}

/// The linking rule: VLFeat's, or scikit-image's variant of quick shift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinkRule {
    /// VLFeat (`vl_quickshift.c`): the nearest denser pixel with
    /// `D ≤ τ²`, searched in a window of radius ⌈τ⌉.
    #[default]
    Vlfeat,
    /// scikit-image (`_quickshift_cython.pyx`): the nearest denser pixel in
    /// the density window (radius ⌈3σ⌉), the link then cut if `√D > τ`.
    Skimage,
}

impl Default for QuickshiftParams {
    fn default() -> Self {
        QuickshiftParams {
            ratio: 0.5,
            kernel_size: 2.0,
            max_dist: 10.0,
            seed: 0,
            split_disconnected: false,
            link: LinkRule::Vlfeat,
        }
    }
}

impl QuickshiftParams {
    fn validate(&self) -> Result<()> {
        positive("ratio", self.ratio)?;
        positive("kernel_size", self.kernel_size)?;
        positive("max_dist", self.max_dist)?;
        Ok(())
    }
}

/// The quick-shift forest: for every pixel its density, its parent (itself
/// for a root) and the distance to it (∞ for a root).
#[derive(Clone, Debug, PartialEq)]
pub struct Forest {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Parzen density `E(i)`.
    pub density: Vec<f32>,
    /// Parent pixel (row-major index).
    pub parent: Vec<u32>,
    /// `√D(i, parent)`, ∞ at roots.
    pub gap: Vec<f32>,
    /// The features the distances use: `ratio·(L, a, b)`, one plane each.
    pub features: [Vec<f32>; 3],
}

/// A uniform value in `[0, 1)` from a seed and a counter (SplitMix64
/// finaliser), so the noise of a pixel does not depend on thread order.
fn noise(seed: u64, k: u64) -> f64 {
    let mut z = seed
        .wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15))
        .wrapping_add(0x632b_e59b_d9b4_e019);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The scaled Lab features as three planes (rows in parallel).
fn features(img: &RgbImage, p: &QuickshiftParams) -> [Vec<f32>; 3] {
    let w = img.width() as usize;
    let n = w * img.height() as usize;
    let raw = img.as_raw();
    let mut lab = vec![[0f32; 3]; n];
    for_rows(&mut lab, w, |y, row| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let rgb = [0, 1, 2].map(|c| {
                raw[3 * i + c] as f64 / 255.0 + noise(p.seed, 3 * i as u64 + c as u64) / 2550.0
            });
            *out = xyz_to_lab_e(rgb_to_xyz_vlfeat(rgb)).map(|v| (v * p.ratio) as f32);
        }
    });
    [0, 1, 2].map(|c| lab.iter().map(|v| v[c]).collect())
}

/// The columns `x0..x0 + m` of a row of width `w` whose pixel shifted by
/// `dx` is still in the row, or `None` if there are none.
#[inline]
fn overlap(w: usize, dx: isize) -> Option<(usize, usize)> {
    let x0 = (-dx).max(0) as usize;
    let x1 = (w as isize - dx.max(0)).max(0) as usize;
    (x0 < x1).then_some((x0, x1 - x0))
}

/// Rows per band of the density computation. Fixed, so that the summation
/// order (and so the result) does not depend on the number of threads.
const BAND: usize = 32;

/// `E(i) = Σ_j exp(scale·D(i,j))` over the `(2r+1)²` window. The kernel is
/// symmetric, so each unordered pair is evaluated once and added to both
/// pixels: every band of [`BAND`] rows visits the half window (`dy > 0`, or
/// `dy = 0, dx > 0`) into a buffer of its own, and the buffers are added in
/// band order.
fn parzen_density(
    l: &[f32],
    a: &[f32],
    b: &[f32],
    w: usize,
    h: usize,
    r: isize,
    scale: f32,
) -> Vec<f32> {
    let band = |y0: usize| -> Vec<f32> {
        let y1 = (y0 + BAND).min(h);
        let ye = (y1 + r as usize).min(h);
        let mut buf = vec![0f32; (ye - y0) * w];
        let mut wt = vec![0f32; w];
        for y in y0..y1 {
            // j = i: D = 0, weight 1.
            buf[(y - y0) * w..(y - y0 + 1) * w].iter_mut().for_each(|e| *e += 1.0);
            let ri = y * w;
            for dy in 0..=r {
                let yy = y + dy as usize;
                if yy >= h {
                    break;
                }
                let rj = yy * w;
                for dx in if dy == 0 { 1 } else { -r }..=r {
                    let Some((x0, m)) = overlap(w, dx) else { continue };
                    let sp = (dx * dx + dy * dy) as f32;
                    let j0 = (rj as isize + x0 as isize + dx) as usize;
                    // Equal-length slices: no bounds checks, the loop vectorises.
                    let (li, lj) = (&l[ri + x0..ri + x0 + m], &l[j0..j0 + m]);
                    let (ai, aj) = (&a[ri + x0..ri + x0 + m], &a[j0..j0 + m]);
                    let (bi, bj) = (&b[ri + x0..ri + x0 + m], &b[j0..j0 + m]);
                    let wt = &mut wt[..m];
                    for k in 0..m {
                        let (dl, da, db) = (li[k] - lj[k], ai[k] - aj[k], bi[k] - bj[k]);
                        wt[k] = exp_neg((sp + dl * dl + da * da + db * db) * scale);
                    }
                    let oi = (y - y0) * w + x0;
                    buf[oi..oi + m].iter_mut().zip(wt.iter()).for_each(|(e, v)| *e += v);
                    let oj = ((yy - y0) * w) as isize + x0 as isize + dx;
                    let oj = oj as usize;
                    buf[oj..oj + m].iter_mut().zip(wt.iter()).for_each(|(e, v)| *e += v);
                }
            }
        }
        buf
    };
    let starts: Vec<usize> = (0..h).step_by(BAND).collect();
    #[cfg(feature = "parallel")]
    let parts: Vec<Vec<f32>> = {
        use rayon::prelude::*;
        starts.par_iter().map(|&y0| band(y0)).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let parts: Vec<Vec<f32>> = starts.iter().map(|&y0| band(y0)).collect();
    let mut density = vec![0f32; w * h];
    for (&y0, part) in starts.iter().zip(parts) {
        density[y0 * w..y0 * w + part.len()].iter_mut().zip(part).for_each(|(e, v)| *e += v);
    }
    density
}

/// [`for_rows`] over two arrays of the same shape.
fn for_rows2<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    w: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        a.par_chunks_mut(w)
            .zip(b.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (ra, rb))| f(y, ra, rb));
    }
    #[cfg(not(feature = "parallel"))]
    a.chunks_mut(w).zip(b.chunks_mut(w)).enumerate().for_each(|(y, (ra, rb))| f(y, ra, rb));
}

/// Runs `f(y, row)` for every row of `out` (`w` values a row), in parallel
/// with the `parallel` feature.
fn for_rows<T: Send>(out: &mut [T], w: usize, f: impl Fn(usize, &mut [T]) + Sync + Send) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| f(y, row));
    }
    #[cfg(not(feature = "parallel"))]
    out.chunks_mut(w).enumerate().for_each(|(y, row)| f(y, row));
}

/// The quick-shift forest of an image (VLFeat `vl_quickshift` on the
/// features of `vl_quickseg`).
///
/// Density `E(i) = Σ_j exp(−D(i,j)/2σ²)` over the `(2⌈3σ⌉+1)²` window
/// (clipped, `j = i` included), with `D` the squared distance in
/// `(x, y, ratio·L, ratio·a, ratio·b)`. Each pixel links to the nearest pixel
/// of strictly higher density within `D ≤ τ²` (window radius `⌈τ⌉`), ties
/// going to the first one in VLFeat's scan order (columns outer, rows
/// inner); [`LinkRule::Skimage`] searches the density window instead and
/// cuts links longer than τ afterwards. Arithmetic is in `f32`.
///
/// # Errors
/// [`Error::EmptyImage`], [`Error::InvalidParameter`].
pub fn quickshift_forest(img: &RgbImage, params: &QuickshiftParams) -> Result<Forest> {
    let (wu, hu) = (img.width(), img.height());
    if wu == 0 || hu == 0 {
        return Err(Error::EmptyImage { width: wu, height: hu });
    }
    params.validate()?;
    let (w, h) = (wu as usize, hu as usize);
    let [l, a, b] = features(img, params);
    let sigma = params.kernel_size;
    let r = (3.0 * sigma).ceil() as isize;
    let scale = (-1.0 / (2.0 * sigma * sigma)) as f32;

    let density = parzen_density(&l, &a, &b, w, h, r, scale);

    let tau = params.max_dist;
    // Search radius and the largest D accepted during the search.
    let (tr, tau2, search_max) = match params.link {
        LinkRule::Vlfeat => (tau.ceil() as isize, (tau * tau) as f32, (tau * tau) as f32),
        LinkRule::Skimage => (r, (tau * tau) as f32, f32::INFINITY),
    };
    // The window offsets that can pass the distance test, each with its
    // rank in VLFeat's scan order (columns outer, rows inner), then sorted
    // by spatial distance. A candidate wins on smaller D, and on equal D on
    // smaller rank: exactly the first-found rule of a full scan in VLFeat's
    // order, but independent of the order we visit offsets in. That lets
    // the search stop for a pixel once the spatial part alone exceeds its
    // best D.
    let mut offsets: Vec<(isize, isize, u32)> = (-tr..=tr)
        .flat_map(|dx| (-tr..=tr).map(move |dy| (dx, dy)))
        .enumerate()
        .map(|(rank, (dx, dy))| (dx, dy, rank as u32))
        .filter(|&(dx, dy, _)| ((dx * dx + dy * dy) as f32) <= search_max)
        .collect();
    offsets.sort_by_key(|&(dx, dy, rank)| (dx * dx + dy * dy, rank));
    // Phase 1 (vectorised over a row): the offsets up to this spatial
    // distance. Phase 2 (per pixel): the rest, for pixels not settled yet.
    const NEAR: isize = 5;
    let near = offsets.iter().take_while(|o| o.0 * o.0 + o.1 * o.1 <= NEAR).count();
    let mut best_d = vec![f32::INFINITY; w * h];
    // Rank of the best candidate's offset; `u32::MAX` = none (a root).
    let mut best_r = vec![u32::MAX; w * h];
    let denser =
        |i: usize, j: usize| density[j] > density[i] || (density[j] == density[i] && j > i);
    let dist = |i: usize, j: usize, sp: f32| {
        let (dl, da, db) = (l[i] - l[j], a[i] - a[j], b[i] - b[j]);
        sp + dl * dl + da * da + db * db
    };
    for_rows2(&mut best_d, &mut best_r, w, |y, bd, br| {
        let ri = y * w;
        for &(dx, dy, rank) in &offsets[..near] {
            let yy = y as isize + dy;
            if yy < 0 || yy >= h as isize {
                continue;
            }
            let Some((x0, m)) = overlap(w, dx) else { continue };
            let sp = (dx * dx + dy * dy) as f32;
            let j0 = ((yy as usize * w) as isize + x0 as isize + dx) as usize;
            // "Denser" is a strict total order: higher density, or equal
            // density and a larger index (offset > 0). In f32 the noise of
            // `vl_quickseg` is below resolution on flat areas, so exact
            // ties occur there; the index rule makes a flat area one tree.
            let forward = dy * w as isize + dx > 0;
            let (ei, ej) = (&density[ri + x0..ri + x0 + m], &density[j0..j0 + m]);
            let (li, lj) = (&l[ri + x0..ri + x0 + m], &l[j0..j0 + m]);
            let (ai, aj) = (&a[ri + x0..ri + x0 + m], &a[j0..j0 + m]);
            let (bi, bj) = (&b[ri + x0..ri + x0 + m], &b[j0..j0 + m]);
            let (bd, br) = (&mut bd[x0..x0 + m], &mut br[x0..x0 + m]);
            for k in 0..m {
                // Branch-free, with the selects written as bit masks: the
                // `if take { … } else { … }` form is turned into a
                // conditional store, which SSE2 cannot vectorise.
                let denser = (ej[k] > ei[k]) | (forward & (ej[k] == ei[k]));
                let (dl, da, db) = (li[k] - lj[k], ai[k] - aj[k], bi[k] - bj[k]);
                let d = sp + dl * dl + da * da + db * db;
                let (cur, cr) = (bd[k], br[k]);
                let better = (d < cur) | ((d == cur) & (rank < cr));
                let take = denser & (d <= search_max) & better;
                let mask = (take as u32).wrapping_neg();
                bd[k] = f32::from_bits((d.to_bits() & mask) | (cur.to_bits() & !mask));
                br[k] = (rank & mask) | (cr & !mask);
            }
        }
        // Phase 2: offsets in increasing spatial distance; once it exceeds
        // the best D no later offset can win (D ≥ spatial distance).
        for x in 0..w {
            let i = ri + x;
            for &(dx, dy, rank) in &offsets[near..] {
                let sp = (dx * dx + dy * dy) as f32;
                if sp > bd[x] {
                    break;
                }
                let (xx, yy) = (x as isize + dx, y as isize + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let j = yy as usize * w + xx as usize;
                if !denser(i, j) {
                    continue;
                }
                let d = dist(i, j, sp);
                if d <= search_max && (d < bd[x] || (d == bd[x] && rank < br[x])) {
                    bd[x] = d;
                    br[x] = rank;
                }
            }
        }
    });
    // Offsets by rank, to turn the winning rank back into a pixel.
    let width = 2 * tr + 1;
    let best_j: Vec<u32> = best_r
        .iter()
        .enumerate()
        .map(|(i, &rank)| {
            if rank == u32::MAX {
                return i as u32;
            }
            let (dx, dy) = (rank as isize / width - tr, rank as isize % width - tr);
            (i as isize + dy * w as isize + dx) as u32
        })
        .collect();
    let links: Vec<(u32, f32)> = best_j.into_iter().zip(best_d).collect();
    // scikit-image cuts the links longer than τ after the search.
    let cut = |i: usize, s: &(u32, f32)| if s.1 > tau2 { (i as u32, f32::INFINITY) } else { *s };
    let links: Vec<(u32, f32)> = links.iter().enumerate().map(|(i, s)| cut(i, s)).collect();
    let parent = links.iter().map(|s| s.0).collect();
    let gap =
        links.iter().map(|s| if s.1.is_finite() { s.1.sqrt() } else { f32::INFINITY }).collect();
    Ok(Forest { width: wu, height: hu, density, parent, gap, features: [l, a, b] })
}

impl Forest {
    /// One superpixel per tree: each pixel gets the label of its root, roots
    /// numbered in raster order (VLFeat `vl_flatmap`).
    pub fn segmentation(&self) -> Segmentation {
        let n = self.parent.len();
        let mut root: Vec<u32> = self.parent.clone();
        // Follow parents to the roots with path halving. Densities strictly
        // increase along links, so there are no cycles.
        for i in 0..n {
            let mut k = i as u32;
            while root[k as usize] != k {
                let g = root[root[k as usize] as usize];
                root[k as usize] = g;
                k = g;
            }
            root[i] = k;
        }
        let mut id = vec![u32::MAX; n];
        let mut count = 0u32;
        for (i, slot) in id.iter_mut().enumerate() {
            if self.parent[i] == i as u32 {
                *slot = count;
                count += 1;
            }
        }
        let labels = root.iter().map(|&r| id[r as usize]).collect();
        Segmentation::from_dense(self.width, self.height, labels, count)
    }
}

/// Quick-shift superpixels of an RGB image (`vl_quickseg`): the forest's
/// trees, optionally split into 4-connected regions.
///
/// # Errors
/// [`Error::EmptyImage`], [`Error::InvalidParameter`].
pub fn quickshift(img: &RgbImage, params: &QuickshiftParams) -> Result<Segmentation> {
    let seg = quickshift_forest(img, params)?.segmentation();
    if params.split_disconnected {
        let (labels, count) =
            connected_components(seg.width() as usize, seg.height() as usize, seg.labels());
        return Ok(Segmentation::from_dense(seg.width(), seg.height(), labels, count));
    }
    Ok(seg)
}
