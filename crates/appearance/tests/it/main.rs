//! Integration tests of appearance: separation of a distinctive object,
//! invariance to label renumbering, model files, determinism and errors.
#![allow(clippy::unwrap_used)]

use appearance::{Error, TrainingImage, UnaryModel, UnaryParams, MODEL_VERSION};
use image::{Rgb, RgbImage};
use superpixel::{slic, RegionGraph, Segmentation, SlicParams};

/// A textured background (green-grey noise with diagonal stripes) and an
/// ellipse "car" of a distinctive red with a fine checker texture.
fn scene(seed: u64) -> (RgbImage, Vec<bool>) {
    let (w, h) = (160u32, 120u32);
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (cx, cy) = (40.0 + 80.0 * r(), 35.0 + 50.0 * r());
    let (ax, ay) = (25.0 + 15.0 * r(), 15.0 + 8.0 * r());
    let mut mask = vec![false; (w * h) as usize];
    let noise: Vec<f64> = (0..w * h).map(|_| r()).collect();
    let img = RgbImage::from_fn(w, h, |x, y| {
        let (dx, dy) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
        let n = noise[(y * w + x) as usize];
        if dx * dx + dy * dy < 1.0 {
            mask[(y * w + x) as usize] = true;
            let check = if (x / 2 + y / 2) % 2 == 0 { 30.0 } else { 0.0 };
            Rgb([(170.0 + check + 20.0 * n) as u8, (25.0 + 15.0 * n) as u8, (30.0 + check) as u8])
        } else {
            let stripe = if (x + y) / 6 % 2 == 0 { 25.0 } else { 0.0 };
            Rgb([
                (80.0 + stripe + 40.0 * n) as u8,
                (110.0 + stripe + 40.0 * n) as u8,
                (70.0 + 30.0 * n) as u8,
            ])
        }
    });
    (img, mask)
}

struct Prepared {
    img: RgbImage,
    mask: Vec<bool>,
    seg: Segmentation,
    graph: RegionGraph,
}

fn prepare(seed: u64) -> Prepared {
    let (img, mask) = scene(seed);
    let seg = slic(&img, &SlicParams { n_segments: 150, ..SlicParams::default() }).unwrap();
    let graph = RegionGraph::build(&seg, &img).unwrap();
    Prepared { img, mask, seg, graph }
}

fn training(p: &[Prepared]) -> Vec<TrainingImage<'_>> {
    p.iter()
        .map(|p| TrainingImage {
            image: &p.img,
            segmentation: &p.seg,
            graph: &p.graph,
            mask: &p.mask,
            void: None,
        })
        .collect()
}

fn small_params() -> UnaryParams {
    UnaryParams {
        rounds: 60,
        texton_samples_per_image: 300,
        colour_textons: 16,
        texture_textons: 16,
        ..UnaryParams::default()
    }
}

/// Left out of training, a feature group is never read: without every
/// group the model predicts the same probability everywhere, and without
/// colour alone it still separates the red object less well than with it.
#[test]
fn feature_groups_left_out_are_not_used() {
    use appearance::FeatureGroup;
    let train: Vec<Prepared> = (0..6).map(prepare).collect();
    let all = vec![
        FeatureGroup::Colour,
        FeatureGroup::Texture,
        FeatureGroup::Gradient,
        FeatureGroup::Place,
    ];
    let (blind, _) =
        UnaryModel::train(&training(&train), &UnaryParams { without: all, ..small_params() })
            .unwrap();
    let t = prepare(100);
    let p = blind.predict(&t.img, &t.seg, &t.graph).unwrap();
    assert!(p.iter().all(|&x| x == p[0]), "{p:?}");
    let (_, with) = UnaryModel::train(&training(&train), &small_params()).unwrap();
    let no_colour = UnaryParams { without: vec![FeatureGroup::Colour], ..small_params() };
    let (_, without) = UnaryModel::train(&training(&train), &no_colour).unwrap();
    assert!(without.train_accuracy <= with.train_accuracy, "{without:?} vs {with:?}");
}

