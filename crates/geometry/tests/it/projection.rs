//! Soundness of the interval projection: for random cells and poses sampled
//! inside them, the exact projection always lies in the interval rectangle.

use geometry::{
    AzimuthTrig, Camera, Dim, Interval, IntervalProjector, PolarXY, Pose, PoseCell, PoseSpace,
};
use glam::DVec3;
use proptest::prelude::*;

/// A random sub-cell of the paper's space: per dimension a random
/// sub-interval whose width is a random power-of-two fraction of the range,
/// as branch and bound produces.
fn cell_strategy() -> impl Strategy<Value = PoseCell> {
    let space = PoseSpace::default();
    let root = space.root();
    proptest::collection::vec((0u32..8, 0.0f64..1.0), 6).prop_map(move |spec| {
        let mut cell = root;
        for d in Dim::ALL {
            let (k, t) = spec[d as usize];
            let iv = root.get(d);
            let w = iv.width() / f64::from(1u32 << k);
            let lo = iv.lo() + t * (iv.width() - w);
            cell = cell.with(d, Interval::new(lo, lo + w).unwrap());
        }
        cell
    })
}

fn point_strategy() -> impl Strategy<Value = DVec3> {
    (-2.4f64..2.4, -1.0f64..1.0, -0.75f64..0.75).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn unit_strategy() -> impl Strategy<Value = DVec3> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-3)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z).normalize())
}

/// Fractions at which poses are sampled in each cell: the 2⁶ corners are
/// covered by the random draws plus the explicit centre and corner.
fn sample_fracs() -> impl Strategy<Value = Vec<[f64; 6]>> {
    proptest::collection::vec(proptest::array::uniform6(0.0f64..=1.0), 12)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn interval_projection_contains_every_sampled_pose(
        cell in cell_strategy(),
        p in point_strategy(),
        e in unit_strategy(),
        n in unit_strategy(),
        mut fracs in sample_fracs(),
    ) {
        // The paper's camera, or (for about half the cases) a real one: its
        // own fx ≠ fy and a principal point off the image centre.
        let cam = if p.x >= 0.0 {
            Camera::new(500, 375).unwrap()
        } else {
            Camera::pinhole(500, 375, 450.0, 470.0, 180.0, 210.0).unwrap()
        };
        fracs.push([0.5; 6]);
        fracs.push([0.0; 6]);
        fracs.push([1.0; 6]);
        let rect = cam.project_interval(p, &cell);
        // The batch projector: sound too, and as tight (within rounding).
        let mut batch = Vec::new();
        let projector = IntervalProjector::new(cam, &[p]);
        projector.project(&cell, &mut batch);
        let mut edges = Vec::new();
        projector.project_edges(&cell, &[(e, PolarXY::new(e.x, e.y))], &mut edges);
        let trig = AzimuthTrig::new(cell.get(Dim::Azimuth));
        // n·(C − p) = d·(n_x sin a − n_y cos a) + n_z·b − n·p.
        let (_, sn) = trig.ranges(&PolarXY::new(n.x, n.y));
        let face_batch = cell.get(Dim::Depth).mul(sn).add(cell.get(Dim::Elevation).scale(n.z)).add_scalar(-n.dot(p));
        if let (Some(r), Some(b)) = (rect, batch[0]) {
            prop_assert!((b.x.width() - r.x.width()).abs() <= 1e-6 * (1.0 + r.x.width()), "{b:?} vs {r:?}");
            prop_assert!((b.y.width() - r.y.width()).abs() <= 1e-6 * (1.0 + r.y.width()), "{b:?} vs {r:?}");
        }
        let dir = cam.direction_interval(p, e, &cell);
        let face = Camera::facing_interval(n, p, &cell);
        for t in &fracs {
            let pose = cell.lerp(*t);
            prop_assert!(cell.contains(&pose));
            let Some(x) = cam.project(p, &pose) else { continue };
            // Depth ≥ 4 m and car-sized points: never behind the camera.
            let rect = rect.expect("a finite rectangle for car-sized points at d ≥ 4 m");
            prop_assert!(rect.contains(x), "{x:?} outside {rect:?} at {pose:?}");
            let b = batch[0].expect("the batch agrees on finiteness");
            prop_assert!(b.contains(x), "{x:?} outside the batch rectangle {b:?} at {pose:?}");
            if let Some(t) = cam.project_direction(p, e, &pose) {
                let rho2 = pose.depth * pose.depth + pose.elevation * pose.elevation;
                let [tx, ty] = dir.expect("finite direction box");
                prop_assert!(tx.contains(rho2 * t.x) && ty.contains(rho2 * t.y),
                    "tangent {t:?} outside {tx:?} × {ty:?}");
                let (rect_b, [bx, by]) = edges[0].expect("the batch agrees on finiteness");
                prop_assert!(bx.contains(rho2 * t.x) && by.contains(rho2 * t.y), "batch tangent {t:?} outside {bx:?} × {by:?}");
                prop_assert!(rect_b.contains(x));
            }
            let f = Camera::facing(n, p, &pose);
            prop_assert!(face.contains(f), "facing {f} outside {face:?}");
            let can = trig.can_face(n.z, &PolarXY::new(n.x, n.y), n.dot(p), &cell);
            prop_assert!(can || f <= 0.0, "facing {f} > 0 at {pose:?} but can_face says no");
            prop_assert!(face_batch.contains(f), "facing {f} outside the batch {face_batch:?}");
        }
    }
}

