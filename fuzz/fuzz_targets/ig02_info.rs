//! Fuzz target: the IG02 `cars_info.txt` parser must return Ok or a
//! message, never panic; what it accepts round-trips through the writer.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(info) = datasets::ig02::parse_info(&text) {
        let again = datasets::ig02::parse_info(&datasets::ig02::write_info(&info));
        assert_eq!(again.as_ref().ok(), Some(&info));
    }
});