#[test]
fn a_distinctive_object_is_separated_on_new_images() {
    let train: Vec<Prepared> = (0..6).map(prepare).collect();
    let (model, info) = UnaryModel::train(&training(&train), &small_params()).unwrap();
    assert!(info.train_accuracy > 0.95, "{info:?}");
    assert!(info.holdout_samples > 0);
    for seed in 100..103 {
        let t = prepare(seed);
        let p = model.predict(&t.img, &t.seg, &t.graph).unwrap();
        let car = t.seg.counts_in_mask(&t.mask).unwrap();
        let (mut right, mut total) = (0.0, 0.0);
        for ((&pi, &c), &a) in p.iter().zip(&car).zip(&t.graph.area) {
            let is_car = 2 * c >= a;
            if (pi > 0.5) == is_car {
                right += a as f64;
            }
            total += a as f64;
        }
        assert!(right / total > 0.93, "seed {seed}: {:.3} of the pixels right", right / total);
        // Unaries: the car label is cheaper where P > ½.
        let u = model.unaries(&t.img, &t.seg, &t.graph).unwrap();
        for (i, (&pi, ui)) in p.iter().zip(&u).enumerate() {
            assert_eq!(pi > 0.5, ui[1] < ui[0], "superpixel {i}: P {pi}, unaries {ui:?}");
            let a = t.graph.area[i] as f64;
            let pc = pi.clamp(1e-4, 1.0 - 1e-4);
            assert!((ui[1] + a * pc.ln()).abs() < 1e-9 * a.max(1.0));
        }
    }
}

/// Renumbering the superpixels permutes their features and nothing else.
#[test]
fn features_do_not_depend_on_label_numbering() {
    let train: Vec<Prepared> = (0..3).map(prepare).collect();
    let (model, _) = UnaryModel::train(&training(&train), &small_params()).unwrap();
    let t = prepare(50);
    let n = t.seg.count();
    // A fixed permutation: reverse, then swap pairs.
    let perm: Vec<u32> = (0..n).map(|i| (n - 1 - i) ^ 1).map(|j| j.min(n - 1)).collect();
    let mut seen = vec![false; n as usize];
    let perm: Vec<u32> = perm
        .into_iter()
        .map(|j| {
            let j = if seen[j as usize] { (0..n).find(|&k| !seen[k as usize]).unwrap() } else { j };
            seen[j as usize] = true;
            j
        })
        .collect();
    let relabelled: Vec<u32> = t.seg.labels().iter().map(|&l| perm[l as usize]).collect();
    let seg2 = Segmentation::from_dense_labels(t.seg.width(), t.seg.height(), relabelled).unwrap();
    let graph2 = RegionGraph::build(&seg2, &t.img).unwrap();
    let f1 = model.features(&t.img, &t.seg, &t.graph).unwrap();
    let f2 = model.features(&t.img, &seg2, &graph2).unwrap();
    // The new label of superpixel i, read off its pixels (the segmentation
    // may compact labels itself).
    let mut new_of = vec![u32::MAX; n as usize];
    for (&a, &b) in t.seg.labels().iter().zip(seg2.labels()) {
        assert!(new_of[a as usize] == u32::MAX || new_of[a as usize] == b);
        new_of[a as usize] = b;
    }
    assert!(new_of.iter().enumerate().any(|(i, &j)| i as u32 != j), "the labels did change");
    for (i, a) in f1.iter().enumerate() {
        let b = &f2[new_of[i] as usize];
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-5 * (1.0 + x.abs()),
                "superpixel {i} feature {k}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn model_files_round_trip_and_bad_ones_are_typed_errors() {
    let train: Vec<Prepared> = (0..3).map(prepare).collect();
    let (model, _) = UnaryModel::train(&training(&train), &small_params()).unwrap();
    let json = model.to_json();
    let back = UnaryModel::from_json(&json).unwrap();
    assert_eq!(back, model);
    let t = prepare(9);
    assert_eq!(
        model.predict(&t.img, &t.seg, &t.graph).unwrap(),
        back.predict(&t.img, &t.seg, &t.graph).unwrap()
    );
    let other = json.replacen(&format!("\"version\":{MODEL_VERSION}"), "\"version\":99", 1);
    assert!(matches!(UnaryModel::from_json(&other), Err(Error::Version { found: 99, .. })));
    assert!(matches!(UnaryModel::from_json(&json[..json.len() / 2]), Err(Error::BadModel { .. })));
    assert!(matches!(UnaryModel::from_json("{\"version\":1}"), Err(Error::BadModel { .. })));
    // A stump pointing outside the features.
    let bad_stump = {
        let i = json.find("\"feature\":").unwrap() + "\"feature\":".len();
        let j = i + json[i..].find(',').unwrap();
        format!("{}{}{}", &json[..i], 99999, &json[j..])
    };
    assert!(
        matches!(UnaryModel::from_json(&bad_stump), Err(Error::BadModel { .. })),
        "an out-of-range stump"
    );
}

#[test]
fn training_is_deterministic_on_one_thread_or_many() {
    let train: Vec<Prepared> = (0..4).map(prepare).collect();
    // Explicit pools of 1 and 3 threads (the default pool is the
    // machine's, which may itself be one thread).
    let on = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| UnaryModel::train(&training(&train), &small_params())).unwrap().0
    };
    let (a, b) = (on(3), on(1));
    assert_eq!(a.to_json(), b.to_json());
    let (c, _) =
        UnaryModel::train(&training(&train), &UnaryParams { seed: 2, ..small_params() }).unwrap();
    assert_ne!(a.to_json(), c.to_json(), "another seed, another model");
}

