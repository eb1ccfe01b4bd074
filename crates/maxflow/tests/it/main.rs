//! Integration tests of the max-flow: brute force on tiny graphs, an
//! independent Edmonds–Karp on larger ones, flow = cut capacity, the
//! DIMACS reader, and the crf-core energies minimised through it.
#![allow(clippy::unwrap_used)]

mod dimacs;
mod energy;
mod flow;
mod util;
