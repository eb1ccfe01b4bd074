//! The real-photo readers (KITTI, IG02, Stanford-Cars-3D) on files the
//! tests write: round trips, the devkit's rules, typed errors naming the
//! file and line.

use std::collections::BTreeMap;

use datasets::ig02::{self, CarFlags, Ig02Root, ImageInfo};
use datasets::kitti::{self, Calibration, Difficulty, KittiObject, KittiRoot, ObjectType};
use datasets::mat::{write_mat, MatValue};
use datasets::stanford3d::{self, CarPose3d};
use datasets::Error;
use image::{Rgb, RgbImage};

use crate::tmp;

fn car(bbox: [f64; 4], truncated: f64, occluded: i32) -> KittiObject {
    KittiObject {
        kind: ObjectType::Car,
        truncated,
        occluded,
        alpha: -1.57,
        bbox,
        dimensions: [1.5, 1.6, 3.9],
        location: [1.84, 1.47, 8.41],
        rotation_y: 0.01,
        score: None,
    }
}

#[test]
fn kitti_labels_round_trip_and_the_devkit_rules_hold() {
    let mut objects = vec![
        car([10.0, 20.0, 110.0, 60.0], 0.0, 0),
        car([10.0, 20.0, 110.0, 59.99], 0.0, 0),
        car([0.0, 0.0, 50.0, 30.0], 0.3, 1),
        car([0.0, 0.0, 50.0, 30.0], 0.5, 2),
        car([0.0, 0.0, 50.0, 30.0], 0.51, 2),
        KittiObject {
            kind: ObjectType::DontCare,
            truncated: -1.0,
            occluded: -1,
            ..car([1.0, 2.0, 3.0, 4.0], 0.0, 0)
        },
        KittiObject {
            kind: ObjectType::PersonSitting,
            score: Some(0.875),
            ..car([5.0, 5.0, 9.0, 90.0], 0.0, 0)
        },
    ];
    objects[1].alpha = 2.75;
    let text = kitti::write_labels(&objects);
    let back = kitti::parse_labels(&text).unwrap();
    assert_eq!(back, objects, "two decimals are exact for these values");
    // Height 40 is Easy, 39.99 is not (it is Moderate); truncation and
    // occlusion limits are inclusive; DontCare is never counted.
    let d: Vec<Option<Difficulty>> = back.iter().map(KittiObject::difficulty).collect();
    assert_eq!(
        d,
        [
            Some(Difficulty::Easy),
            Some(Difficulty::Moderate),
            Some(Difficulty::Moderate),
            Some(Difficulty::Hard),
            None,
            None,
            Some(Difficulty::Easy)
        ]
    );
    assert!(back[0].fits(Difficulty::Hard), "the classes nest");
    // The corners: the bottom face's centre is the location, the top face
    // is one height above (y points down), the box has the given length.
    let c = back[0].corners();
    let mean = |ks: &[usize], i: usize| ks.iter().map(|&k| c[k][i]).sum::<f64>() / ks.len() as f64;
    for i in 0..3 {
        assert!((mean(&[0, 1, 2, 3], i) - back[0].location[i]).abs() < 1e-12);
    }
    assert!((mean(&[4, 5, 6, 7], 1) - (back[0].location[1] - 1.5)).abs() < 1e-12);
    let len = ((c[0][0] - c[3][0]).powi(2) + (c[0][2] - c[3][2]).powi(2)).sqrt();
    assert!((len - 3.9).abs() < 1e-12);
}

#[test]
fn bad_kitti_lines_name_the_line_and_the_field() {
    let good = kitti::write_labels(&[car([1.0, 2.0, 3.0, 4.0], 0.0, 0)]);
    let cases = [
        (format!("{good}Car 0 0 0 1 2 3\n"), "line 2: 7 fields"),
        (good.replace("Car", "Lorry"), "line 1: unknown type \"Lorry\""),
        (good.replace("1.84", "nan"), "line 1: x \"nan\""),
        (good.replace(" 0 -1.57", " 7 -1.57"), "occluded 7"),
        (good.replace("1.00 2.00 3.00", "9.00 2.00 3.00"), "inverted"),
    ];
    for (text, want) in cases {
        let e = kitti::parse_labels(&text).unwrap_err();
        assert!(e.contains(want), "{e:?} should say {want:?}");
    }
}

