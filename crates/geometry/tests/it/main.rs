//! Integration tests of the geometry crate.
#![allow(clippy::unwrap_used)]
mod meshes;
mod projection;
#[cfg(feature = "shapes")]
mod shapes;
