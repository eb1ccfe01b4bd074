//! Delaunay triangulation by sweep-hull (the algorithm of Mapbox's
//! delaunator): points sorted by distance from a seed triangle's
//! circumcentre are added one by one to a convex hull kept as a linked
//! list with an angular hash; each new point is joined to the hull edges
//! it sees, and the new triangles are made Delaunay by edge flips.
//!
//! Plain `f64` predicates, which is right for image coordinates; a point
//! the hull walk cannot place (a near-duplicate, or a degenerate case) is
//! left out, so the triangulation covers a subset of the points' hull —
//! still inside it, which is all the volume bounds rely on.

use glam::DVec2;

/// A triangulation: `triangles[3t..3t+3]` are the counter-clockwise
/// vertices of triangle `t` (indices into the input); `halfedges[e]` is the
/// opposite half-edge of half-edge `e` (from `triangles[e]` to the next
/// vertex of its triangle), or `u32::MAX` on the convex hull.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Delaunay {
    /// Vertex indices, three per triangle.
    pub triangles: Vec<u32>,
    /// Twin of each half-edge, `u32::MAX` on the hull.
    pub halfedges: Vec<u32>,
}

/// No twin: a hull edge.
pub const NO_EDGE: u32 = u32::MAX;

#[inline]
fn ccw(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Whether `d` lies strictly inside the circumcircle of the
/// counter-clockwise triangle `(a, b, c)`.
#[inline]
fn in_circle(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (ad, bd, cd) = (a - d, b - d, c - d);
    let (al, bl, cl) = (ad.length_squared(), bd.length_squared(), cd.length_squared());
    ad.x * (bd.y * cl - bl * cd.y) - ad.y * (bd.x * cl - bl * cd.x)
        + al * (bd.x * cd.y - bd.y * cd.x)
        > 0.0
}

fn circumradius2(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let (d, e) = (b - a, c - a);
    let (bl, cl) = (d.length_squared(), e.length_squared());
    let det = 0.5 / d.perp_dot(e);
    let x = (e.y * bl - d.y * cl) * det;
    let y = (d.x * cl - e.x * bl) * det;
    let r = x * x + y * y;
    if r.is_finite() {
        r
    } else {
        f64::INFINITY
    }
}

fn circumcentre(a: DVec2, b: DVec2, c: DVec2) -> DVec2 {
    let (d, e) = (b - a, c - a);
    let (bl, cl) = (d.length_squared(), e.length_squared());
    let det = 0.5 / d.perp_dot(e);
    a + DVec2::new((e.y * bl - d.y * cl) * det, (d.x * cl - e.x * bl) * det)
}

/// Monotone in the angle of `d` (a cheap stand-in for `atan2`), in `[0, 1)`.
fn pseudo_angle(d: DVec2) -> f64 {
    let p = d.x / (d.x.abs() + d.y.abs());
    (if d.y > 0.0 { 3.0 - p } else { 1.0 + p }) / 4.0
}

struct Builder<'a> {
    pts: &'a [DVec2],
    triangles: Vec<u32>,
    halfedges: Vec<u32>,
    hull_prev: Vec<u32>,
    hull_next: Vec<u32>,
    hull_tri: Vec<u32>,
    hull_hash: Vec<u32>,
    hull_start: u32,
    centre: DVec2,
    stack: Vec<u32>,
}

