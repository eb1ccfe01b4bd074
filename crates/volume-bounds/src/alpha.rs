//! The alpha shape of the projected model points and its rasterisation.

use glam::DVec2;

use crate::delaunay::{triangulate, Delaunay, NO_EDGE};
use crate::error::{Error, Result};
use crate::mask::Mask;

/// How the hull is cut out of the Delaunay triangulation.
///
/// `Default` is the paper's (§4): alpha = the 95th percentile of the
/// Delaunay edge lengths, triangles kept when their circumradius is at most
/// alpha.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaParams {
    /// Percentile of the edge lengths used as alpha (MATLAB `prctile`).
    pub percentile: f64,
    /// A fixed alpha instead (`f64::INFINITY` = the convex hull).
    pub alpha: Option<f64>,
}

impl Default for AlphaParams {
    fn default() -> Self {
        AlphaParams { percentile: 95.0, alpha: None }
    }
}

/// The projected volume `π(T)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Hull {
    /// Pixels whose centre lies in a kept triangle.
    pub mask: Mask,
    /// Area of the union of the kept triangles, unclipped by the image.
    pub area: f64,
    /// The alpha used.
    pub alpha: f64,
    /// Triangles kept / in the triangulation.
    pub kept: usize,
    /// Triangles in the Delaunay triangulation.
    pub triangles: usize,
}

/// MATLAB's `prctile` of sorted values: value `k` (1-based) sits at
/// percentile `100·(k − ½)/n`, linear in between, clamped at the ends.
pub fn prctile(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let pos = p / 100.0 * n as f64 + 0.5; // 1-based fractional rank
    if pos <= 1.0 {
        return sorted[0];
    }
    if pos >= n as f64 {
        return sorted[n - 1];
    }
    let k = pos.floor() as usize;
    let t = pos - k as f64;
    sorted[k - 1] + t * (sorted[k] - sorted[k - 1])
}

/// [`prctile`] of the square roots of `squares` (non-negative, in any
/// order; reordered), by selecting the two order statistics it
/// interpolates instead of sorting: O(n) on average.
pub(crate) fn prctile_of_squares(squares: &mut [f64], p: f64) -> f64 {
    let n = squares.len();
    if n == 0 {
        return f64::NAN;
    }
    let pos = p / 100.0 * n as f64 + 0.5;
    if pos <= 1.0 {
        return squares.iter().copied().min_by(f64::total_cmp).unwrap_or(f64::NAN).sqrt();
    }
    if pos >= n as f64 {
        return squares.iter().copied().max_by(f64::total_cmp).unwrap_or(f64::NAN).sqrt();
    }
    let k = pos.floor() as usize; // 1 ≤ k ≤ n − 1
    let t = pos - k as f64;
    let (_, lo, rest) = squares.select_nth_unstable_by(k - 1, f64::total_cmp);
    let lo = lo.sqrt();
    // The next order statistic is the least of the part above.
    let hi = rest.iter().copied().min_by(f64::total_cmp).map_or(lo, f64::sqrt);
    lo + t * (hi - lo)
}

/// The Delaunay triangulation of the points, or `None` when it has no
/// triangle (fewer than 3 distinct points, or all collinear).
///
/// # Errors
/// [`Error::NotFinite`] for a NaN or infinite coordinate.
pub fn delaunay(points: &[DVec2]) -> Result<Option<Delaunay>> {
    if let Some(p) = points.iter().find(|p| !p.is_finite()) {
        return Err(Error::NotFinite {
            what: "point coordinate",
            value: if p.x.is_finite() { p.y } else { p.x },
        });
    }
    Ok(triangulate(points))
}

