//! Integration tests of datasets: files written by scipy (an independent
//! writer), round trips of every format through a written dataset, and
//! typed errors for broken ones.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use datasets::mat::{read_mat, MatValue};
use datasets::{
    check, object3d, paper_split, pascal3d, sbd, voc, write_dataset, DatasetRoots, Error,
    ImageEncoding, P3dRecord, PoseConversion, Sample, Split, WriteParams,
};
use geometry::Pose;
use image::{Rgb, RgbImage};

pub(crate) fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/datasets").join(name)
}

/// A fresh temporary folder for one test.
pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("datasets-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn scipy_pascal3d_records_read_compressed_or_not() {
    for name in ["p3d_record_raw.mat", "p3d_record_z.mat"] {
        let r = P3dRecord::read(&fixture(name)).unwrap();
        assert_eq!((r.width, r.height), (500, 375), "{name}");
        assert_eq!(r.filename, "2008_000027.jpg");
        assert_eq!(r.objects.len(), 2);
        let car = &r.objects[0];
        assert_eq!(car.class, "car");
        assert_eq!(car.bbox, [12.0, 40.0, 300.0, 281.0]);
        assert!(car.occluded && !car.truncated && !car.difficult);
        assert_eq!(car.cad_index, Some(3));
        let vp = car.viewpoint.unwrap();
        assert_eq!((vp.azimuth, vp.elevation, vp.theta, vp.distance), (212.5, 8.25, -3.5, 5.75));
        assert_eq!((vp.px, vp.py, vp.viewport, vp.focal), (160.5, 150.25, 2000.0, 1.0));
        assert!(vp.is_fine());
        let person = &r.objects[1];
        assert_eq!(person.class, "person");
        assert!(person.viewpoint.is_none() && person.cad_index.is_none());
        assert!(person.truncated && person.difficult);
    }
    let c = P3dRecord::read(&fixture("p3d_record_coarse.mat")).unwrap();
    assert!(!c.objects[0].viewpoint.unwrap().is_fine());
}

#[test]
fn scipy_sbd_files_read() {
    for name in ["sbd_cls_raw.mat", "sbd_cls_z.mat"] {
        let m = sbd::read_cls(&fixture(name)).unwrap();
        assert_eq!((m.width, m.height), (9, 7));
        for y in 0..7 {
            for x in 0..9 {
                let want = if (2..5).contains(&y) && (3..8).contains(&x) {
                    7
                } else if (x, y) == (0, 0) {
                    15
                } else {
                    0
                };
                assert_eq!(m.labels[y * 9 + x], want, "{name} ({x},{y})");
            }
        }
        // The Boundaries are sparse logical arrays in a 20×1 cell.
        let vars = read_mat(&std::fs::read(fixture(name)).unwrap()).unwrap();
        let b = vars[0].1.field("Boundaries").unwrap();
        let MatValue::Cell { dims, items } = b else { panic!("{}", b.kind()) };
        assert_eq!(dims, &vec![20, 1]);
        let MatValue::Sparse { rows, col_starts, logical, .. } = &items[6] else { panic!() };
        assert!(*logical);
        assert_eq!(rows.len(), 5);
        assert_eq!(col_starts.len(), 10);
    }
    let inst = sbd::read_inst(&fixture("sbd_inst_z.mat")).unwrap();
    assert_eq!(inst.labels[2 * 9 + 3], 1);
    assert_eq!(inst.labels[0], 2);
}

#[test]
fn scipy_numeric_types_convert() {
    let vars = read_mat(&std::fs::read(fixture("numeric_types.mat")).unwrap()).unwrap();
    let get = |n: &str| &vars.iter().find(|(k, _)| k == n).unwrap().1;
    // Column-major: [[1.5, -2], [3.25, 4]] is stored 1.5, 3.25, -2, 4.
    assert_eq!(get("d").numbers().unwrap(), &[1.5, 3.25, -2.0, 4.0]);
    assert_eq!(get("i8").numbers().unwrap(), &[-3.0, 4.0]);
    assert_eq!(get("u16").as_scalar(), Some(65535.0));
    assert_eq!(get("i64").as_scalar(), Some(-(2f64.powi(40))));
    assert_eq!(get("f32").as_scalar(), Some(0.5));
    assert!(matches!(get("b"), MatValue::Numeric { logical: true, .. }));
    assert_eq!(get("s").as_str(), Some("héllo"));
    let MatValue::Cell { items, .. } = get("c") else { panic!() };
    assert_eq!(items[1].as_str(), Some("two"));
    assert_eq!(get("z").as_scalar(), Some(1.0), "the real part of a complex number");
}