impl Builder<'_> {
    fn key(&self, p: DVec2) -> usize {
        let n = self.hull_hash.len();
        ((pseudo_angle(p - self.centre) * n as f64).floor() as usize) % n
    }

    fn link(&mut self, a: u32, b: u32) {
        self.halfedges[a as usize] = b;
        if b != NO_EDGE {
            self.halfedges[b as usize] = a;
        }
    }

    fn add(&mut self, i0: u32, i1: u32, i2: u32, a: u32, b: u32, c: u32) -> u32 {
        let t = self.triangles.len() as u32;
        self.triangles.extend([i0, i1, i2]);
        self.halfedges.extend([NO_EDGE; 3]);
        self.link(t, a);
        self.link(t + 1, b);
        self.link(t + 2, c);
        t
    }

    /// Flips edges until the triangles around `a` are Delaunay; returns the
    /// half-edge that ends at the new point.
    fn legalize(&mut self, mut a: u32) -> u32 {
        let mut ar;
        self.stack.clear();
        loop {
            let b = self.halfedges[a as usize];
            let a0 = a - a % 3;
            ar = a0 + (a + 2) % 3;
            if b == NO_EDGE {
                match self.stack.pop() {
                    Some(e) => {
                        a = e;
                        continue;
                    }
                    None => break,
                }
            }
            let b0 = b - b % 3;
            let al = a0 + (a + 1) % 3;
            let bl = b0 + (b + 2) % 3;
            let p0 = self.triangles[ar as usize];
            let pr = self.triangles[a as usize];
            let pl = self.triangles[al as usize];
            let p1 = self.triangles[bl as usize];
            let v = |k: u32| self.pts[k as usize];
            if in_circle(v(p0), v(pr), v(pl), v(p1)) {
                self.triangles[a as usize] = p1;
                self.triangles[b as usize] = p0;
                let hbl = self.halfedges[bl as usize];
                if hbl == NO_EDGE {
                    // The flipped edge was on the hull: repoint the hull.
                    let mut e = self.hull_start;
                    loop {
                        if self.hull_tri[e as usize] == bl {
                            self.hull_tri[e as usize] = a;
                            break;
                        }
                        e = self.hull_prev[e as usize];
                        if e == self.hull_start {
                            break;
                        }
                    }
                }
                self.link(a, hbl);
                let har = self.halfedges[ar as usize];
                self.link(b, har);
                self.link(ar, bl);
                let br = b0 + (b + 1) % 3;
                self.stack.push(br);
            } else {
                match self.stack.pop() {
                    Some(e) => a = e,
                    None => break,
                }
            }
        }
        ar
    }
}

/// The Delaunay triangulation of `pts`, or `None` when it has no triangle
/// (fewer than 3 distinct points, or all collinear). Coordinates should be
/// finite: with NaN or ∞ the result is unspecified (but the call returns);
/// [`delaunay`](crate::delaunay) checks them and reports an error.
///
/// The sweep-hull construction with plain `f64` predicates can, on runs of
/// nearly collinear points (projected straight wireframe edges), make
/// triangles that overlap. That is caught in O(n) — the triangles' areas
/// then add up to more than the area inside the hull edges — and such
/// inputs are triangulated again by spade (robust predicates, about 4×
/// slower), as are inputs where the sweep could not place a point (which
/// would leave a corner of the hull out).
pub fn triangulate(pts: &[DVec2]) -> Option<Delaunay> {
    let (t, dropped) = sweep(pts)?;
    if !dropped && t.is_consistent(pts) {
        Some(t)
    } else {
        robust(pts)
    }
}

impl Delaunay {
    /// Whether every triangle is counter-clockwise, the triangles' areas
    /// add up to the area the hull edges enclose (to rounding; otherwise
    /// some overlap), and those edges turn left at every vertex (otherwise
    /// a part of the points' hull is left out), once around.
    fn is_consistent(&self, pts: &[DVec2]) -> bool {
        let p = |e: usize| pts[self.triangles[e] as usize];
        let next = |e: usize| if e % 3 == 2 { e - 2 } else { e + 1 };
        let (mut sum, mut scale) = (0.0f64, 0.0f64);
        for t in self.triangles.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| pts[t[k] as usize]);
            let ar = ccw(a, b, c);
            if ar.is_nan() || ar < 0.0 {
                return false;
            }
            sum += ar;
            scale += ar.abs();
        }
        let mut enclosed = 0.0f64;
        // The hull's turn at every vertex: left (to rounding), else the
        // boundary cuts into the points' hull.
        let mut after = vec![u32::MAX; pts.len()];
        for e in 0..self.triangles.len() {
            if self.halfedges[e] == NO_EDGE {
                enclosed += p(e).perp_dot(p(next(e)));
                after[self.triangles[e] as usize] = self.triangles[next(e)];
            }
        }
        let mut turning = 0.0f64;
        for e in 0..self.triangles.len() {
            if self.halfedges[e] == NO_EDGE {
                let (a, b) = (self.triangles[e], self.triangles[next(e)]);
                let c = after[b as usize];
                if c == u32::MAX {
                    return false;
                }
                let (pa, pb, pc) = (pts[a as usize], pts[b as usize], pts[c as usize]);
                let turn = ccw(pa, pb, pc);
                if turn < -1e-9 * (pb - pa).length() * (pc - pb).length() {
                    return false;
                }
                turning += turn.atan2((pb - pa).dot(pc - pb));
            }
        }
        // Once around, not twice (a boundary that winds twice turns left
        // everywhere too, and its triangles overlap consistently).
        (turning - std::f64::consts::TAU).abs() <= 1e-6
            && (sum - enclosed).abs() <= 1e-9 * scale.max(1e-300)
    }
}

