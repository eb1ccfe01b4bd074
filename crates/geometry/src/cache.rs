//! A bounded, thread-safe store of what a projection computes for a cell
//! before its translation.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::pose::PoseCell;

/// Values keyed by an owner's identity and a cell's azimuth, elevation,
/// tilt and depth ([`PoseCell::orientation_depth_bits`]): branch and bound
/// splits `u` and `v` under each such box, and those cells share a value.
/// Safe to share between threads (two that miss the same key both compute
/// it and get equal values). Holds at most `capacity` keys; beyond that,
/// values are computed and not kept.
///
/// # Example
/// ```
/// use geometry::{Dim, Interval, OrientationCache, PoseSpace};
///
/// let cache = OrientationCache::new(16);
/// let cell = PoseSpace::default().root();
/// let moved = cell.with(Dim::U, Interval::new(0.0, 0.1)?);
/// assert_eq!(*cache.get_or_insert(7, &cell, || 42), 42);
/// // Another u, v: the value kept for the box.
/// assert_eq!(*cache.get_or_insert(7, &moved, || 0), 42);
/// // Another owner: its own value.
/// assert_eq!(*cache.get_or_insert(8, &cell, || 1), 1);
/// assert_eq!(cache.len(), 2);
/// # Ok::<(), geometry::Error>(())
/// ```
#[derive(Debug)]
pub struct OrientationCache<V> {
    map: Mutex<HashMap<[u64; 9], Arc<V>>>,
    capacity: usize,
}

impl<V> OrientationCache<V> {
    /// An empty cache for at most `capacity` keys.
    pub fn new(capacity: usize) -> OrientationCache<V> {
        OrientationCache { map: Mutex::new(HashMap::new()), capacity }
    }

    /// Keys held.
    pub fn len(&self) -> usize {
        self.map.lock().map_or(0, |m| m.len())
    }

    /// Whether no key is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The value of `owner` for the cell's box, made by `make` (outside
    /// the lock) when it is not held.
    pub fn get_or_insert(&self, owner: u64, cell: &PoseCell, make: impl FnOnce() -> V) -> Arc<V> {
        let mut key = [0u64; 9];
        key[..8].copy_from_slice(&cell.orientation_depth_bits());
        key[8] = owner;
        if let Some(v) = self.map.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return v;
        }
        let v = Arc::new(make());
        if let Ok(mut m) = self.map.lock() {
            if m.len() < self.capacity {
                m.insert(key, v.clone());
            }
        }
        v
    }
}
