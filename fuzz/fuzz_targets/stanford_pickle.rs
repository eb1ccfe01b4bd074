//! Fuzz target: the Stanford-Cars-3D pose pickle and devkit MAT parsers
//! must return Ok or a message on any bytes, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(poses) = datasets::stanford3d::parse_poses(data) {
        let bytes = datasets::stanford3d::write_poses(&poses).expect("own poses encode");
        assert_eq!(datasets::stanford3d::parse_poses(&bytes).map(|p| p.len()), Ok(poses.len()));
    }
    let _ = datasets::stanford3d::parse_devkit(data);
});
