//! Integration tests of the pipeline: the loss-augmented oracle against
//! brute force, segmentation given the true pose, branch and bound against
//! exhaustive search, and the alternation's energy.
#![allow(clippy::unwrap_used)]

use appearance::{TrainingImage, UnaryModel, UnaryParams};
use geometry::{Camera, Dim, Interval, PoseSpace};
use hog3d::{hog, ExtractParams, HogParams, MatchMap, Wireframe};
use image::{Rgb, RgbImage};
use pipeline::energy::{energy, features, FEATURES};
use pipeline::metrics::IouCounts;
use pipeline::SuperpixelLabels;
use pipeline::{
    best_pose, joint, pairwise, segment_given_pose, superpixels, CarModel3d, Frame, FrameParams,
    FrameTimings, JointMethod, JointParams, Labelling, LeafValue, ModelKind, PoseLabel,
    PoseObjective, PoseParams, PoseTerms, SegExample, SegExperiment, Weights,
};
use ssvm_learn::StructuredModel;
use superpixel::{RegionGraph, Segmentation};
use synth::{CarParams, SceneOverrides, SceneParams};

mod boxes;
mod colour;
mod crop;
mod soundness;

struct Rng(u64);
impl Rng {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A hand-made frame of 12 superpixels (a 4×3 grid of 12×12 blocks) with
/// random unaries.
fn tiny_frame(r: &mut Rng) -> Frame {
    let img = RgbImage::from_fn(48, 36, |x, y| {
        Rgb([(x * 5) as u8, (y * 7) as u8, ((x * y) % 255) as u8])
    });
    let labels: Vec<u32> =
        (0..48 * 36).map(|i| ((i / 48) / 12 * 4 + (i % 48) / 12) as u32).collect();
    let segmentation = Segmentation::from_labels(48, 36, &labels).unwrap();
    let graph = RegionGraph::build(&segmentation, &img).unwrap();
    let unaries = (0..12).map(|_| [500.0 * r.f64(), 500.0 * r.f64()]).collect();
    Frame {
        camera: Camera::new(48, 36).unwrap(),
        pairs: pairwise(&graph, 0.03),
        map: MatchMap::new(&hog(&img, &HogParams::default()).unwrap(), None),
        segmentation,
        graph,
        unaries,
        image: img,
        colour: None,
        timings: FrameTimings::default(),
        norm_pixels: 48 * 36,
        parts: Default::default(),
        view: None,
    }
}

#[test]
fn the_loss_augmented_oracle_is_the_brute_force_argmin() {
    let mut r = Rng(17);
    for round in 0..40 {
        let frame = tiny_frame(&mut r);
        let terms = PoseTerms {
            h2: (0..12).map(|_| 3.0 * r.f64()).collect(),
            inside: (0..12).map(|_| (144.0 * r.f64()) as u32).collect(),
            outside: vec![0; 12],
            hull: pipeline::PixelMask::empty(48, 36),
            primitives: 10,
            view: 0.0,
        };
        let terms = PoseTerms { outside: terms.inside.iter().map(|&i| 144 - i).collect(), ..terms };
        let mut frame = frame;
        // Every third round with the colour term and the box constraint.
        if round % 3 == 2 {
            frame.fit_colour([6.0, 5.0, 37.0, 28.0], None, &Default::default()).unwrap();
        }
        let x = SegExample { frame, terms: Some(terms) };
        let kind =
            [ModelKind::Unary, ModelKind::UnaryPairwise, ModelKind::Shape, ModelKind::Volume]
                [round % 4];
        let model = SegExperiment { kind };
        let w: Vec<f64> = (0..FEATURES).map(|_| 3.0 * r.f64()).collect();
        let truth = Labelling::new(&x.frame, (0..12).map(|_| r.f64() < 0.5).collect());
        let got = model.oracle(&w, &x, &truth).unwrap();
        let value = |y: &Labelling| {
            let mut psi = vec![0.0; FEATURES];
            model.joint_feature(&x, y, &mut psi).unwrap();
            psi.iter().zip(&w).map(|(p, w)| p * w).sum::<f64>() - model.loss(&truth, y)
        };
        // Brute force over the labellings the box allows.
        let best = (0..1u32 << 12)
            .filter(|m| (0..12).all(|i| m >> i & 1 == 0 || x.frame.may_be_car(i)))
            .map(|m| value(&Labelling::new(&x.frame, (0..12).map(|i| m >> i & 1 == 1).collect())))
            .fold(f64::INFINITY, f64::min);
        assert!((0..12).all(|i| !got.labels[i] || x.frame.may_be_car(i)));
        assert!(
            (value(&got) - best).abs() < 1e-9,
            "round {round} ({kind:?}): oracle {} vs brute force {best}",
            value(&got)
        );
        assert_eq!(model.loss(&truth, &truth), 0.0);
    }
}

#[test]
fn the_graph_cut_energy_equals_the_feature_energy() {
    let mut r = Rng(5);
    let frame = tiny_frame(&mut r);
    let w = Weights::paper([1.0, 2.0, 0.0, 0.0, 0.0]);
    let (x, e) = segment_given_pose(&frame, None, &w, None).unwrap();
    assert!((energy(&frame, &x, None, &w).unwrap() - e).abs() < 1e-9);
    // Every other labelling costs at least as much.
    for m in 0..1u32 << 12 {
        let y: SuperpixelLabels = (0..12).map(|i| m >> i & 1 == 1).collect();
        assert!(energy(&frame, &y, None, &w).unwrap() >= e - 1e-9);
    }
    assert!(features(&frame, &x[1..].to_vec().into(), None).is_err());
    assert!(segment_given_pose(&frame, None, &Weights::paper([1.0, -1.0, 0.0, 0.0, 0.0]), None)
        .is_err());
}

/// A weak unary model: `rounds` of boosting on one scene.
fn unary_from(scene: &synth::Scene, rounds: usize) -> UnaryModel {
    let (seg, graph) = superpixels(&scene.image, &FrameParams::default()).unwrap();
    let t = TrainingImage {
        image: &scene.image,
        segmentation: &seg,
        graph: &graph,
        mask: &scene.mask,
        void: None,
    };
    let params = UnaryParams { rounds, holdout_fraction: 0.0, ..UnaryParams::default() };
    UnaryModel::train(&[t], &params).unwrap().0
}

/// A scene of the model's own car, its frame (weak unaries trained on
/// another scene) and the 3-D model.
fn own_car_scene(seed: u64, size: (u32, u32)) -> (synth::Scene, Frame, CarModel3d) {
    let car = CarParams::mean_sedan().build().unwrap();
    let wf = Wireframe::from_mesh(
        &car.mesh,
        &ExtractParams { spacing: 0.15, ..ExtractParams::default() },
    )
    .unwrap();
    let params = SceneParams {
        width: size.0,
        height: size.1,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 300,
        ..SceneParams::default()
    };
    let fixed = SceneOverrides {
        car: Some((car, Some(CarParams::mean_sedan()))),
        ..SceneOverrides::default()
    };
    let scene = synth::render_scene_with(&params, seed, &fixed).unwrap();
    let other = synth::render_scene_with(&params, seed + 100, &fixed).unwrap();
    let unary = unary_from(&other, 10);
    let frame = Frame::new(scene.image.clone(), &unary, &FrameParams::default()).unwrap();
    let model =
        CarModel3d::new(&wf, params.camera().unwrap(), 8, volume_bounds::AlphaParams::default())
            .unwrap();
    (scene, frame, model)
}

/// The Volume model's weights learnt by BCFW on three scenes, then
/// segmentation given the true pose on three others.
#[test]
fn segmentation_given_the_true_pose_beats_the_unaries() {
    let example = |seed: u64| {
        let (scene, frame, model) = own_car_scene(seed, (200, 150));
        let terms = PoseTerms::new(&frame, &model, &scene.pose).unwrap();
        let truth = Labelling::new(
            &frame,
            frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap(),
        );
        (SegExample { frame, terms: Some(terms) }, truth, scene)
    };
    let train: Vec<_> = [13u64, 14, 15].into_iter().map(example).collect();
    let data: Vec<(SegExample, Labelling)> = train.into_iter().map(|(x, y, _)| (x, y)).collect();
    let params = ssvm_learn::BcfwParams {
        lambda: Some(1e-3),
        max_passes: 30,
        ..ssvm_learn::BcfwParams::default()
    };
    let (w, _) = pipeline::learn_seg_weights(&data, ModelKind::Volume, &params, |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert!(w.to_array().iter().all(|&x| x >= 0.0) && w.uses_pose(), "{w:?}");
    let (mut u, mut v) = (IouCounts::default(), IouCounts::default());
    for seed in [3u64, 4, 5] {
        let (x, _, scene) = example(seed);
        let (frame, terms) = (&x.frame, x.terms.as_ref().unwrap());
        let (xu, _) =
            segment_given_pose(frame, None, &Weights::paper([1.0, 0.0, 0.0, 0.0, 0.0]), None)
                .unwrap();
        let (xv, _) = segment_given_pose(frame, Some(terms), &w, None).unwrap();
        u.add(&frame.paint(&xu).unwrap(), &scene.mask, None);
        v.add(&frame.paint(&xv).unwrap(), &scene.mask, None);
    }
    let (cu, cv) = (u.iou().car, v.iou().car);
    assert!(cv > cu + 30.0 && cv > 50.0, "unary {cu:.1}, volume given the true pose {cv:.1}");
}

/// A coarse space around a pose: 8 azimuths, 2 heights, 4 depths, 4 × 4
/// translations.
fn coarse_space() -> PoseSpace {
    let d = PoseSpace::default();
    let root = d.root().with(Dim::Depth, Interval::new(5.0, 17.0).unwrap());
    let res = d.resolution();
    let deg = std::f64::consts::PI / 180.0;
    let root = root
        .with(Dim::U, Interval::new(-8.0 * deg, 8.0 * deg).unwrap())
        .with(Dim::V, Interval::new(-8.0 * deg, 8.0 * deg).unwrap());
    PoseSpace::new(root, [std::f64::consts::TAU / 8.0, 1.5, res[2], 3.0, 4.0 * deg, 4.0 * deg])
        .unwrap()
}

/// On five rendered scenes, with and without segmentation, for batches of
/// 1 and 4 cells, every centre scored (so an unsound bound would be seen,
/// and with the debug builds' `fail_on_unsound_bound` it is an error).
#[test]
fn branch_and_bound_equals_exhaustive_search_on_a_coarse_grid() {
    for seed in [7u64, 3, 8, 11, 13] {
        bnb_equals_exhaustive_on(seed);
    }
}

fn bnb_equals_exhaustive_on(seed: u64) {
    let (scene, mut frame, model) = own_car_scene(seed, (160, 120));
    // Two of the scenes with a view prior (a box classifier's sector
    // log-probabilities) in the score and the bounds.
    // On seed 3 a weak, normalised one; on seed 8 one far larger than the
    // shape term's slack, so a bound that counted it wrongly (twice, say)
    // would fall below a centre's score and fail the search.
    if seed == 3 {
        let lp = [-0.3, -2.0, -4.0, -1.2, -0.9, -3.0, -2.5, -5.0];
        let m = lp.iter().map(|v: &f64| v.exp()).sum::<f64>().ln();
        let lp: Vec<f64> = lp.iter().map(|v| v - m).collect();
        frame.view = Some(pipeline::ViewPrior::new(&lp, 0.05).unwrap());
    }
    if seed == 8 {
        let lp = [-3.0, -6.0, -4.0, -8.0, -5.0, -7.0, -3.5, -9.0];
        frame.view = Some(pipeline::ViewPrior::new(&lp, 1.0).unwrap());
    }
    let frame = frame;
    let space = coarse_space();
    let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
    for w in [Weights::paper([0.0, 0.0, 1.0, 0.0, 0.0]), Weights::paper([0.0, 0.0, 1.0, 3.0, 3.0])]
    {
        for seg in [None, Some(&labels)] {
            let pp = PoseParams {
                max_expansions: None,
                batch: 1,
                leaf_value: LeafValue::CentreScore,
                fail_on_unsound_bound: true,
                ..PoseParams::default()
            };
            let obj = PoseObjective::new(&frame, &model, &w, seg, &pp).unwrap();
            let ex = bnb_pose::exhaustive(&obj, &space, 1 << 20).unwrap();
            for batch in [1, 4] {
                // Leaves only: the best leaf centre, as exhaustive search.
                let pb = PoseParams { batch, ..pp.clone() };
                let (pose, score, info) = best_pose(&obj, &space, &pb, None, None).unwrap();
                assert_eq!(info.bound_violations, 0);
                assert!(
                    (score - ex.score).abs() < 1e-9,
                    "seed {seed}, batch {batch}, {w:?}: B&B {score} at {pose:?}, exhaustive {} at {:?}",
                    ex.score,
                    ex.pose
                );
                // Every centre scored: each is checked against its cell's
                // bound (an error if above it), and the best centre seen
                // is at least the best leaf centre.
                let every = PoseParams { score_leaves_only: false, ..pb };
                let obj2 = PoseObjective::new(&frame, &model, &w, seg, &every).unwrap();
                let (_, s2, info) = best_pose(&obj2, &space, &every, None, None).unwrap();
                assert_eq!(info.bound_violations, 0);
                assert!(
                    s2 >= ex.score - 1e-9,
                    "seed {seed}: {s2} below the best leaf's {}",
                    ex.score
                );
            }
            assert!((ex.bound - ex.score).abs() < 1e-9, "a leaf's bound is its centre's score");
            // The paper's search (a leaf is worth its bound) and the pooled
            // one (shape bound + exact volume): the search returns the leaf
            // of largest value, as exhaustive search finds it, and reports
            // the exact score of its centre.
            for lv in [LeafValue::Bound, LeafValue::PooledShape] {
                let pb = PoseParams { leaf_value: lv, ..pp.clone() };
                let obj = PoseObjective::new(&frame, &model, &w, seg, &pb).unwrap();
                let (pose, score, _) = best_pose(&obj, &space, &pb, None, None).unwrap();
                let ex = bnb_pose::exhaustive(&obj, &space, 1 << 20).unwrap();
                let leaf = space.leaf_containing(&pose).unwrap();
                assert!(
                    (obj.leaf_value(&leaf).unwrap() - ex.bound).abs() < 1e-9,
                    "{w:?} {lv:?}: B&B leaf value {} at {pose:?}, exhaustive {} at {:?}",
                    obj.leaf_value(&leaf).unwrap(),
                    ex.bound,
                    ex.cell
                );
                assert!((score - obj.score(&pose).unwrap()).abs() < 1e-12);
            }
        }
    }
}

/// A view prior's bound over an azimuth range is never below its score at
/// an azimuth in the range, and is the score itself on a range inside one
/// sector; ranges of a whole turn or more reach the best sector.
#[test]
fn the_view_prior_bound_is_sound() {
    let mut r = Rng(5);
    for k in [2usize, 3, 8, 16] {
        let lp: Vec<f64> = (0..k).map(|_| -4.0 * r.f64()).collect();
        let v = pipeline::ViewPrior::new(&lp, 0.7).unwrap();
        let best = lp.iter().copied().fold(f64::NEG_INFINITY, f64::max) * 0.7;
        for _ in 0..2000 {
            let lo = -10.0 + 20.0 * r.f64();
            let hi = lo + 7.0 * r.f64() * r.f64();
            let cell = geometry::Interval::new(lo, hi).unwrap();
            let b = v.bound(cell);
            for t in 0..=8 {
                let a = lo + (hi - lo) * f64::from(t) / 8.0;
                assert!(b >= v.score(a), "{k}: {b} below {} at {a} in [{lo}, {hi}]", v.score(a));
            }
            if hi - lo >= std::f64::consts::TAU {
                assert_eq!(b, best);
            }
        }
        let sector = std::f64::consts::TAU / k as f64;
        let inside = geometry::Interval::new(sector * 0.9, sector * 1.1).unwrap();
        assert_eq!(v.bound(inside), v.score(sector));
    }
    assert!(pipeline::ViewPrior::new(&[0.0], 1.0).is_err());
    assert!(pipeline::ViewPrior::new(&[-1.0, f64::NAN], 1.0).is_err());
    assert!(pipeline::ViewPrior::new(&[-1.0, -0.5], -1.0).is_err());
    assert!(pipeline::ViewPrior::new(&[-1.0, 0.5], 1.0).is_err());
}

/// The mixture's search over (model, cell) returns what exhaustive search
/// over every model's leaves does: the scene's own car and the mean
/// hatchback (with the segmentation, also with a convex volume), on three
/// scenes, with and without segmentation, the exact leaves (their cells
/// bounded over the leaves' centres) and the paper's, batches of 1 and 4.
/// Searched one model at a time ([`pipeline::MixtureSearch::PerModel`]),
/// the answer is a leaf of largest value of its model, and its exact score
/// is at least the worst exact score among every model's such leaves and
/// at most the best (ties are common when a leaf is worth its bound).
#[test]
fn a_mixture_search_equals_exhaustive_search_over_models_and_leaves() {
    let hatch = CarParams::mean(synth::BodyType::Hatchback).build().unwrap();
    let wf = Wireframe::from_mesh(
        &hatch.mesh,
        &ExtractParams { spacing: 0.15, ..ExtractParams::default() },
    )
    .unwrap();
    let space = coarse_space();
    for seed in [7u64, 8, 13] {
        let (scene, frame, own) = own_car_scene(seed, (160, 120));
        let other =
            CarModel3d::new(&wf, frame.camera, 8, volume_bounds::AlphaParams::default()).unwrap();
        // The hatchback again with a convex volume, whose outside term has a
        // real bound (with the segmentation).
        let convex =
            CarModel3d::new(&wf, frame.camera, 8, pipeline::VolumeHull::Convex.alpha()).unwrap();
        let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
        let w = Weights::paper([0.0, 0.0, 1.0, 3.0, 3.0]);
        for seg in [None, Some(&labels)] {
            for lv in [LeafValue::CentreScore, LeafValue::Bound] {
                let pp = PoseParams {
                    max_expansions: None,
                    leaf_value: lv,
                    fail_on_unsound_bound: true,
                    // Exact leaves: cells bounded over their leaves' centres.
                    centre_bounds: lv == LeafValue::CentreScore,
                    ..PoseParams::default()
                };
                let models =
                    if seg.is_some() { vec![&own, &other, &convex] } else { vec![&own, &other] };
                let objs: Vec<_> = models
                    .iter()
                    .map(|m| PoseObjective::new(&frame, m, &w, seg, &pp).unwrap())
                    .collect();
                let refs: Vec<&PoseObjective<'_>> = objs.iter().collect();
                let ex = bnb_pose::exhaustive_models(&refs, &space, 1 << 21).unwrap();
                // Per model: each model's leaves of largest value (ties are
                // common when a leaf is worth its bound), with the range of
                // exact scores at their centres.
                let per_model: Vec<(f64, f64, f64)> = refs
                    .iter()
                    .map(|o| {
                        let values: Vec<(f64, f64)> = leaf_centres(&space, space.root())
                            .iter()
                            .map(|c| {
                                let leaf = space.leaf_containing(c).unwrap();
                                (o.leaf_value(&leaf).unwrap(), o.score(c).unwrap())
                            })
                            .collect();
                        let top = values.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
                        let tied = values.iter().filter(|v| v.0 >= top - 1e-12).map(|v| v.1);
                        let lo = tied.clone().fold(f64::INFINITY, f64::min);
                        (top, lo, tied.fold(f64::NEG_INFINITY, f64::max))
                    })
                    .collect();
                let searches = [pipeline::MixtureSearch::Joint, pipeline::MixtureSearch::PerModel];
                for (batch, mixture_search) in
                    [1, 4].into_iter().flat_map(|b| searches.iter().map(move |m| (b, *m)))
                {
                    // Batches of 4 also dive to a leaf every 16 expansions:
                    // the same answer.
                    let dive_every = (batch > 1).then_some(16);
                    let pb = PoseParams { batch, dive_every, mixture_search, ..pp.clone() };
                    let what = format!(
                        "seed {seed}, {lv:?}, {:?}, batch {batch}, dives {dive_every:?}, seg {}",
                        pb.mixture_search,
                        seg.is_some()
                    );
                    let none = vec![None; refs.len()];
                    let m = pipeline::best_pose_models(&refs, &none, &space, &pb).unwrap();
                    // Without a budget every search ends on its proof.
                    assert!(m.proved, "{what}: not proved without a budget");
                    let leaf = space.leaf_containing(&m.pose).unwrap();
                    if pb.mixture_search == pipeline::MixtureSearch::PerModel {
                        // The answer is a leaf of largest value of its model,
                        // and scores at least what every model's worst such
                        // leaf does, at most what the best does.
                        let lv_m = objs[m.model].leaf_value(&leaf).unwrap();
                        assert!((lv_m - per_model[m.model].0).abs() < 1e-12, "{what}: leaf value");
                        assert!((m.score - objs[m.model].score(&m.pose).unwrap()).abs() < 1e-12);
                        let hi = per_model.iter().map(|p| p.2).fold(f64::NEG_INFINITY, f64::max);
                        assert!(m.score <= hi + 1e-12, "{what}: {} above {hi}", m.score);
                        for (k, p) in per_model.iter().enumerate() {
                            assert!(m.score >= p.1 - 1e-12, "{what}: {} below model {k}", m.score);
                        }
                        continue;
                    }
                    assert_eq!(m.model, ex.model, "{what}: model");
                    assert!(
                        (objs[m.model].leaf_value(&leaf).unwrap() - ex.bound).abs() < 1e-9,
                        "{what}: leaf value {} against exhaustive {}",
                        objs[m.model].leaf_value(&leaf).unwrap(),
                        ex.bound
                    );
                    assert!((m.score - objs[m.model].score(&m.pose).unwrap()).abs() < 1e-12);
                }
            }
        }
    }
}

/// `PoseParams::max_expansions` is a budget per model: a mixture of `K`
/// copies of one model expands up to `K` times the cells of the model
/// alone, more than one model's budget; with refinement each model's
/// sector search has the whole budget too, and the copies answer the
/// model's pose.
#[test]
fn a_mixture_has_a_budget_per_model() {
    let (_, frame, own) = own_car_scene(7, (160, 120));
    let space = coarse_space();
    let w = Weights::paper([0.0, 0.0, 1.0, 3.0, 3.0]);
    let budget = 40;
    let pp = PoseParams {
        max_expansions: Some(budget),
        batch: 1,
        fail_on_unsound_bound: true,
        ..PoseParams::default()
    };
    let obj = PoseObjective::new(&frame, &own, &w, None, &pp).unwrap();
    let (_, _, info) = pipeline::best_pose(&obj, &space, &pp, None, None).unwrap();
    assert!(info.budget_hit(), "the test needs a search the budget stops");
    assert_eq!(info.expanded, budget);
    for k in [2u64, 3] {
        let refs = vec![&obj; k as usize];
        let none = vec![None; refs.len()];
        let m = pipeline::best_pose_models(&refs, &none, &space, &pp).unwrap();
        assert!(m.expanded > budget && m.expanded <= k * budget, "{k} models: {}", m.expanded);
        assert!(!m.proved, "{k} models: a search its budget stopped proves nothing");
    }
    let refine = pipeline::RefineParams { sectors: 2, rounds: 1 };
    let pr = PoseParams { refine: Some(refine), ..pp.clone() };
    let one = pipeline::search_pose_models(&[&obj], &[None], &space, &pr).unwrap();
    let two = pipeline::search_pose_models(&[&obj, &obj], &[None, None], &space, &pr).unwrap();
    assert_eq!(two.expanded, 2 * one.expanded);
    assert!(!one.proved && !two.proved, "a refined pose is not a grid leaf's optimum");
    assert_eq!((two.model, two.pose), (0, one.pose));
}

#[test]
fn alternating_minimisation_never_raises_the_energy() {
    let (scene, frame, model) = own_car_scene(9, (160, 120));
    let space = coarse_space();
    let w = Weights::paper([1.0, 1.0, 0.5, 3.0, 3.0]);
    let params = JointParams {
        max_iterations: 4,
        pose: PoseParams { max_expansions: Some(400), batch: 4, ..PoseParams::default() },
        ..JointParams::default()
    };
    let am = joint(&frame, &model, &w, JointMethod::Alternating, &space, None, &params).unwrap();
    assert!(am.iterations >= 1 && am.steps.len() == am.iterations);
    for s in am.steps.windows(2) {
        assert!(s[1].energy <= s[0].energy + 1e-9, "{:?}", am.steps);
    }
    let e =
        energy(&frame, &am.labels, Some(&PoseTerms::new(&frame, &model, &am.pose).unwrap()), &w)
            .unwrap();
    assert!((e - am.energy).abs() < 1e-9);
    // The order the construction guarantees: with X⁰ the Unary+Pairwise
    // cut and T⁰ the No-Seg pose, E(X⁰, T⁰) ≥ E_B2 (B2's cut is the exact
    // minimiser given T⁰) ≥ E_AM (the alternation starts with that cut and
    // never rises). B1 runs and is finite (its pose is searched given X⁰,
    // which bounds nothing).
    let t0 = pipeline::no_seg_start(&frame, &model, &space, None, &params).unwrap().pose;
    let up = w.restricted(ModelKind::UnaryPairwise);
    let (x0, _) = segment_given_pose(&frame, None, &up, None).unwrap();
    let e_start =
        energy(&frame, &x0, Some(&PoseTerms::new(&frame, &model, &t0).unwrap()), &w).unwrap();
    let b2 = joint(&frame, &model, &w, JointMethod::B2, &space, None, &params).unwrap();
    assert_eq!(b2.pose, t0);
    assert!(b2.energy <= e_start + 1e-9, "B2 {} above the start {e_start}", b2.energy);
    assert!(am.energy <= b2.energy + 1e-9, "AM {} above B2 {}", am.energy, b2.energy);
    assert!(am.steps[0].energy <= b2.energy + 1e-9);
    let b1 = joint(&frame, &model, &w, JointMethod::B1, &space, None, &params).unwrap();
    assert!(b1.energy.is_finite() && b1.iterations == 1 && b2.iterations == 1);
    assert_eq!(b1.labels, x0, "B1 keeps the Unary+Pairwise cut");
    // A T⁰ searched once gives the runs that search it themselves.
    let start = pipeline::no_seg_start(&frame, &model, &space, None, &params).unwrap();
    for m in [JointMethod::B2, JointMethod::Alternating] {
        let a = joint(&frame, &model, &w, m, &space, None, &params).unwrap();
        let b = pipeline::joint_from(&frame, &model, &w, m, &space, None, &params, Some(&start))
            .unwrap();
        assert_eq!(
            (a.pose, &a.labels, a.energy, a.expanded),
            (b.pose, &b.labels, b.energy, b.expanded)
        );
    }
    let _ = scene;
}

/// The Volume pose experiment whose oracle runs to the grid's best leaf
/// centre (exact leaves, no budget, one cell at a time).
fn exact_volume_experiment() -> pipeline::PoseExperiment {
    pipeline::PoseExperiment {
        params: PoseParams {
            max_expansions: None,
            batch: 1,
            leaf_value: LeafValue::CentreScore,
            ..PoseParams::default()
        },
        kind: ModelKind::Volume,
    }
}

/// The centres of every leaf of `space` inside `root`.
fn leaf_centres(space: &PoseSpace, root: geometry::PoseCell) -> Vec<geometry::Pose> {
    let (mut out, mut stack) = (Vec::new(), vec![root]);
    while let Some(c) = stack.pop() {
        match space.split_dim(&c) {
            None => out.push(c.centre()),
            Some(d) => {
                let (a, b) = c.split(d);
                stack.push(a);
                stack.push(b);
            }
        }
    }
    out
}

/// The pose experiment's loss-augmented oracle returns the grid pose that
/// minimises `w·Ψ(T) − Δ2(T)`, as exhaustive search over the coarse grid's
/// leaf centres finds it.
#[test]
fn the_pose_oracle_is_the_exhaustive_argmin_on_a_coarse_grid() {
    use pipeline::PoseExample;
    let (scene, frame, model) = own_car_scene(21, (160, 120));
    let space = coarse_space();
    let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
    let x = PoseExample {
        frame,
        model: std::sync::Arc::new(model),
        labels,
        space,
        restrict: None,
        mixture: Vec::new(),
    };
    let exp = exact_volume_experiment();
    let truth = PoseLabel::from(scene.pose);
    let value = |w: &[f64], t: &geometry::Pose| {
        let mut psi = vec![0.0; FEATURES];
        let t = PoseLabel::from(*t);
        exp.joint_feature(&x, &t, &mut psi).unwrap();
        psi.iter().zip(w).map(|(p, w)| p * w).sum::<f64>() - exp.loss(&truth, &t)
    };
    // With cells bounded over the whole cell, and over their leaves' centres.
    let centred = pipeline::PoseExperiment {
        params: PoseParams { centre_bounds: true, ..exp.params.clone() },
        kind: exp.kind,
    };
    for (e, w) in [&exp, &centred].into_iter().flat_map(|e| {
        [[0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.5, 2.0, 2.0], [0.0; 5]].map(|w| (e, w))
    }) {
        let got = e.oracle(&w, &x, &truth).unwrap();
        assert_eq!(got.model, 0);
        let got = got.pose;
        // Every leaf centre of the grid.
        let best = leaf_centres(&space, space.root())
            .iter()
            .map(|p| value(&w, p))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (value(&w, &got) - best).abs() < 1e-9,
            "{w:?}: oracle {} vs exhaustive {best}",
            value(&w, &got)
        );
    }
    assert_eq!(exp.loss(&truth, &truth), 0.0);
}

/// Over a mixture the oracle returns the (model, grid pose) that minimises
/// `w·Ψ(T) − Δ2(T)` among every model's leaf centres, each model inside its
/// own restriction; the truth is the model whose volume fits the true
/// segmentation best; a label past the mixture is an error.
#[test]
fn the_pose_oracle_over_a_mixture_is_the_exhaustive_argmin_over_models() {
    use pipeline::PoseExample;
    let (scene, frame, model) = own_car_scene(22, (160, 120));
    let space = coarse_space();
    let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
    // A smaller, boxier car beside the scene's own model, and the own
    // model restricted to half the azimuths.
    let small = CarParams::mean(synth::BodyType::Suv).build().unwrap();
    let wf = Wireframe::from_mesh(
        &small.mesh,
        &ExtractParams { spacing: 0.15, ..ExtractParams::default() },
    )
    .unwrap();
    let camera = *model.volume.camera();
    let other = CarModel3d::new(&wf, camera, 8, volume_bounds::AlphaParams::default()).unwrap();
    let model = std::sync::Arc::new(model);
    let half = space.root().with(Dim::Azimuth, Interval::new(0.0, std::f64::consts::PI).unwrap());
    let x = PoseExample {
        frame,
        model: model.clone(),
        labels,
        space,
        restrict: None,
        mixture: vec![(std::sync::Arc::new(other), None), (model, Some(half))],
    };
    let truth = x.truth(scene.pose).unwrap();
    assert_eq!(truth.model, 1, "the scene's own car fits its mask best");
    assert_eq!(truth.pose, scene.pose);
    let exp = exact_volume_experiment();
    let value = |w: &[f64], t: &PoseLabel| {
        let mut psi = vec![0.0; FEATURES];
        exp.joint_feature(&x, t, &mut psi).unwrap();
        psi.iter().zip(w).map(|(p, w)| p * w).sum::<f64>() - exp.loss(&truth, t)
    };
    let mut chosen = [false; 2];
    for w in [[0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.5, 2.0, 2.0], [0.0, 0.0, 0.1, 3.0, 0.5]] {
        let got = exp.oracle(&w, &x, &truth).unwrap();
        chosen[got.model] = true;
        let best = [(0, space.root()), (1, half)]
            .iter()
            .flat_map(|&(model, root)| {
                leaf_centres(&space, root).into_iter().map(move |pose| PoseLabel { model, pose })
            })
            .map(|t| value(&w, &t))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (value(&w, &got) - best).abs() < 1e-9,
            "{w:?}: oracle {} (model {}) vs exhaustive {best}",
            value(&w, &got),
            got.model
        );
        if got.model == 1 {
            assert!(half.contains(&got.pose), "{:?} outside its restriction", got.pose);
        }
    }
    assert_eq!(chosen, [true, true], "the weights pick either model");
    let mut psi = vec![0.0; FEATURES];
    assert!(exp.joint_feature(&x, &PoseLabel { model: 2, pose: scene.pose }, &mut psi).is_err());
}

