//! The real pose objective's bound is sound: on rendered scenes, for cells
//! of every size drawn by random descents of the pose grid, the bound is
//! at least the exact score at poses sampled in the cell — for the Shape
//! and Volume weights, with and without a segmentation, with and without
//! the segment inset, and in a space whose tilt range is not 0.

use geometry::{Dim, Interval, PoseSpace};
use pipeline::{CarModel3d, PoseObjective, PoseParams, Weights};
use synth::SceneParams;

use super::default_model;

use super::Rng;

#[test]
fn the_real_objectives_bound_is_never_below_its_score() {
    let model = default_model();
    let est = pipeline::Estimator::new(model.clone(), Default::default()).unwrap();
    let paper = PoseSpace::default();
    let tilted = PoseSpace::new(
        paper.root().with(Dim::Tilt, Interval::new(-0.3, 0.3).unwrap()),
        paper.resolution(),
    )
    .unwrap();
    let weights = [
        ("shape", Weights::paper([0.0, 0.0, 1.0, 0.0, 0.0])),
        ("volume", Weights::paper([0.0, 0.0, 1.0, 4.0, 4.0])),
        ("learnt", model.pose_weights(pipeline::ModelKind::Volume).unwrap()),
    ];
    let mut r = Rng(99);
    let (mut checked, mut worst_slack) = (0usize, f64::INFINITY);
    for seed in [3u64, 8] {
        let params = SceneParams { width: 160, height: 120, ..SceneParams::default() };
        let scene = synth::render_scene(&params, seed).unwrap();
        let frame = est.frame(scene.image.clone()).unwrap();
        let labels = frame.majority(&frame.pixel_mask(scene.mask.clone()).unwrap()).unwrap();
        let cam = frame.camera;
        let plain = CarModel3d::new(&model.wireframe, cam, 8, Default::default()).unwrap();
        let mut inset = CarModel3d::new(&model.wireframe, cam, 8, Default::default()).unwrap();
        inset.shape = inset.shape.with_inset(3.0).unwrap();
        for (space_name, space) in [("paper", &paper), ("tilted", &tilted)] {
            for (inset_name, cm) in [("plain", &plain), ("inset", &inset)] {
                for (wname, w) in &weights {
                    for seg in [None, Some(&labels)] {
                        let obj =
                            PoseObjective::new(&frame, cm, w, seg, &PoseParams::default()).unwrap();
                        for _ in 0..8 {
                            // A random descent: each cell on the way is checked.
                            let mut cell = space.root();
                            loop {
                                let b = obj.bound(&cell).unwrap();
                                for _ in 0..3 {
                                    let t = std::array::from_fn(|_| r.f64());
                                    let pose = cell.lerp(t);
                                    let s = obj.score(&pose).unwrap();
                                    assert!(
                                        b >= s - 1e-9 * (1.0 + s.abs()),
                                        "seed {seed}, {space_name}, {inset_name}, {wname}, \
                                         seg {}: bound {b} < score {s} at {pose:?} in {cell:?}",
                                        seg.is_some()
                                    );
                                    worst_slack = worst_slack.min(b - s);
                                    checked += 1;
                                }
                                match space.bisect(&cell) {
                                    Some((_, a, c)) => cell = if r.f64() < 0.5 { a } else { c },
                                    None => break,
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    eprintln!("{checked} poses checked; least slack {worst_slack:.3e}");
    assert!(checked > 10_000, "{checked}");
}

/// What the default path achieves: the committed default model and
/// [`pipeline::EstimatorParams::default`] (the paper's search: a leaf is
/// worth its bound; the box prior of the mask's box; a 3 000-cell budget)
/// given the true mask, on eight clean scenes of the model's own car (the
/// mean sedan, no occluder, not truncated). Measured when written: the
/// azimuth within 20° on 1 of 8, within 20° of the azimuth or its
/// front/back flip on 3 of 8 (five errors are 148–173°: the front/back
/// confusion of issue 21), the depth within 25 % on 6 of 8. Asserted with a
/// margin of one scene where there is room (the flip-aware count and the
/// depth), and as measured for the azimuth itself, so a worse default path
/// fails here; the tuned search (the hatchback's own wireframe, sectors,
/// inset) is tested beside it in
/// `pose_given_the_true_mask_finds_the_rendered_azimuth`.
#[test]
fn the_default_path_given_the_true_mask_on_the_models_own_car() {
    use synth::{CarParams, SceneOverrides};
    let model = default_model();
    let est = pipeline::Estimator::new(model, Default::default()).unwrap();
    let car = CarParams::mean_sedan().build().unwrap();
    let params = SceneParams {
        width: 320,
        height: 240,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 600,
        ..SceneParams::default()
    };
    let fixed =
        SceneOverrides { car: Some((car, Some(CarParams::mean_sedan()))), ..Default::default() };
    let (mut within20, mut flip20, mut depth_ok) = (0, 0, 0);
    for seed in 1..=8u64 {
        let s = synth::render_scene_with(&params, seed, &fixed).unwrap();
        let mask = pipeline::PixelMask::new(320, 240, s.mask.clone()).unwrap();
        let e = est.estimate(&s.image, pipeline::Given::Mask(&mask)).unwrap();
        let err = pipeline::metrics::azimuth_error_deg(e.pose.azimuth, s.pose.azimuth);
        let derr = (e.pose.depth - s.pose.depth).abs() / s.pose.depth;
        eprintln!(
            "seed {seed}: azimuth error {err:.1}°, depth {:.2} (true {:.2})",
            e.pose.depth, s.pose.depth
        );
        within20 += usize::from(err < 20.0);
        flip20 += usize::from(!(20.0..=160.0).contains(&err));
        depth_ok += usize::from(derr < 0.25);
    }
    eprintln!(
        "within 20°: {within20}/8, or of its flip: {flip20}/8, depth within 25 %: {depth_ok}/8"
    );
    assert!(within20 >= 1 && flip20 >= 2 && depth_ok >= 5, "{within20} {flip20} {depth_ok}");
}