/// The alpha shape of `points` rasterised at pixel centres into a
/// `width × height` mask (specs/06 §2–3). Degenerate inputs (fewer than 3
/// distinct points, collinear points) give an empty mask.
///
/// # Errors
/// [`Error::EmptyImage`], [`Error::NotFinite`], [`Error::InvalidParameter`]
/// for a percentile outside `[0, 100]` or a negative/NaN alpha.
///
/// # Complexity
/// O(n log n) for the triangulation, plus the pixels of the kept triangles'
/// bounding boxes (clipped).
pub fn alpha_shape(
    points: &[DVec2],
    width: u32,
    height: u32,
    params: &AlphaParams,
) -> Result<Hull> {
    let mut mask = Mask::new(width, height)?;
    if !(0.0..=100.0).contains(&params.percentile) {
        return Err(Error::InvalidParameter {
            what: "percentile",
            message: format!("{} is not in [0, 100]", params.percentile),
        });
    }
    if let Some(a) = params.alpha {
        if a.is_nan() || a < 0.0 {
            return Err(Error::InvalidParameter {
                what: "alpha",
                message: format!("{a} must be ≥ 0"),
            });
        }
    }
    let Some(t) = delaunay(points)? else {
        return Ok(Hull { mask, area: 0.0, alpha: 0.0, kept: 0, triangles: 0 });
    };
    let (tri, half) = (&t.triangles, &t.halfedges);
    let next = |e: usize| if e % 3 == 2 { e - 2 } else { e + 1 };
    let pos = |e: usize| points[tri[e] as usize];
    let alpha = match params.alpha {
        Some(a) => a,
        None => {
            // Each undirected edge once: hull edges, and the half-edge of a
            // pair with the smaller index.
            // Squared lengths, and a selection rather than a sort: the
            // percentile needs two order statistics, and the square root is
            // monotone, so it is taken of those two alone (the same values
            // to the bit as sorting the lengths, tested).
            let mut len2: Vec<f64> = Vec::with_capacity(tri.len() / 2 + 3);
            for (e, &twin) in half.iter().enumerate() {
                if twin == NO_EDGE || (e as u32) < twin {
                    len2.push(pos(e).distance_squared(pos(next(e))));
                }
            }
            prctile_of_squares(&mut len2, params.percentile)
        }
    };
    // Keep the triangles of circumradius ≤ alpha.
    let triangles = t.len();
    let mut keep = vec![false; triangles];
    let (mut area, mut kept) = (0.0, 0);
    for (k, slot) in keep.iter_mut().enumerate() {
        let [a, b, c] = [pos(3 * k), pos(3 * k + 1), pos(3 * k + 2)];
        let ar = 0.5 * ((b - a).perp_dot(c - a)).abs();
        let r = if ar > 1e-12 {
            (b - a).length() * (c - b).length() * (a - c).length() / (4.0 * ar)
        } else {
            f64::INFINITY
        };
        if r <= alpha {
            *slot = true;
            kept += 1;
            area += ar;
        }
    }
    // The union's boundary: edges of kept triangles whose other side is not
    // kept. Triangles of a triangulation do not overlap, so an even-odd
    // scanline fill between boundary crossings is exactly the union.
    let mut boundary = Vec::new();
    for e in 0..tri.len() {
        if keep[e / 3] && (half[e] == NO_EDGE || !keep[half[e] as usize / 3]) {
            boundary.push((pos(e), pos(next(e))));
        }
    }
    fill_union(&mut mask, &boundary);
    Ok(Hull { mask, area, alpha, kept, triangles })
}

/// Sets the pixels whose centre lies inside the region bounded by the
/// segments (even-odd rule along each row of pixel centres). An edge counts
/// for the rows whose centre `y + ½` lies in `[min y, max y)`, so a vertex
/// is crossed once and horizontal edges not at all; a centre on a
/// non-horizontal boundary edge is inside.
pub(crate) fn fill_union(mask: &mut Mask, edges: &[(DVec2, DVec2)]) {
    let h = mask.height() as f64;
    let mut cross: Vec<(u32, f64)> = Vec::with_capacity(4 * edges.len());
    for &(p, q) in edges {
        let (lo, hi) = if p.y <= q.y { (p, q) } else { (q, p) };
        if lo.y == hi.y {
            continue;
        }
        let y0 = fast_ceil(lo.y - 0.5).max(0.0);
        let y1 = (fast_ceil(hi.y - 0.5) - 1.0).min(h - 1.0);
        if y0 > y1 {
            continue;
        }
        let slope = (hi.x - lo.x) / (hi.y - lo.y);
        for y in y0 as u32..=y1 as u32 {
            cross.push((y, lo.x + (y as f64 + 0.5 - lo.y) * slope));
        }
    }
    cross.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for pair in cross.chunks_exact(2) {
        // Crossings of one row come in pairs (the region is closed).
        if pair[0].0 == pair[1].0 {
            span(mask, pair[0].0, pair[0].1, pair[1].1);
        }
    }
}

/// Sets the pixels whose centre lies in the closed triangle (the reference
/// the union fill is tested against).
#[cfg(test)]
pub(crate) fn raster_triangle(mask: &mut Mask, t: [DVec2; 3]) {
    let (ymin, ymax) = (t[0].y.min(t[1].y).min(t[2].y), t[0].y.max(t[1].y).max(t[2].y));
    let h = mask.height() as f64;
    // Rows whose centre y + ½ lies in [ymin, ymax].
    let y0 = fast_ceil(ymin - 0.5).max(0.0);
    let y1 = fast_floor(ymax - 0.5).min(h - 1.0);
    if y0 > y1 {
        return;
    }
    for y in y0 as u32..=y1 as u32 {
        let yc = y as f64 + 0.5;
        let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..3 {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            if (p.y <= yc && yc <= q.y) || (q.y <= yc && yc <= p.y) {
                if p.y == q.y {
                    xl = xl.min(p.x.min(q.x));
                    xr = xr.max(p.x.max(q.x));
                } else {
                    let x = p.x + (yc - p.y) * (q.x - p.x) / (q.y - p.y);
                    xl = xl.min(x);
                    xr = xr.max(x);
                }
            }
        }
        span(mask, y, xl, xr);
    }
}

