//! Integration tests of volume-bounds: alpha shapes of known shapes, masks
//! and integral images, typed errors, and the bounds over random cells
//! against sampled exact values.
#![allow(clippy::unwrap_used)]

use geometry::{Camera, Dim, Interval, Pose, PoseCell, PoseSpace};
use glam::{DVec2, DVec3};
use volume_bounds::{
    alpha_shape, AlphaParams, BoundKind, Error, IntegralImage, Mask, Segment, VolumeModel,
};

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Points uniform in the L = [0,40]² minus [15,40]² (area 1600 − 625 = 975).
fn l_points(rng: &mut Rng, n: usize) -> Vec<DVec2> {
    let mut v = Vec::with_capacity(n);
    while v.len() < n {
        let p = DVec2::new(40.0 * rng.f64(), 40.0 * rng.f64());
        if p.x < 15.0 || p.y < 15.0 {
            v.push(p + DVec2::splat(4.0));
        }
    }
    v
}

/// Area of the convex hull (monotone chain), written independently here.
fn convex_area(pts: &[DVec2]) -> f64 {
    let mut p: Vec<DVec2> = pts.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let n = hull.len();
    (0..n).map(|i| hull[i].perp_dot(hull[(i + 1) % n])).sum::<f64>().abs() / 2.0
}

#[test]
fn alpha_shape_recovers_a_non_convex_area() {
    let mut rng = Rng(1);
    let pts = l_points(&mut rng, 3000);
    let hull = alpha_shape(&pts, 50, 50, &AlphaParams::default()).unwrap();
    assert!((hull.area - 975.0).abs() < 0.05 * 975.0, "alpha-shape area {}", hull.area);
    let convex = convex_area(&pts);
    assert!(convex > 1.25 * 975.0, "the convex hull would not: {convex}");
    // Pixels roughly match the area; the notch stays empty.
    assert!((hull.mask.count() as f64 - hull.area).abs() < 0.08 * hull.area);
    assert!(!hull.mask.get(35, 35));
    let inf = alpha_shape(
        &pts,
        50,
        50,
        &AlphaParams { alpha: Some(f64::INFINITY), ..Default::default() },
    )
    .unwrap();
    assert!((inf.area - convex).abs() < 1e-6 * convex, "{} vs {convex}", inf.area);
    assert_eq!(inf.kept, inf.triangles);
}

#[test]
fn alpha_shape_is_permutation_invariant() {
    let mut rng = Rng(2);
    let pts = l_points(&mut rng, 800);
    let a = alpha_shape(&pts, 50, 50, &AlphaParams::default()).unwrap();
    let mut shuffled = pts.clone();
    for i in (1..shuffled.len()).rev() {
        let j = (rng.f64() * (i + 1) as f64) as usize;
        shuffled.swap(i, j);
    }
    let b = alpha_shape(&shuffled, 50, 50, &AlphaParams::default()).unwrap();
    assert_eq!(a.mask, b.mask);
    assert_eq!(a.kept, b.kept);
    assert!((a.area - b.area).abs() < 1e-9 * a.area);
    assert_eq!(a.alpha, b.alpha);
}

#[test]
fn degenerate_points_give_an_empty_mask() {
    let p = AlphaParams::default();
    for pts in [
        vec![],
        vec![DVec2::new(1.0, 1.0)],
        vec![DVec2::new(1.0, 1.0), DVec2::new(5.0, 5.0)],
        vec![DVec2::new(1.0, 1.0); 10],
        (0..20).map(|i| DVec2::new(i as f64, 2.0 * i as f64)).collect(),
    ] {
        let h = alpha_shape(&pts, 30, 30, &p).unwrap();
        assert_eq!(h.mask.count(), 0);
        assert_eq!(h.area, 0.0);
    }
    let nan = [DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(f64::NAN, 1.0)];
    assert!(matches!(alpha_shape(&nan, 30, 30, &p), Err(Error::NotFinite { .. })));
    assert!(matches!(alpha_shape(&nan, 0, 30, &p), Err(Error::EmptyImage { .. })));
    let bad = AlphaParams { percentile: 120.0, alpha: None };
    assert!(matches!(alpha_shape(&nan[..2], 30, 30, &bad), Err(Error::InvalidParameter { .. })));
}

