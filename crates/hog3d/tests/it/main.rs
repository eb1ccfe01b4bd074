//! Integration tests of hog3d's HOG features on images generated here.
#![allow(clippy::unwrap_used)]

use hog3d::{hog, Error, HogParams, HOG_DIMS, INSENSITIVE};
use image::{Rgb, RgbImage};

mod reference;
mod sedan;

fn ramp(w: u32, h: u32, angle_deg: f64) -> RgbImage {
    let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
    RgbImage::from_fn(w, h, |x, y| {
        // A sinusoidal grating: strong gradients along (c, s) (y down).
        let t = (x as f64 * c + y as f64 * s) / 6.0;
        let v = (128.0 + 100.0 * t.sin()) as u8;
        Rgb([v, v, v])
    })
}

fn textured(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let f = |a: f64| (127.0 + 120.0 * a.sin()) as u8;
        Rgb([f(x as f64 / 3.0 + y as f64 / 7.0), f(y as f64 / 5.0), f((x * y) as f64 / 50.0)])
    })
}

#[test]
fn grid_size_and_value_ranges() {
    let img = textured(101, 77);
    let f = hog(&img, &HogParams::default()).unwrap();
    // round(77/8) − 2 = 8, round(101/8) − 2 = 11.
    assert_eq!((f.width(), f.height()), (11, 8));
    assert_eq!(f.data().len(), 11 * 8 * HOG_DIMS);
    for y in 0..f.height() {
        for x in 0..f.width() {
            let c = f.cell(x, y);
            for (k, &v) in c.iter().enumerate() {
                assert!(v.is_finite() && v >= 0.0, "channel {k} = {v}");
                if k < 27 {
                    assert!(v <= 0.4 + 1e-6, "channel {k} = {v} above 0.5·4·0.2");
                }
            }
            assert_eq!(c[31], 0.0);
        }
    }
    // round(16/8) − 2 = 0 cells; round(20/8) = round(2.5) = 3 gives one.
    assert_eq!(hog(&textured(16, 16), &HogParams::default()).unwrap().data().len(), 0);
    assert_eq!(hog(&textured(20, 20), &HogParams::default()).unwrap().data().len(), HOG_DIMS);
    assert!(matches!(hog(&img, &HogParams { cell_size: 0 }), Err(Error::InvalidParameter { .. })));
}

#[test]
fn a_flat_image_has_no_gradient() {
    let f = hog(&RgbImage::from_pixel(64, 64, Rgb([90, 40, 200])), &HogParams::default()).unwrap();
    assert!(f.data().iter().all(|&v| v == 0.0));
}

#[test]
fn inverting_contrast_swaps_the_signed_bins_only() {
    let img = textured(96, 80);
    let inv = RgbImage::from_fn(96, 80, |x, y| {
        let p = img.get_pixel(x, y);
        Rgb([255 - p[0], 255 - p[1], 255 - p[2]])
    });
    let (a, b) =
        (hog(&img, &HogParams::default()).unwrap(), hog(&inv, &HogParams::default()).unwrap());
    for y in 0..a.height() {
        for x in 0..a.width() {
            let (ca, cb) = (a.cell(x, y), b.cell(x, y));
            for o in 0..9 {
                assert_eq!(ca[o], cb[o + 9]);
                assert_eq!(ca[o + 9], cb[o]);
            }
            assert_eq!(&ca[INSENSITIVE..27], &cb[INSENSITIVE..27]);
            // Texture channels sum the 18 bins in another order: equal up
            // to rounding.
            for k in 27..HOG_DIMS {
                assert!((ca[k] - cb[k]).abs() <= 1e-6, "{} vs {}", ca[k], cb[k]);
            }
        }
    }
}

#[test]
fn gratings_land_in_their_orientation_bin() {
    for k in 0..9 {
        // Gradient direction k·20° (+3°, off the bin boundaries).
        let angle = k as f64 * 20.0 + 3.0;
        let f = hog(&ramp(96, 96, angle), &HogParams::default()).unwrap();
        let c = f.cell(5, 5);
        let best =
            (0..9).max_by(|&i, &j| c[INSENSITIVE + i].total_cmp(&c[INSENSITIVE + j])).unwrap();
        assert_eq!(best, k, "angle {angle}°: insensitive channels {:?}", &c[INSENSITIVE..27]);
    }
}

