//! Integration tests of the detector: trained on synthetic scenes it finds
//! cars in new ones; its JSON round trip; files of another version or with
//! a cut template are errors; bad training data is an error.
#![allow(clippy::unwrap_used)]

use detector::{voc_overlap, Detector, DetectorImage, DetectorParams};
use synth::SceneParams;

mod view;

/// Clean 320×240 scenes (no occluders, no truncation).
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

/// Trained on synthetic scenes, the detector's best box overlaps the car on
/// new scenes far more often than chance, survives a JSON round trip, and
/// rejects a file of another version.
#[test]
fn the_detector_finds_cars_in_new_scenes() {
    let params = scene_params();
    let scenes: Vec<_> =
        (0..30u64).map(|k| synth::render_scene(&params, 500 + k).unwrap()).collect();
    let (train, test) = scenes.split_at(22);
    let imgs: Vec<DetectorImage<'_>> = train
        .iter()
        .map(|s| DetectorImage {
            image: &s.image,
            boxes: s.bbox.map(|b| b.map(f64::from)).into_iter().collect(),
            ignore: vec![],
        })
        .collect();
    let dp = DetectorParams {
        components: 2,
        hard_negative_images: 8,
        levels_per_octave: 3,
        ..DetectorParams::default()
    };
    let det = Detector::train(&imgs, &dp).unwrap();
    let mut hits = 0;
    for s in test {
        let best = det.best(&s.image).unwrap().unwrap();
        if s.bbox.map_or(0.0, |b| voc_overlap(best.bbox, b.map(f64::from))) > 0.5 {
            hits += 1;
        }
    }
    assert!(hits >= test.len() / 2, "{hits} of {} test cars found", test.len());
    // JSON round trip, same detections.
    let json = serde_json::to_string(&det).unwrap();
    let back: Detector = serde_json::from_str(&json).unwrap();
    assert_eq!(back, det);
    assert_eq!(back.detect(&test[0].image).unwrap(), det.detect(&test[0].image).unwrap());
    // Another version, a malformed template.
    let mut old = det.clone();
    old.version += 1;
    assert!(old.detect(&test[0].image).unwrap_err().to_string().contains("version"));
    let mut cut = det.clone();
    cut.components[0].weights.pop();
    assert!(cut.detect(&test[0].image).is_err());
}

#[test]
fn bad_training_data_is_an_error() {
    let img = image::RgbImage::new(64, 48);
    let none = [DetectorImage { image: &img, boxes: vec![], ignore: vec![] }];
    assert!(Detector::train(&none, &DetectorParams::default()).is_err());
    let inverted =
        [DetectorImage { image: &img, boxes: vec![[30.0, 10.0, 5.0, 40.0]], ignore: vec![] }];
    assert!(Detector::train(&inverted, &DetectorParams::default()).is_err());
    assert!(Detector::train(&[], &DetectorParams::default()).is_err());
}
