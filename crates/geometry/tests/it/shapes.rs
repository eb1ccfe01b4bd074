//! Procrustes alignment, mean shapes and k-medoids (`shapes` feature).

use geometry::shapes::{align, k_medoids, procrustes, shape_distance, AlignParams};
use geometry::TriMesh;
use glam::{DMat3, DQuat, DVec3};

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    fn point(&mut self) -> DVec3 {
        DVec3::new(self.range(-2.0, 2.0), self.range(-1.0, 1.0), self.range(-0.7, 0.7))
    }
    fn rotation(&mut self) -> DMat3 {
        let axis = self.point().normalize();
        DMat3::from_quat(DQuat::from_axis_angle(axis, self.range(-3.1, 3.1)))
    }
}

#[test]
fn procrustes_recovers_a_rigid_motion_and_never_reflects() {
    let mut r = Rng(7);
    for _ in 0..200 {
        let n = 4 + (r.f64() * 40.0) as usize;
        let from: Vec<DVec3> = (0..n).map(|_| r.point()).collect();
        let (rot, t) = (r.rotation(), r.point() * 3.0);
        let to: Vec<DVec3> = from.iter().map(|&p| rot * p + t).collect();
        let m = procrustes(&from, &to).unwrap();
        assert!(m.rotation.abs_diff_eq(rot, 1e-9), "{:?} vs {rot:?}", m.rotation);
        assert!(m.translation.abs_diff_eq(t, 1e-9));
        // A mirrored target: the best proper rotation, not the mirror.
        let mirrored: Vec<DVec3> = to.iter().map(|p| DVec3::new(-p.x, p.y, p.z)).collect();
        let m = procrustes(&from, &mirrored).unwrap();
        assert!((m.rotation.determinant() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn procrustes_is_the_least_squares_motion() {
    // Noisy correspondences: no nearby rotation does better.
    let mut r = Rng(11);
    let from: Vec<DVec3> = (0..30).map(|_| r.point()).collect();
    let rot = r.rotation();
    let to: Vec<DVec3> = from.iter().map(|&p| rot * p + r.point() * 0.05).collect();
    let m = procrustes(&from, &to).unwrap();
    let err = |rr: DMat3, t: DVec3| -> f64 {
        from.iter().zip(&to).map(|(&a, &b)| (rr * a + t).distance_squared(b)).sum()
    };
    let best = err(m.rotation, m.translation);
    for _ in 0..500 {
        let small = DMat3::from_quat(DQuat::from_axis_angle(r.point().normalize(), 0.02));
        let rr = small * m.rotation;
        let c_from = from.iter().sum::<DVec3>() / 30.0;
        let c_to = to.iter().sum::<DVec3>() / 30.0;
        assert!(err(rr, c_to - rr * c_from) >= best - 1e-12);
    }
}

#[test]
fn procrustes_refuses_bad_sets() {
    assert!(procrustes(&[], &[]).is_err());
    assert!(procrustes(&[DVec3::X], &[DVec3::X, DVec3::Y]).is_err());
    assert!(procrustes(&[DVec3::new(f64::NAN, 0.0, 0.0)], &[DVec3::X]).is_err());
}

#[test]
fn shape_distance_is_symmetric_and_zero_for_rigid_copies() {
    let mut r = Rng(3);
    let a: Vec<DVec3> = (0..50).map(|_| r.point()).collect();
    let (rot, t) = (r.rotation(), r.point());
    let copy: Vec<DVec3> = a.iter().map(|&p| rot * p + t).collect();
    assert!(shape_distance(&a, &copy).unwrap() < 1e-9);
    let b: Vec<DVec3> = a.iter().map(|&p| p + r.point() * 0.1).collect();
    let (ab, ba) = (shape_distance(&a, &b).unwrap(), shape_distance(&b, &a).unwrap());
    assert!(ab > 0.01 && (ab - ba).abs() < 1e-9, "{ab} vs {ba}");
}

fn box_mesh(l: f64, w: f64, h: f64) -> TriMesh {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -l } else { l },
                if i & 2 == 0 { -w } else { w },
                if i & 4 == 0 { -h } else { h },
            ) / 2.0
        })
        .collect();
    let t = vec![
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    TriMesh::new(v, t).unwrap()
}

#[test]
fn the_mean_of_moved_and_rescaled_copies_is_the_shape() {
    let base = box_mesh(4.0, 1.8, 1.4);
    let mut r = Rng(5);
    let copies: Vec<TriMesh> = (0..5)
        .map(|k| {
            // A roll keeps the length along x; the scale and shift vary.
            let rot = DMat3::from_rotation_x(0.3 * k as f64);
            let s = 0.3 + k as f64 * 0.1;
            let t = r.point();
            TriMesh::new(
                base.vertices().iter().map(|&p| rot * p * s + t).collect(),
                base.triangles().to_vec(),
            )
            .unwrap()
        })
        .collect();
    let a = align(&copies, &AlignParams { length: 4.0, rounds: 3 }).unwrap();
    assert!(shape_distance(a.mean.vertices(), base.vertices()).unwrap() < 1e-3);
    let (lo, hi) = a.mean.bounding_box();
    assert!((hi.x - lo.x - 4.0).abs() < 1e-9, "the mean has the common length");
    for m in &a.meshes {
        assert!(shape_distance(m.vertices(), a.mean.vertices()).unwrap() < 1e-3);
    }
    // Two shapes: the mean lies between them.
    let long = box_mesh(5.0, 1.8, 1.4);
    let tall = box_mesh(5.0, 1.8, 2.4);
    let a = align(&[long.clone(), tall.clone()], &AlignParams { length: 5.0, rounds: 3 }).unwrap();
    let (lo, hi) = a.mean.bounding_box();
    assert!((hi.z - lo.z - 1.9).abs() < 0.05, "mean height {}", hi.z - lo.z);
    // Meshes of another topology are refused, naming the mesh.
    let other = TriMesh::new(long.vertices()[..7].to_vec(), vec![[0, 1, 2]]).unwrap();
    let e = align(&[long, other], &AlignParams::default()).unwrap_err().to_string();
    assert!(e.contains("mesh 1"), "{e}");
    assert!(align(&[], &AlignParams::default()).is_err());
}

#[test]
fn k_medoids_equals_brute_force_on_small_sets() {
    let mut r = Rng(99);
    for _ in 0..40 {
        let n = 3 + (r.f64() * 6.0) as usize;
        let pts: Vec<DVec3> = (0..n).map(|_| r.point()).collect();
        let dist: Vec<Vec<f64>> =
            pts.iter().map(|a| pts.iter().map(|b| a.distance(*b)).collect()).collect();
        for k in 1..=n.min(3) {
            let (meds, total) = k_medoids(&dist, k).unwrap();
            assert_eq!(meds.len(), k);
            assert!(meds.windows(2).all(|w| w[0] < w[1]));
            // The best total over every k-subset.
            let mut best = f64::INFINITY;
            for mask in 0u32..(1 << n) {
                if mask.count_ones() as usize != k {
                    continue;
                }
                let c: f64 = (0..n)
                    .map(|i| {
                        (0..n)
                            .filter(|j| mask & (1 << j) != 0)
                            .map(|j| dist[i][j])
                            .fold(f64::INFINITY, f64::min)
                    })
                    .sum();
                best = best.min(c);
            }
            // PAM reaches a local optimum: on these sets, the global one
            // within 5 %, and never below it.
            assert!(total >= best - 1e-9 && total <= best * 1.05 + 1e-9, "{total} vs {best}");
        }
    }
    assert!(k_medoids(&[vec![0.0]], 2).is_err());
    assert!(k_medoids(&[vec![0.0, 1.0]], 1).is_err());
}
