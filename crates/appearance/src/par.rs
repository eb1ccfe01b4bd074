//! In-order maps, over rayon's pool with the `parallel` feature: the
//! result is the sequential one whatever the thread count.

/// `(0..n).map(job)`, collected in order.
pub(crate) fn map_range<T: Send>(n: usize, job: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(job).collect()
    }
    #[cfg(not(feature = "parallel"))]
    (0..n).map(job).collect()
}

/// `items.iter().enumerate().map(job)`, collected in order.
pub(crate) fn map<T: Sync, U: Send>(
    items: &[T],
    job: impl Fn(usize, &T) -> U + Sync + Send,
) -> Vec<U> {
    map_range(items.len(), |i| job(i, &items[i]))
}