fn calibration() -> Calibration {
    let p =
        |tx: f64| [707.0493, 0.0, 604.0814, tx, 0.0, 707.0493, 180.5066, 0.0, 0.0, 0.0, 1.0, 0.0];
    Calibration {
        p: [p(0.0), p(-379.7842), p(45.75831), p(-334.1081)],
        r0_rect: [
            0.9999128,
            0.01009263,
            -0.008511932,
            -0.01012729,
            0.9999406,
            -0.004037671,
            0.008470675,
            0.004123522,
            0.9999556,
        ],
        tr_velo_to_cam: [
            0.006927964,
            -0.9999722,
            -0.002757829,
            -0.02457729,
            -0.001162982,
            0.002749836,
            -0.9999955,
            -0.06127237,
            0.9999753,
            0.006931141,
            -0.001143899,
            -0.3321029,
        ],
        tr_imu_to_velo: None,
    }
}

#[test]
fn kitti_calibrations_round_trip_and_project() {
    let c = calibration();
    let back = kitti::parse_calibration(&kitti::write_calibration(&c)).unwrap();
    assert_eq!(back, c);
    let k = back.intrinsics(2);
    assert_eq!((k.fx, k.fy, k.cx, k.cy), (707.0493, 707.0493, 604.0814, 180.5066));
    // A point on the optical axis of camera 2 projects to its principal
    // point shifted by tx/z.
    let [u, v] = back.project(2, [0.0, 0.0, 10.0]).unwrap();
    assert!((u - (604.0814 + 4.575831)).abs() < 1e-9 && (v - 180.5066).abs() < 1e-9);
    assert!(back.project(2, [0.0, 0.0, -1.0]).is_none(), "behind the camera");
    let text = kitti::write_calibration(&c);
    let e = kitti::parse_calibration(&text.replace("R0_rect", "R9")).unwrap_err();
    assert!(e.contains("no R0_rect"), "{e}");
    let e = kitti::parse_calibration(&text.replacen("P2: ", "P2: 1 ", 1)).unwrap_err();
    assert!(e.contains("line 3") && e.contains("13 values"), "{e}");
}