#[test]
fn bad_inputs_are_typed_errors() {
    let p = prepare(1);
    let short = &p.mask[1..];
    let bad = [TrainingImage {
        image: &p.img,
        segmentation: &p.seg,
        graph: &p.graph,
        mask: short,
        void: None,
    }];
    assert!(matches!(UnaryModel::train(&bad, &small_params()), Err(Error::SizeMismatch { .. })));
    assert!(matches!(UnaryModel::train(&[], &small_params()), Err(Error::InvalidParameter { .. })));
    let none = vec![false; p.mask.len()];
    let empty = [TrainingImage {
        image: &p.img,
        segmentation: &p.seg,
        graph: &p.graph,
        mask: &none,
        void: None,
    }];
    let e = UnaryModel::train(&empty, &small_params()).unwrap_err();
    assert!(e.to_string().contains("both classes"), "{e}");
    for params in [
        UnaryParams { rounds: 0, ..small_params() },
        UnaryParams { holdout_fraction: 1.0, ..small_params() },
        UnaryParams { clamp: f64::NAN, ..small_params() },
        UnaryParams { colour_textons: 1, ..small_params() },
    ] {
        assert!(matches!(
            UnaryModel::train(&training(std::slice::from_ref(&p)), &params),
            Err(Error::InvalidParameter { .. })
        ));
    }
    let (model, _) =
        UnaryModel::train(&training(std::slice::from_ref(&p)), &small_params()).unwrap();
    // A graph of another segmentation (with another number of regions:
    // checked, so the assertion always runs) is a size mismatch.
    let other = (2..20)
        .map(prepare)
        .find(|o| o.seg.count() != p.seg.count())
        .expect("a segmentation with another number of superpixels");
    let wrong = RegionGraph::build(&other.seg, &other.img).unwrap();
    assert!(matches!(model.predict(&p.img, &p.seg, &wrong), Err(Error::SizeMismatch { .. })));
    let big = RgbImage::new(10, 10);
    assert!(matches!(model.predict(&big, &p.seg, &p.graph), Err(Error::SizeMismatch { .. })));
}