#[test]
fn integral_image_counts_match_brute_force() {
    let mut rng = Rng(3);
    for _ in 0..20 {
        let (w, h) = (1 + (rng.f64() * 70.0) as u32, 1 + (rng.f64() * 50.0) as u32);
        let dens = rng.f64();
        let bools: Vec<bool> = (0..w * h).map(|_| rng.f64() < dens).collect();
        let m = Mask::from_bools(w, h, &bools).unwrap();
        assert_eq!(m.to_bools(), bools);
        let ii = IntegralImage::new(&m);
        assert_eq!(ii.total(), bools.iter().filter(|&&b| b).count() as u64);
        for _ in 0..200 {
            let r = |n: u32, rng: &mut Rng| (rng.f64() * (n as f64 + 20.0)) as i64 - 10;
            let (x0, x1, y0, y1) = (r(w, &mut rng), r(w, &mut rng), r(h, &mut rng), r(h, &mut rng));
            let mut brute = 0;
            for y in y0.max(0)..y1.min(h as i64) {
                for x in x0.max(0)..x1.min(w as i64) {
                    brute += bools[(y * w as i64 + x) as usize] as u64;
                }
            }
            assert_eq!(ii.count(x0, y0, x1, y1), brute);
        }
    }
    let mut m = Mask::new(130, 2).unwrap();
    m.set_span(1, 60, 129);
    assert_eq!(m.count(), 69);
    assert!(m.get(60, 1) && m.get(128, 1) && !m.get(59, 1) && !m.get(129, 1));
    assert!(matches!(Mask::from_bools(3, 3, &[true; 8]), Err(Error::BadLength { .. })));
}

/// A car-like wireframe: the edges of a body box and a cabin, sampled
/// every 12 cm.
fn car_points() -> Vec<DVec3> {
    volume_bounds::synthetic::box_car_points(0.12).unwrap()
}

/// A random cell of the paper's space, sized like branch-and-bound cells
/// near the leaves (1 to 16 leaf widths per dimension), in front of the
/// camera and roughly in view.
fn random_cell(rng: &mut Rng) -> PoseCell {
    let space = PoseSpace::default();
    let res = space.resolution();
    let root = space.root();
    let mut cell = root;
    for d in Dim::ALL {
        let iv = root.get(d);
        let w = (res[d as usize] * (1 << (rng.f64() * 5.0) as u32) as f64).min(iv.width());
        let span = match d {
            Dim::Depth => (4.0, 14.0),
            Dim::U | Dim::V => (-0.25, 0.25),
            _ => (iv.lo(), iv.hi()),
        };
        let lo = span.0 + rng.f64() * (span.1 - span.0 - w).max(0.0);
        cell = cell.with(d, Interval::new(lo, (lo + w).min(iv.hi())).unwrap());
    }
    cell
}

/// The `k`-th of a cell's sample points, in the cell's unit coordinates:
/// for `k < 16` a corner of the first four dimensions (each of the last
/// two taken with the first two's choice), else a random point.
fn sample_point(k: usize, rng: &mut Rng) -> [f64; 6] {
    std::array::from_fn(|j| {
        if k < 16 {
            f64::from(u8::from((k >> (j % 4)) & 1 == 1))
        } else {
            rng.f64()
        }
    })
}

/// A curved car outline: no three consecutive points collinear.
fn curved_points() -> Vec<DVec3> {
    let mut pts = Vec::new();
    for k in 0..5 {
        let y = -0.9 + 1.8 * k as f64 / 4.0;
        for i in 0..60 {
            let t = std::f64::consts::TAU * i as f64 / 60.0;
            let (c, s) = (t.cos(), t.sin());
            pts.push(DVec3::new(
                2.3 * c.signum() * c.abs().powf(0.6),
                y,
                0.7 * s.signum() * s.abs().powf(0.8),
            ));
        }
    }
    pts
}

#[test]
fn certified_bounds_hold_and_the_papers_recipe_is_measured() {
    let cam = Camera::new(160, 120).unwrap();
    let convex = AlphaParams { alpha: Some(f64::INFINITY), ..AlphaParams::default() };
    for (name, pts) in [("box", car_points()), ("curved", curved_points())] {
        check_bounds(name, VolumeModel::new(pts.clone(), cam, AlphaParams::default()).unwrap());
        check_bounds(&format!("{name}, convex"), VolumeModel::new(pts, cam, convex).unwrap());
    }
}

