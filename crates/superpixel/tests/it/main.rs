//! Integration tests of the superpixel crate on images generated here.
#![allow(clippy::unwrap_used)]

use image::{Rgb, RgbImage};
use superpixel::{
    quickshift, quickshift_forest, segment, slic, Algorithm, Error, LinkRule, QuickshiftParams,
    RegionGraph, Segmentation, SlicParams,
};

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

/// Smooth colour blobs plus noise: a small natural-looking image.
fn blobs(seed: u64, w: u32, h: u32) -> RgbImage {
    blobs_with_noise(seed, w, h, 10)
}

/// Voronoi blobs of random colours with ±`amp` noise (0: flat areas, where
/// densities tie exactly).
fn blobs_with_noise(seed: u64, w: u32, h: u32, amp: u64) -> RgbImage {
    let mut r = Rng(seed);
    let centres: Vec<(f64, f64, [f64; 3])> = (0..6)
        .map(|_| {
            let c = [0, 1, 2].map(|_| (r.next() % 256) as f64);
            ((r.next() % w as u64) as f64, (r.next() % h as u64) as f64, c)
        })
        .collect();
    RgbImage::from_fn(w, h, |x, y| {
        let (mut best, mut col) = (f64::INFINITY, [0.0; 3]);
        for &(cx, cy, c) in &centres {
            let d = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
            if d < best {
                best = d;
                col = c;
            }
        }
        let n = (r.next() % (2 * amp + 1)) as f64 - amp as f64;
        Rgb(col.map(|v| (v + n).clamp(0.0, 255.0) as u8))
    })
}

fn two_colour(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, _| if x < w / 2 { Rgb([220, 40, 40]) } else { Rgb([30, 60, 210]) })
}

fn assert_partition(seg: &Segmentation) {
    let mut used = vec![false; seg.count() as usize];
    for &l in seg.labels() {
        assert!(l < seg.count());
        used[l as usize] = true;
    }
    assert!(used.iter().all(|&u| u), "every label is used");
    assert_eq!(seg.labels().len(), (seg.width() * seg.height()) as usize);
}

#[test]
fn a_two_colour_image_splits_along_the_edge() {
    let img = two_colour(48, 30);
    for algo in [
        Algorithm::Quickshift(QuickshiftParams::default()),
        Algorithm::Quickshift(QuickshiftParams {
            link: LinkRule::Skimage,
            ..QuickshiftParams::default()
        }),
        Algorithm::Slic(SlicParams { n_segments: 12, ..SlicParams::default() }),
    ] {
        let seg = segment(&img, &algo).unwrap();
        assert_partition(&seg);
        for y in 0..30 {
            for x in 0..48 {
                // No superpixel has pixels of both colours.
                let l = seg.label(x, y);
                let side = x < 24;
                for x2 in 0..48 {
                    if seg.label(x2, y) == l {
                        assert_eq!(x2 < 24, side, "{algo:?}: label {l} straddles the edge");
                    }
                }
            }
        }
    }
}