/// The triangulation by spade ([`triangulate`]'s fallback), in the same
/// layout: the input indices of each inner face's corners, counter-
/// clockwise, and the twin of every half-edge.
fn robust(pts: &[DVec2]) -> Option<Delaunay> {
    use spade::{DelaunayTriangulation, Point2, Triangulation};
    use std::collections::HashMap;
    let sp = DelaunayTriangulation::<Point2<f64>>::bulk_load(
        pts.iter().map(|p| Point2::new(p.x, p.y)).collect(),
    )
    .ok()?;
    // spade merges duplicates and numbers vertices its own way: back to the
    // first input index at each position.
    let mut index: HashMap<(u64, u64), u32> = HashMap::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        index.entry((p.x.to_bits(), p.y.to_bits())).or_insert(i as u32);
    }
    let mut triangles = Vec::new();
    for f in sp.inner_faces() {
        for v in f.positions() {
            let key = (v.x.to_bits(), v.y.to_bits());
            triangles.push(*index.get(&key)?);
        }
    }
    if triangles.is_empty() {
        return None;
    }
    let mut edge: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len());
    let next = |e: usize| if e % 3 == 2 { e - 2 } else { e + 1 };
    for e in 0..triangles.len() {
        edge.insert((triangles[e], triangles[next(e)]), e as u32);
    }
    let halfedges = (0..triangles.len())
        .map(|e| edge.get(&(triangles[next(e)], triangles[e])).copied().unwrap_or(NO_EDGE))
        .collect();
    Some(Delaunay { triangles, halfedges })
}

