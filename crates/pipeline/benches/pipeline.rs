//! Criterion benchmarks of the pipeline (to come with pose inference).
#![allow(missing_docs)]
fn main() {}