#[test]
fn shifting_the_image_by_a_cell_shifts_the_features() {
    let big = textured(128, 96);
    let shifted = RgbImage::from_fn(120, 96, |x, y| *big.get_pixel(x + 8, y));
    let (a, b) =
        (hog(&big, &HogParams::default()).unwrap(), hog(&shifted, &HogParams::default()).unwrap());
    // Interior cells (away from the clamped last row/column) agree.
    for y in 1..a.height() - 2 {
        for x in 1..b.width() - 2 {
            let (ca, cb) = (a.cell(x + 1, y), b.cell(x, y));
            for k in 0..HOG_DIMS {
                assert!(
                    (ca[k] - cb[k]).abs() < 1e-6,
                    "cell ({x},{y}) channel {k}: {} vs {}",
                    ca[k],
                    cb[k]
                );
            }
        }
    }
}

/// The features are those of the plain per-pixel implementation, to the
/// bit, on images of several sizes (multiples of the cell size or not,
/// smaller and larger than a band of rows) and kinds (texture, gratings,
/// noise, flat), at several cell sizes.
#[test]
fn the_features_are_the_per_pixel_implementations_to_the_bit() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = |w: u32, h: u32| {
        RgbImage::from_fn(w, h, |_, _| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            Rgb([seed as u8, (seed >> 8) as u8, (seed >> 16) as u8])
        })
    };
    let images = [
        textured(101, 77),
        textured(333, 250),
        ramp(64, 48, 30.0),
        ramp(203, 99, 115.0),
        noise(75, 61),
        noise(40, 300),
        RgbImage::from_pixel(50, 40, Rgb([90, 90, 90])),
        textured(21, 19),
    ];
    for img in &images {
        for sbin in [8, 5, 4] {
            let f = hog(img, &HogParams { cell_size: sbin }).unwrap();
            let (w, h, want) = reference::reference_hog(img, sbin);
            assert_eq!(
                (f.width(), f.height()),
                (w, h),
                "{}x{} sbin {sbin}",
                img.width(),
                img.height()
            );
            let same = f.data().iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same && f.data().len() == want.len(),
                "{}x{} sbin {sbin}",
                img.width(),
                img.height()
            );
        }
    }
}