/// The sweep-hull construction of [`triangulate`], and whether it left out
/// a point it could not place (other than an exact duplicate).
fn sweep(pts: &[DVec2]) -> Option<(Delaunay, bool)> {
    let n = pts.len();
    if n < 3 || n >= (u32::MAX / 4) as usize {
        return None;
    }
    let (lo, hi) = pts
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let c = 0.5 * (lo + hi);
    let i0 = (0..n)
        .min_by(|&a, &b| pts[a].distance_squared(c).total_cmp(&pts[b].distance_squared(c)))?;
    let p0 = pts[i0];
    let i1 = (0..n)
        .filter(|&i| i != i0 && pts[i] != p0)
        .min_by(|&a, &b| pts[a].distance_squared(p0).total_cmp(&pts[b].distance_squared(p0)))?;
    let p1 = pts[i1];
    let (mut i2, mut r2) = (usize::MAX, f64::INFINITY);
    for (i, &p) in pts.iter().enumerate() {
        if i == i0 || i == i1 {
            continue;
        }
        let r = circumradius2(p0, p1, p);
        if r < r2 {
            i2 = i;
            r2 = r;
        }
    }
    if !r2.is_finite() {
        return None;
    }
    let (i1, i2) = if ccw(p0, p1, pts[i2]) < 0.0 { (i2, i1) } else { (i1, i2) };
    let centre = circumcentre(pts[i0], pts[i1], pts[i2]);
    let mut ids: Vec<u32> = (0..n as u32).collect();
    let dist: Vec<f64> = pts.iter().map(|p| p.distance_squared(centre)).collect();
    ids.sort_unstable_by(|&a, &b| dist[a as usize].total_cmp(&dist[b as usize]).then(a.cmp(&b)));
    let hash = (n as f64).sqrt().ceil() as usize;
    let mut bld = Builder {
        pts,
        triangles: Vec::with_capacity(6 * n),
        halfedges: Vec::with_capacity(6 * n),
        hull_prev: vec![0; n],
        hull_next: vec![0; n],
        hull_tri: vec![0; n],
        hull_hash: vec![NO_EDGE; hash.max(1)],
        hull_start: i0 as u32,
        centre,
        stack: Vec::new(),
    };
    let (i0, i1, i2) = (i0 as u32, i1 as u32, i2 as u32);
    bld.hull_next[i0 as usize] = i1;
    bld.hull_prev[i2 as usize] = i1;
    bld.hull_next[i1 as usize] = i2;
    bld.hull_prev[i0 as usize] = i2;
    bld.hull_next[i2 as usize] = i0;
    bld.hull_prev[i1 as usize] = i0;
    bld.hull_tri[i0 as usize] = 0;
    bld.hull_tri[i1 as usize] = 1;
    bld.hull_tri[i2 as usize] = 2;
    for i in [i0, i1, i2] {
        let k = bld.key(pts[i as usize]);
        bld.hull_hash[k] = i;
    }
    bld.add(i0, i1, i2, NO_EDGE, NO_EDGE, NO_EDGE);
    let mut prev: Option<DVec2> = None;
    let mut dropped = false;
    for &i in &ids {
        let p = pts[i as usize];
        // Skip exact duplicates (they sort next to each other) and seeds.
        if prev == Some(p) || i == i0 || i == i1 || i == i2 {
            prev = Some(p);
            continue;
        }
        prev = Some(p);
        // A hull vertex near p's angle, then the first edge p sees.
        let key = bld.key(p);
        let mut start = NO_EDGE;
        for j in 0..bld.hull_hash.len() {
            let s = bld.hull_hash[(key + j) % bld.hull_hash.len()];
            if s != NO_EDGE && s != bld.hull_next[s as usize] {
                start = s;
                break;
            }
        }
        if start == NO_EDGE {
            dropped = true;
            continue;
        }
        let start = bld.hull_prev[start as usize];
        let mut e = start;
        let mut found = true;
        loop {
            let q = bld.hull_next[e as usize];
            if ccw(p, pts[e as usize], pts[q as usize]) < 0.0 {
                break;
            }
            e = q;
            if e == start {
                found = false;
                break;
            }
        }
        if !found {
            dropped = true;
            continue; // a near-duplicate or a degenerate point: left out
        }
        let ht = bld.hull_tri[e as usize];
        let t = bld.add(e, i, bld.hull_next[e as usize], NO_EDGE, NO_EDGE, ht);
        bld.hull_tri[i as usize] = bld.legalize(t + 2);
        bld.hull_tri[e as usize] = t;
        // Walk forward along the hull.
        let mut nx = bld.hull_next[e as usize];
        loop {
            let q = bld.hull_next[nx as usize];
            if ccw(p, pts[nx as usize], pts[q as usize]) >= 0.0 {
                break;
            }
            let (hi_, hn) = (bld.hull_tri[i as usize], bld.hull_tri[nx as usize]);
            let t = bld.add(nx, i, q, hi_, NO_EDGE, hn);
            bld.hull_tri[i as usize] = bld.legalize(t + 2);
            bld.hull_next[nx as usize] = nx; // removed from the hull
            nx = q;
        }
        // And backward, if the first visible edge was the walk's start.
        if e == start {
            loop {
                let q = bld.hull_prev[e as usize];
                if ccw(p, pts[q as usize], pts[e as usize]) >= 0.0 {
                    break;
                }
                let (he, hq) = (bld.hull_tri[e as usize], bld.hull_tri[q as usize]);
                let t = bld.add(q, i, e, NO_EDGE, he, hq);
                bld.legalize(t + 2);
                bld.hull_tri[q as usize] = t;
                bld.hull_next[e as usize] = e;
                e = q;
            }
        }
        bld.hull_start = e;
        bld.hull_prev[i as usize] = e;
        bld.hull_next[e as usize] = i;
        bld.hull_prev[nx as usize] = i;
        bld.hull_next[i as usize] = nx;
        let ki = bld.key(p);
        bld.hull_hash[ki] = i;
        let ke = bld.key(pts[e as usize]);
        bld.hull_hash[ke] = e;
    }
    Some((Delaunay { triangles: bld.triangles, halfedges: bld.halfedges }, dropped))
}

impl Delaunay {
    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len() / 3
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_input_returns() {
        let mut pts: Vec<DVec2> =
            (0..50).map(|k| DVec2::new((k % 7) as f64, (k / 7) as f64)).collect();
        pts[10] = DVec2::new(f64::NAN, 1.0);
        pts[20] = DVec2::new(f64::INFINITY, 2.0);
        let _ = triangulate(&pts);
        assert!(triangulate(&[DVec2::ZERO, DVec2::X]).is_none());
        assert!(triangulate(&[DVec2::ZERO, DVec2::X, DVec2::new(2.0, 0.0)]).is_none());
    }
}
