//! Binary energies and their exact minimisation by graph cut.
//!
//! [`BinaryEnergy`] holds unary costs per site and submodular pairwise
//! terms (Potts weights or general 2×2 tables); every term is validated when
//! it is added, so NaN and non-submodular terms are errors, not wrong
//! answers. [`BinaryEnergy::minimize`] reduces the energy to an s-t cut
//! (Kolmogorov & Zabih, PAMI 2004) through the [`StGraph`] trait and
//! returns the minimising [`Labeling`] with its energy.
//!
//! This crate knows no images, no geometry and no concrete solver: the
//! `maxflow` crate implements [`StGraph`] with Boykov–Kolmogorov.
//!
//! # Example
//!
//! A tiny solver that tries every cut stands in for a real max-flow here.
//!
//! ```
//! use crf_core::{BinaryEnergy, StGraph};
//!
//! /// Brute-force min cut over at most a handful of nodes.
//! #[derive(Default)]
//! struct Brute { n: usize, t: Vec<(f64, f64)>, e: Vec<(usize, usize, f64, f64)>, best: u32 }
//! impl StGraph for Brute {
//!     fn reset(&mut self, n: usize) { *self = Brute { n, t: vec![(0.0, 0.0); n], ..Default::default() } }
//!     fn add_tweights(&mut self, i: usize, s: f64, t: f64) { self.t[i].0 += s; self.t[i].1 += t; }
//!     fn add_edge(&mut self, i: usize, j: usize, c: f64, r: f64) { self.e.push((i, j, c, r)); }
//!     fn maxflow(&mut self) -> f64 {
//!         let cut = |m: u32| {
//!             let sink = |i: usize| m >> i & 1 == 1;
//!             let mut c: f64 = (0..self.n).map(|i| if sink(i) { self.t[i].0 } else { self.t[i].1 }).sum();
//!             for &(i, j, f, r) in &self.e {
//!                 if !sink(i) && sink(j) { c += f }
//!                 if sink(i) && !sink(j) { c += r }
//!             }
//!             c
//!         };
//!         self.best = (0..1u32 << self.n).min_by(|&a, &b| cut(a).total_cmp(&cut(b))).unwrap_or(0);
//!         cut(self.best)
//!     }
//!     fn is_sink(&self, i: usize) -> bool { self.best >> i & 1 == 1 }
//! }
//!
//! let mut e = BinaryEnergy::new(3);
//! e.add_unary(0, 0.0, 5.0)?;   // site 0 prefers label 0
//! e.add_unary(2, 4.0, 0.0)?;   // site 2 prefers label 1
//! e.add_potts(0, 1, 1.0)?;
//! e.add_potts(1, 2, 2.0)?;     // site 1 follows the stronger neighbour
//! let min = e.minimize(&mut Brute::default())?;
//! assert_eq!(min.labeling.as_slice(), &[false, true, true]);
//! assert_eq!(min.energy, 1.0);
//! # Ok::<(), crf_core::Error>(())
//! ```

mod energy;
mod error;
mod graph;

pub use energy::{BinaryEnergy, Labeling, MinimizeInfo, Minimum, PairTerm, Pairwise};
pub use error::{Error, Result};
pub use graph::StGraph;
