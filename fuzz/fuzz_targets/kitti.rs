//! Fuzz target: the KITTI label and calibration parsers must return Ok or
//! a message, never panic; accepted labels and calibrations must parse
//! again from what the writers make of them.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(objects) = datasets::kitti::parse_labels(&text) {
        let again = datasets::kitti::parse_labels(&datasets::kitti::write_labels(&objects));
        assert_eq!(again.map(|o| o.len()), Ok(objects.len()));
    }
    if let Ok(c) = datasets::kitti::parse_calibration(&text) {
        let text = datasets::kitti::write_calibration(&c);
        assert!(datasets::kitti::parse_calibration(&text).is_ok());
    }
});
