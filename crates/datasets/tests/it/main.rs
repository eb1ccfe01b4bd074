//! Integration tests of datasets.
#![allow(clippy::unwrap_used)]