/// Samples with content, masks and poses that differ, for the round trip.
fn samples(prefix: &str, n: usize) -> Vec<Sample> {
    (0..n)
        .map(|k| {
            let (w, h) = (64 + 8 * k as u32, 48);
            let image = RgbImage::from_fn(w, h, |x, y| {
                Rgb([(x * 3 + k as u32) as u8, (y * 5) as u8, ((x ^ y) * 7) as u8])
            });
            let (x0, y0, x1, y1) = (10 + k, 12, 40 + k, 30);
            let mask = (0..(w * h) as usize)
                .map(|i| {
                    let (x, y) = (i % w as usize, i / w as usize);
                    (x0..=x1).contains(&x) && (y0..=y1).contains(&y)
                })
                .collect();
            Sample {
                id: format!("{prefix}_{k:06}"),
                image,
                mask,
                pose: Pose {
                    azimuth: Pose::wrap_angle(0.7 * k as f64 - 2.0),
                    elevation: 0.5 + 0.3 * k as f64,
                    tilt: 0.0,
                    depth: 6.0 + k as f64,
                    u: 0.02 * k as f64 - 0.03,
                    v: -0.01 * k as f64,
                },
                bbox: [x0 as f64, y0 as f64, x1 as f64, y1 as f64],
                truncated: k % 2 == 1,
                occluded: k % 3 == 1,
                difficult: false,
            }
        })
        .collect()
}

fn assert_same(a: &Sample, b: &Sample, exact_image: bool) {
    assert_eq!(a.id, b.id);
    assert_eq!(a.mask, b.mask, "{}", a.id);
    assert_eq!(a.bbox, b.bbox);
    assert_eq!((a.truncated, a.occluded, a.difficult), (b.truncated, b.occluded, b.difficult));
    let d = a
        .pose
        .to_array()
        .iter()
        .zip(b.pose.to_array())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-9, "{:?} vs {:?}", a.pose, b.pose);
    if exact_image {
        assert_eq!(a.image, b.image);
    } else {
        assert_eq!(a.image.dimensions(), b.image.dimensions());
        let err: f64 = a
            .image
            .as_raw()
            .iter()
            .zip(b.image.as_raw())
            .map(|(&p, &q)| (p as f64 - q as f64).abs())
            .sum::<f64>()
            / a.image.as_raw().len() as f64;
        assert!(err < 12.0, "JPEG error {err}");
    }
}

