//! The real pose objective's bound is sound: on rendered scenes, for cells
//! of every size drawn by random descents of the pose grid, the bound is
//! at least the exact score at poses sampled in the cell — for the Shape
//! and Volume weights, with and without a segmentation, with and without
//! the segment inset, and in a space whose tilt range is not 0.

use geometry::{Dim, Interval, PoseSpace};
use pipeline::{CarModel3d, PoseObjective, PoseParams, Weights};
use synth::SceneParams;

use super::Rng;

fn default_model() -> pipeline::Model {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/default");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let [m, w, u, d] = pipeline::MODEL_FILES;
    pipeline::Model::from_files(&read(m), &read(w), &read(u), Some(&read(d))).unwrap().0
}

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