#[test]
fn quickshift_links_are_the_brute_force_links() {
    // With the forest's own densities, every parent is the nearest strictly
    // denser pixel within τ (ties: first in VLFeat's column-outer order),
    // found here by a plain full scan; densities match a direct sum.
    for seed in 1..=8u64 {
        let img = blobs_with_noise(seed, 37, 29, if seed % 2 == 0 { 0 } else { 10 });
        for link in [LinkRule::Vlfeat, LinkRule::Skimage] {
            let p = QuickshiftParams {
                kernel_size: 1.5,
                max_dist: 6.0,
                link,
                seed,
                ..QuickshiftParams::default()
            };
            let f = quickshift_forest(&img, &p).unwrap();
            let (w, h) = (37i64, 29i64);
            let [l, a, b] = &f.features;
            let r = (3.0f64 * p.kernel_size).ceil() as i64;
            let (tr, accept) = match link {
                LinkRule::Vlfeat => (p.max_dist.ceil() as i64, (p.max_dist * p.max_dist) as f32),
                LinkRule::Skimage => (r, f32::INFINITY),
            };
            let tau2 = (p.max_dist * p.max_dist) as f32;
            for i in 0..(w * h) as usize {
                let (x, y) = (i as i64 % w, i as i64 / w);
                // Full scan in VLFeat's order: columns outer, rows inner,
                // the first strictly smaller D wins.
                let mut best: (f32, usize) = (f32::INFINITY, i);
                for dx in -tr..=tr {
                    for dy in -tr..=tr {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < 0 || yy < 0 || xx >= w || yy >= h {
                            continue;
                        }
                        let j = (yy * w + xx) as usize;
                        let denser =
                            f.density[j] > f.density[i] || (f.density[j] == f.density[i] && j > i);
                        if !denser {
                            continue;
                        }
                        let (dl, da, db) = (l[i] - l[j], a[i] - a[j], b[i] - b[j]);
                        let d = (dx * dx + dy * dy) as f32 + dl * dl + da * da + db * db;
                        if d <= accept && d < best.0 {
                            best = (d, j);
                        }
                    }
                }
                if best.0 > tau2 {
                    best = (f32::INFINITY, i);
                }
                assert_eq!(f.parent[i] as usize, best.1, "seed {seed} {link:?}: pixel {i}");
                if best.1 == i {
                    assert!(f.gap[i].is_infinite());
                } else {
                    assert_eq!(f.gap[i], best.0.sqrt());
                }
            }
            // The density against a direct sum over the window.
            for i in 0..(w * h) as usize {
                let (x, y) = (i as i64 % w, i as i64 / w);
                let mut e = 0f64;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < 0 || yy < 0 || xx >= w || yy >= h {
                            continue;
                        }
                        let j = (yy * w + xx) as usize;
                        let (dl, da, db) = (l[i] - l[j], a[i] - a[j], b[i] - b[j]);
                        let d = (dx * dx + dy * dy) as f64 + (dl * dl + da * da + db * db) as f64;
                        e += (-d / (2.0 * p.kernel_size * p.kernel_size)).exp();
                    }
                }
                assert!(
                    (f.density[i] as f64 - e).abs() <= 1e-5 * e,
                    "density {} vs {e}",
                    f.density[i]
                );
            }
            // Density: every pixel counts itself (weight 1) and at most the
            // whole window.
            let wmax = ((2 * r + 1) * (2 * r + 1)) as f32;
            assert!(f.density.iter().all(|&d| (1.0..=wmax + 1e-3).contains(&d)));
            // Links go uphill, so following them never cycles.
            let seg = f.segmentation();
            assert_partition(&seg);
        }
    }
}

#[test]
fn split_disconnected_gives_connected_regions() {
    let img = blobs(9, 60, 45);
    let p = QuickshiftParams { split_disconnected: true, ..QuickshiftParams::default() };
    let seg = quickshift(&img, &p).unwrap();
    assert_partition(&seg);
    // Splitting again changes nothing: every region is already connected.
    assert_eq!(seg.split_disconnected().count(), seg.count());
    let raw = quickshift(&img, &QuickshiftParams::default()).unwrap();
    assert!(seg.count() >= raw.count());
}

#[test]
fn same_labels_on_one_thread_or_many_and_for_a_seed() {
    let img = blobs(4, 90, 70);
    let run = |threads: usize, algo: &Algorithm| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| segment(&img, algo).unwrap())
    };
    for algo in [
        Algorithm::Quickshift(QuickshiftParams::default()),
        Algorithm::Quickshift(QuickshiftParams {
            kernel_size: 3.0,
            max_dist: 15.0,
            ..QuickshiftParams::default()
        }),
        Algorithm::Slic(SlicParams { n_segments: 50, ..SlicParams::default() }),
    ] {
        let a = run(1, &algo);
        let b = run(3, &algo);
        assert_eq!(a, b, "{algo:?}");
        assert_eq!(segment(&img, &algo).unwrap(), a);
    }
    let a = quickshift_forest(&img, &QuickshiftParams { seed: 7, ..QuickshiftParams::default() })
        .unwrap();
    let b = quickshift_forest(&img, &QuickshiftParams { seed: 7, ..QuickshiftParams::default() })
        .unwrap();
    assert_eq!(a, b);
}

#[test]
fn graph_boundary_lengths_sum_to_the_differing_pairs() {
    for seed in 1..=4u64 {
        let img = blobs(seed, 50, 40);
        for seg in [
            quickshift(&img, &QuickshiftParams::default()).unwrap(),
            slic(&img, &SlicParams { n_segments: 30, ..SlicParams::default() }).unwrap(),
        ] {
            let g = RegionGraph::build(&seg, &img).unwrap();
            let (w, h) = (50usize, 40usize);
            let mut differing = 0u32;
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    differing += (x + 1 < w && seg.labels()[i] != seg.labels()[i + 1]) as u32;
                    differing += (y + 1 < h && seg.labels()[i] != seg.labels()[i + w]) as u32;
                }
            }
            assert_eq!(g.edges.iter().map(|e| e.length).sum::<u32>(), differing);
            assert_eq!(g.area.iter().sum::<u32>(), (w * h) as u32);
            assert!(g.edges.windows(2).all(|p| (p[0].a, p[0].b) < (p[1].a, p[1].b)));
            for (k, e) in g.edges.iter().enumerate() {
                assert!(e.a < e.b);
                assert!(g.neighbours[e.a as usize].contains(&(k as u32)));
                assert!(g.neighbours[e.b as usize].contains(&(k as u32)));
            }
            for i in 0..g.len() {
                let [x0, y0, x1, y1] = g.bbox[i];
                let [cx, cy] = g.centroid[i];
                assert!(x0 as f64 <= cx && cx <= x1 as f64 && y0 as f64 <= cy && cy <= y1 as f64);
            }
        }
    }
}