#[test]
fn void_pixels_are_left_out_of_training() {
    let train: Vec<Prepared> = (0..3).map(prepare).collect();
    let params = UnaryParams { holdout_fraction: 0.0, ..small_params() };
    let (_, plain) = UnaryModel::train(&training(&train), &params).unwrap();
    // Void over the left quarter of every image: the superpixels wholly
    // inside it drop out of the training set.
    let voids: Vec<Vec<bool>> = train
        .iter()
        .map(|p| (0..p.mask.len()).map(|i| (i as u32 % p.img.width()) < 40).collect())
        .collect();
    fn with_void<'a>(
        train: &'a [Prepared],
        voids: &'a [Vec<bool>],
        masks: Vec<&'a [bool]>,
        void: bool,
    ) -> Vec<TrainingImage<'a>> {
        train
            .iter()
            .zip(voids)
            .zip(masks)
            .map(|((p, v), m)| TrainingImage {
                image: &p.img,
                segmentation: &p.seg,
                graph: &p.graph,
                mask: m,
                void: void.then_some(v.as_slice()),
            })
            .collect()
    }
    let all_void: usize = train
        .iter()
        .zip(&voids)
        .map(|(p, v)| {
            let n = p.seg.counts_in_mask(v).unwrap();
            n.iter().zip(&p.graph.area).filter(|(&c, &a)| c == a).count()
        })
        .sum();
    assert!(all_void > 0);
    let truth: Vec<&[bool]> = train.iter().map(|p| p.mask.as_slice()).collect();
    let (honest, info) =
        UnaryModel::train(&with_void(&train, &voids, truth, true), &params).unwrap();
    assert_eq!(info.train_samples, plain.train_samples - all_void);
    // Marking every void pixel car as well changes nothing (void pixels are
    // never read as labels); without the void mask it does.
    let marked: Vec<Vec<bool>> = train
        .iter()
        .zip(&voids)
        .map(|(p, v)| p.mask.iter().zip(v).map(|(&m, &v)| m || v).collect())
        .collect();
    let refs = || marked.iter().map(Vec::as_slice).collect::<Vec<_>>();
    let (with, _) = UnaryModel::train(&with_void(&train, &voids, refs(), true), &params).unwrap();
    assert_eq!(honest.to_json(), with.to_json());
    let (without, _) =
        UnaryModel::train(&with_void(&train, &voids, refs(), false), &params).unwrap();
    assert_ne!(honest.to_json(), without.to_json());
    // A void mask of the wrong size is an error.
    let short = &voids[0][1..];
    let bad = [TrainingImage {
        image: &train[0].img,
        segmentation: &train[0].seg,
        graph: &train[0].graph,
        mask: &train[0].mask,
        void: Some(short),
    }];
    assert!(matches!(UnaryModel::train(&bad, &params), Err(Error::SizeMismatch { .. })));
}

#[test]
fn wider_context_rings_add_features_and_still_separate() {
    let train: Vec<Prepared> = (0..3).map(prepare).collect();
    let one = small_params();
    let three = UnaryParams { context_rings: 3, ..small_params() };
    let (m1, _) = UnaryModel::train(&training(&train), &one).unwrap();
    let (m3, i3) = UnaryModel::train(&training(&train), &three).unwrap();
    // Two more context blocks.
    assert_eq!(m3.feature_dimension(), m1.feature_dimension() + 2 * ctx_size(&m1));
    assert!(i3.holdout_accuracy > 0.9, "{i3:?}");
    let test = prepare(11);
    let p = m3.predict(&test.img, &test.seg, &test.graph).unwrap();
    let car = test.seg.counts_in_mask(&test.mask).unwrap();
    let (mut ok, mut all) = (0.0, 0.0);
    for ((&c, &a), &pc) in car.iter().zip(&test.graph.area).zip(&p) {
        ok += f64::from(a) * f64::from(u8::from((pc > 0.5) == (2 * c >= a)));
        all += f64::from(a);
    }
    assert!(ok / all > 0.9, "pixel accuracy {}", ok / all);
    // The file keeps the setting; a file without it reads as one ring.
    let back = UnaryModel::from_json(&m3.to_json()).unwrap();
    assert_eq!(back.params().context_rings, 3);
    let old = m1.to_json().replace(",\"context_rings\":1", "");
    assert!(!old.contains("context_rings"));
    assert_eq!(UnaryModel::from_json(&old).unwrap().params().context_rings, 1);
    assert!(UnaryModel::train(
        &training(&train),
        &UnaryParams { context_rings: 0, ..small_params() }
    )
    .is_err());
}

/// The length of one context block: Lab mean (3), both histograms, the
/// gradient histogram and magnitude.
fn ctx_size(m: &UnaryModel) -> usize {
    3 + m.params().colour_textons + m.params().texture_textons + 9 + 1
}

