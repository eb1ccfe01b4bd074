//! The three experiments on small rendered scenes of the model's own car,
//! through the estimator, with a throw-away unary model and fixed weights.

use std::collections::BTreeMap;

use datasets::Sample;
use experiments::{evaluate_image, prepare, summarize, Plan, JOINT_RUNS, POSE_RUNS, SEG_RUNS};
use pipeline::appearance::{TrainingImage, UnaryModel, UnaryParams};
use pipeline::hog3d::{ExtractParams, Wireframe};
use pipeline::{
    superpixels, Estimator, EstimatorParams, FrameParams, JointParams, Model, ModelKind,
    PoseParams, Weights,
};
use synth::{CarParams, SceneOverrides, SceneParams};

fn scenes() -> (Vec<synth::Scene>, Wireframe) {
    let car = CarParams::mean_sedan().build().unwrap();
    let wf = Wireframe::from_mesh(
        &car.mesh,
        &ExtractParams { spacing: 0.15, ..ExtractParams::default() },
    )
    .unwrap();
    let params = SceneParams {
        width: 200,
        height: 150,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 600,
        ..SceneParams::default()
    };
    let fixed = SceneOverrides {
        car: Some((car, Some(CarParams::mean_sedan()))),
        ..SceneOverrides::default()
    };
    let s = [31u64, 32, 33].map(|k| synth::render_scene_with(&params, k, &fixed).unwrap());
    (s.into(), wf)
}

fn model(train: &synth::Scene, wireframe: Wireframe) -> Model {
    let (seg, graph) = superpixels(&train.image, &FrameParams::default()).unwrap();
    let t = TrainingImage {
        image: &train.image,
        segmentation: &seg,
        graph: &graph,
        mask: &train.mask,
        void: None,
    };
    let up = UnaryParams { rounds: 10, holdout_fraction: 0.0, ..UnaryParams::default() };
    let unary = UnaryModel::train(&[t], &up).unwrap().0;
    let w = |a| Weights::paper(a);
    Model {
        frame: FrameParams::default(),
        unary,
        wireframe,
        detector: None,
        weights: BTreeMap::from([
            (ModelKind::Unary, w([1.0, 0.0, 0.0, 0.0, 0.0])),
            (ModelKind::UnaryPairwise, w([1.0, 1.0, 0.0, 0.0, 0.0])),
            (ModelKind::Shape, w([1.0, 1.0, 1.0, 0.0, 0.0])),
            (ModelKind::Volume, w([1.0, 1.0, 1.0, 4.0, 4.0])),
        ]),
        repose: false,
        pose_leaf: Default::default(),
        pose_refine: Default::default(),
        mixture_kinds: None,
        pose_weights: BTreeMap::from([
            (ModelKind::Shape, w([0.0, 0.0, 1.0, 0.0, 0.0])),
            (ModelKind::Volume, w([0.0, 0.0, 1.0, 4.0, 4.0])),
        ]),
        mixture: Vec::new(),
        view: None,
    }
}

fn sample(id: &str, s: &synth::Scene) -> Sample {
    Sample {
        id: id.into(),
        image: s.image.clone(),
        mask: s.mask.clone(),
        pose: s.pose,
        bbox: s.bbox.unwrap().map(f64::from),
        truncated: false,
        occluded: false,
        difficult: false,
    }
}