#[test]
fn a_kitti_folder_reads_back_and_bad_files_are_named() {
    let dir = tmp("kitti").join("training");
    for sub in ["image_2", "label_2", "calib"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let objects = vec![car([10.0, 20.0, 110.0, 60.0], 0.0, 0)];
    std::fs::write(dir.join("label_2/000003.txt"), kitti::write_labels(&objects)).unwrap();
    std::fs::write(dir.join("calib/000003.txt"), kitti::write_calibration(&calibration())).unwrap();
    RgbImage::from_pixel(40, 12, Rgb([9, 8, 7])).save(dir.join("image_2/000003.png")).unwrap();
    let root = KittiRoot::under(dir.parent().unwrap());
    assert_eq!(root.ids().unwrap(), ["000003"]);
    let f = root.frame("000003").unwrap();
    assert_eq!(
        (f.objects, f.calibration, f.image.dimensions()),
        (objects, calibration(), (40, 12))
    );
    // A truncated label file names the file and the line.
    std::fs::write(dir.join("label_2/000004.txt"), "Car 0.00 0 1.0 2\n").unwrap();
    let e = root.labels("000004").unwrap_err().to_string();
    assert!(e.contains("000004.txt") && e.contains("line 1"), "{e}");
    // A missing calibration and a missing image are named.
    assert!(matches!(root.calibration("000004"), Err(Error::Missing { .. })));
    std::fs::write(dir.join("image_2/000004.png"), b"not a png").unwrap();
    let e = root.frame("000004").unwrap_err().to_string();
    assert!(e.contains("000004"), "{e}");
    assert!(matches!(KittiRoot::under(&tmp("kitti-empty")).ids(), Err(Error::Missing { .. })));
}

#[test]
fn ig02_info_round_trips_and_bad_lines_are_named() {
    let mut info = BTreeMap::new();
    info.insert(
        "carsgraz_001".to_string(),
        ImageInfo {
            training: true,
            testing: false,
            cars: BTreeMap::from([
                (0, CarFlags::default()),
                (1, CarFlags { truncated: true, multiple: false, difficult: true }),
            ]),
        },
    );
    info.insert("carsgraz_002".to_string(), ImageInfo { testing: true, ..ImageInfo::default() });
    let text = ig02::write_info(&info);
    assert_eq!(ig02::parse_info(&text).unwrap(), info);
    let e = ig02::parse_info("  carsgraz_009.mask.0.png: car\n").unwrap_err();
    assert!(e.contains("line 1") && e.contains("outside"), "{e}");
    let e = ig02::parse_info(&text.replace("difficult", "shiny")).unwrap_err();
    assert!(e.contains("line 3") && e.contains("shiny"), "{e}");
}

/// A palette mask as IG02 draws it: red visible pixels, green occluded.
fn mask(w: u32, h: u32, red: [u32; 4], green: [u32; 4]) -> RgbImage {
    let inside = |r: [u32; 4], x: u32, y: u32| x >= r[0] && x < r[2] && y >= r[1] && y < r[3];
    RgbImage::from_fn(w, h, |x, y| {
        if inside(red, x, y) {
            Rgb([255, 0, 0])
        } else if inside(green, x, y) {
            Rgb([0, 255, 0])
        } else {
            Rgb([0, 0, 0])
        }
    })
}

#[test]
fn ig02_masks_give_car_and_void_pixels() {
    let dir = tmp("ig02");
    std::fs::create_dir_all(dir.join("cars")).unwrap();
    RgbImage::from_pixel(20, 10, Rgb([100, 110, 120]))
        .save(dir.join("cars/carsgraz_001.image.png"))
        .unwrap();
    // Car 0 at x 2..8 with its occluded part x 8..10; car 1 at x 9..15 —
    // its visible pixels win over car 0's occluded part at x = 9.
    mask(20, 10, [2, 0, 8, 10], [8, 0, 10, 10])
        .save(dir.join("cars/carsgraz_001.mask.0.png"))
        .unwrap();
    mask(20, 10, [9, 0, 15, 10], [0, 0, 0, 0])
        .save(dir.join("cars/carsgraz_001.mask.1.png"))
        .unwrap();
    std::fs::write(dir.join("cars_val.txt"), "carsgraz_001\n").unwrap();
    let info = ImageInfo {
        training: true,
        testing: true,
        cars: BTreeMap::from([(1, CarFlags { truncated: true, ..CarFlags::default() })]),
    };
    std::fs::write(
        dir.join("cars_info.txt"),
        ig02::write_info(&BTreeMap::from([("carsgraz_001".to_string(), info)])),
    )
    .unwrap();
    let root = Ig02Root::new(&dir);
    assert_eq!(root.split("cars_val.txt").unwrap(), ["carsgraz_001"]);
    let all = root.info().unwrap();
    let img = root.load("carsgraz_001", all.get("carsgraz_001")).unwrap();
    let row: Vec<u8> = (0..20).map(|x| u8::from(img.car[x]) + 2 * u8::from(img.void[x])).collect();
    assert_eq!(row, [0, 0, 1, 1, 1, 1, 1, 1, 2, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0]);
    assert_eq!(img.cars.len(), 2);
    assert!(img.cars[1].2.truncated && !img.cars[0].2.truncated);
    assert_eq!(img.car_box(&img.cars[1].1), Some([9.0, 0.0, 14.0, 9.0]));
    // A mask of another size, a list naming a missing image.
    mask(19, 10, [0; 4], [0; 4]).save(dir.join("cars/carsgraz_001.mask.2.png")).unwrap();
    assert!(matches!(root.load("carsgraz_001", None), Err(Error::SizeMismatch { .. })));
    std::fs::write(dir.join("cars_train.txt"), "carsgraz_001\ncarsgraz_404\n").unwrap();
    let e = root.split("cars_train.txt").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("carsgraz_404"), "{e}");
}