/// With a convex `π` the outside term's bound counts the background that
/// every pose of the cell covers: never below the term anywhere in the
/// cell (64 poses of each, corners among them), below `|Xᶜ|` on a fifth of
/// the leaf cells of the paper's grid at least (they are wide at 160 × 120:
/// `u` alone moves the car 9 px; measured 7 and 16 of 30 for the box car and
/// the curved outline), and, on a cell a micro-radian wide, within a
/// band of about a pixel along the hull's outline of the term at its centre.
#[test]
fn the_outside_bound_of_a_convex_volume_holds_and_bites() {
    let cam = Camera::new(160, 120).unwrap();
    let convex = AlphaParams { alpha: Some(f64::INFINITY), ..AlphaParams::default() };
    let space = PoseSpace::default();
    let res = space.resolution();
    for pts in [car_points(), curved_points()] {
        let model = VolumeModel::new(pts, cam, convex).unwrap();
        let mut rng = Rng(17);
        let (mut bites, mut leaves) = (0, 0);
        for round in 0..90 {
            // An empty segmentation (all background: the bound is then the
            // image less the covered pixels), a disc, or a car.
            let seg = match round % 3 {
                0 => Segment::new(Mask::new(160, 120).unwrap()),
                1 => Segment::new(
                    Mask::from_fn(160, 120, |x, y| (x as f64 - 70.0).hypot(y as f64 - 55.0) < 30.0)
                        .unwrap(),
                ),
                _ => Segment::new(model.hull(&random_cell(&mut rng).centre()).unwrap().mask),
            };
            // Cells of 1 to 16 leaf widths, one leaf, or nearly a pose.
            let mut cell = random_cell(&mut rng);
            let kind = (round / 3) % 3;
            if kind > 0 {
                for d in Dim::ALL {
                    let iv = cell.get(d);
                    let w = if kind == 1 { res[d as usize] } else { 1e-6 };
                    cell = cell.with(d, Interval::new(iv.lo(), iv.lo() + w).unwrap());
                }
            }
            let b = model.bound(&seg, &cell, BoundKind::Certified).unwrap();
            let mut worst = 0.0f64;
            for k in 0..64 {
                let t = sample_point(k, &mut rng);
                let exact = model.terms(&seg, &cell.lerp(t)).unwrap();
                assert!(
                    exact.outside <= b.outside,
                    "round {round}: |Xᶜ∩πᶜ| = {} above its bound {} over {cell:?} at {t:?}",
                    exact.outside,
                    b.outside
                );
                worst = worst.max(exact.outside);
            }
            if kind == 1 {
                leaves += 1;
                bites += usize::from(b.outside < seg.background() as f64);
            }
            if kind == 2 {
                let hull = model.hull(&cell.centre()).unwrap();
                let band = 4.0 * hull.area.sqrt() * 1.5 + 4.0;
                assert!(
                    b.outside - worst <= band,
                    "round {round}: a pose's bound {} is {} px above the term (band {band})",
                    b.outside,
                    b.outside - worst
                );
            }
        }
        assert!(bites * 5 >= leaves, "below |Xᶜ| on only {bites} of {leaves} leaves");
    }
}