#[test]
fn a_written_dataset_reads_back_the_same_samples() {
    let dir = tmp("roundtrip");
    let (train, val) = (samples("2008", 4), samples("2009", 3));
    let mesh = geometry::TriMesh::from_obj_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let roots = write_dataset(&dir, &train, &val, Some(&mesh), &WriteParams::default()).unwrap();
    assert_eq!(roots, DatasetRoots::under(&dir));
    let conv = PoseConversion::default();
    for (split, want) in [(Split::Train, &train), (Split::Val, &val)] {
        let (refs, counts) = paper_split(&roots, split, &conv).unwrap();
        assert_eq!(counts.in_sbd, want.len(), "{counts:?}");
        assert_eq!(counts.listed, want.len());
        for (r, s) in refs.iter().zip(want.iter()) {
            assert_same(&r.load().unwrap(), s, true);
        }
    }
    assert!(check(&roots, &conv).is_empty(), "{:?}", check(&roots, &conv));
    // Every format on its own: the VOC palette PNG, the XML, the lists.
    let voc_mask =
        voc::LabelMap::read_png(&roots.voc.join("SegmentationClass").join("2008_000001.png"))
            .unwrap();
    assert_eq!(
        voc_mask.labels.iter().filter(|&&l| l == voc::CAR).count(),
        train[1].mask.iter().filter(|&&m| m).count()
    );
    let ann =
        voc::VocAnnotation::read(&roots.voc.join("Annotations").join("2008_000001.xml")).unwrap();
    assert_eq!(ann.objects[0].bbox, [12.0, 13.0, 42.0, 31.0], "1-based in the file");
    let lists = voc::read_list(&roots.voc.join("ImageSets/Main/car_val.txt"), true).unwrap();
    assert_eq!(lists.len(), 3);
    assert_eq!(roots.read_cad(1).unwrap(), mesh);
    assert!(matches!(roots.read_cad(2), Err(Error::Missing { .. })));
    // project_3d with the written viewpoint puts the object's origin where
    // the paper's camera does.
    let rec =
        P3dRecord::read(&roots.pascal3d.join("Annotations/car_pascal/2008_000002.mat")).unwrap();
    let vp = rec.objects[0].viewpoint.unwrap();
    let o = pascal3d::project_3d(&[glam::DVec3::ZERO], &vp).unwrap()[0];
    let cam = geometry::Camera::new(rec.width, rec.height).unwrap();
    let ours = cam.project(glam::DVec3::ZERO, &train[2].pose).unwrap();
    assert!((ours - (o - glam::DVec2::splat(0.5))).length() < 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn jpeg_images_round_trip_within_compression_error() {
    let dir = tmp("jpeg");
    let train = samples("2010", 2);
    let params = WriteParams { images: ImageEncoding::Jpeg(95), ..WriteParams::default() };
    let roots = write_dataset(&dir, &train, &[], None, &params).unwrap();
    let (refs, _) = paper_split(&roots, Split::Train, &PoseConversion::default()).unwrap();
    assert!(refs[0].image_path.extension().unwrap() == "jpg");
    for (r, s) in refs.iter().zip(&train) {
        assert_same(&r.load().unwrap(), s, false);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_filter_drops_what_the_paper_drops() {
    let dir = tmp("filter");
    let train = samples("2011", 5);
    let roots = write_dataset(&dir, &train, &[], None, &WriteParams::default()).unwrap();
    // 2011_000000: a second car; 2011_000001: coarse viewpoint only;
    // 2011_000002: not in SBD's lists; 2011_000003: flag −1.
    let rp = |id: &str| roots.pascal3d.join("Annotations/car_pascal").join(format!("{id}.mat"));
    let mut r = P3dRecord::read(&rp("2011_000000")).unwrap();
    r.objects.push(r.objects[0].clone());
    std::fs::write(rp("2011_000000"), r.to_mat()).unwrap();
    let mut r = P3dRecord::read(&rp("2011_000001")).unwrap();
    r.objects[0].viewpoint.as_mut().unwrap().distance = 0.0;
    std::fs::write(rp("2011_000001"), r.to_mat()).unwrap();
    std::fs::write(
        roots.sbd.join("train.txt"),
        "2011_000000\n2011_000001\n2011_000003\n2011_000004\n",
    )
    .unwrap();
    std::fs::write(
        roots.voc.join("ImageSets/Main/car_train.txt"),
        "2011_000000  1\n2011_000001  1\n2011_000002  1\n2011_000003 -1\n2011_000004  1\n2011_000099  0\n",
    )
    .unwrap();
    let (refs, c) = paper_split(&roots, Split::Train, &PoseConversion::default()).unwrap();
    assert_eq!(refs.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), vec!["2011_000004"]);
    assert_eq!(
        (c.listed, c.with_record, c.one_car, c.fine_viewpoint, c.in_sbd),
        (4, 4, 3, 2, 1),
        "{c:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn broken_datasets_give_typed_errors_naming_the_file() {
    let dir = tmp("broken");
    let train = samples("2012", 3);
    let roots = write_dataset(&dir, &train, &[], None, &WriteParams::default()).unwrap();
    let conv = PoseConversion::default();
    // A truncated record.
    let rp = roots.pascal3d.join("Annotations/car_pascal/2012_000000.mat");
    let bytes = std::fs::read(&rp).unwrap();
    std::fs::write(&rp, &bytes[..bytes.len() / 2]).unwrap();
    let e = paper_split(&roots, Split::Train, &conv).unwrap_err();
    assert!(matches!(e, Error::Mat { .. }) && e.to_string().contains("2012_000000.mat"), "{e}");
    std::fs::write(&rp, &bytes).unwrap();
    // A mask of another size than its image.
    let small = voc::LabelMap { width: 5, height: 5, labels: vec![7; 25] };
    let cp = roots.sbd.join("cls/2012_000001.mat");
    std::fs::write(&cp, sbd::cls_mat(&small)).unwrap();
    let (refs, _) = paper_split(&roots, Split::Train, &conv).unwrap();
    let e = refs[1].load().unwrap_err();
    assert!(
        matches!(e, Error::SizeMismatch { .. }) && e.to_string().contains("2012_000001.mat"),
        "{e}"
    );
    // A listed id without an image, and a field of the wrong type.
    std::fs::remove_file(roots.voc.join("JPEGImages/2012_000002.png")).unwrap();
    let rec = MatValue::record(vec![
        ("imgsize", MatValue::doubles(vec![1, 3], vec![64.0, 48.0, 3.0])),
        (
            "objects",
            MatValue::struct_row(vec![vec![
                ("class", MatValue::text("car")),
                ("bbox", MatValue::text("oops")),
            ]]),
        ),
    ]);
    let wrong = roots.pascal3d.join("Annotations/car_pascal/2012_000000.mat");
    std::fs::write(&wrong, datasets::mat::write_mat(&[("record", &rec)], false)).unwrap();
    let e = P3dRecord::read(&wrong).unwrap_err();
    assert!(matches!(e, Error::Format { .. }) && e.to_string().contains("bbox"), "{e}");
    // `check` lists all three problems.
    let problems = check(&roots, &conv);
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(problems.iter().any(|p| p.path.to_string_lossy().contains("JPEGImages/2012_000002.")));
    assert!(problems.iter().any(|p| p.path.ends_with("2012_000001.mat")));
    // A missing folder.
    let none = DatasetRoots::under(&dir.join("nowhere"));
    assert!(matches!(paper_split(&none, Split::Val, &conv), Err(Error::Missing { .. })));
    assert_eq!(check(&none, &conv).len(), 1);
    // A non-VOC colour in a segmentation PNG.
    let bad_png = dir.join("bad.png");
    RgbImage::from_pixel(4, 4, Rgb([1, 2, 3])).save(&bad_png).unwrap();
    let e = voc::LabelMap::read_png(&bad_png).unwrap_err();
    assert!(e.to_string().contains("not in the VOC palette"), "{e}");
    // A list line without its flag.
    let lp = dir.join("list.txt");
    std::fs::write(&lp, "2008_000001 1\n2008_000002\n").unwrap();
    assert!(voc::read_list(&lp, true).unwrap_err().to_string().contains("line 2"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_3dobject_layout_round_trips() {
    let dir = tmp("3dobject");
    let img = RgbImage::from_fn(16, 12, |x, y| Rgb([x as u8, y as u8, 9]));
    let mask: Vec<bool> = (0..16 * 12).map(|i| i % 3 == 0).collect();
    for (i, a, h, s) in [(0, 0, 0, 0), (1, 7, 1, 2), (0, 3, 1, 0)] {
        object3d::write_view(&dir, (i, a, h, s), &img, &mask).unwrap();
    }
    let views = object3d::list(&dir).unwrap();
    assert_eq!(views.len(), 3);
    assert_eq!((views[0].instance, views[0].azimuth), (0, 0));
    assert_eq!((views[1].instance, views[1].azimuth, views[1].elevation), (0, 3, 1));
    assert_eq!((views[2].instance, views[2].azimuth, views[2].distance), (1, 7, 2));
    let (w, h, m) = object3d::read_mask(views[2].mask.as_ref().unwrap()).unwrap();
    assert_eq!((w, h), (16, 12));
    assert_eq!(m, mask);
    assert!(matches!(object3d::list(&dir.join("none")), Err(Error::Missing { .. })));
    std::fs::create_dir_all(dir.join("car/bus")).unwrap();
    assert!(matches!(object3d::list(&dir), Err(Error::Format { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

mod real;