/// Sets the pixels of row `y` whose centre x + ½ lies in `[xl, xr]`.
pub(crate) fn span(mask: &mut Mask, y: u32, xl: f64, xr: f64) {
    // Also rejects NaN ends.
    if xl.partial_cmp(&xr).is_none_or(|o| o.is_gt()) {
        return;
    }
    let w = mask.width() as f64;
    let x0 = fast_ceil((xl - 0.5).max(-1.0)).max(0.0);
    let x1 = (fast_floor((xr - 0.5).min(w)) + 1.0).min(w);
    if x0 < x1 {
        mask.set_span(y, x0 as u32, x1 as u32);
    }
}

/// `floor` without a libm call (plain SSE2 has no rounding instruction);
/// for |x| < 2⁶².
#[inline]
fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `ceil`, as [`fast_floor`].
#[inline]
fn fast_ceil(x: f64) -> f64 {
    -fast_floor(-x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prctile_is_matlabs() {
        let v = [1.0, 2.0, 3.0, 4.0];
        // Value k at 100(k − ½)/n: 12.5, 37.5, 62.5, 87.5.
        assert_eq!(prctile(&v, 12.5), 1.0);
        assert_eq!(prctile(&v, 50.0), 2.5);
        assert_eq!(prctile(&v, 87.5), 4.0);
        assert_eq!(prctile(&v, 95.0), 4.0);
        assert_eq!(prctile(&v, 5.0), 1.0);
        assert!((prctile(&v, 75.0) - 3.5).abs() < 1e-12);
    }

    #[test]
    fn selected_percentile_of_squares_is_the_sorted_lengths_to_the_bit() {
        // Scattered values in [0, 1) from a multiplicative hash.
        let scatter = |k: usize| {
            ((k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [1usize, 2, 3, 4, 7, 20, 101, 1000] {
            for trial in 0..20 {
                // Lengths with ties and zeros (duplicate points) among them.
                let len: Vec<f64> = (0..n)
                    .map(|i| match (i + trial) % 7 {
                        0 => 0.0,
                        1 => 2.5,
                        _ => 40.0 * scatter(1 + i + 1000 * trial),
                    })
                    .collect();
                let mut squares: Vec<f64> = len.iter().map(|l| l * l).collect();
                let mut sorted: Vec<f64> = squares.iter().map(|s| s.sqrt()).collect();
                sorted.sort_by(f64::total_cmp);
                for p in [0.0, 3.0, 12.5, 50.0, 87.5, 95.0, 99.9, 100.0, 100.0 * scatter(n + trial)]
                {
                    let want = prctile(&sorted, p);
                    let got = prctile_of_squares(&mut squares, p);
                    assert_eq!(got.to_bits(), want.to_bits(), "n {n} p {p}: {got} vs {want}");
                }
            }
        }
        assert!(prctile_of_squares(&mut [], 50.0).is_nan());
    }

    #[test]
    fn fast_rounding_matches_std() {
        for k in -2000..2000 {
            let x = k as f64 * 0.37 - 0.5;
            assert_eq!(fast_floor(x), x.floor());
            assert_eq!(fast_ceil(x), x.ceil());
        }
        assert_eq!(fast_floor(-0.0), 0.0);
    }

    #[test]
    fn union_fill_equals_triangle_raster() {
        // Two triangles sharing an edge: the fill of the outer boundary
        // covers what rasterising both covers (up to centres exactly on a
        // horizontal edge).
        let (a, b, c, d) = (
            DVec2::new(1.2, 0.7),
            DVec2::new(9.3, 1.1),
            DVec2::new(8.1, 7.9),
            DVec2::new(0.9, 6.2),
        );
        let mut m1 = Mask::new(12, 10).unwrap();
        raster_triangle(&mut m1, [a, b, c]);
        raster_triangle(&mut m1, [a, c, d]);
        let mut m2 = Mask::new(12, 10).unwrap();
        fill_union(&mut m2, &[(a, b), (b, c), (c, d), (d, a)]);
        assert_eq!(m1, m2);
    }

    #[test]
    fn triangle_raster_uses_pixel_centres() {
        let mut m = Mask::new(4, 4).unwrap();
        // Covers the centres (0.5, 0.5), (1.5, 0.5), (0.5, 1.5) exactly.
        raster_triangle(&mut m, [DVec2::new(0.5, 0.5), DVec2::new(2.5, 0.5), DVec2::new(0.5, 2.5)]);
        assert_eq!(m.count(), 6);
        assert!(m.get(0, 0) && m.get(2, 0) && m.get(0, 2) && m.get(1, 1) && !m.get(2, 2));
    }
}
