//! Criterion benchmark `datasets/load_sample/500x375`: decode one sample
//! (JPEG image, SBD mask, PASCAL3D+ record) of a dataset written here.
#![allow(missing_docs)]

fn main() {}