#[test]
fn stanford_poses_and_devkit_boxes_round_trip() {
    let pose = |a: f64| CarPose3d {
        azimuth: a,
        elevation: 0.2,
        theta: 0.01,
        distance: 2.5,
        f: 336.4,
        u: 27.0,
        v: -28.0,
        model_id: "8b722405131e569db927782fc69a1fbb".into(),
    };
    let poses = BTreeMap::from([
        ("00001.jpg".to_string(), pose(1.18)),
        ("00002.jpg".to_string(), pose(-0.3)),
    ]);
    let bytes = stanford3d::write_poses(&poses).unwrap();
    assert_eq!(stanford3d::parse_poses(&bytes).unwrap(), poses);
    assert!(stanford3d::parse_poses(b"\x80\x04not a pickle").is_err());
    assert!(stanford3d::parse_poses(&bytes[..bytes.len() / 2]).is_err(), "a truncated pickle");
    let mut bad = poses.clone();
    bad.get_mut("00001.jpg").unwrap().azimuth = f64::NAN;
    let e = stanford3d::parse_poses(&stanford3d::write_poses(&bad).unwrap()).unwrap_err();
    assert!(e.contains("00001.jpg") && e.contains("azimuth"), "{e}");
    // The devkit's struct array, written by our MAT writer.
    let anno = |x1: f64, name: &str| {
        vec![
            ("bbox_x1", MatValue::scalar(x1)),
            ("bbox_y1", MatValue::scalar(5.0)),
            ("bbox_x2", MatValue::scalar(200.0)),
            ("bbox_y2", MatValue::scalar(90.0)),
            ("class", MatValue::scalar(14.0)),
            ("fname", MatValue::text(name)),
        ]
    };
    let annos = MatValue::struct_row(vec![anno(39.0, "00001.jpg"), anno(1.0, "00002.jpg")]);
    let boxes = stanford3d::parse_devkit(&write_mat(&[("annotations", &annos)], true)).unwrap();
    assert_eq!(boxes["00001.jpg"].bbox, [39.0, 5.0, 200.0, 90.0]);
    assert_eq!(boxes["00002.jpg"].class, 14);
    let inverted = MatValue::struct_row(vec![anno(300.0, "00003.jpg")]);
    let e = stanford3d::parse_devkit(&write_mat(&[("annotations", &inverted)], false)).unwrap_err();
    assert!(e.contains("00003.jpg") && e.contains("inverted"), "{e}");
    assert!(stanford3d::parse_devkit(&write_mat(&[("other", &annos)], false)).is_err());
}

/// Corner errors (pixels) between KITTI's projection of a car's 3-D box by
/// `P2` and our camera's projection of the same box at the converted pose.
fn corner_errors(o: &KittiObject, c: &Calibration) -> Vec<f64> {
    let cam = c.camera(2, 1242, 375).unwrap();
    let pose = o.pose(c, 2);
    o.corners()
        .iter()
        .zip(o.model_corners())
        .map(|(&k, m)| {
            let theirs = c.project(2, k).unwrap();
            let ours = cam.project(m, &pose).unwrap();
            (ours.x - theirs[0]).hypot(ours.y - theirs[1])
        })
        .collect()
}

#[test]
fn kitti_objects_convert_to_poses_and_back() {
    let c = calibration();
    let t = c.offset(2);
    assert!((t[0] - 45.75831 / 707.0493).abs() < 1e-12 && t[1] == 0.0 && t[2] == 0.0);
    for (x, z, ry) in [(-6.0, 12.0, 0.4), (0.5, 30.0, -2.9), (9.0, 45.0, 1.57), (-1.0, 5.0, 3.1)] {
        let o = KittiObject { location: [x, 1.65, z], rotation_y: ry, ..car([0.0; 4], 0.0, 0) };
        let pose = o.pose(&c, 2);
        // The azimuth is KITTI's α of the centre as camera 2 sees it.
        let ctr = o.centre_in(&c, 2);
        let alpha = ry - ctr.x.atan2(ctr.z);
        assert!((pose.azimuth - alpha).sin().abs() < 1e-12 && (pose.azimuth - alpha).cos() > 0.0);
        assert!((pose.depth - ctr.x.hypot(ctr.z)).abs() < 1e-12);
        assert!((pose.elevation - (1.65 - 0.75)).abs() < 1e-12, "camera above the car's centre");
        let back = KittiObject::from_pose(ObjectType::Car, o.dimensions, &pose, &c, 2);
        for i in 0..3 {
            assert!((back.location[i] - o.location[i]).abs() < 1e-9, "{back:?} vs {o:?}");
        }
        assert!((back.rotation_y - ry).sin().abs() < 1e-12 && (back.rotation_y - ry).cos() > 0.0);
        assert!(back.bbox[2] > back.bbox[0] && back.bbox[3] > back.bbox[1]);
    }
    // A car whose centre is on camera 2's optical axis projects exactly as
    // KITTI projects it; off the axis the paper's image shift departs from
    // the real camera's turn: about tan²(14°) = 6 % of the car's size for
    // a car 14° off the axis.
    let on_axis =
        KittiObject { location: [-t[0], 0.75, 15.0], rotation_y: 0.7, ..car([0.0; 4], 0.0, 0) };
    let e = corner_errors(&on_axis, &c);
    assert!(e.iter().all(|&x| x < 1e-6), "{e:?}");
    let off_axis =
        KittiObject { location: [5.0, 1.65, 20.0], rotation_y: 0.7, ..car([0.0; 4], 0.0, 0) };
    let e = corner_errors(&off_axis, &c);
    let size = 707.0 * 3.9 / 20.0;
    let worst = e.iter().copied().fold(0.0, f64::max);
    assert!(
        worst > 0.05 && worst < 0.08 * size,
        "worst corner error {worst} px of a {size} px car"
    );
    // Through a virtual camera turned towards the car, the paper's
    // projection is exact wherever the car is: 35° off the axis, near,
    // below the horizon.
    for o in [
        off_axis,
        on_axis,
        KittiObject { location: [-14.0, 1.7, 20.0], rotation_y: -2.2, ..car([0.0; 4], 0.0, 0) },
        KittiObject { location: [3.0, 1.8, 5.0], rotation_y: 1.9, ..car([0.0; 4], 0.0, 0) },
    ] {
        let (view, pose) = o.turned_view(&c, 2, 1242, 375).unwrap();
        for (&k, m) in o.corners().iter().zip(o.model_corners()) {
            let theirs = c.project(2, k).unwrap();
            let ours = view.to_real(view.view().project(m, &pose).unwrap()).unwrap();
            let e = (ours.x - theirs[0]).hypot(ours.y - theirs[1]);
            assert!(e < 1e-6, "{o:?}: corner off by {e} px");
        }
    }
}