#[allow(clippy::print_stdout)]
fn check_bounds(name: &str, model: VolumeModel) {
    let mut rng = Rng(4);
    let (mut samples, mut paper_low_inside, mut paper_low_outside) = (0u32, 0u32, 0u32);
    let (mut gap_cert, mut gap_paper) = (0.0f64, 0.0f64);
    for round in 0..120 {
        // Segmentations: blobs, or the car itself at a random pose.
        let seg = if round % 2 == 0 {
            let (cx, cy, r) = (160.0 * rng.f64(), 120.0 * rng.f64(), 10.0 + 50.0 * rng.f64());
            Segment::new(
                Mask::from_fn(160, 120, |x, y| (x as f64 - cx).hypot(y as f64 - cy) < r).unwrap(),
            )
        } else {
            let pose = random_cell(&mut rng).centre();
            Segment::new(model.hull(&pose).unwrap().mask)
        };
        let cell = random_cell(&mut rng);
        let cert = model.bound(&seg, &cell, BoundKind::Certified).unwrap();
        let paper = model.bound(&seg, &cell, BoundKind::Paper).unwrap();
        let mut best = (0.0f64, 0.0f64);
        for k in 0..10 {
            let t = std::array::from_fn(|j| {
                if k == 0 {
                    0.5
                } else if j == 0 && k == 1 {
                    0.0
                } else {
                    rng.f64()
                }
            });
            let pose: Pose = cell.lerp(t);
            let exact = model.terms(&seg, &pose).unwrap();
            assert!(
                exact.inside <= cert.inside,
                "round {round}: |X∩π| {} above the certified bound {}",
                exact.inside,
                cert.inside
            );
            assert!(
                exact.outside <= cert.outside,
                "round {round}: |Xᶜ∩πᶜ| above the certified bound"
            );
            samples += 1;
            paper_low_inside += (exact.inside > paper.inside) as u32;
            paper_low_outside += (exact.outside > paper.outside) as u32;
            best = (best.0.max(exact.inside), best.1.max(exact.outside));
        }
        gap_cert += (cert.inside - best.0) + (cert.outside - best.1);
        gap_paper += (paper.inside - best.0) + (paper.outside - best.1);
    }
    println!(
        "{name}: paper's recipe below a sampled value: inside {paper_low_inside}/{samples}, outside {paper_low_outside}/{samples}; \
         mean slack over the sampled max: certified {:.1} px, paper {:.1} px",
        gap_cert / 120.0,
        gap_paper / 120.0
    );
    assert!(gap_paper <= gap_cert, "the heuristic recipe is the tighter one");
}

#[test]
fn mismatched_sizes_are_errors() {
    let cam = Camera::new(64, 48).unwrap();
    let model = VolumeModel::new(car_points(), cam, AlphaParams::default()).unwrap();
    let seg = Segment::new(Mask::new(48, 64).unwrap());
    let pose = Pose { azimuth: 0.3, elevation: 1.0, tilt: 0.0, depth: 8.0, u: 0.0, v: 0.0 };
    assert!(matches!(model.terms(&seg, &pose), Err(Error::SizeMismatch { .. })));
    let cell = PoseCell::from_pose(&pose);
    assert!(matches!(
        model.bound(&seg, &cell, BoundKind::Certified),
        Err(Error::SizeMismatch { .. })
    ));
    assert!(matches!(
        VolumeModel::new(vec![], cam, AlphaParams::default()),
        Err(Error::EmptyModel)
    ));
    let a = Mask::new(4, 4).unwrap();
    assert!(matches!(a.and_count(&Mask::new(4, 5).unwrap()), Err(Error::SizeMismatch { .. })));
}

#[test]
fn exact_terms_add_up() {
    let cam = Camera::new(120, 90).unwrap();
    let model = VolumeModel::new(car_points(), cam, AlphaParams::default()).unwrap();
    let pose = Pose { azimuth: 0.4, elevation: 1.2, tilt: 0.0, depth: 9.0, u: 0.02, v: -0.03 };
    let pi = model.hull(&pose).unwrap().mask;
    assert!(pi.count() > 200, "the car is visible");
    let seg = Segment::new(Mask::from_fn(120, 90, |x, _| x < 60).unwrap());
    let t = model.terms(&seg, &pose).unwrap();
    let (xb, pb) = (seg.mask().to_bools(), pi.to_bools());
    let inside = xb.iter().zip(&pb).filter(|(x, p)| **x && **p).count() as f64;
    let outside = xb.iter().zip(&pb).filter(|(x, p)| !**x && !**p).count() as f64;
    assert_eq!((t.inside, t.outside), (inside, outside));
    // A car close enough to fill most of the image, and a segment covering
    // most of it too: |X| + |π| exceeds |I| (an underflow of the partial
    // sum |I| − |X| − |π| before this was reordered).
    let near = Pose { depth: 3.5, ..pose };
    let pi = model.hull(&near).unwrap().mask;
    let seg = Segment::new(Mask::from_fn(120, 90, |x, y| x > 3 || y > 3).unwrap());
    assert!(pi.count() + seg.mask().count() > 120 * 90, "{} + {}", pi.count(), seg.mask().count());
    let t = model.terms(&seg, &near).unwrap();
    let (xb, pb) = (seg.mask().to_bools(), pi.to_bools());
    let outside = xb.iter().zip(&pb).filter(|(x, p)| !**x && !**p).count() as f64;
    assert_eq!(t.outside, outside);
}