#[test]
fn same_features_on_one_thread_or_many() {
    let img = textured(333, 250);
    let run = |t: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
        pool.install(|| hog(&img, &HogParams::default()).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn range_maxima_equal_brute_force() {
    use hog3d::{MatchMap, BINS};
    let f = hog(&textured(181, 133), &HogParams::default()).unwrap();
    for levels in [None, Some(8)] {
        let m = MatchMap::new(&f, levels);
        assert_eq!((m.width(), m.height()), (f.width(), f.height()));
        let mut rng = Rng(12345);
        let mut r = |n: i64| (rng.next_u64() % (n as u64 + 6)) as i64 - 3;
        for _ in 0..3000 {
            let (a, b) = (r(m.width() as i64), r(m.width() as i64));
            let (c, d) = (r(m.height() as i64), r(m.height() as i64));
            let bins = (r(600).unsigned_abs() % 512) as u16;
            let (u0, u1, v0, v1) = (a.min(b), a.max(b) + 1, c.min(d), c.max(d) + 1);
            let mut brute = 0f32;
            for v in v0..v1 {
                for u in u0..u1 {
                    for w in 0..BINS {
                        if bins & (1 << w) != 0 {
                            brute = brute.max(m.value(u, v, w));
                        }
                    }
                }
            }
            assert_eq!(
                m.max_in(u0, v0, u1, v1, bins),
                brute,
                "[{u0},{u1})x[{v0},{v1}) bins {bins:b}"
            );
        }
        // Values are in [0, 1], and on the Q-level grid when quantised.
        for v in 0..m.height() as i64 {
            for u in 0..m.width() as i64 {
                for w in 0..BINS {
                    let x = m.value(u, v, w);
                    assert!((0.0..=1.0).contains(&x));
                    if let Some(q) = levels {
                        assert_eq!((x * q as f32).round() / q as f32, x);
                    }
                }
            }
        }
        assert_eq!(m.max_in(5, 5, 5, 9, 0x1ff), 0.0, "empty rectangle");
    }
}

fn cube() -> geometry::TriMesh {
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
               f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    geometry::TriMesh::from_obj_str(obj).unwrap()
}

#[test]
fn cube_feature_edges_become_primitives() {
    use hog3d::{ExtractParams, Wireframe};
    let w = Wireframe::from_mesh(&cube(), &ExtractParams::default()).unwrap();
    // 12 edges of length 1, 13 samples each; the face diagonals are flat.
    assert_eq!(w.primitives.len(), 12 * 13);
    let c = w.primitives.iter().map(|q| q.p).sum::<glam::DVec3>() / w.primitives.len() as f64;
    assert!(c.length() < 1e-12, "centred: {c}");
    for q in &w.primitives {
        assert!((q.e.length() - 1.0).abs() < 1e-12);
        assert!(q.n1.dot(q.n2).abs() < 1e-12, "cube faces meet at right angles");
        assert!(q.e.dot(q.n1).abs() < 1e-12 && q.e.dot(q.n2).abs() < 1e-12);
        // On an edge of the unit cube centred at the origin.
        assert!(q.p.abs().max_element() <= 0.5 + 1e-12);
    }
    // A flat square: only its 4 boundary edges (normals equal).
    let sq =
        geometry::TriMesh::from_obj_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let w = Wireframe::from_mesh(&sq, &ExtractParams::default()).unwrap();
    assert_eq!(w.primitives.len(), 4 * 13);
    assert!(w.primitives.iter().all(|q| q.n1 == q.n2));
    assert!(Wireframe::from_mesh(&sq, &ExtractParams { spacing: 0.0, ..ExtractParams::default() })
        .is_err());
}

#[test]
fn wireframe_json_round_trips_and_rejects_bad_files() {
    use hog3d::{ExtractParams, Wireframe};
    let w =
        Wireframe::from_mesh(&cube(), &ExtractParams { spacing: 0.31, ..ExtractParams::default() })
            .unwrap();
    let json = w.to_json();
    assert!(json.contains("\"units\":\"m\"") && json.contains("x front"));
    assert_eq!(Wireframe::from_json(&json).unwrap(), w);
    let e = Wireframe::from_json("{\"units\": \"m\",\n \"axes\": 3").unwrap_err();
    assert!(matches!(e, Error::Json { line: 2, .. }), "{e}");
    let e = Wireframe::from_json(&json.replace("\"units\":\"m\"", "\"units\":\"cm\"")).unwrap_err();
    assert!(matches!(e, Error::InvalidParameter { what: "units", .. }), "{e}");
    let mut shifted = w.clone();
    shifted.primitives.iter_mut().for_each(|q| q.p.x += 1.0);
    assert!(Wireframe::from_json(&shifted.to_json()).is_err(), "not centred");
    assert!(Wireframe::new(vec![]).is_err());
}

/// A car-sized box wireframe.
fn car_box() -> hog3d::Wireframe {
    use hog3d::{ExtractParams, Wireframe};
    let m = cube();
    let scaled: Vec<glam::DVec3> = m
        .vertices()
        .iter()
        .map(|v| (*v - glam::DVec3::splat(0.5)) * glam::DVec3::new(4.5, 1.8, 1.4))
        .collect();
    let mesh = geometry::TriMesh::new(scaled, m.triangles().to_vec()).unwrap();
    Wireframe::from_mesh(&mesh, &ExtractParams { spacing: 0.1, ..ExtractParams::default() })
        .unwrap()
}

/// A xorshift64 generator, so the tests need no rand dependency.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    pub(crate) fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random cell sized like branch-and-bound cells near the leaves (1 to 16
/// leaf widths per dimension), at depth 4–20 and roughly in view.
fn random_cell(space: &geometry::PoseSpace, r: &mut Rng) -> geometry::PoseCell {
    use geometry::{Dim, Interval};
    let (root, res) = (space.root(), space.resolution());
    let mut cell = root;
    for d in Dim::ALL {
        let iv = root.get(d);
        let w = (res[d as usize] * (1 << (r.f64() * 4.0) as u32) as f64).min(iv.width());
        let span = match d {
            Dim::Depth => (4.0, 20.0),
            Dim::U | Dim::V => (-0.3, 0.3),
            _ => (iv.lo(), iv.hi()),
        };
        let lo = span.0 + r.f64() * (span.1 - span.0 - w).max(0.0);
        cell = cell.with(d, Interval::new(lo, (lo + w).min(iv.hi())).unwrap());
    }
    cell
}

#[test]
fn detection_bound_is_never_below_the_score() {
    use geometry::{Camera, PoseSpace};
    use hog3d::{MatchMap, ShapeModel};
    let img = textured(320, 240);
    let map = MatchMap::new(&hog(&img, &HogParams::default()).unwrap(), None);
    let model = ShapeModel::new(car_box(), Camera::new(320, 240).unwrap(), 8);
    let space = PoseSpace::default();
    let mut r = Rng(99);
    let (mut slack, mut n) = (0.0, 0);
    for round in 0..300 {
        let cell = random_cell(&space, &mut r);
        let b = model.bound_det(&map, &cell);
        let mut best = 0.0f64;
        for k in 0..12 {
            let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
            let score = model.f_det(&map, &cell.lerp(t));
            assert!(score <= b + 1e-9, "round {round}: score {score} above bound {b}");
            best = best.max(score);
        }
        slack += b - best;
        n += 1;
    }
    println!("mean bound − sampled max over {n} cells: {:.2}", slack / n as f64);
    // Measured 150.3 (of bounds in the hundreds to thousands on these
    // cells of up to 8 leaves a side): a bound of +∞, or one loosened,
    // fails here.
    assert!(slack / n as f64 <= 155.0, "mean slack {:.1}", slack / n as f64);
}

/// Primitives sampled along one straight edge share the orientation bins
/// their run's ends can reach. On gratings, whose `H` lives in one or two
/// bins (so a wrong bin costs the bound its whole value), the bound of the
/// box's edges in order (runs; each point nudged up to 1e-10 m off its
/// line, which the runs' offsets cover) is never below a sampled score, and
/// on the whole tighter than the bound of the same primitives in an order
/// that leaves no two neighbours on one line (every primitive its own bins:
/// a member's own box may still exclude a bin that both ends reach, so a
/// few cells come out looser; measured 147 tighter, 10 looser of 480, mean
/// 121.4 against 124.4).
#[test]
fn straight_runs_share_their_bins_soundly() {
    use geometry::{Camera, PoseSpace};
    use hog3d::{MatchMap, ShapeModel, Wireframe};
    let mut wf = car_box();
    for (k, q) in wf.primitives.iter_mut().enumerate() {
        q.p += q.n1 * (1e-10 * (k % 3) as f64 - 1e-10);
    }
    let n = wf.primitives.len();
    let stride = (37..).find(|s| n % s != 0).unwrap();
    let shuffled = (0..n).map(|i| wf.primitives[i * stride % n]).collect();
    let camera = Camera::new(320, 240).unwrap();
    let runs = ShapeModel::new(wf, camera, 8);
    let each = ShapeModel::new(Wireframe::new(shuffled).unwrap(), camera, 8);
    let space = PoseSpace::default();
    let mut r = Rng(7);
    let (mut tighter, mut looser, mut cells) = (0, 0, 0);
    let (mut sum, mut sum_each) = (0.0, 0.0);
    for angle in [3.0, 50.0, 97.0, 143.0] {
        let map = MatchMap::new(&hog(&ramp(320, 240, angle), &HogParams::default()).unwrap(), None);
        for round in 0..120 {
            let cell = random_cell(&space, &mut r);
            let (b, b_each) = (runs.bound_det(&map, &cell), each.bound_det(&map, &cell));
            looser += usize::from(b > b_each + 1e-6);
            sum += b;
            sum_each += b_each;
            for k in 0..12 {
                let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
                let score = runs.f_det(&map, &cell.lerp(t));
                assert!(score <= b + 1e-9, "{angle}° round {round}: score {score} above {b}");
            }
            tighter += usize::from(b < b_each - 1e-6);
            cells += 1;
        }
    }
    println!(
        "the runs' bound is below the per-primitive one on {tighter} of {cells} cells, above on \
         {looser}; mean {:.2} against {:.2}",
        sum / cells as f64,
        sum_each / cells as f64
    );
    assert!(
        tighter > 4 * looser && sum < sum_each,
        "the runs' shared bins do not tighten the bound"
    );
}

/// The cached bound is the bound, to the bit, for cells that share their
/// azimuth, elevation, tilt and depth and differ in `u`, `v` (the cache's
/// hits), across matching maps, and with a cache too small to keep
/// anything.
#[test]
fn the_cached_bound_is_the_bound() {
    use geometry::{Camera, Dim, Interval, PoseSpace};
    use hog3d::{BoundCache, MatchMap, ShapeModel};
    let (w, h) = (320usize, 240usize);
    let img = textured(w as u32, h as u32);
    let map = MatchMap::new(&hog(&img, &HogParams::default()).unwrap(), None);
    let mask: Vec<bool> = (0..w * h).map(|i| (i % w) > 100 && (i / w) > 60).collect();
    let masked = map.masked(&mask, w, h, 8).unwrap();
    let model = ShapeModel::new(car_box(), Camera::new(w as u32, h as u32).unwrap(), 8);
    let space = PoseSpace::default();
    let (cache, none) = (BoundCache::default(), BoundCache::new(0));
    let mut r = Rng(41);
    let mut calls = 0;
    for _ in 0..60 {
        let cell = random_cell(&space, &mut r);
        for _ in 0..4 {
            // Another (u, v) box under the same (a, b, c, d).
            let mut c = cell;
            for d in [Dim::U, Dim::V] {
                let lo = -0.4 + 0.6 * r.f64();
                c = c.with(d, Interval::new(lo, lo + 0.2 * r.f64()).unwrap());
            }
            for m in [&map, &masked] {
                let exact = model.bound_det(m, &c);
                assert_eq!(model.bound_det_cached(m, &c, &cache).to_bits(), exact.to_bits());
                assert_eq!(model.bound_det_cached(m, &c, &none).to_bits(), exact.to_bits());
                calls += 1;
            }
        }
    }
    assert_eq!(cache.len(), 60, "one entry per (a, b, c, d) box, {calls} calls");
    assert!(none.is_empty());
}

#[test]
fn visibility_and_bins_of_a_side_view() {
    use geometry::{Camera, Pose};
    use hog3d::ShapeModel;
    let model = ShapeModel::new(car_box(), Camera::new(640, 480).unwrap(), 8);
    // Side view from the car's right: the right face (y = −0.9) is seen,
    // the left one (y = +0.9) is not unless a top/bottom face is seen too.
    let pose = Pose { azimuth: 0.0, elevation: 0.0, tilt: 0.0, depth: 10.0, u: 0.0, v: 0.0 };
    let proj = model.project(&pose);
    for (q, p) in model.wireframe().primitives.iter().zip(&proj) {
        let p = p.unwrap();
        let on_right = q.n1.y < -0.5 || q.n2.y < -0.5;
        assert_eq!(p.visible, on_right, "primitive at {}", q.p);
        // Horizontal edges (along x) have vertical gradients: bin 90° / 20 = 4.5 → 4 or 5;
        // vertical edges (along z) horizontal gradients: bin 0.
        if q.e.x.abs() > 0.99 {
            assert!(p.bin == 4 || p.bin == 5, "bin {}", p.bin);
        }
        if q.e.z.abs() > 0.99 {
            assert_eq!(p.bin, 0);
        }
    }
}

#[test]
fn f_seg_h2_and_the_masked_bound() {
    use geometry::{Camera, Pose, PoseSpace};
    use hog3d::{MatchMap, ShapeModel};
    let (w, h) = (320usize, 240usize);
    let img = textured(w as u32, h as u32);
    let map = MatchMap::new(&hog(&img, &HogParams::default()).unwrap(), None);
    let model = ShapeModel::new(car_box(), Camera::new(w as u32, h as u32).unwrap(), 8);
    // Superpixels: a 16×12 grid of 20×20 squares.
    let labels: Vec<u32> = (0..w * h).map(|i| ((i / w) / 20 * 16 + (i % w) / 20) as u32).collect();
    let pose = Pose { azimuth: 0.4, elevation: 1.0, tilt: 0.0, depth: 9.0, u: 0.02, v: 0.0 };
    let det = model.f_det(&map, &pose);
    assert!(det > 0.0);
    let all = vec![true; 192];
    assert!((model.f_seg(&map, &pose, &labels, &all).unwrap() - det).abs() < 1e-9);
    assert_eq!(model.f_seg(&map, &pose, &labels, &[false; 192]).unwrap(), 0.0);
    let h2 = model.h2(&map, &pose, &labels, 192).unwrap();
    assert!((h2.iter().sum::<f64>() - det).abs() < 1e-9);
    assert!(model.h2(&map, &pose, &labels[1..], 192).is_err());
    assert!(model.h2(&map, &pose, &labels, 10).is_err(), "labels beyond the count");
    // The masked map bounds f_seg over cells, with the segment read at the
    // primitive's pixel (the paper) or a few pixels inside (`with_inset`,
    // whose masked map is dilated to match).
    let space = PoseSpace::default();
    let mut r = Rng(5);
    for inset in [0.0, 3.0, 7.5] {
        let model = model.clone().with_inset(inset).unwrap();
        for round in 0..100 {
            let car: Vec<bool> = (0..192).map(|_| r.f64() < 0.4).collect();
            let mask: Vec<bool> = labels.iter().map(|&l| car[l as usize]).collect();
            let masked = model.masked_map(&map, &mask).unwrap();
            if inset == 0.0 {
                assert!(masked == map.masked(&mask, w, h, 8).unwrap());
            }
            let mut cell = random_cell(&space, &mut r);
            if round % 2 == 1 {
                // A single pose: the bound reads one HOG cell per primitive,
                // where an undilated map would miss labels read inside.
                let p = cell.lerp(std::array::from_fn(|_| r.f64()));
                for d in geometry::Dim::ALL {
                    cell = cell.with(d, geometry::Interval::point(p.get(d)));
                }
            }
            let b = model.bound_det(&masked, &cell);
            assert!(b <= model.bound_det(&map, &cell) + 1e-9, "masking only lowers the bound");
            for k in 0..8 {
                let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
                let f = model.f_seg(&map, &cell.lerp(t), &labels, &car).unwrap();
                assert!(
                    f <= b + 1e-9,
                    "inset {inset}, round {round}: f_seg {f} above the masked bound {b}"
                );
            }
        }
    }
    // The inset moves labels across superpixels: another f_seg.
    let some: Vec<bool> = (0..192).map(|i| i % 3 == 0).collect();
    let moved = model.clone().with_inset(7.5).unwrap();
    assert!(
        (moved.f_seg(&map, &pose, &labels, &some).unwrap()
            - model.f_seg(&map, &pose, &labels, &some).unwrap())
        .abs()
            > 1e-6
    );
    assert_eq!(moved.inset(), 7.5);
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        let e = model.clone().with_inset(bad).unwrap_err().to_string();
        assert!(e.contains("inset"), "{e}");
    }
    assert!(map.masked(&[true; 10], w, h, 8).is_err());
}

#[test]
fn mirroring_the_image_mirrors_the_bins() {
    // x → −x maps a gradient at angle θ to 180° − θ: insensitive bin k to
    // (9 − k) mod 9. Not exactly: a vertical gradient ties between bins 4
    // and 5 (80° and 100°) and the first maximum (bin 4) wins either way,
    // which moves energy between them (truncated separately) and changes
    // the block norms a little; hence the tolerance, and bins 4 and 5 left
    // out.
    let img = textured(96, 80);
    let flip = RgbImage::from_fn(96, 80, |x, y| *img.get_pixel(95 - x, y));
    let (a, b) =
        (hog(&img, &HogParams::default()).unwrap(), hog(&flip, &HogParams::default()).unwrap());
    let wd = a.width();
    // Mirror cells away from the clamped last column.
    for y in 0..a.height() {
        for x in 1..wd - 2 {
            let (ca, cb) = (a.cell(x, y), b.cell(wd - 1 - x, y));
            for k in [0, 1, 2, 3, 6, 7, 8] {
                let (ia, ib) = (INSENSITIVE + k, INSENSITIVE + (9 - k) % 9);
                assert!(
                    (ca[ia] - cb[ib]).abs() < 1e-2,
                    "cell ({x},{y}) bin {k}: {} vs {}",
                    ca[ia],
                    cb[ib]
                );
            }
        }
    }
    // A constant intensity shift changes nothing (gradients are differences).
    let dark = RgbImage::from_fn(96, 80, |x, y| {
        let p = img.get_pixel(x, y);
        Rgb([p[0] / 2, p[1] / 2, p[2] / 2])
    });
    let up = RgbImage::from_fn(96, 80, |x, y| {
        let p = dark.get_pixel(x, y);
        Rgb([p[0] + 60, p[1] + 60, p[2] + 60])
    });
    assert_eq!(
        hog(&dark, &HogParams::default()).unwrap(),
        hog(&up, &HogParams::default()).unwrap()
    );
}

/// Re-masking in place gives exactly the map masked from scratch, over a
/// sequence of masks that change a little (as alternating minimisation
/// does) and a lot.
#[test]
fn remasking_in_place_equals_masking_from_scratch() {
    use hog3d::MatchMap;
    let (w, h) = (200usize, 150usize);
    let map =
        MatchMap::new(&hog(&textured(w as u32, h as u32), &HogParams::default()).unwrap(), None);
    let mut r = Rng(31);
    // A disc that moves and grows.
    let disc = |cx: f64, cy: f64, rad: f64| -> Vec<bool> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                (x - cx).powi(2) + (y - cy).powi(2) < rad * rad
            })
            .collect()
    };
    let first = disc(100.0, 75.0, 30.0);
    let mut live = map.masked(&first, w, h, 8).unwrap();
    let (mut cx, mut cy, mut rad) = (100.0, 75.0, 30.0);
    for step in 0..40 {
        if step % 10 == 9 {
            (cx, cy, rad) = (r.f64() * 200.0, r.f64() * 150.0, 5.0 + r.f64() * 60.0);
        } else {
            cx += (r.f64() - 0.5) * 12.0;
            cy += (r.f64() - 0.5) * 12.0;
            rad = (rad + (r.f64() - 0.5) * 8.0).max(1.0);
        }
        let m = disc(cx, cy, rad);
        let changed = live.remask(&map, &m, w, h, 8).unwrap();
        let fresh = map.masked(&m, w, h, 8).unwrap();
        assert!(live == fresh, "step {step}: {changed} changed cells, maps differ");
    }
    // Unmasked → masked in place as well.
    let mut whole = map.clone();
    whole.remask(&map, &first, w, h, 8).unwrap();
    assert!(whole == map.masked(&first, w, h, 8).unwrap());
    assert_eq!(whole.remask(&map, &first, w, h, 8).unwrap(), 0, "same mask, nothing to do");
    let masked_base = map.masked(&first, w, h, 8).unwrap();
    assert!(whole.remask(&masked_base, &first, w, h, 8).is_err(), "the base must be unmasked");
    assert!(whole.remask(&map, &first[1..], w, h, 8).is_err());
}

