//! The sampling's seeded generator: `rand_xoshiro`'s SplitMix64 (Steele,
//! Lea & Flood 2014) with the draws BCFW needs; its state is one `u64`, so
//! it fits in a checkpoint (written as `{"state": …}`, as before).

use rand_core::{Rng as _, SeedableRng};
use serde::{Deserialize, Serialize};

/// The generator, serialised as its state.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "State", into = "State")]
pub(crate) struct SplitMix64(rand_xoshiro::SplitMix64);

/// What a checkpoint stores.
#[derive(Serialize, Deserialize)]
struct State {
    state: u64,
}

impl From<State> for SplitMix64 {
    fn from(s: State) -> Self {
        SplitMix64::new(s.state)
    }
}

impl From<SplitMix64> for State {
    fn from(r: SplitMix64) -> Self {
        State { state: u64::from_le_bytes(r.0.state()) }
    }
}

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64(rand_xoshiro::SplitMix64::seed_from_u64(seed))
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `0..n` (Lemire's multiply-shift with rejection).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        loop {
            let m = (self.next_u64() as u128) * (n as u128);
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                return (m >> 64) as usize;
            }
        }
    }

    /// Fisher–Yates shuffle.
    pub(crate) fn shuffle(&mut self, v: &mut [usize]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}
