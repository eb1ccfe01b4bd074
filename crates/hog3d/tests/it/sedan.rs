//! The shape score and its bound on the committed synthetic scene and the
//! mean-sedan wireframe (`fixtures/synth/`, made by synth).

use geometry::{Camera, Dim, Interval, Pose, PoseCell, PoseSpace, TriMesh};
use hog3d::{hog, ExtractParams, HogParams, MatchMap, ShapeModel, Wireframe};

use crate::Rng;

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/synth").join(name)
}

pub(crate) fn sedan() -> Wireframe {
    let text = std::fs::read_to_string(fixture("mean_sedan.obj")).unwrap();
    let mesh = TriMesh::from_obj_str(&text).unwrap();
    Wireframe::from_mesh(&mesh, &ExtractParams::default()).unwrap()
}

fn scene() -> (MatchMap, Pose, image::RgbImage) {
    let img = image::open(fixture("scene.png")).unwrap().to_rgb8();
    let map = MatchMap::new(&hog(&img, &HogParams::default()).unwrap(), None);
    let p: Vec<f64> = std::fs::read_to_string(fixture("scene_pose.txt"))
        .unwrap()
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    (map, Pose::from_array([p[0], p[1], p[2], p[3], p[4], p[5]]), img)
}

#[test]
fn the_mean_sedan_has_a_typical_primitive_count() {
    let wf = sedan();
    let n = wf.primitives.len();
    println!("mean sedan: {n} primitives");
    assert!((500..=1500).contains(&n), "{n} primitives");
    let without = Wireframe::from_mesh(
        &TriMesh::from_obj_str(&std::fs::read_to_string(fixture("mean_sedan.obj")).unwrap())
            .unwrap(),
        &ExtractParams { silhouette: false, ..ExtractParams::default() },
    )
    .unwrap();
    assert!(without.primitives.len() < n, "contour edges add primitives");
}

#[test]
fn the_true_pose_scores_higher_than_wrong_ones() {
    let (map, pose, img) = scene();
    let model = ShapeModel::new(sedan(), Camera::new(img.width(), img.height()).unwrap(), 8);
    let at = model.f_det(&map, &pose);
    // Turning the car around or moving it off scores less.
    for wrong in [
        Pose { azimuth: Pose::wrap_angle(pose.azimuth + 1.5), ..pose },
        Pose { depth: pose.depth * 1.6, ..pose },
        Pose { u: pose.u + 0.25, ..pose },
    ] {
        let f = model.f_det(&map, &wrong);
        assert!(f < at, "{f} at {wrong:?} ≥ {at} at the true pose");
    }
}

/// A random cell: per dimension 2^k leaf widths, k uniform from 0 up to
/// the whole range, at a random place inside the root.
fn any_cell(space: &PoseSpace, r: &mut Rng) -> PoseCell {
    let (root, res) = (space.root(), space.resolution());
    let mut cell = root;
    for d in Dim::ALL {
        let iv = root.get(d);
        if iv.width() == 0.0 {
            continue;
        }
        let levels = (iv.width() / res[d as usize]).log2().round() as u32;
        let k = (r.f64() * (levels + 1) as f64) as u32;
        let w = res[d as usize] * (1u64 << k.min(levels)) as f64;
        let lo = iv.lo() + r.f64() * (iv.width() - w);
        cell = cell.with(d, Interval::new(lo, (lo + w).min(iv.hi())).unwrap());
    }
    cell
}

/// bound(cell) ≥ f_det(T) for every sampled pose of 2000 random cells of
/// every size, and the same for f_seg with the masked map of the scene's
/// true mask.
#[test]
fn the_bound_holds_on_a_real_looking_scene() {
    let (map, _, img) = scene();
    let (w, h) = (img.width() as usize, img.height() as usize);
    let model = ShapeModel::new(sedan(), Camera::new(img.width(), img.height()).unwrap(), 8);
    let mask_img = image::open(fixture("scene_mask.png")).unwrap().to_luma8();
    let mask: Vec<bool> = mask_img.pixels().map(|p| p[0] > 127).collect();
    let masked = map.masked(&mask, w, h, 8).unwrap();
    // One superpixel per pixel: f_seg then counts exactly the car pixels.
    let labels: Vec<u32> = (0..(w * h) as u32).collect();
    let space = PoseSpace::default();
    let mut r = Rng(2024);
    for round in 0..2000 {
        let cell = any_cell(&space, &mut r);
        let b = model.bound_det(&map, &cell);
        let bm = model.bound_det(&masked, &cell);
        for k in 0..4 {
            let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
            let pose = cell.lerp(t);
            let f = model.f_det(&map, &pose);
            assert!(f <= b + 1e-9, "round {round}: f_det {f} above the bound {b} in {cell:?}");
            if round % 10 == 0 {
                let fs = model.f_seg(&map, &pose, &labels, &mask).unwrap();
                assert!(fs <= bm + 1e-9, "round {round}: f_seg {fs} above the masked bound {bm}");
            }
        }
    }
}

/// Tightness at leaf-sized cells near the scene's car: bound / the best
/// of 64 sampled scores. Printed for `docs/benchmarks.md`.
#[test]
fn tightness_at_leaf_cells() {
    let (map, pose, img) = scene();
    let model = ShapeModel::new(sedan(), Camera::new(img.width(), img.height()).unwrap(), 8);
    let res = PoseSpace::default().resolution();
    let mut r = Rng(77);
    let mut ratios = Vec::new();
    for _ in 0..60 {
        // A leaf cell within a few leaves of the true pose.
        let mut cell = PoseCell::from_pose(&pose);
        for d in [Dim::Azimuth, Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
            let wd = res[d as usize];
            let c = pose.get(d) + (r.f64() - 0.5) * 4.0 * wd;
            cell = cell.with(d, Interval::new(c - wd / 2.0, c + wd / 2.0).unwrap());
        }
        let b = model.bound_det(&map, &cell);
        let best = (0..64)
            .map(|k| {
                let t = std::array::from_fn(|_| if k == 0 { 0.5 } else { r.f64() });
                model.f_det(&map, &cell.lerp(t))
            })
            .fold(0.0f64, f64::max);
        assert!(best <= b + 1e-9);
        ratios.push(b / best);
    }
    ratios.sort_by(f64::total_cmp);
    let q = |p: f64| ratios[((ratios.len() - 1) as f64 * p) as usize];
    println!(
        "leaf-cell tightness bound/best-sampled: median {:.3}, p90 {:.3}, max {:.3}",
        q(0.5),
        q(0.9),
        q(1.0)
    );
    // The figures docs/benchmarks.md reports (median 1.61, p90 1.79): a
    // looser bound fails here; a tighter one should lower these.
    assert!(q(0.5) >= 1.0);
    assert!(q(0.5) <= 1.62 && q(0.9) <= 1.80, "looser than documented");
}