/// One BCFW run over both kinds of example: given only segmentation
/// examples it learns what the segmentation experiment learns, given only
/// pose examples what the pose experiment learns (the same block order and
/// steps, so the same weights to the bit), and a truth of the other kind is
/// an error.
#[test]
fn mixed_examples_learn_what_each_experiment_learns_alone() {
    use pipeline::{MixedExample, MixedTruth, PoseExample};
    let seg = |seed: u64| {
        let (scene, frame, model) = own_car_scene(seed, (200, 150));
        let terms = PoseTerms::new(&frame, &model, &scene.pose).unwrap();
        let truth = Labelling::new(
            &frame,
            frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap(),
        );
        (SegExample { frame, terms: Some(terms) }, truth)
    };
    let pose = |seed: u64| {
        let (scene, frame, model) = own_car_scene(seed, (160, 120));
        let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
        let space = coarse_space();
        let model = std::sync::Arc::new(model);
        (
            PoseExample { frame, model, labels, space, restrict: None, mixture: Vec::new() },
            scene.pose.into(),
        )
    };
    let params = ssvm_learn::BcfwParams { lambda: Some(1e-2), max_passes: 4, ..Default::default() };
    let search = PoseParams { max_expansions: Some(400), ..PoseParams::default() };
    let go = |_: &ssvm_learn::Progress<'_>| std::ops::ControlFlow::Continue(());
    let seeds = [13u64, 14, 15];
    let seg_data: Vec<_> = seeds.iter().map(|&s| seg(s)).collect();
    let (alone, _) =
        pipeline::learn_seg_weights(&seg_data, ModelKind::Volume, &params, go).unwrap();
    let mixed: Vec<_> =
        seg_data.into_iter().map(|(x, y)| (MixedExample::Seg(x), MixedTruth::Labels(y))).collect();
    let (both, _) =
        pipeline::learn_mixed_weights(&mixed, ModelKind::Volume, &search, &params, go).unwrap();
    assert_eq!(alone, both);
    assert!(alone.uses_pose(), "{alone:?}");
    let pose_data: Vec<_> = [21u64, 22].iter().map(|&s| pose(s)).collect();
    let (alone, _) =
        pipeline::learn_pose_weights(&pose_data, ModelKind::Volume, &search, &params, go).unwrap();
    let mixed: Vec<_> =
        pose_data.into_iter().map(|(x, y)| (MixedExample::Pose(x), MixedTruth::Pose(y))).collect();
    let (both, _) =
        pipeline::learn_mixed_weights(&mixed, ModelKind::Volume, &search, &params, go).unwrap();
    assert_eq!(alone, both);
    assert!(both.to_array().iter().all(|&w| w >= 0.0), "{both:?}");
    // A pose example with a labelling for its truth.
    let (x, _) = pose(21);
    let (_, y) = seg(13);
    let bad = vec![(MixedExample::Pose(x), MixedTruth::Labels(y))];
    assert!(pipeline::learn_mixed_weights(&bad, ModelKind::Volume, &search, &params, go).is_err());
    assert!(pipeline::learn_mixed_weights(&mixed, ModelKind::Unary, &search, &params, go).is_err());
}

