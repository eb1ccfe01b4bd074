//! The box as a constraint from a crop ([`pipeline::Estimator::car_in_box`]):
//! the crop's camera sees the whole image's pose, the box prior is the
//! same cell, and the result is a whole-image mask inside the box.

use geometry::{Camera, Dim, Pose};
use pipeline::{BoxCrop, CarModel3d, ColourStageParams, EstimatorParams, JointMethod, ModelKind};
use synth::SceneParams;

use super::default_model;

#[test]
fn the_crop_rectangle_grows_the_box_and_stays_in_the_image() {
    let c = BoxCrop { margin: 0.5, min_margin: 4 };
    // A 21×11 box: margin 0.5 × 21 = 10.5 px on every side.
    assert_eq!(c.rect([40.0, 30.0, 60.0, 40.0], 200, 100), Some([29, 19, 43, 33]));
    // Clamped at the image's sides.
    assert_eq!(c.rect([0.0, 0.0, 20.0, 10.0], 200, 100), Some([0, 0, 32, 22]));
    assert_eq!(c.rect([180.0, 80.0, 199.0, 99.0], 200, 100), Some([170, 70, 30, 30]));
    // The least margin for a tiny box.
    let m = BoxCrop { margin: 0.0, min_margin: 4 };
    assert_eq!(m.rect([50.0, 50.0, 51.0, 51.0], 200, 100), Some([46, 46, 10, 10]));
    // Inverted or non-finite boxes and a negative margin: no crop.
    assert_eq!(c.rect([60.0, 30.0, 40.0, 40.0], 200, 100), None);
    assert_eq!(c.rect([f64::NAN, 30.0, 40.0, 40.0], 200, 100), None);
    assert_eq!(BoxCrop { margin: -1.0, min_margin: 0 }.rect([1.0, 1.0, 5.0, 5.0], 20, 20), None);
}