/// Images under three cells a side give an empty grid (documented on
/// `hog`), and everything downstream takes it: no panic, zero scores.
#[test]
fn images_smaller_than_three_cells_give_an_empty_map() {
    use geometry::{Camera, Pose, PoseSpace};
    use hog3d::{MatchMap, ShapeModel};
    // round(n/8) < 3 for n < 20 pixels.
    for (w, h) in [(19u32, 19u32), (100, 12), (2, 2), (1, 300)] {
        let f = hog(&textured(w, h), &HogParams::default()).unwrap();
        assert!(f.width() == 0 || f.height() == 0, "{w}x{h}");
        assert!(f.data().is_empty());
        let map = MatchMap::new(&f, None);
        assert_eq!(map.max_in(0, 0, 10, 10, 0x1ff), 0.0);
        let model = ShapeModel::new(car_box(), Camera::new(w, h).unwrap(), 8);
        let pose = Pose { azimuth: 0.3, elevation: 1.0, tilt: 0.0, depth: 8.0, u: 0.0, v: 0.0 };
        assert_eq!(model.f_det(&map, &pose), 0.0);
        assert_eq!(model.bound_det(&map, &PoseSpace::default().root()), 0.0);
        let mask = vec![true; (w * h) as usize];
        assert!(map.masked(&mask, w as usize, h as usize, 8).is_ok());
    }
    assert!(hog(&textured(64, 64), &HogParams { cell_size: 0 }).is_err());
}
