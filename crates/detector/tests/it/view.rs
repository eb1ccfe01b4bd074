//! The viewpoint classifier: it learns the views of rendered cars (far
//! above chance on scenes it did not see), its sectors are the 8-way
//! classes, it survives a JSON round trip, and bad boxes, parameters and
//! files are typed errors.

use detector::{view_bin, ViewClassifier, ViewExample, ViewParams};
use image::{Rgb, RgbImage};

fn quick() -> ViewParams {
    ViewParams { iterations: 150, ..ViewParams::default() }
}

/// Sector `k` of 8 is the azimuths within 22.5° of `k·45°`, whatever turn
/// the angle is written in; a half-way angle goes to the larger sector.
#[test]
fn the_sectors_are_the_eight_way_classes() {
    for k in 0..8 {
        for delta in [-22.4, -10.0, 0.0, 10.0, 22.4] {
            for turn in [-720.0, -360.0, 0.0, 360.0] {
                let a = (45.0 * k as f64 + delta + turn).to_radians();
                assert_eq!(view_bin(a, 8), k, "{k} {delta} {turn}");
            }
        }
        assert_eq!(view_bin((45.0 * k as f64 + 22.5).to_radians(), 8), (k + 1) % 8);
    }
    assert_eq!(view_bin(-std::f64::consts::PI, 4), 2);
}

/// Trained on rendered street scenes, the classifier names the sector of
/// new scenes' cars far more often than chance (1 in 8), and its JSON
/// round trip gives the same answers.
#[test]
fn the_classifier_learns_the_views_of_rendered_cars() {
    let params = synth::SceneParams {
        width: 240,
        height: 180,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 1500,
        ..synth::SceneParams::default()
    };
    let scenes: Vec<_> = (0..64u64)
        .map(|k| synth::render_scene(&params, 900 + k).unwrap())
        .filter(|s| s.bbox.is_some())
        .collect();
    let (train, test) = scenes.split_at(scenes.len() * 3 / 4);
    let examples: Vec<ViewExample<'_>> = train
        .iter()
        .map(|s| ViewExample {
            image: &s.image,
            bbox: s.bbox.unwrap().map(f64::from),
            azimuth: s.pose.azimuth,
        })
        .collect();
    let clf = ViewClassifier::train(&examples, &quick()).unwrap();
    let mut right = 0;
    for s in test {
        let lp = clf.log_probs(&s.image, s.bbox.unwrap().map(f64::from)).unwrap();
        let total: f64 = lp.iter().map(|v| v.exp()).sum();
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        let best = (0..lp.len()).max_by(|&a, &b| lp[a].total_cmp(&lp[b])).unwrap();
        right += usize::from(best == view_bin(s.pose.azimuth, 8));
    }
    assert!(right * 8 >= test.len() * 3, "{right} of {} (chance: 1 in 8)", test.len());
    let back: ViewClassifier = serde_json::from_str(&serde_json::to_string(&clf).unwrap()).unwrap();
    assert_eq!(back, clf);
}

/// Mirroring teaches the mirrored view: every training box has its bright
/// part on the left and azimuth 0; their mirror images (bright on the
/// right) are sector 4 (`π − 0`), and new boxes of either kind get their
/// sector.
#[test]
fn mirroring_turns_a_view_into_its_mirror_view() {
    // The bright part's edge moves with `shift`; the shading down the
    // rows is the same either way round.
    let img = |left: bool, shift: u32| {
        RgbImage::from_fn(100, 60, |x, y| {
            let edge = 40 + shift;
            let bright = if left { x < edge } else { x >= 100 - edge };
            let v = if bright { 200 } else { 40 } + (y / 6) as u8;
            Rgb([v, v, v])
        })
    };
    let imgs: Vec<RgbImage> = (0..6).map(|k| img(true, 4 * k)).collect();
    let examples: Vec<ViewExample<'_>> = imgs
        .iter()
        .map(|i| ViewExample { image: i, bbox: [0.0, 0.0, 99.0, 59.0], azimuth: 0.0 })
        .collect();
    let clf = ViewClassifier::train(&examples, &quick()).unwrap();
    let best = |i: &RgbImage| {
        let lp = clf.log_probs(i, [0.0, 0.0, 99.0, 59.0]).unwrap();
        (0..lp.len()).max_by(|&a, &b| lp[a].total_cmp(&lp[b])).unwrap()
    };
    assert_eq!(best(&img(true, 10)), 0);
    assert_eq!(best(&img(false, 10)), 4);
    assert_eq!(best(&img(false, 14)), 4);
}

#[test]
fn bad_boxes_parameters_and_files_are_errors() {
    let im = RgbImage::new(50, 40);
    let ex = |b| vec![ViewExample { image: &im, bbox: b, azimuth: 0.0 }];
    for b in [[f64::NAN, 0.0, 10.0, 10.0], [10.0, 0.0, 5.0, 10.0], [60.0, 50.0, 70.0, 60.0]] {
        let e = ViewClassifier::train(&ex(b), &quick()).unwrap_err();
        assert!(e.to_string().contains("view box"), "{e}");
    }
    assert!(ViewClassifier::train(&[], &quick()).unwrap_err().to_string().contains("none"));
    let bad = ViewParams { bins: 1, ..quick() };
    assert!(ViewClassifier::train(&ex([0.0, 0.0, 49.0, 39.0]), &bad).is_err());
    let nan = vec![ViewExample { image: &im, bbox: [0.0, 0.0, 49.0, 39.0], azimuth: f64::NAN }];
    assert!(ViewClassifier::train(&nan, &quick()).unwrap_err().to_string().contains("azimuth"));
    let mut clf = ViewClassifier::train(&ex([0.0, 0.0, 49.0, 39.0]), &quick()).unwrap();
    assert!(clf.log_probs(&im, [0.0, 0.0, 49.0, 39.0]).is_ok());
    clf.version += 1;
    assert!(clf
        .log_probs(&im, [0.0, 0.0, 49.0, 39.0])
        .unwrap_err()
        .to_string()
        .contains("version"));
    clf.version -= 1;
    clf.weights[3].pop();
    assert!(clf.validate().unwrap_err().to_string().contains("rows"));
}