#[test]
fn the_experiments_run_end_to_end_and_the_true_pose_helps() {
    let (scenes, wf) = scenes();
    let params = EstimatorParams {
        joint: JointParams {
            pose: PoseParams { max_expansions: Some(300), batch: 4, ..PoseParams::default() },
            max_iterations: 2,
            ..JointParams::default()
        },
        ..EstimatorParams::default()
    };
    let est = Estimator::new(model(&scenes[0], wf), params).unwrap();
    let samples: Vec<Sample> =
        scenes[1..].iter().enumerate().map(|(i, s)| sample(&format!("s{i}"), s)).collect();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let fp = est.model().frame.clone();
    let prepared = prepare(est.car_models(), &samples, &est.model().unary, &fp, || {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(calls.into_inner(), samples.len(), "one progress call per sample");
    // Experiments 2 and 3 on the first image only.
    let plan = Plan { pose_images: 1, joint_images: 1, ..Plan::default() };
    let results: Vec<_> = samples
        .iter()
        .zip(&prepared)
        .enumerate()
        .map(|(i, (s, p))| evaluate_image(&est, i, s, p, &plan, 0.0).unwrap())
        .collect();
    let first = &results[0].record;
    for &run in SEG_RUNS {
        assert!(first.seg.contains_key(run.key()), "{}", run.key());
    }
    for run in POSE_RUNS {
        let r = &first.pose[&run.key()];
        assert!(r.score.is_finite() && (0.0..=180.0).contains(&r.azimuth_error_deg));
    }
    for run in JOINT_RUNS {
        assert!(first.joint[&run.key()].energy.is_finite());
    }
    assert!(results[1].record.pose.is_empty() && results[1].record.joint.is_empty());
    assert_eq!(results[0].volume_mask.len(), samples[0].mask.len());
    // Without a detector the box-prior runs search the whole space: the
    // same search as the runs without the prior.
    assert_eq!(first.pose["volume"].azimuth_deg, first.pose["volume_box"].azimuth_deg);
    // Given the true pose, the Volume model segments the car better than
    // the unaries alone.
    let records: Vec<_> = results.iter().map(|r| r.record.clone()).collect();
    let t = summarize(&records, &[], 0);
    let (u, v) = (t.seg_given_gt_pose["unary"].car, t.seg_given_gt_pose["volume"].car);
    assert!(v > u + 10.0, "unary {u:.1}, volume given the true pose {v:.1}");
    // The same records again (same seed, same result; times aside).
    let again = evaluate_image(&est, 0, &samples[0], &prepared[0], &plan, 0.0).unwrap();
    let strip = |r: &experiments::ImageRecord| {
        let mut r = r.clone();
        r.pose.values_mut().for_each(|p| p.seconds = 0.0);
        r.joint.values_mut().for_each(|p| p.seconds = 0.0);
        r
    };
    assert_eq!(strip(&again.record), strip(first));
    // Table 3 on a view: a mask of the wrong size is an error naming the
    // view; the right one gives a class for every run.
    let small = pipeline::PixelMask::new(3, 1, vec![true; 3]).unwrap();
    let err = experiments::azimuth8_view(&est, 7, 0, samples[0].image.clone(), &small)
        .unwrap_err()
        .to_string();
    assert!(err.contains("view 7") && err.contains("mask"), "{err}");
    let (w, h) = samples[0].image.dimensions();
    let mask = pipeline::PixelMask::new(w, h, samples[0].mask.clone()).unwrap();
    let view = experiments::azimuth8_view(&est, 0, 0, samples[0].image.clone(), &mask).unwrap();
    assert_eq!(view.found.len(), 3);
    assert!(view.found.values().all(|&c| c < 8));
    // The paper's protocol searches the whole space (no box prior).
    let whole =
        experiments::azimuth8_view_in(&est, 0, 0, samples[0].image.clone(), &mask, false).unwrap();
    assert_eq!(whole.found.len(), 3);
    assert!(whole.found.values().all(|&c| c < 8));
    // A mixture of the model's own wireframe twice is searched over both
    // (model, cell) trees; ties go to the first model, so, run to the
    // optimal leaf (a budget would be shared by the two trees), Table 3's
    // classes are the single model's.
    let named = |name: &str| pipeline::NamedWireframe {
        name: name.into(),
        wireframe: est.model().wireframe.clone(),
    };
    let mut full = est.params().clone();
    full.joint.pose.max_expansions = None;
    let single = est.with_params(full.clone()).unwrap();
    let twice = pipeline::Model { mixture: vec![named("a"), named("b")], ..est.model().clone() };
    let mixed = pipeline::Estimator::new(twice, full).unwrap();
    assert_eq!(mixed.mixture_models(est.default_camera(w, h).unwrap()).unwrap().len(), 2);
    let img = || samples[0].image.clone();
    let view1 = experiments::azimuth8_view(&single, 0, 0, img(), &mask).unwrap();
    let view2 = experiments::azimuth8_view(&mixed, 0, 0, img(), &mask).unwrap();
    assert_eq!(view2.found, view1.found);
}