/// The sector search with refinement: the refined pose scores at least as
/// well as every sector's own answer and stays inside the restriction.
#[test]
fn sector_search_refines_without_losing_score() {
    use pipeline::{best_pose_by_sectors, refine_pose, RefineParams};
    let (scene, frame, model) = own_car_scene(41, (160, 120));
    let space = coarse_space();
    let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
    let w = Weights::paper([0.0, 0.0, 1.0, 3.0, 3.0]);
    let pp = PoseParams { max_expansions: Some(2000), batch: 1, ..PoseParams::default() };
    let obj = PoseObjective::new(&frame, &model, &w, Some(&labels), &pp).unwrap();
    let rp = RefineParams { sectors: 4, rounds: 3 };
    let (pose, score, _) = best_pose_by_sectors(&obj, &space, &pp, None, &rp).unwrap();
    assert!((score - obj.score(&pose).unwrap()).abs() < 1e-12);
    // At least as good as each sector's unrefined answer (same budget share).
    let per = PoseParams { max_expansions: Some(500), ..pp.clone() };
    let az = space.root().get(Dim::Azimuth);
    for k in 0..4 {
        let (lo, hi) =
            (az.lo() + az.width() * k as f64 / 4.0, az.lo() + az.width() * (k + 1) as f64 / 4.0);
        let sector = space.root().with(Dim::Azimuth, Interval::new(lo, hi).unwrap());
        let (p, s, _) = best_pose(&obj, &space, &per, Some(sector), None).unwrap();
        assert!(score >= s - 1e-12, "sector {k}: {s} at {p:?} beats {score}");
    }
    let (plain, plain_score, _) = best_pose(&obj, &space, &pp, None, None).unwrap();
    // Refinement inside a cell never lowers the score nor leaves the cell
    // (but for the azimuth, which wraps).
    let cell = space.leaf_containing(&plain).unwrap();
    let (p, s) = refine_pose(&obj, &plain, &space, Some(&cell), &rp).unwrap();
    assert!(s >= plain_score - 1e-12);
    for d in [Dim::Elevation, Dim::Depth, Dim::U, Dim::V] {
        assert!(cell.get(d).contains(p.get(d)), "{} left the cell", d.name());
    }
    assert!(best_pose_by_sectors(&obj, &space, &pp, None, &RefineParams { sectors: 0, rounds: 1 })
        .is_err());
}