/// A triangle by its corners' bits, sorted (triangulations number their
/// vertices and order their corners differently).
fn corner_key(t: [DVec2; 3]) -> [(u64, u64); 3] {
    let mut k = t.map(|p| (p.x.to_bits(), p.y.to_bits()));
    k.sort_unstable();
    k
}

/// Our triangulation's triangles by their corners, sorted.
fn our_triangles(pts: &[DVec2]) -> Vec<[(u64, u64); 3]> {
    let ours = volume_bounds::triangulate(pts).unwrap();
    let mut a: Vec<_> = ours
        .triangles
        .chunks_exact(3)
        .map(|t| corner_key([0, 1, 2].map(|k| pts[t[k] as usize])))
        .collect();
    a.sort_unstable();
    a
}

/// The sweep-hull triangulation equals the `delaunator` crate's (the same
/// algorithm, an independent implementation) on points in general position
/// and on projected wireframes, where near-collinear runs make the
/// orientation tests hard.
#[test]
fn triangulation_equals_delaunator() {
    let triangles = |pts: &[DVec2]| {
        let a = our_triangles(pts);
        let theirs = delaunator::triangulate(
            &pts.iter().map(|p| delaunator::Point { x: p.x, y: p.y }).collect::<Vec<_>>(),
        );
        let mut b: Vec<_> = theirs
            .triangles
            .chunks_exact(3)
            .map(|t| corner_key([0, 1, 2].map(|k| pts[t[k]])))
            .collect();
        b.sort_unstable();
        (a, b)
    };
    let mut rng = Rng(91);
    for round in 0..30 {
        let n = 3 + (rng.f64() * 3000.0) as usize;
        let pts: Vec<DVec2> =
            (0..n).map(|_| DVec2::new(500.0 * rng.f64(), 375.0 * rng.f64())).collect();
        let (a, b) = triangles(&pts);
        assert_eq!(a, b, "round {round}, n = {n}");
    }
    // A projected box wireframe (points along straight edges): the
    // triangulation is not unique there, so compare the counts (Euler) and
    // the covered area.
    let cam = Camera::new(500, 375).unwrap();
    let pts3 = volume_bounds::synthetic::box_car_points(0.05).unwrap();
    let pose = Pose { azimuth: 0.5, elevation: 1.2, tilt: 0.0, depth: 8.0, u: 0.02, v: 0.01 };
    let pts: Vec<DVec2> = pts3.iter().filter_map(|&p| cam.project(p, &pose)).collect();
    let (a, b) = triangles(&pts);
    assert_eq!(a.len(), b.len(), "triangles of the projected wireframe");
    let area = |t: &[[(u64, u64); 3]]| -> f64 {
        t.iter()
            .map(|k| {
                let p = k.map(|(x, y)| DVec2::new(f64::from_bits(x), f64::from_bits(y)));
                0.5 * (p[1] - p[0]).perp_dot(p[2] - p[0]).abs()
            })
            .sum()
    };
    let (sa, sb) = (area(&a), area(&b));
    assert!((sa - sb).abs() <= 1e-9 * sa, "hull areas {sa} and {sb}");
}

