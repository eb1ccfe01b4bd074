//! The vertices of the 3-D convex hull of the model points, computed once
//! per model so that the bounds project only the points that can be
//! extreme.
//!
//! Incremental construction on points moved by a tiny fixed offset: a step
//! of 10⁻⁹·R toward the centroid (so points on the hull's faces and edges —
//! wireframe samples along straight edges — fall strictly inside) plus a
//! 10⁻¹³·R random jitter (general position, so that plain `f64`
//! orientation tests decide correctly). Each point moves by at most
//! `JITTER`·R. The hull of the moved points contains every moved point, so
//! every original point lies within `2·JITTER·R` of the hull of the
//! original vertices; the bounds widen their rectangles by the image of
//! that distance (see `VolumeModel`).

use glam::DVec3;
use std::collections::HashSet;

/// Largest distance a point is moved, relative to the model radius.
pub(crate) const JITTER: f64 = 1.1e-9;

/// A deterministic value in `[−1, 1]` from a counter.
fn unit(k: u64) -> f64 {
    let mut z = k.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(0x632b_e59b_d9b4_e019);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn orient(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    (b - a).cross(c - a).dot(d - a)
}

/// Indices of the points that are vertices of the convex hull of the
/// jittered points, sorted. All indices when the points do not span 3-D.
pub(crate) fn hull_vertices(points: &[DVec3]) -> Vec<usize> {
    let n = points.len();
    let all = || (0..n).collect::<Vec<_>>();
    if n < 5 {
        return all();
    }
    let radius = points.iter().map(|p| p.length()).fold(0.0f64, f64::max).max(1e-3);
    let centroid = points.iter().sum::<DVec3>() / n as f64;
    let (inward, random) = (1e-9 * radius, 1e-13 * radius / 3f64.sqrt());
    let p: Vec<DVec3> = points
        .iter()
        .enumerate()
        .map(|(i, &q)| {
            let towards = (centroid - q).normalize_or_zero();
            let k = 3 * i as u64;
            q + inward * towards + random * DVec3::new(unit(k), unit(k + 1), unit(k + 2))
        })
        .collect();
    // Initial tetrahedron: far-apart points.
    let i0 = 0;
    let i1 = (0..n)
        .max_by(|&a, &b| p[a].distance_squared(p[i0]).total_cmp(&p[b].distance_squared(p[i0])))
        .unwrap_or(0);
    let line = p[i1] - p[i0];
    let i2 = (0..n)
        .max_by(|&a, &b| {
            line.cross(p[a] - p[i0])
                .length_squared()
                .total_cmp(&line.cross(p[b] - p[i0]).length_squared())
        })
        .unwrap_or(0);
    let i3 = (0..n)
        .max_by(|&a, &b| {
            orient(p[i0], p[i1], p[i2], p[a])
                .abs()
                .total_cmp(&orient(p[i0], p[i1], p[i2], p[b]).abs())
        })
        .unwrap_or(0);
    let vol = orient(p[i0], p[i1], p[i2], p[i3]);
    if vol.abs() <= 1e-12 * radius.powi(3)
        || [i0, i1, i2, i3].iter().collect::<HashSet<_>>().len() < 4
    {
        return all();
    }
    // Faces oriented so that the inside is on the negative side.
    let mut faces: Vec<[usize; 3]> = if vol > 0.0 {
        vec![[i0, i2, i1], [i0, i1, i3], [i1, i2, i3], [i0, i3, i2]]
    } else {
        vec![[i0, i1, i2], [i0, i3, i1], [i1, i3, i2], [i0, i2, i3]]
    };
    let mut edges: HashSet<(usize, usize)> = HashSet::new();
    for (k, q) in p.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&k) {
            continue;
        }
        let visible: Vec<bool> =
            faces.iter().map(|f| orient(p[f[0]], p[f[1]], p[f[2]], *q) > 0.0).collect();
        if !visible.iter().any(|&v| v) {
            continue;
        }
        edges.clear();
        for (f, _) in faces.iter().zip(&visible).filter(|(_, &v)| v) {
            edges.extend([(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]);
        }
        let mut next: Vec<[usize; 3]> = Vec::with_capacity(faces.len() + 8);
        for (f, &v) in faces.iter().zip(&visible) {
            if !v {
                next.push(*f);
            }
        }
        for &(a, b) in &edges {
            if !edges.contains(&(b, a)) {
                // A horizon edge: it keeps the orientation it had in the
                // visible face, so the new face faces outward.
                next.push([a, b, k]);
            }
        }
        faces = next;
    }
    let mut v: Vec<usize> =
        faces.iter().flatten().copied().collect::<HashSet<_>>().into_iter().collect();
    v.sort_unstable();
    v
}