/// Pose given the true mask recovers the rendered pose on clean scenes:
/// the mean hatchback (a car whose front and back differ, unlike the
/// near-symmetric mean sedan, whose front/back flips the wireframe cannot
/// tell apart at HOG resolution), its own wireframe, the search inside the
/// prior of the mask's box with the sector search and local refinement,
/// and the segment read 3 px inside the silhouette (`with_inset`). The
/// azimuth must fall in the true leaf or a neighbour of it on at least 6
/// of 8 scenes; the paper's reading of the segment (no inset) makes the
/// poses systematically too far and must do worse on depth.
#[test]
fn pose_given_the_true_mask_finds_the_rendered_azimuth() {
    use pipeline::{box_prior, search_pose, BoxPriorParams, RefineParams};
    let body = CarParams::mean(synth::BodyType::Hatchback);
    let car = body.build().unwrap();
    let wf = Wireframe::from_mesh(&car.mesh, &ExtractParams::default()).unwrap();
    let params = SceneParams {
        width: 320,
        height: 240,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        ..SceneParams::default()
    };
    let fixed = SceneOverrides { car: Some((car, Some(body))), ..SceneOverrides::default() };
    let scenes: Vec<_> =
        (1..=8u64).map(|s| synth::render_scene_with(&params, s, &fixed).unwrap()).collect();
    let fp = FrameParams::default();
    // The pose search does not read the unaries.
    let unary = unary_from(&scenes[0], 2);
    let model3d = || {
        CarModel3d::new(&wf, params.camera().unwrap(), 8, volume_bounds::AlphaParams::default())
            .unwrap()
    };
    let plain = model3d();
    let mut inset = model3d();
    inset.shape = inset.shape.with_inset(3.0).unwrap();
    let space = PoseSpace::default();
    let leaf = space.resolution()[Dim::Azimuth as usize];
    let leaves = (space.root().get(Dim::Azimuth).width() / leaf).round() as i64;
    let w = Weights::paper([0.0, 0.0, 1.0, 4.0, 4.0]);
    let pp = PoseParams { refine: Some(RefineParams::default()), ..PoseParams::default() };
    let (mut hits, mut depth_err) = (0, [0.0; 2]);
    for s in &scenes {
        let frame = Frame::new(s.image.clone(), &unary, &fp).unwrap();
        let labels = frame.majority(&frame.pixel_mask(s.mask.clone()).unwrap()).unwrap();
        // The clean scene's box is the mask's box.
        let bbox = s.bbox.unwrap().map(f64::from);
        for (k, model) in [&inset, &plain].into_iter().enumerate() {
            let prior = box_prior(model, &space, bbox, &BoxPriorParams::default()).unwrap();
            let obj = PoseObjective::new(&frame, model, &w, Some(&labels), &pp).unwrap();
            let (pose, score, _) = search_pose(&obj, &space, &pp, Some(prior)).unwrap();
            assert!((score - obj.score(&pose).unwrap()).abs() < 1e-12);
            depth_err[k] += (pose.depth - s.pose.depth).abs() / scenes.len() as f64;
            if k == 0 {
                let err = geometry::Pose::wrap_angle(pose.azimuth - s.pose.azimuth).abs();
                // Leaf indices at most one apart.
                let index = |a: f64| ((a + std::f64::consts::PI) / leaf).floor() as i64;
                let di = (index(pose.azimuth) - index(s.pose.azimuth)).rem_euclid(leaves);
                if di <= 1 || di >= leaves - 1 {
                    hits += 1;
                }
                eprintln!("seed {}: azimuth error {:.1}°", s.seed, err.to_degrees());
            }
        }
    }
    assert!(hits >= 6, "{hits} of 8 in the true azimuth leaf or next to it");
    assert!(
        depth_err[0] < 0.5 * space.resolution()[Dim::Depth as usize] && depth_err[0] < depth_err[1],
        "mean depth error {:.2} m with the inset, {:.2} m without",
        depth_err[0],
        depth_err[1]
    );
}