/// Tightness on cells of the leaf size, where it matters for the bounds:
/// the rectangle may be wider than the sampled extent (interval arithmetic
/// loses dependencies) but not by much. Prints the distribution.
#[test]
fn interval_projection_is_tight_on_leaf_cells() {
    let cam = Camera::new(500, 375).unwrap();
    let space = PoseSpace::default();
    let mut ratios = Vec::new();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let counts = space.leaf_counts();
    for _ in 0..2000 {
        let idx = counts.map(|c| ((next() * c as f64) as u64).min(c - 1));
        let cell = space.leaf(idx);
        let p = DVec3::new(4.8 * next() - 2.4, 2.0 * next() - 1.0, 1.5 * next() - 0.75);
        let rect = cam.project_interval(p, &cell).unwrap();
        // Dense sampling of the cell gives a near-exact extent.
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..729 {
            let mut t = [0.0; 6];
            let mut r = k;
            for d in [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V, Dim::Tilt] {
                if d == Dim::Tilt {
                    continue;
                }
                t[d as usize] = (r % 3) as f64 / 2.0;
                r /= 3;
            }
            let x = cam.project(p, &cell.lerp(t)).unwrap().x;
            lo = lo.min(x);
            hi = hi.max(x);
        }
        assert!(rect.x.lo() <= lo && rect.x.hi() >= hi);
        ratios.push(rect.x.width() / (hi - lo).max(1e-9));
    }
    ratios.sort_by(f64::total_cmp);
    let q = |f: f64| ratios[((ratios.len() - 1) as f64 * f) as usize];
    println!(
        "leaf-cell rectangle width / sampled extent: median {:.3}, 90% {:.3}, max {:.3}",
        q(0.5),
        q(0.9),
        q(1.0)
    );
    assert!(q(0.5) < 2.0, "median over-estimate {}", q(0.5));
}

#[test]
fn degenerate_cell_gives_the_exact_point() {
    let cam = Camera::new(640, 480).unwrap();
    let pose = Pose { azimuth: 1.1, elevation: 2.0, tilt: 0.2, depth: 12.0, u: 0.1, v: -0.2 };
    let p = DVec3::new(1.5, -0.4, 0.3);
    let x = cam.project(p, &pose).unwrap();
    let r = cam.project_interval(p, &PoseCell::from_pose(&pose)).unwrap();
    assert!(r.contains(x));
    assert!(r.x.width() < 1e-6 && r.y.width() < 1e-6, "{r:?}");
}

#[test]
fn behind_the_camera_has_no_rectangle() {
    let cam = Camera::new(100, 100).unwrap();
    let pose = Pose { azimuth: 0.0, elevation: 0.0, tilt: 0.0, depth: 4.0, u: 0.0, v: 0.0 };
    // Camera at (0, −4, 0) looking along +y; a point at y = −5 is behind it.
    let p = DVec3::new(0.0, -5.0, 0.0);
    assert!(cam.project(p, &pose).is_none());
    assert!(cam.project_interval(p, &PoseCell::from_pose(&pose)).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The batch visibility test gives `can_face`'s answer for every
    /// surface, on the space's cells, on cells of the whole azimuth circle
    /// or beyond it, and on cells of negative depth (its fallback).
    #[test]
    fn the_batch_visibility_test_is_can_face(
        cell in cell_strategy(),
        surfaces in proptest::collection::vec(
            ((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), point_strategy()), 1..40),
        widen in 0u32..4,
    ) {
        let cell = match widen {
            1 => cell.with(Dim::Azimuth, Interval::new(-4.0, 4.0).unwrap()),
            2 => cell.with(Dim::Depth, Interval::new(-1.0, 3.0).unwrap()),
            3 => cell.with(Dim::Azimuth, Interval::new(7.0e6, 7.0e6 + 0.1).unwrap()),
            _ => cell,
        };
        let surfaces: Vec<(DVec3, DVec3)> =
            surfaces.into_iter().map(|((a, b, c), p)| (DVec3::new(a, b, c), p)).collect();
        let normals = geometry::FacingNormals::new(surfaces.iter().copied());
        let trig = AzimuthTrig::new(cell.get(Dim::Azimuth));
        let mut each = Vec::new();
        trig.can_face_each(&normals, &cell, &mut each);
        let one: Vec<bool> = surfaces
            .iter()
            .map(|(n, p)| trig.can_face(n.z, &PolarXY::new(n.x, n.y), n.dot(*p), &cell))
            .collect();
        prop_assert_eq!(each, one);
    }
}