/// A projected box wireframe on which the plain-`f64` sweep made
/// overlapping triangles (found by the convex volume's bound test: the
/// hull lost 870 of its 7 457 pixels between two poses a micro-radian
/// apart): the triangles now tile the convex hull, as delaunator's do.
#[test]
fn a_wireframe_that_broke_the_sweep_is_tiled_without_overlap() {
    let cam = Camera::new(160, 120).unwrap();
    let pose = Pose {
        azimuth: 2.3121058068377467,
        elevation: 0.7016759866087774,
        tilt: 0.0,
        depth: 4.000001,
        u: -0.21358426153714252,
        v: -0.23639586183705907,
    };
    let pts: Vec<DVec2> = car_points().iter().filter_map(|&p| cam.project(p, &pose)).collect();
    let ours = volume_bounds::triangulate(&pts).unwrap();
    let area: f64 = ours
        .triangles
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [0, 1, 2].map(|k| pts[t[k] as usize]);
            0.5 * (b - a).perp_dot(c - a)
        })
        .sum();
    let theirs = delaunator::triangulate(
        &pts.iter().map(|p| delaunator::Point { x: p.x, y: p.y }).collect::<Vec<_>>(),
    );
    let hull: f64 = theirs
        .triangles
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [0, 1, 2].map(|k| pts[t[k]]);
            0.5 * (b - a).perp_dot(c - a).abs()
        })
        .sum();
    assert!((area - hull).abs() <= 1e-9 * hull, "triangles cover {area} px², the hull {hull}");
    assert_eq!(ours.triangles.len() / 3, theirs.triangles.len() / 3);
    let convex = AlphaParams { alpha: Some(f64::INFINITY), ..AlphaParams::default() };
    let shape = alpha_shape(&pts, 160, 120, &convex).unwrap();
    assert!((shape.area - hull).abs() <= 1e-9 * hull);
}

/// The sweep-hull triangulation equals spade's on points in general
/// position (where the Delaunay triangulation is unique), and keeps the
/// Euler count on near-degenerate wireframe projections.
#[test]
fn triangulation_equals_spade() {
    use spade::{DelaunayTriangulation, Point2, Triangulation};
    let mut rng = Rng(77);
    for round in 0..40 {
        let n = 3 + (rng.f64() * 2000.0) as usize;
        let pts: Vec<DVec2> =
            (0..n).map(|_| DVec2::new(500.0 * rng.f64(), 375.0 * rng.f64())).collect();
        let ours = volume_bounds::triangulate(&pts).unwrap();
        let sp = DelaunayTriangulation::<Point2<f64>>::bulk_load(
            pts.iter().map(|p| Point2::new(p.x, p.y)).collect(),
        )
        .unwrap();
        // spade renumbers vertices: compare triangles by their corners.
        let a = our_triangles(&pts);
        let mut b: Vec<_> = sp
            .inner_faces()
            .map(|f| corner_key(f.positions().map(|p| DVec2::new(p.x, p.y))))
            .collect();
        b.sort_unstable();
        assert_eq!(a, b, "round {round}, n = {n}");
        // Twins are consistent.
        for (e, &h) in ours.halfedges.iter().enumerate() {
            if h != volume_bounds::NO_EDGE {
                assert_eq!(ours.halfedges[h as usize] as usize, e);
            }
        }
    }
    // Degenerate: points along the edges of a projected box wireframe,
    // with exact duplicates at the corners.
    let cam = Camera::new(500, 375).unwrap();
    let pose = Pose { azimuth: 0.3, elevation: 1.0, tilt: 0.0, depth: 9.0, u: 0.0, v: 0.0 };
    let pts: Vec<DVec2> = car_points().iter().filter_map(|&p| cam.project(p, &pose)).collect();
    let ours = volume_bounds::triangulate(&pts).unwrap();
    let sp = DelaunayTriangulation::<Point2<f64>>::bulk_load(
        pts.iter().map(|p| Point2::new(p.x, p.y)).collect(),
    )
    .unwrap();
    assert!(
        ours.len() as f64 >= 0.97 * sp.num_inner_faces() as f64,
        "{} vs {}",
        ours.len(),
        sp.num_inner_faces()
    );
    let hull = alpha_shape(
        &pts,
        500,
        375,
        &AlphaParams { alpha: Some(f64::INFINITY), ..Default::default() },
    )
    .unwrap();
    assert!(
        (hull.area - convex_area(&pts)).abs() < 1e-6 * hull.area,
        "the triangles tile the convex hull"
    );
}