#[test]
fn a_crop_camera_projects_the_whole_images_pose_shifted_by_the_origin() {
    let whole = Camera::new(320, 240).unwrap();
    let (x0, y0) = (71u32, 38u32);
    let (f, c) = (whole.focal(), whole.principal_point());
    let crop =
        Camera::pinhole(150, 120, f.x, f.y, c.x - f64::from(x0), c.y - f64::from(y0)).unwrap();
    let wf = hog3d::Wireframe::from_json(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../fixtures/models/default/wireframe.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let a = CarModel3d::new(&wf, whole, 8, volume_bounds::AlphaParams::default()).unwrap();
    let b = CarModel3d::new(&wf, crop, 8, volume_bounds::AlphaParams::default()).unwrap();
    for (k, az) in [-2.5f64, -0.7, 0.4, 1.9].into_iter().enumerate() {
        let pose = Pose {
            azimuth: az,
            elevation: 1.5 + 0.5 * k as f64,
            tilt: 0.05 * k as f64,
            depth: 9.0 + k as f64,
            u: -0.05 + 0.03 * k as f64,
            v: 0.02,
        };
        let ha = a.volume.hull(&pose).unwrap().mask.to_bools();
        let hb = b.volume.hull(&pose).unwrap().mask.to_bools();
        let (mut differ, mut inside) = (0usize, 0usize);
        for y in 0..120usize {
            for x in 0..150usize {
                let wa = ha[(y + y0 as usize) * 320 + x + x0 as usize];
                inside += usize::from(wa);
                differ += usize::from(wa != hb[y * 150 + x]);
            }
        }
        assert!(inside > 500, "pose {k}: the hull should be in the crop ({inside} px)");
        assert!(differ * 200 <= inside, "pose {k}: {differ} of {inside} pixels differ");
    }
}

#[test]
fn the_car_in_a_box_is_found_on_the_crop_inside_the_box() {
    let mut model = default_model();
    // The committed synthetic model gives the colour term no weight; give
    // it one so the box is a constraint.
    model.weights.get_mut(&ModelKind::Volume).unwrap().colour = 0.5;
    let scene =
        synth::render_scene(&SceneParams { width: 240, height: 180, ..SceneParams::default() }, 5)
            .unwrap();
    let b = scene.bbox.unwrap().map(f64::from);
    let params = EstimatorParams {
        joint: pipeline::JointParams {
            max_iterations: 2,
            pose: pipeline::PoseParams { max_expansions: Some(400), ..Default::default() },
            ..Default::default()
        },
        colour: ColourStageParams {
            crop: Some(BoxCrop { margin: 0.15, min_margin: 8 }),
            ..Default::default()
        },
        ..Default::default()
    };
    let est = pipeline::Estimator::new(model, params).unwrap();
    let r = est.car_in_box(&scene.image, None, b, ModelKind::Volume, JointMethod::Alternating);
    let r = r.unwrap();
    let [x0, y0, cw, ch] = r.crop;
    assert!(cw * ch < 240 * 180, "the crop {:?} is smaller than the image", r.crop);
    assert!(f64::from(x0) <= b[0] && f64::from(y0) <= b[1]);
    assert!(f64::from(x0 + cw) > b[2] && f64::from(y0 + ch) > b[3]);
    // A whole-image mask, car only inside the box.
    let m = &r.joint.mask;
    assert_eq!((m.width(), m.height()), (240, 180));
    assert!(m.car_pixels() > 0);
    for (i, &c) in m.iter().enumerate() {
        let (x, y) = ((i % 240) as f64, (i / 240) as f64);
        assert!(!c || (x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]), "car at ({x}, {y})");
    }
    let (sp, mask) = (&r.superpixels, m);
    assert_eq!((sp.width(), sp.height()), (240, 180));
    // The crop's box prior is the whole image's (the same angles).
    let frame = est.frame(scene.image.clone()).unwrap();
    let whole = est.prior(&frame, b).unwrap();
    for d in Dim::ALL {
        let (p, q) = (whole.get(d), r.restrict.get(d));
        assert!((p.lo() - q.lo()).abs() < 1e-9 && (p.hi() - q.hi()).abs() < 1e-9, "{d:?}");
    }
    // The pose is in the whole image: its hull meets the box.
    let cm = est.car_model(r.camera).unwrap();
    let hull = cm.volume.hull(&r.joint.joint.pose).unwrap().mask.to_bools();
    let (mut hit, mut all) = (0usize, 0usize);
    for (i, &h) in hull.iter().enumerate() {
        let (x, y) = ((i % 240) as f64, (i / 240) as f64);
        all += usize::from(h);
        hit += usize::from(h && x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]);
    }
    assert!(2 * hit > all, "{hit} of the hull's {all} pixels in the box");
    // `estimate` with the box gives the same result, and says it cropped.
    let e = est.estimate(&scene.image, pipeline::Given::Box(b)).unwrap();
    assert_eq!(e.crop, Some(r.crop));
    assert_eq!(&e.mask, mask);
    assert_eq!(e.pose, r.joint.joint.pose);
    // Bad boxes are typed errors.
    for bad in [[f64::NAN, 0.0, 5.0, 5.0], [50.0, 0.0, 10.0, 5.0], [300.0, 200.0, 310.0, 210.0]] {
        let e = est.car_in_box(&scene.image, None, bad, ModelKind::Volume, JointMethod::B2);
        assert!(matches!(e, Err(pipeline::Error::InvalidParameter { .. })), "{bad:?}: {e:?}");
    }
}

#[test]
fn a_frame_normalised_as_its_photo_weighs_the_terms_by_the_photos_pixels() {
    let mut r = super::Rng(7);
    let f = super::tiny_frame(&mut r);
    let own = f.pixels();
    assert!(f.clone().normalised_as(own - 1).is_err());
    let g = f.clone().normalised_as(4 * own).unwrap();
    assert_eq!(g.pixels(), 4 * own);
    // The unary feature is divided by |I|: four times the pixels, a quarter.
    let x = pipeline::SuperpixelLabels::new(vec![true; f.len()]);
    let a = pipeline::energy::features(&f, &x, None).unwrap();
    let b = pipeline::energy::features(&g, &x, None).unwrap();
    assert!((a.unary - 4.0 * b.unary).abs() <= 1e-12 * a.unary.abs().max(1.0));
}
