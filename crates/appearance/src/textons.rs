//! Textons: full whitening of feature vectors (`diag(1/√s)·Vᵀ·(x − mean)`
//! from the eigen-decomposition of their covariance, specs/08 §1) and a
//! seeded k-means (k-means++ seeding, Lloyd iterations) with
//! nearest-centre assignment.

use serde::{Deserialize, Serialize};

use crate::rng::Rng;

/// A whitening transform and the cluster centres in the whitened space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Textons {
    /// Feature mean.
    pub mean: Vec<f32>,
    /// Rows of `diag(1/√s)·Vᵀ` (dimension × dimension, row-major).
    pub whiten: Vec<f32>,
    /// Centres, `k × dimension`, row-major.
    pub centres: Vec<f32>,
}

/// Eigen-decomposition of the symmetric `n × n` matrix `a` (row-major, its
/// lower triangle read) by faer: the eigenvalues and the eigenvectors as
/// columns (row-major `n × n`). A matrix faer cannot decompose (non-finite
/// entries) gives its diagonal and the identity, so whitening falls back
/// to scaling each feature.
fn eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let fallback = || {
        (
            (0..n).map(|i| a[i * n + i]).collect(),
            (0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect(),
        )
    };
    if a.iter().any(|v| !v.is_finite()) {
        return fallback();
    }
    let m = faer::Mat::<f64>::from_fn(n, n, |i, j| a[i * n + j]);
    match m.self_adjoint_eigen(faer::Side::Lower) {
        Ok(e) => {
            let (s, u) = (e.S().column_vector(), e.U());
            let vals: Vec<f64> = (0..n).map(|i| s[i]).collect();
            let vecs: Vec<f64> = (0..n * n).map(|k| u[(k / n, k % n)]).collect();
            if vals.iter().chain(&vecs).all(|v| v.is_finite()) {
                (vals, vecs)
            } else {
                fallback()
            }
        }
        Err(_) => fallback(),
    }
}

impl Textons {
    /// Dimension of the features.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Number of textons.
    pub fn len(&self) -> usize {
        if self.dim() == 0 {
            0
        } else {
            self.centres.len() / self.dim()
        }
    }

