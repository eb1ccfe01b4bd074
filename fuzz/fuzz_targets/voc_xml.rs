//! Fuzz target: the VOC annotation parser must return Ok or a typed error,
//! never panic; what it accepts must survive a write/parse round trip.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = std::path::Path::new("fuzz.xml");
    if let Ok(a) = datasets::voc::VocAnnotation::parse(&text, path) {
        let b = datasets::voc::VocAnnotation::parse(&a.to_xml(), path).expect("own output parses");
        assert_eq!(a.objects.len(), b.objects.len());
    }
});