#[test]
fn helpers_count_vote_and_paint() {
    let seg = Segmentation::from_labels(4, 2, &[7, 7, 3, 3, 7, 9, 9, 3]).unwrap();
    assert_eq!(seg.count(), 3);
    assert_eq!(seg.labels(), &[0, 0, 1, 1, 0, 2, 2, 1]);
    let mask = [true, false, true, true, true, true, false, false];
    assert_eq!(seg.counts_in_mask(&mask).unwrap(), vec![2, 2, 1]);
    let gt = [0u8, 7, 7, 7, 7, 255, 255, 0];
    assert_eq!(seg.majority_labels(&gt, 255).unwrap(), vec![Some(7), Some(7), None]);
    assert_eq!(seg.paint(&[1u8, 2, 3]).unwrap(), vec![1, 1, 2, 2, 1, 3, 3, 2]);
    assert!(matches!(seg.paint(&[1u8]), Err(Error::SizeMismatch { .. })));
    assert!(matches!(seg.counts_in_mask(&[true]), Err(Error::SizeMismatch { .. })));
    // Boundary recall: the label boundary coincides with the mask boundary.
    let half = Segmentation::from_labels(6, 1, &[0, 0, 0, 1, 1, 1]).unwrap();
    let m = [false, false, false, true, true, true];
    assert_eq!(half.boundary_recall(&m, 0).unwrap(), 1.0);
    let none = Segmentation::from_labels(6, 1, &[0; 6]).unwrap();
    assert_eq!(none.boundary_recall(&m, 2).unwrap(), 0.0);
    let pgm = half.to_pgm16();
    assert!(pgm.starts_with(b"P5\n6 1\n65535\n") && pgm.len() == 13 + 12);
}

#[test]
fn mean_luv_of_a_uniform_image() {
    let img = RgbImage::from_pixel(10, 10, Rgb([255, 255, 255]));
    let seg = quickshift(&img, &QuickshiftParams::default()).unwrap();
    assert_eq!(seg.count(), 1, "a flat image is one tree");
    let g = RegionGraph::build(&seg, &img).unwrap();
    assert!((g.mean_luv[0][0] - 100.0).abs() < 0.05, "{:?}", g.mean_luv[0]);
    let other = RgbImage::new(9, 10);
    assert!(matches!(RegionGraph::build(&seg, &other), Err(Error::SizeMismatch { .. })));
}

#[test]
fn bad_input_is_a_typed_error() {
    let empty = RgbImage::new(0, 5);
    assert!(matches!(
        quickshift(&empty, &QuickshiftParams::default()),
        Err(Error::EmptyImage { .. })
    ));
    assert!(matches!(slic(&empty, &SlicParams::default()), Err(Error::EmptyImage { .. })));
    let img = two_colour(8, 8);
    for (what, p) in [
        ("ratio", QuickshiftParams { ratio: 0.0, ..QuickshiftParams::default() }),
        ("kernel_size", QuickshiftParams { kernel_size: -1.0, ..QuickshiftParams::default() }),
        ("max_dist", QuickshiftParams { max_dist: f64::NAN, ..QuickshiftParams::default() }),
    ] {
        match quickshift(&img, &p) {
            Err(Error::InvalidParameter { what: w, .. }) => assert_eq!(w, what),
            other => panic!("{what}: {other:?}"),
        }
    }
    assert!(slic(&img, &SlicParams { n_segments: 0, ..SlicParams::default() }).is_err());
    assert!(
        slic(&img, &SlicParams { compactness: f64::INFINITY, ..SlicParams::default() }).is_err()
    );
    assert!(slic(&img, &SlicParams { min_size_factor: -1.0, ..SlicParams::default() }).is_err());
    assert!(matches!(Segmentation::from_labels(2, 2, &[0, 1, 2]), Err(Error::SizeMismatch { .. })));
    assert!(matches!(Segmentation::from_labels(0, 2, &[]), Err(Error::EmptyImage { .. })));
}

#[test]
fn slic_segments_are_connected_and_near_the_requested_count() {
    let img = blobs(11, 120, 80);
    for n in [20u32, 60, 150] {
        let seg = slic(&img, &SlicParams { n_segments: n, ..SlicParams::default() }).unwrap();
        assert_partition(&seg);
        assert_eq!(seg.split_disconnected().count(), seg.count(), "connectivity enforced");
        let c = seg.count() as f64;
        assert!(c > 0.4 * n as f64 && c < 1.6 * n as f64, "n = {n}: {c} segments");
    }
}
