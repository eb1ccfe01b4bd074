//! Integration tests of the pipeline.
#![allow(clippy::unwrap_used)]