/// Degenerate inputs (grids with cocircular quadruples, collinear runs with
/// one point off the line, many duplicates, tiny perturbations): the
/// triangulation never panics, its triangles are counter-clockwise and its
/// twins consistent, and with alpha = ∞ it tiles the convex hull.
#[test]
fn triangulation_survives_degenerate_input() {
    let mut rng = Rng(99);
    let mut cases: Vec<Vec<DVec2>> = Vec::new();
    cases.push((0..400).map(|k| DVec2::new((k % 20) as f64, (k / 20) as f64)).collect());
    let mut line: Vec<DVec2> = (0..100).map(|k| DVec2::new(k as f64, 2.0 * k as f64)).collect();
    line.push(DVec2::new(10.0, 0.0));
    cases.push(line);
    cases.push((0..300).map(|k| DVec2::new((k % 7) as f64, (k % 5) as f64)).collect());
    cases.push(
        (0..500)
            .map(|k| {
                DVec2::new((k % 25) as f64 + 1e-12 * rng.f64(), (k / 25) as f64 + 1e-12 * rng.f64())
            })
            .collect(),
    );
    cases.push(
        (0..200)
            .map(|k| {
                let t = k as f64 * 0.1;
                DVec2::new(100.0 + 50.0 * t.cos(), 100.0 + 50.0 * t.sin())
            })
            .collect(),
    );
    for (c, pts) in cases.iter().enumerate() {
        let Some(t) = volume_bounds::triangulate(pts) else { panic!("case {c}: no triangulation") };
        for tri in t.triangles.chunks_exact(3) {
            let [a, b, d] = [0, 1, 2].map(|k| pts[tri[k] as usize]);
            assert!((b - a).perp_dot(d - a) >= 0.0, "case {c}: a clockwise triangle");
        }
        for (e, &h) in t.halfedges.iter().enumerate() {
            if h != volume_bounds::NO_EDGE {
                assert_eq!(t.halfedges[h as usize] as usize, e, "case {c}");
            }
        }
        let hull = alpha_shape(
            pts,
            300,
            300,
            &AlphaParams { alpha: Some(f64::INFINITY), ..Default::default() },
        )
        .unwrap();
        let conv = convex_area(pts);
        assert!(
            (hull.area - conv).abs() <= 1e-6 * conv.max(1.0),
            "case {c}: {} vs {conv}",
            hull.area
        );
    }
}

/// The inside term's bound never exceeds the most pixels a pose of the
/// cell can cover: on cells of far cars whose translation spans the whole
/// space (where the polygon of every rectangle holds the whole segment),
/// it stays above the term at every pose sampled (corners among them),
/// and falls below `|X|/2`.
#[test]
fn the_inside_bound_is_capped_by_the_pixels_a_far_car_covers() {
    let cam = Camera::new(160, 120).unwrap();
    let convex = AlphaParams { alpha: Some(f64::INFINITY), ..AlphaParams::default() };
    let root = PoseSpace::default().root();
    for (name, pts, alpha) in
        [("box", car_points(), AlphaParams::default()), ("curved, convex", curved_points(), convex)]
    {
        let model = VolumeModel::new(pts, cam, alpha).unwrap();
        let mut rng = Rng(23);
        // Most of the image is car, or all of it (the term is then the
        // hull's own pixel count).
        let disc = Segment::new(
            Mask::from_fn(160, 120, |x, y| (x as f64 - 80.0).hypot(y as f64 - 60.0) < 55.0)
                .unwrap(),
        );
        let all = Segment::new(Mask::from_fn(160, 120, |_, _| true).unwrap());
        let mut capped = 0;
        for round in 0..24 {
            let seg = if round % 2 == 0 { &disc } else { &all };
            let mut cell = random_cell(&mut rng);
            let near = 10.0 + 4.0 * rng.f64();
            cell = cell
                .with(Dim::Depth, Interval::new(near, near + 1.0).unwrap())
                .with(Dim::U, root.get(Dim::U))
                .with(Dim::V, root.get(Dim::V));
            let b = model.bound(seg, &cell, BoundKind::Certified).unwrap();
            for k in 0..64 {
                let t = sample_point(k, &mut rng);
                let pose = cell.lerp(t);
                let exact = model.terms(seg, &pose).unwrap();
                assert!(
                    exact.inside <= b.inside,
                    "{name}, round {round}: {} car pixels above the bound {} over {cell:?} at {t:?}",
                    exact.inside,
                    b.inside
                );
            }
            capped += usize::from(b.inside * 2.0 < seg.foreground() as f64);
        }
        assert!(capped >= 20, "{name}: below |X|/2 on only {capped} of 24 far cells");
    }
}