    /// Whether there are no textons.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Learns `k` textons from `samples` (each of the same dimension).
    pub(crate) fn learn(samples: &[Vec<f32>], k: usize, iterations: usize, seed: u64) -> Textons {
        let d = samples.first().map_or(0, Vec::len);
        let n = samples.len().max(1);
        let mut mean = vec![0f64; d];
        for s in samples {
            for (m, &x) in mean.iter_mut().zip(s) {
                *m += x as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut cov = vec![0f64; d * d];
        for s in samples {
            for i in 0..d {
                let xi = s[i] as f64 - mean[i];
                for j in i..d {
                    cov[i * d + j] += xi * (s[j] as f64 - mean[j]);
                }
            }
        }
        for i in 0..d {
            for j in i..d {
                let c = cov[i * d + j] / n as f64;
                cov[i * d + j] = c;
                cov[j * d + i] = c;
            }
        }
        let (vals, vecs) = eigen(&cov, d);
        // Rows of diag(1/√s)·Vᵀ; a tiny floor keeps flat directions finite.
        let scale = vals.iter().copied().fold(0.0, f64::max).max(1e-12);
        let mut whiten = vec![0f32; d * d];
        for r in 0..d {
            let s = 1.0 / vals[r].max(scale * 1e-6).sqrt();
            for c in 0..d {
                whiten[r * d + c] = (vecs[c * d + r] * s) as f32;
            }
        }
        let mut t =
            Textons { mean: mean.iter().map(|&m| m as f32).collect(), whiten, centres: Vec::new() };
        let white: Vec<Vec<f32>> = samples.iter().map(|s| t.whitened(s)).collect();
        t.centres = kmeans(&white, k, iterations, seed);
        t
    }

    /// A feature vector in the whitened space.
    pub(crate) fn whitened(&self, x: &[f32]) -> Vec<f32> {
        let d = self.dim();
        let centred: Vec<f32> = x.iter().zip(&self.mean).map(|(a, m)| a - m).collect();
        (0..d)
            .map(|r| self.whiten[r * d..(r + 1) * d].iter().zip(&centred).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// The nearest texton of a (raw) feature vector.
    pub(crate) fn assign(&self, x: &[f32]) -> usize {
        nearest(&self.centres, self.dim(), &self.whitened(x))
    }
}

fn nearest(centres: &[f32], d: usize, x: &[f32]) -> usize {
    let (mut best, mut arg) = (f32::INFINITY, 0);
    for (k, c) in centres.chunks_exact(d.max(1)).enumerate() {
        let dist: f32 = c.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
        if dist < best {
            best = dist;
            arg = k;
        }
    }
    arg
}

/// k-means++ seeding and Lloyd iterations; an empty cluster takes the
/// point farthest from its centre. Deterministic for a seed.
fn kmeans(x: &[Vec<f32>], k: usize, iterations: usize, seed: u64) -> Vec<f32> {
    let d = x.first().map_or(0, Vec::len);
    if x.is_empty() || d == 0 {
        return Vec::new();
    }
    let k = k.min(x.len()).max(1);
    let mut r = Rng::new(seed);
    let dist =
        |a: &[f32], b: &[f32]| -> f32 { a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum() };
    let mut centres: Vec<f32> = x[r.below(x.len())].clone();
    let mut d2: Vec<f32> = x.iter().map(|p| dist(p, &centres[..d])).collect();
    while centres.len() / d < k {
        let total: f64 = d2.iter().map(|&v| v as f64).sum();
        let pick = if total > 0.0 {
            let mut t = r.f64() * total;
            let mut i = 0;
            while i + 1 < x.len() && t >= d2[i] as f64 {
                t -= d2[i] as f64;
                i += 1;
            }
            i
        } else {
            r.below(x.len())
        };
        let c = x[pick].clone();
        for (v, p) in d2.iter_mut().zip(x) {
            *v = v.min(dist(p, &c));
        }
        centres.extend_from_slice(&c);
    }
    let mut assign = vec![0usize; x.len()];
    for _ in 0..iterations {
        let mut changed = false;
        for (a, p) in assign.iter_mut().zip(x) {
            let n = nearest(&centres, d, p);
            changed |= n != *a;
            *a = n;
        }
        let mut sums = vec![0f64; k * d];
        let mut counts = vec![0usize; k];
        for (a, p) in assign.iter().zip(x) {
            counts[*a] += 1;
            for j in 0..d {
                sums[a * d + j] += p[j] as f64;
            }
        }
        for c in 0..k {
            if counts[c] == 0 {
                // Re-seed an empty cluster with the worst-fitted point.
                let far = (0..x.len())
                    .max_by(|&i, &j| {
                        let di = dist(&x[i], &centres[assign[i] * d..(assign[i] + 1) * d]);
                        let dj = dist(&x[j], &centres[assign[j] * d..(assign[j] + 1) * d]);
                        di.total_cmp(&dj).then(j.cmp(&i))
                    })
                    .unwrap_or(0);
                centres[c * d..(c + 1) * d].copy_from_slice(&x[far]);
                changed = true;
            } else {
                for j in 0..d {
                    centres[c * d + j] = (sums[c * d + j] / counts[c] as f64) as f32;
                }
            }
        }
        if !changed {
            break;
        }
    }
    centres
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_diagonalises() {
        let a = vec![4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (vals, v) = eigen(&a, 3);
        // Orthonormal eigenvectors.
        for (i, j) in [(0, 0), (0, 1), (1, 2), (2, 2)] {
            let dot: f64 = (0..3).map(|k| v[k * 3 + i] * v[k * 3 + j]).sum();
            assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
        }
        // The trace is kept, and a non-finite matrix falls back.
        assert!((vals.iter().sum::<f64>() - 8.0).abs() < 1e-12);
        let (d, id) = eigen(&[f64::NAN, 0.0, 0.0, 1.0], 2);
        assert_eq!((d[1], id), (1.0, vec![1.0, 0.0, 0.0, 1.0]));
        for c in 0..3 {
            // A v = λ v.
            for r in 0..3 {
                let av: f64 = (0..3).map(|k| a[r * 3 + k] * v[k * 3 + c]).sum();
                assert!((av - vals[c] * v[r * 3 + c]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn whitened_samples_have_unit_covariance_and_clusters_are_found() {
        let mut r = Rng::new(3);
        // Three blobs, stretched and correlated.
        let centres = [[0.0f32, 0.0], [10.0, 4.0], [-6.0, 9.0]];
        let samples: Vec<Vec<f32>> = (0..3000)
            .map(|i| {
                let c = centres[i % 3];
                let (a, b) = (r.f64() as f32 - 0.5, r.f64() as f32 - 0.5);
                vec![c[0] + 2.0 * a + b, c[1] + a - 0.5 * b]
            })
            .collect();
        let t = Textons::learn(&samples, 3, 30, 1);
        let w: Vec<Vec<f32>> = samples.iter().map(|s| t.whitened(s)).collect();
        for i in 0..2 {
            for j in 0..2 {
                let c: f32 = w.iter().map(|v| v[i] * v[j]).sum::<f32>() / w.len() as f32;
                assert!((c - if i == j { 1.0 } else { 0.0 }).abs() < 1e-3, "cov[{i}][{j}] = {c}");
            }
        }
        // Every blob gets its own texton.
        let labels: Vec<usize> =
            (0..3).map(|k| t.assign(&[centres[k][0], centres[k][1]])).collect();
        assert!(
            labels[0] != labels[1] && labels[1] != labels[2] && labels[0] != labels[2],
            "{labels:?}"
        );
        assert_eq!(t, Textons::learn(&samples, 3, 30, 1), "deterministic");
    }
}
