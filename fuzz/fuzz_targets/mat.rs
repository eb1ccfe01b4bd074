//! Fuzz target: the MAT level-5 reader and the PASCAL3D+ / SBD decoders on
//! top of it must return Ok or a typed error, never panic or run away.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = datasets::mat::read_mat(data);
    let _ = datasets::P3dRecord::from_mat(data, std::path::Path::new("fuzz.mat"));
});