/// The detector's "no car" threshold: above every score, the estimate says
/// no car (empty mask, no energy, the pose inside the best box's prior);
/// below every score, joint inference runs as before; a given box always
/// runs it.
/// The committed default model (`fixtures/models/default`).
fn default_model() -> pipeline::Model {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let [m, w, u, d] = pipeline::MODEL_FILES;
    pipeline::Model::from_files(&read(m), &read(w), &read(u), Some(&read(d))).unwrap().0
}

#[test]
fn a_detector_threshold_says_no_car() {
    let model = default_model();
    let scene =
        synth::render_scene(&SceneParams { width: 200, height: 150, ..SceneParams::default() }, 3)
            .unwrap();
    let params = pipeline::EstimatorParams {
        joint: pipeline::JointParams { max_iterations: 1, ..Default::default() },
        ..Default::default()
    };
    let with = |t: f64| {
        let mut m = model.clone();
        m.detector.as_mut().unwrap().threshold = Some(t);
        pipeline::Estimator::new(m, params.clone()).unwrap()
    };
    let none = with(1e9).estimate(&scene.image, pipeline::Given::Nothing).unwrap();
    assert!(!none.car);
    assert_eq!(none.mask.car_pixels(), 0);
    assert!(none.energy.is_none() && none.restrict.is_some());
    let (b, s) = none.bbox.unwrap();
    assert!(s.unwrap() < 1e9);
    let some = with(-1e9).estimate(&scene.image, pipeline::Given::Nothing).unwrap();
    assert!(some.car && some.energy.is_some());
    let boxed = with(1e9).estimate(&scene.image, pipeline::Given::Box(b)).unwrap();
    assert!(boxed.car, "a given box is a car");
    // A non-finite threshold is a malformed detector.
    let mut bad = model.clone();
    bad.detector.as_mut().unwrap().threshold = Some(f64::NAN);
    assert!(bad.detector.as_ref().unwrap().validate().is_err());
}

