//! Fuzz target: the obj mesh parser must return Ok or a typed error, never
//! panic, and a parsed mesh must satisfy the TriMesh invariants.
#![no_main]

use geometry::{MeshFormat, TriMesh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(mesh) = TriMesh::parse(MeshFormat::Obj, text) {
            let n = mesh.vertices().len() as u32;
            assert!(mesh.triangles().iter().all(|t| t.iter().all(|&i| i < n)));
            assert!(mesh.vertices().iter().all(|v| v.is_finite()));
        }
    }
});