/// The committed KITTI sample (`fixtures/kitti`): four frames read with
/// their labels and calibrations, 12 Easy cars, each converted to a pose
/// whose projected 3-D box covers its 2-D label box — closely near the
/// optical axis, less so at the border, where the paper's image shift
/// stretches the car (docs/datasets.md).
#[test]
fn the_embedded_kitti_sample_reads() {
    let root = KittiRoot::under(&crate::fixture("../kitti"));
    let ids = root.ids().unwrap();
    assert_eq!(ids, ["000010", "000025", "000031", "000038"]);
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    let mut overlaps = Vec::new();
    for id in &ids {
        let f = root.frame(id).unwrap();
        assert_eq!(f.image.dimensions(), (1242, 375));
        let k = f.calibration.intrinsics(2);
        assert!((k.fx - 721.5377).abs() < 1e-9 && (k.cx - 609.5593).abs() < 1e-9);
        let cam = f.calibration.camera(2, 1242, 375).unwrap();
        for o in &f.objects {
            *count.entry(o.kind.name()).or_default() += 1;
            if o.kind != ObjectType::Car || !o.fits(Difficulty::Easy) {
                continue;
            }
            let pose = o.pose(&f.calibration, 2);
            assert!((4.0..60.0).contains(&pose.depth), "{id}: depth {}", pose.depth);
            let px: Vec<_> =
                o.model_corners().iter().filter_map(|&m| cam.project(m, &pose)).collect();
            let (x0, x1) =
                px.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
            let (y0, y1) =
                px.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
            let ov = datasets_iou([x0, y0, x1, y1], o.bbox);
            assert!(
                ov > 0.6,
                "{id}: projected box {:?} vs label {:?} (IoU {ov:.2})",
                [x0, y0, x1, y1],
                o.bbox
            );
            overlaps.push(ov);
        }
    }
    assert_eq!(overlaps.len(), 12);
    overlaps.sort_by(f64::total_cmp);
    assert!(overlaps[6] > 0.85, "median IoU {:.3} ({overlaps:?})", overlaps[6]);
    let want = BTreeMap::from([
        ("Car", 28),
        ("Cyclist", 1),
        ("DontCare", 11),
        ("Pedestrian", 1),
        ("Truck", 1),
        ("Van", 2),
    ]);
    assert_eq!(count, want);
}

fn datasets_iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let i = iw * ih;
    i / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i)
}

#[test]
fn stanford_azimuths_convert_to_the_papers() {
    let pose = |deg: f64| CarPose3d {
        azimuth: deg.to_radians(),
        elevation: 0.1,
        theta: 0.0,
        distance: 1.0,
        f: 300.0,
        u: 0.0,
        v: 0.0,
        model_id: String::new(),
    };
    // Side view front left → the paper's 180°; frontal stays frontal; side
    // view front right → 0°; rear → −90°.
    for (st, ours) in [(0.0, 180.0), (90.0, 90.0), (180.0, 0.0), (270.0, -90.0), (62.7, 117.3)] {
        let a = pose(st).paper_azimuth().to_degrees();
        assert!((a - ours).abs() < 1e-9 || (a - ours).abs() > 359.999, "{st} → {a}, want {ours}");
    }
}
