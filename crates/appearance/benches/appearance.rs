//! Criterion benchmark placeholder, filled below.
#![allow(missing_docs)]
fn main() {}