#[test]
fn a_prior_shift_moves_the_log_odds_of_every_superpixel() {
    let train: Vec<Prepared> = (0..2).map(prepare).collect();
    // Few rounds: soft probabilities.
    let soft = UnaryParams { rounds: 2, ..small_params() };
    let (m, _) = UnaryModel::train(&training(&train), &soft).unwrap();
    let t = prepare(5);
    let p = m.predict(&t.img, &t.seg, &t.graph).unwrap();
    let q = m.with_prior_shift(1.5).unwrap().predict(&t.img, &t.seg, &t.graph).unwrap();
    let logit = |p: f64| (p / (1.0 - p)).ln();
    let mut checked = 0;
    for (a, b) in p.iter().zip(&q).filter(|(a, _)| **a > 1e-6 && **a < 1.0 - 1e-6) {
        assert!((logit(*b) - logit(*a) - 1.5).abs() < 1e-5, "{a} → {b}");
        checked += 1;
    }
    assert!(checked >= 5, "{checked} unsaturated superpixels");
    assert!(m.with_prior_shift(f64::NAN).is_err());
    let back = UnaryModel::from_json(&m.with_prior_shift(-2.0).unwrap().to_json()).unwrap();
    let r = back.predict(&t.img, &t.seg, &t.graph).unwrap();
    let i = p.iter().position(|&a| a > 1e-6 && a < 1.0 - 1e-6).unwrap();
    assert!((logit(r[i]) - logit(p[i]) + 2.0).abs() < 1e-5);
}

mod colour {
    use appearance::{ColourModel, ColourParams, ColourSpace, Error, Gmm};
    use image::{Rgb, RgbImage};