/// Keeps, along the input order, the fewest points such that every dropped
/// point lies within `tol` of the segment between the kept points around
/// it (a greedy chord walk); returns the kept indices and the largest
/// distance actually found. Every dropped point is then within that
/// distance of the convex hull of the kept ones, since the segment lies in
/// it.
pub(crate) fn simplify(points: &[DVec3], tol: f64) -> (Vec<usize>, f64) {
    let n = points.len();
    if n <= 2 || tol <= 0.0 {
        return ((0..n).collect(), 0.0);
    }
    let seg_dist = |p: DVec3, a: DVec3, b: DVec3| {
        let ab = b - a;
        let t = ((p - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        (p - a - ab * t).length()
    };
    let mut keep = vec![0usize];
    let mut worst = 0.0f64;
    let mut a = 0usize;
    while a + 1 < n {
        // Extend the chord from `a` as far as every point in between stays
        // within `tol`.
        let mut b = a + 1;
        let mut chord_worst = 0.0;
        while b + 1 < n {
            let cand = b + 1;
            let w = (a + 1..cand)
                .map(|i| seg_dist(points[i], points[a], points[cand]))
                .fold(0.0, f64::max);
            if w > tol {
                break;
            }
            b = cand;
            chord_worst = w;
        }
        worst = worst.max(chord_worst);
        keep.push(b);
        a = b;
    }
    (keep, worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simplify_keeps_chords_within_tolerance() {
        // A quarter circle of radius 1 sampled every ~1 cm.
        let pts: Vec<DVec3> = (0..=157)
            .map(|k| {
                let t = k as f64 / 100.0;
                DVec3::new(t.cos(), t.sin(), 0.0)
            })
            .collect();
        let (keep, worst) = simplify(&pts, 5e-3);
        assert!(keep.len() < pts.len() / 4, "{}", keep.len());
        assert!(worst <= 5e-3);
        assert_eq!((keep[0], *keep.last().unwrap()), (0, pts.len() - 1));
        // Every point is within `worst` of the polyline of kept points.
        for (i, p) in pts.iter().enumerate() {
            let k = keep.partition_point(|&j| j <= i);
            if k == 0 || k == keep.len() {
                continue;
            }
            let (a, b) = (pts[keep[k - 1]], pts[keep[k]]);
            let ab = b - a;
            let t = ((*p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
            assert!((*p - a - ab * t).length() <= worst + 1e-15);
        }
    }

    #[test]
    fn cube_corners_are_the_vertices() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push(DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64));
        }
        // Points inside, on faces and on edges.
        for k in 0..200 {
            let t = |j: u64| 0.5 + 0.5 * unit(1000 + 3 * k + j);
            pts.push(DVec3::new(t(0), t(1), t(2)));
            pts.push(DVec3::new(t(0), t(1), 1.0));
            pts.push(DVec3::new(t(0), 0.0, 1.0));
        }
        // The corners, and hardly anything else: a sample within ~10⁻⁹ of a
        // corner may survive as an extra vertex (harmless: a superset).
        let v = hull_vertices(&pts);
        assert!((0..8).all(|c| v.contains(&c)), "{v:?}");
        assert!(v.len() <= 12, "{v:?}");
    }

    #[test]
    fn every_point_is_inside_the_hull_of_the_vertices() {
        let pts: Vec<DVec3> = (0..500)
            .map(|k| DVec3::new(unit(3 * k), unit(3 * k + 1), 0.5 * unit(3 * k + 2)))
            .collect();
        let v = hull_vertices(&pts);
        assert!(v.len() < pts.len());
        // Brute force: a point outside conv(V) would be strictly beyond some
        // plane through three vertices with all vertices on one side.
        for (a, &ia) in v.iter().enumerate() {
            for (b, &ib) in v.iter().enumerate().skip(a + 1) {
                for &ic in v.iter().skip(b + 1) {
                    let (pa, pb, pc) = (pts[ia], pts[ib], pts[ic]);
                    let side: Vec<f64> = v.iter().map(|&i| orient(pa, pb, pc, pts[i])).collect();
                    let tol = 1e-9;
                    let all_neg = side.iter().all(|&s| s <= tol);
                    let all_pos = side.iter().all(|&s| s >= -tol);
                    if all_neg || all_pos {
                        for q in &pts {
                            let s = orient(pa, pb, pc, *q);
                            assert!(
                                if all_neg { s <= tol } else { s >= -tol },
                                "a point beyond a hull plane"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod count_tests {
    use super::*;

    #[test]
    #[allow(clippy::print_stdout)]
    fn wireframe_box_keeps_few_vertices() {
        // The two-box car sampled densely (about 40 points per long edge).
        let pts = crate::synthetic::box_car_points(0.05).expect("a valid step");
        let v = hull_vertices(&pts);
        println!("box wireframe: {} of {} points are hull vertices", v.len(), pts.len());

        assert!(v.len() <= 40, "{}", v.len());
    }
}
