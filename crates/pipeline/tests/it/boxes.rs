//! The box prior.

use geometry::{Dim, PoseSpace};
use hog3d::{ExtractParams, Wireframe};
use pipeline::{box_prior, model_box, BoxPriorParams, CarModel3d};
use synth::{CarParams, SceneOverrides, SceneParams};

fn scene_params() -> SceneParams {
    SceneParams {
        width: 320,
        height: 240,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 1500,
        ..SceneParams::default()
    }
}

fn sedan_model(params: &SceneParams) -> CarModel3d {
    let car = CarParams::mean_sedan().build().unwrap();
    let wf = Wireframe::from_mesh(&car.mesh, &ExtractParams::default()).unwrap();
    CarModel3d::new(&wf, params.camera().unwrap(), 8, volume_bounds::AlphaParams::default())
        .unwrap()
}

/// The prior from the true box keeps the true pose's depth and `(u, v)`.
#[test]
fn the_prior_of_the_true_box_holds_the_true_pose() {
    let params = scene_params();
    let model = sedan_model(&params);
    let car = CarParams::mean_sedan().build().unwrap();
    let fixed = SceneOverrides {
        car: Some((car, Some(CarParams::mean_sedan()))),
        ..SceneOverrides::default()
    };
    let space = PoseSpace::default();
    let full = space.root();
    for seed in 1..=6u64 {
        let s = synth::render_scene_with(&params, seed, &fixed).unwrap();
        // The rendered car's visible box, as a user or a dataset gives it
        // (not the model's box at the true pose: the wireframe's points and
        // the rendered surface differ by a pixel or two).
        let bbox = s.bbox.unwrap().map(f64::from);
        let mb = model_box(&model, &s.pose).unwrap();
        assert!(pipeline::metrics::voc_overlap(bbox, mb) > 0.8, "seed {seed}: {bbox:?} {mb:?}");
        let cell = box_prior(&model, &space, bbox, &BoxPriorParams::default()).unwrap();
        for d in [Dim::Depth, Dim::U, Dim::V] {
            let (iv, x) = (cell.get(d), s.pose.get(d));
            assert!(iv.lo() <= x && x <= iv.hi(), "seed {seed}: {} {x} outside {iv:?}", d.name());
            assert!(full.get(d).contains_interval(iv), "inside the root");
        }
        // It narrows the search: (u, v) to 10° of 55°, depth to a few leaves.
        let shrink = |d: Dim| cell.get(d).width() / full.get(d).width();
        assert!(shrink(Dim::U) < 0.2 && shrink(Dim::V) < 0.2);
        assert!(shrink(Dim::Depth) < 0.5, "seed {seed}: depth {:?}", cell.get(Dim::Depth));
        // Azimuth and elevation are left alone.
        assert_eq!(cell.get(Dim::Azimuth), full.get(Dim::Azimuth));
        assert_eq!(cell.get(Dim::Elevation), full.get(Dim::Elevation));
    }
}

#[test]
fn bad_boxes_are_errors() {
    let params = scene_params();
    let model = sedan_model(&params);
    let space = PoseSpace::default();
    let p = BoxPriorParams::default();
    for b in [
        [10.0, 10.0, 5.0, 20.0],
        [10.0, 10.0, 20.0, 10.0],
        [f64::NAN, 0.0, 10.0, 10.0],
        [0.0, 0.0, f64::INFINITY, 10.0],
        // Centre far outside the image: outside the (u, v) range.
        [5000.0, 10.0, 5100.0, 60.0],
    ] {
        let e = box_prior(&model, &space, b, &p).unwrap_err().to_string();
        assert!(e.contains("box"), "{e}");
    }
    for bad in [
        BoxPriorParams { min_iou: 1.0, ..p },
        BoxPriorParams { uv_half_width_deg: 0.0, ..p },
        BoxPriorParams { azimuth_samples: 0, ..p },
    ] {
        assert!(box_prior(&model, &space, [10.0, 10.0, 60.0, 40.0], &bad).is_err());
    }
}

/// The model box from the hull's vertices is the box of all the model's
/// points, to a fraction of a pixel.
#[test]
fn the_model_box_is_the_box_of_all_points() {
    let params = scene_params();
    let model = sedan_model(&params);
    let cam = params.camera().unwrap();
    let space = PoseSpace::default();
    let mut checked = 0;
    for i in (0..space.leaf_count()).step_by(104_729) {
        let pose = space.leaf_at(i).centre();
        let Some(b) = model_box(&model, &pose) else { continue };
        let pts: Vec<_> =
            model.volume.points().iter().filter_map(|&p| cam.project(p, &pose)).collect();
        if pts.len() < model.volume.points().len() {
            continue; // part of the car behind the camera
        }
        let all = pts
            .iter()
            .fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |a, q| {
                [a[0].min(q.x), a[1].min(q.y), a[2].max(q.x), a[3].max(q.y)]
            });
        for k in 0..4 {
            assert!((b[k] - all[k]).abs() < 0.5, "{pose:?}: {b:?} vs {all:?}");
        }
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} poses checked");
}
