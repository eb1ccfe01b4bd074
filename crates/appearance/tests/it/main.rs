//! Integration tests of appearance.
#![allow(clippy::unwrap_used)]
