//! Dense vector kernels with several accumulators.
//!
//! A plain `iter().sum()` adds into one register, so every addition waits
//! for the previous one (4 cycles): a 640-long dot product costs ~2 500
//! cycles. Eight independent partial sums let the additions overlap. The
//! summation order is fixed, so results are deterministic.

const LANES: usize = 8;

/// Views a slice of length 8 as an array (`chunks_exact(LANES)` chunks).
#[inline(always)]
fn lanes(x: &[f64]) -> &[f64; LANES] {
    x.try_into().expect("chunks_exact yields LANES elements")
}

/// `Σ a_j·b_j`.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; LANES];
    let tail = dot_acc(a, b, &mut acc);
    reduce(acc) + tail
}

/// `Σ a_j·b_j` over the chunks of `mask` (see `support`): the same value,
/// bit for bit, as [`dot`] when the skipped chunks of `b` are zero.
#[inline]
pub(crate) fn dot_masked(a: &[f64], b: &[f64], mask: &[u64]) -> f64 {
    let mut acc = [0.0f64; LANES];
    let mut tail = 0.0;
    for r in crate::support::ranges(mask, a.len().min(b.len())) {
        tail += dot_acc(&a[r.clone()], &b[r], &mut acc);
    }
    reduce(acc) + tail
}

/// Adds `a_j·b_j` into the lanes (whole groups of `LANES`) and returns the
/// sum of the leftover products.
#[inline]
fn dot_acc(a: &[f64], b: &[f64], acc: &mut [f64; LANES]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let ca = a.chunks_exact(LANES);
    let cb = b.chunks_exact(LANES);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        let (x, y) = (lanes(x), lanes(y));
        for k in 0..LANES {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    tail
}

/// Accumulator of `(Σ w_j·d_j, Σ d_j²)` with `d_j = u_j − s·v_j` over
/// several pieces (chunks),
/// in the order a single sweep would add them. Four lanes: eight would
/// need more registers than SSE2 has and the loop would not vectorise.
#[derive(Default)]
pub(crate) struct DiffAcc {
    num: [f64; 4],
    den: [f64; 4],
    tn: f64,
    td: f64,
}

impl DiffAcc {
    /// Adds one piece (a whole number of lanes, except possibly the last).
    #[inline]
    pub(crate) fn add(&mut self, w: &[f64], u: &[f64], v: &[f64], s: f64) {
        const L: usize = 4;
        let n = w.len().min(u.len()).min(v.len());
        let (w, u, v) = (&w[..n], &u[..n], &v[..n]);
        let (cw, cu, cv) = (w.chunks_exact(L), u.chunks_exact(L), v.chunks_exact(L));
        let (rw, ru, rv) = (cw.remainder(), cu.remainder(), cv.remainder());
        for ((w, u), v) in cw.zip(cu).zip(cv) {
            let w: &[f64; L] = w.try_into().expect("chunks_exact yields L elements");
            let u: &[f64; L] = u.try_into().expect("chunks_exact yields L elements");
            let v: &[f64; L] = v.try_into().expect("chunks_exact yields L elements");
            for k in 0..L {
                let d = u[k] - s * v[k];
                self.num[k] += w[k] * d;
                self.den[k] += d * d;
            }
        }
        for ((w, u), v) in rw.iter().zip(ru).zip(rv) {
            let d = u - s * v;
            self.tn += w * d;
            self.td += d * d;
        }
    }

    /// The two sums.
    #[inline]
    pub(crate) fn finish(&self) -> (f64, f64) {
        let (n, d) = (&self.num, &self.den);
        (((n[0] + n[2]) + (n[1] + n[3])) + self.tn, ((d[0] + d[2]) + (d[1] + d[3])) + self.td)
    }
}

#[inline]
fn reduce(a: [f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_match_naive_sums() {
        for n in [0usize, 1, 7, 8, 9, 64, 100, 640] {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
            let c: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - naive).abs() < 1e-12);
            let mut acc = DiffAcc::default();
            acc.add(&a, &b, &c, 0.5);
            let (p, q) = acc.finish();
            // In pieces of 16, as the chunked sweep adds them: the same bits.
            let mut pieces = DiffAcc::default();
            for k in (0..n).step_by(16) {
                let e = (k + 16).min(n);
                pieces.add(&a[k..e], &b[k..e], &c[k..e], 0.5);
            }
            assert_eq!(pieces.finish(), (p, q));
            let d: Vec<f64> = b.iter().zip(&c).map(|(u, v)| u - 0.5 * v).collect();
            assert!((p - a.iter().zip(&d).map(|(x, y)| x * y).sum::<f64>()).abs() < 1e-12);
            assert!((q - d.iter().map(|x| x * x).sum::<f64>()).abs() < 1e-12);
        }
    }
}