/// With `Model::repose` joint inference keeps the alternation's
/// segmentation and energy and answers the pose that the pose experiment's
/// weights find given that segmentation; without it, the alternation's
/// pose. A model file keeps the flag (and one without it reads as off).
#[test]
fn repose_searches_the_pose_again_given_the_joint_segmentation() {
    let model = default_model();
    assert!(!model.repose);
    let scene =
        synth::render_scene(&SceneParams { width: 200, height: 150, ..SceneParams::default() }, 5)
            .unwrap();
    // The last search over the whole restriction (the sectors have a test
    // of their own).
    let params = pipeline::EstimatorParams {
        joint: pipeline::JointParams { max_iterations: 2, ..Default::default() },
        repose_sectors: None,
        ..Default::default()
    };
    // Pose weights unlike the segmentation weights, so the answers differ.
    let mut m = model.clone();
    m.repose = true;
    m.pose_weights.insert(ModelKind::Volume, Weights::paper([0.0, 0.0, 0.0, 1.0, 1.0]));
    let plain = pipeline::Estimator::new(model.clone(), params.clone()).unwrap();
    let again = pipeline::Estimator::new(m.clone(), params).unwrap();
    let frame = plain.frame(scene.image.clone()).unwrap();
    let bb = scene.bbox.unwrap().map(f64::from);
    let restrict = Some(plain.prior(&frame, bb).unwrap());
    let a = plain.joint_on(&frame, ModelKind::Volume, JointMethod::Alternating, restrict, None);
    let b = again.joint_on(&frame, ModelKind::Volume, JointMethod::Alternating, restrict, None);
    let (a, b) = (a.unwrap(), b.unwrap());
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.energy, b.energy);
    assert!(b.expanded > a.expanded);
    let cm = again.car_model(frame.camera).unwrap();
    let wp = m.pose_weights(ModelKind::Volume).unwrap();
    // As the pose weights were learnt (the committed model's Volume leaves
    // are worth their exact score).
    let pp = &m.pose_search(ModelKind::Volume, &again.params().joint.pose);
    let obj = PoseObjective::new(&frame, &cm, &wp, Some(&b.labels), pp).unwrap();
    let (want, _, _) = pipeline::search_pose(&obj, &again.params().space, pp, restrict).unwrap();
    assert_eq!(b.pose, want);
    assert_ne!(a.pose, b.pose, "the test's pose weights should move the pose");
    // Unary+Pairwise has no pose terms to search with: nothing changes.
    let u =
        again.joint_on(&frame, ModelKind::UnaryPairwise, JointMethod::Alternating, restrict, None);
    let v =
        plain.joint_on(&frame, ModelKind::UnaryPairwise, JointMethod::Alternating, restrict, None);
    assert_eq!(u.unwrap().pose, v.unwrap().pose);
    // The flag survives the model's files.
    let info = pipeline::ModelInfo { command: "test".into(), training: serde_json::Value::Null };
    let files = m.to_files(&info).unwrap();
    let text = |name: &str| files.iter().find(|(n, _)| *n == name).unwrap().1.clone();
    let [mj, wj, uj, dj] = pipeline::MODEL_FILES;
    assert!(text(mj).contains("\"repose\": true"));
    let back =
        pipeline::Model::from_files(&text(mj), &text(wj), &text(uj), Some(&text(dj))).unwrap().0;
    assert!(back.repose);
    let files = model.to_files(&info).unwrap();
    assert!(!files.iter().find(|(n, _)| *n == mj).unwrap().1.contains("repose"));
}