    fn noise(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// With one component the mixture is the samples' Gaussian: its log
    /// density is the closed form with the sample mean and covariance
    /// (plus the variance floor on the diagonal).
    #[test]
    fn one_component_is_the_sample_gaussian() {
        let mut r = noise(3);
        let z: Vec<[f64; 3]> = (0..500)
            .map(|_| {
                let (a, b, c) = (r(), r(), r());
                [100.0 + 30.0 * a, 50.0 + 10.0 * a + 20.0 * b, 20.0 + 5.0 * c]
            })
            .collect();
        let p = ColourParams { components: 1, min_variance: 0.5, ..ColourParams::default() };
        let g = Gmm::fit(&z, &p).unwrap();
        assert_eq!(g.len(), 1);
        let n = z.len() as f64;
        let m: [f64; 3] = std::array::from_fn(|a| z.iter().map(|x| x[a]).sum::<f64>() / n);
        let c: [[f64; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|b| {
                z.iter().map(|x| (x[a] - m[a]) * (x[b] - m[b])).sum::<f64>() / n
                    + if a == b { 0.5 } else { 0.0 }
            })
        });
        // Inverse and determinant by cofactors.
        let det = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
            - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
            + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
        let cof = |i: usize, j: usize| {
            let rows: Vec<usize> = (0..3).filter(|&k| k != j).collect();
            let cols: Vec<usize> = (0..3).filter(|&k| k != i).collect();
            let s = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
            s * (c[rows[0]][cols[0]] * c[rows[1]][cols[1]]
                - c[rows[0]][cols[1]] * c[rows[1]][cols[0]])
        };
        for q in [[110.0, 60.0, 22.0], [90.0, 40.0, 30.0], [150.0, 80.0, 10.0]] {
            let d: [f64; 3] = std::array::from_fn(|a| q[a] - m[a]);
            let mut maha = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    maha += d[i] * cof(i, j) / det * d[j];
                }
            }
            let want = -0.5 * maha - 0.5 * det.ln() - 1.5 * (2.0 * std::f64::consts::PI).ln();
            let got = g.log_likelihood(q);
            assert!((got - want).abs() < 1e-9 * (1.0 + want.abs()), "{got} vs {want}");
        }
    }

    /// Two well-separated clusters: each sample is more likely under the
    /// mixture than the midpoint between the clusters, and a two-part
    /// image's costs point each pixel to its side.
    #[test]
    fn mixtures_separate_two_clusters_and_costs_point_to_the_right_side() {
        let mut r = noise(9);
        let z: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let c = if k % 2 == 0 { 40.0 } else { 200.0 };
                [c + 8.0 * r(), c + 8.0 * r(), 120.0 + 8.0 * r()]
            })
            .collect();
        let g = Gmm::fit(&z, &ColourParams { components: 2, ..ColourParams::default() }).unwrap();
        let mid = g.log_likelihood([124.0, 124.0, 124.0]);
        assert!(g.log_likelihood([44.0, 44.0, 124.0]) > mid + 50.0);
        assert!(g.log_likelihood([204.0, 204.0, 124.0]) > mid + 50.0);
        for space in [ColourSpace::Rgb, ColourSpace::Lab] {
            let img = RgbImage::from_fn(30, 20, |x, y| {
                let n = ((x * 7 + y * 3) % 9) as u8;
                if x < 12 {
                    Rgb([200 + n, 30, 40 + n])
                } else {
                    Rgb([30 + n, 90, 200])
                }
            });
            let car: Vec<bool> = (0..600).map(|i| i % 30 < 12).collect();
            let p = ColourParams { space, ..ColourParams::default() };
            let m = ColourModel::fit(&img, &car, None, &p).unwrap();
            let costs = m.costs(&img).unwrap();
            for (i, c) in costs.iter().enumerate() {
                assert!(c[0].min(c[1]) == 0.0 && c[0].is_finite() && c[1].is_finite());
                assert_eq!(c[1] == 0.0, car[i], "pixel {i}: {c:?} ({space:?})");
            }
        }
    }

    /// A photo-sized image gets its costs through its distinct colours; an
    /// image below 65 536 pixels pixel by pixel. Both give every pixel the
    /// same costs, to the bit, inside a mask and 0 outside it.
    #[test]
    fn costs_by_distinct_colour_equal_costs_pixel_by_pixel() {
        let mut r = noise(17);
        // 320×240 = 76 800 pixels, colours drawn from a small palette and
        // noise, so that both repeats and singletons occur.
        let img = RgbImage::from_fn(320, 240, |x, y| {
            let base = if (x / 40 + y / 30) % 2 == 0 { [180, 60, 40] } else { [40, 110, 170] };
            // Independent noise per channel: colours that share their red
            // and green (one word of the table) differ in blue.
            let mut n = || if r() < 0.3 { 0 } else { (r() * 40.0) as u8 };
            Rgb([base[0] + n(), base[1] + n(), base[2] + n()])
        });
        let car: Vec<bool> =
            (0..320 * 240).map(|i| (i % 320 / 40 + i / 320 / 30) % 2 == 0).collect();
        let within: Vec<bool> = (0..320 * 240).map(|i| (i * 7919) % 5 != 0).collect();
        for space in [ColourSpace::Rgb, ColourSpace::Lab] {
            let p = ColourParams { space, ..ColourParams::default() };
            let m = ColourModel::fit(&img, &car, None, &p).unwrap();
            let whole = m.costs_within(&img, Some(&within)).unwrap();
            // The same pixels in bands of 200 rows or fewer: 64 000 pixels,
            // below the threshold.
            for (y0, rows) in [(0u32, 200u32), (200, 40)] {
                let band = image::imageops::crop_imm(&img, 0, y0, 320, rows).to_image();
                let lo = (y0 * 320) as usize;
                let hi = lo + (rows * 320) as usize;
                let direct = m.costs_within(&band, Some(&within[lo..hi])).unwrap();
                for (k, (a, b)) in whole[lo..hi].iter().zip(&direct).enumerate() {
                    assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "pixel {}", lo + k);
                    if !within[lo + k] {
                        assert_eq!(*a, [0.0, 0.0]);
                    }
                }
            }
        }
    }

    #[test]
    fn bad_colour_inputs_are_typed_errors() {
        let p = ColourParams::default();
        assert!(matches!(Gmm::fit(&[], &p), Err(Error::InvalidParameter { .. })));
        assert!(matches!(
            Gmm::fit(&[[1.0, f64::NAN, 0.0]], &p),
            Err(Error::InvalidParameter { .. })
        ));
        let bad = ColourParams { components: 0, ..p.clone() };
        assert!(Gmm::fit(&[[1.0, 2.0, 3.0]], &bad).is_err());
        let bad = ColourParams { min_variance: f64::NAN, ..p.clone() };
        assert!(Gmm::fit(&[[1.0, 2.0, 3.0]], &bad).is_err());
        let img = RgbImage::new(4, 4);
        assert!(matches!(
            ColourModel::fit(&img, &[true; 15], None, &p),
            Err(Error::SizeMismatch { .. })
        ));
        // No background pixel.
        assert!(matches!(
            ColourModel::fit(&img, &[true; 16], None, &p),
            Err(Error::InvalidParameter { .. })
        ));
        // A flat colour still gives a proper (finite) model.
        let m = ColourModel::fit(&img, &[[true; 8], [false; 8]].concat(), None, &p).unwrap();
        assert!(m.costs(&img).unwrap().iter().all(|c| c[0].is_finite() && c[1].is_finite()));
    }
}