/// The default model searching the pose again after the alternation, with
/// the paper's leaves and one search per model (exact leaves cost minutes
/// in a debug build here) and Volume pose weights of the volume terms
/// alone, and a small scene.
fn reposing_model_and_scene() -> (pipeline::Model, synth::Scene) {
    let mut model = default_model();
    model.repose = true;
    model.pose_leaf.clear();
    model.pose_refine.clear();
    model.pose_weights.insert(ModelKind::Volume, Weights::paper([0.0, 0.0, 0.0, 1.0, 1.0]));
    let scene =
        synth::render_scene(&SceneParams { width: 200, height: 150, ..SceneParams::default() }, 5)
            .unwrap();
    (model, scene)
}

/// With `repose_sectors`, the last pose search runs over the four azimuth
/// sectors near the alternation's azimuth and its half turn
/// (`pipeline::repose_cells`), as one search: its answer lies in one of
/// them, and its leaf is worth the best of those cells' own searches; the
/// labels and energy stay the alternation's. A sector count that is not a
/// power of two ≥ 4 is an error, not a panic.
#[test]
fn the_repose_sectors_search_near_the_alternations_azimuth_and_its_half_turn() {
    let (model, scene) = reposing_model_and_scene();
    let params = pipeline::EstimatorParams {
        joint: pipeline::JointParams { max_iterations: 2, ..Default::default() },
        ..Default::default()
    };
    let plain = pipeline::Estimator::new(
        pipeline::Model { repose: false, ..model.clone() },
        params.clone(),
    )
    .unwrap();
    let near = pipeline::Estimator::new(
        model.clone(),
        pipeline::EstimatorParams { repose_sectors: Some(8), ..params.clone() },
    )
    .unwrap();
    let frame = plain.frame(scene.image.clone()).unwrap();
    let bb = scene.bbox.unwrap().map(f64::from);
    let restrict = plain.prior(&frame, bb).unwrap();
    let run = |e: &pipeline::Estimator| {
        e.joint_on(&frame, ModelKind::Volume, JointMethod::Alternating, Some(restrict), None)
    };
    let (a, b) = (run(&plain).unwrap(), run(&near).unwrap());
    assert_eq!((&a.labels, a.energy), (&b.labels, b.energy));
    let root = restrict.intersect(&near.params().space.root()).unwrap();
    let cells = pipeline::repose_cells(root, a.pose.azimuth, 8).unwrap();
    assert_eq!(cells.len(), 4);
    let cm = near.car_model(frame.camera).unwrap();
    let wp = model.pose_weights(ModelKind::Volume).unwrap();
    let pp = &model.pose_search(ModelKind::Volume, &near.params().joint.pose);
    let obj = PoseObjective::new(&frame, &cm, &wp, Some(&b.labels), pp).unwrap();
    // A pose's leaf value: the bound of the leaf holding it, reached by
    // bisection from the cell it was searched in (the paper's leaves).
    let space = &near.params().space;
    let leaf_value = |pose: &geometry::Pose, from: geometry::PoseCell| {
        use bnb_pose::Objective;
        let mut cell = from;
        while let Some((_, l, r)) = space.bisect(&cell) {
            cell = if l.contains(pose) { l } else { r };
        }
        obj.evaluate(&cell, true).unwrap().bound
    };
    let best = cells
        .iter()
        .map(|c| {
            let (p, _, _) = pipeline::search_pose(&obj, space, pp, Some(*c)).unwrap();
            leaf_value(&p, *c)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let home = cells.iter().find(|c| c.contains(&b.pose)).expect("the answer is in a cell");
    assert_eq!(leaf_value(&b.pose, *home), best);
    for bad in [0, 3, 6] {
        let e = pipeline::Estimator::new(
            model.clone(),
            pipeline::EstimatorParams { repose_sectors: Some(bad), ..params.clone() },
        )
        .unwrap();
        assert!(run(&e).is_err(), "{bad} sectors");
    }
}

/// Alternation from several starts (`JointParams::starts`) ends at an
/// energy no higher than from `T⁰` alone, with as many searches more as it
/// had starts; none is an error.
#[test]
fn more_alternation_starts_never_end_higher() {
    let model = default_model();
    let scene =
        synth::render_scene(&SceneParams { width: 200, height: 150, ..SceneParams::default() }, 7)
            .unwrap();
    let space = PoseSpace::default();
    let with = |starts: usize| pipeline::JointParams {
        max_iterations: 2,
        pose: pipeline::PoseParams { max_expansions: Some(300), ..Default::default() },
        starts,
        ..Default::default()
    };
    let e = pipeline::Estimator::new(model.clone(), pipeline::EstimatorParams::default()).unwrap();
    let frame = e.frame(scene.image.clone()).unwrap();
    let cm = e.car_model(frame.camera).unwrap();
    let w = model.weights(ModelKind::Volume).unwrap();
    let run = |p: &pipeline::JointParams| {
        pipeline::joint(&frame, &cm, &w, JointMethod::Alternating, &space, None, p)
    };
    let one = run(&with(1)).unwrap();
    let four = run(&with(4)).unwrap();
    assert!(four.energy <= one.energy, "{} > {}", four.energy, one.energy);
    assert!(four.expanded > one.expanded);
    assert!(run(&with(0)).is_err());
    assert!(run(&with(pipeline::MAX_STARTS + 1)).is_err());
}

/// With a mixture, the last pose search of joint inference (and the pose
/// given a mask) is one branch and bound over (model, cell): its answer is
/// `search_pose_models`' over the mixture's objectives, its model is
/// reported and drawn by `pose_model`; a mixture of the model's own
/// wireframe alone answers what no mixture does.
#[test]
fn the_last_pose_search_searches_the_mixture() {
    let (mut model, scene) = reposing_model_and_scene();
    // Every search over the mixture.
    model.mixture_kinds = None;
    // The last search over the whole restriction (the sectors have a test
    // of their own).
    let params = pipeline::EstimatorParams {
        joint: pipeline::JointParams { max_iterations: 2, ..Default::default() },
        repose_sectors: None,
        ..Default::default()
    };
    let own = pipeline::NamedWireframe { name: "own".into(), wireframe: model.wireframe.clone() };
    let small = Wireframe::new(
        model
            .wireframe
            .primitives
            .iter()
            .map(|q| hog3d::EdgePrimitive { p: q.p * 0.8, ..*q })
            .collect(),
    )
    .unwrap();
    let small = pipeline::NamedWireframe { name: "small".into(), wireframe: small };
    let with = |mixture: Vec<pipeline::NamedWireframe>| {
        let m = pipeline::Model { mixture, ..model.clone() };
        pipeline::Estimator::new(m, params.clone()).unwrap()
    };
    let plain = with(Vec::new());
    let alone = with(vec![own.clone()]);
    let two = with(vec![small, own]);
    let frame = plain.frame(scene.image.clone()).unwrap();
    let bb = scene.bbox.unwrap().map(f64::from);
    let restrict = Some(plain.prior(&frame, bb).unwrap());
    let run = |e: &pipeline::Estimator| {
        e.joint_on(&frame, ModelKind::Volume, JointMethod::Alternating, restrict, None).unwrap()
    };
    let (a, b, c) = (run(&plain), run(&alone), run(&two));
    assert_eq!(a.model, None);
    // A mixture for Shape's searches only leaves Volume's on the model's
    // own wireframe: the plain answer, no model index.
    let mut shape_only = two.model().clone();
    shape_only.mixture_kinds = Some([ModelKind::Shape].into());
    let d = run(&pipeline::Estimator::new(shape_only, params.clone()).unwrap());
    assert_eq!((d.model, d.pose, &d.labels), (None, a.pose, &a.labels));
    assert_eq!((b.model, b.pose, &b.labels), (Some(0), a.pose, &a.labels));
    // The alternation is the model's own; only the last search differs.
    assert_eq!((&c.labels, c.energy), (&a.labels, a.energy));
    let models = two.mixture_models(frame.camera).unwrap();
    let wp = two.model().pose_weights(ModelKind::Volume).unwrap();
    let pp = &two.model().pose_search(ModelKind::Volume, &two.params().joint.pose);
    let objs: Vec<_> = models
        .iter()
        .map(|m| PoseObjective::new(&frame, m, &wp, Some(&c.labels), pp).unwrap())
        .collect();
    let refs: Vec<&PoseObjective<'_>> = objs.iter().collect();
    let want = pipeline::search_pose_models(&refs, &[restrict, restrict], &two.params().space, pp)
        .unwrap();
    assert_eq!((c.model, c.pose), (Some(want.model), want.pose));
    // `pose_model` gives the answer's model; an index past the mixture is an error.
    let drawn = two.pose_model(frame.camera, c.model).unwrap();
    assert!(std::sync::Arc::ptr_eq(&drawn, &models[want.model]));
    assert!(two.pose_model(frame.camera, Some(2)).is_err());
    assert!(std::sync::Arc::ptr_eq(
        &plain.pose_model(frame.camera, None).unwrap(),
        &plain.car_model(frame.camera).unwrap()
    ));
    // The pose given a mask reports its model too.
    let mask = pipeline::PixelMask::new(200, 150, scene.mask.clone()).unwrap();
    let e = two.estimate(&scene.image, pipeline::Given::Mask(&mask)).unwrap();
    assert!(e.model.is_some());
    assert_eq!(plain.estimate(&scene.image, pipeline::Given::Mask(&mask)).unwrap().model, None);
}

/// A model's `model.json` text and the model read back from all the
/// files it writes.
fn through_files(m: &pipeline::Model) -> (String, pipeline::Model) {
    let info = pipeline::ModelInfo { command: "test".into(), training: serde_json::Value::Null };
    let files = m.to_files(&info).unwrap();
    let text = |name: &str| files.iter().find(|(n, _)| *n == name).unwrap().1.clone();
    let [mj, wj, uj, dj] = pipeline::MODEL_FILES;
    let back =
        pipeline::Model::from_files(&text(mj), &text(wj), &text(uj), Some(&text(dj))).unwrap().0;
    (text(mj), back)
}

/// `Model::pose_leaf` survives the model's files (and is absent when
/// empty), and sets the leaf value of the searches with the pose weights
/// of its kinds only.
#[test]
fn pose_leaf_values_round_trip_and_set_the_pose_search() {
    let mut model = default_model();
    // The committed model's Volume weights were learnt with exact leaves.
    assert_eq!(model.pose_leaf.get(&ModelKind::Volume), Some(&LeafValue::CentreScore));
    model.pose_leaf.clear();
    assert!(!through_files(&model).0.contains("pose_leaf_values"));
    let mut m = model.clone();
    m.pose_leaf.insert(ModelKind::Volume, LeafValue::CentreScore);
    let (text, back) = through_files(&m);
    assert!(text.contains("\"pose_leaf_values\""));
    assert_eq!(back.pose_leaf, m.pose_leaf);
    let base = PoseParams { max_expansions: Some(123), ..PoseParams::default() };
    assert_eq!(base.leaf_value, LeafValue::Bound);
    let v = back.pose_search(ModelKind::Volume, &base);
    assert_eq!((v.leaf_value, v.max_expansions), (LeafValue::CentreScore, Some(123)));
    assert_eq!(back.pose_search(ModelKind::Shape, &base), base);
}

/// `Model::pose_refine` and `Model::mixture_kinds` survive the model's
/// files (and are absent when empty / `None`); `pose_search` refines the
/// kinds named only, keeping refinement settings already given; the
/// mixture serves the kinds `mixture_kinds` names (every search, No-Seg's
/// too, when it is `None`; none without a mixture).
#[test]
fn pose_refine_and_mixture_kinds_round_trip_and_choose_the_searches() {
    let mut model = default_model();
    model.pose_refine.clear();
    model.mixture_kinds = None;
    let text = through_files(&model).0;
    assert!(!text.contains("pose_refine") && !text.contains("mixture_kinds"), "{text}");
    let mut m = model.clone();
    m.pose_refine.insert(ModelKind::Volume);
    m.mixture_kinds = Some([ModelKind::Volume].into());
    let (text, mut back) = through_files(&m);
    assert!(text.contains("\"pose_refine\"") && text.contains("\"mixture_kinds\""), "{text}");
    assert_eq!((&back.pose_refine, &back.mixture_kinds), (&m.pose_refine, &m.mixture_kinds));
    let base = PoseParams::default();
    assert!(base.refine.is_none());
    assert_eq!(
        back.pose_search(ModelKind::Volume, &base).refine,
        Some(pipeline::RefineParams::default())
    );
    assert_eq!(back.pose_search(ModelKind::Shape, &base).refine, None);
    let own = pipeline::RefineParams { sectors: 4, rounds: 1 };
    let given = PoseParams { refine: Some(own), ..base.clone() };
    assert_eq!(back.pose_search(ModelKind::Shape, &given).refine, Some(own));
    // Without a mixture no search uses one, whatever `mixture_kinds` says.
    for k in [None, Some(ModelKind::Shape), Some(ModelKind::Volume)] {
        assert!(!back.uses_mixture(k));
    }
    back.mixture = vec![
        pipeline::NamedWireframe { name: "a".into(), wireframe: back.wireframe.clone() },
        pipeline::NamedWireframe { name: "b".into(), wireframe: back.wireframe.clone() },
    ];
    assert!(back.uses_mixture(Some(ModelKind::Volume)));
    assert!(!back.uses_mixture(Some(ModelKind::Shape)));
    assert!(!back.uses_mixture(None));
    let est = pipeline::Estimator::new(back.clone(), pipeline::EstimatorParams::default()).unwrap();
    let cam = est.default_camera(200, 150).unwrap();
    assert_eq!(est.search_models(cam, Some(ModelKind::Volume)).unwrap().len(), 2);
    let single = est.search_models(cam, Some(ModelKind::Shape)).unwrap();
    assert_eq!(single.len(), 1);
    assert!(std::sync::Arc::ptr_eq(&single[0], &est.car_model(cam).unwrap()));
    back.mixture_kinds = None;
    for k in [None, Some(ModelKind::Shape), Some(ModelKind::Volume)] {
        assert!(back.uses_mixture(k));
    }
}
