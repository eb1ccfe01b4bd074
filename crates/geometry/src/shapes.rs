//! Shape statistics of car meshes that share one topology (vertex `i` is
//! the same point of the car on every mesh, as in ApolloCar3D's re-meshed
//! models): rigid Procrustes alignment, a mean shape by generalised
//! Procrustes analysis, a shape distance and k-medoids exemplars.
//!
//! Every mesh is first scaled to one length (the scale normalisation), so
//! the shapes compared are proportions, not sizes; alignment is then a
//! rotation and a translation (an SVD of the 3×3 cross-covariance, with
//! faer).

use glam::{DMat3, DVec3};

use crate::error::{Error, Result};
use crate::mesh::TriMesh;

/// The rigid motion `x ↦ R·x + t` that best maps one point set onto
/// another in the least-squares sense.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    /// A proper rotation (determinant +1).
    pub rotation: DMat3,
    /// The translation.
    pub translation: DVec3,
}

impl Rigid {
    /// Applies the motion to a point.
    pub fn apply(&self, x: DVec3) -> DVec3 {
        self.rotation * x + self.translation
    }
}

fn invalid(what: &str, message: String) -> Error {
    Error::InvalidParameter { what: what.into(), message }
}

fn centroid(p: &[DVec3]) -> DVec3 {
    p.iter().sum::<DVec3>() / p.len() as f64
}

/// The rotation and translation minimising `Σ ‖R·from_i + t − to_i‖²`
/// (Kabsch: `R = V·diag(1, 1, ±1)·Uᵀ` from the SVD `U·S·Vᵀ` of
/// `Σ (from_i − f̄)(to_i − t̄)ᵀ`, the sign keeping `det R = +1`).
///
/// # Example
/// ```
/// use geometry::shapes::procrustes;
/// use glam::{DMat3, DVec3};
/// let from = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(1.0, 2.0, 3.0)];
/// let r = DMat3::from_rotation_z(0.3);
/// let to: Vec<DVec3> = from.iter().map(|&p| r * p + DVec3::new(4.0, 0.0, -1.0)).collect();
/// let m = procrustes(&from, &to)?;
/// assert!(m.rotation.abs_diff_eq(r, 1e-12));
/// assert!(m.translation.abs_diff_eq(DVec3::new(4.0, 0.0, -1.0), 1e-12));
/// # Ok::<(), geometry::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidParameter`] for sets of different or zero length or
/// with a non-finite coordinate, or when the SVD does not converge.
pub fn procrustes(from: &[DVec3], to: &[DVec3]) -> Result<Rigid> {
    if from.len() != to.len() || from.is_empty() {
        return Err(invalid(
            "point sets",
            format!("{} and {} points (need the same number, at least 1)", from.len(), to.len()),
        ));
    }
    if from.iter().chain(to).any(|p| !p.is_finite()) {
        return Err(invalid("point sets", "a non-finite coordinate".into()));
    }
    let (cf, ct) = (centroid(from), centroid(to));
    let mut h = [[0.0f64; 3]; 3];
    for (a, b) in from.iter().zip(to) {
        let (a, b) = ((*a - cf).to_array(), (*b - ct).to_array());
        for (i, row) in h.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += a[i] * b[j];
            }
        }
    }
    let m = faer::Mat::<f64>::from_fn(3, 3, |i, j| h[i][j]);
    let svd = m.svd().map_err(|e| invalid("cross-covariance", format!("SVD failed: {e:?}")))?;
    let (u, v) = (svd.U(), svd.V());
    let mat = |a: faer::MatRef<'_, f64>| {
        DMat3::from_cols_array_2d(&[
            [a[(0, 0)], a[(1, 0)], a[(2, 0)]],
            [a[(0, 1)], a[(1, 1)], a[(2, 1)]],
            [a[(0, 2)], a[(1, 2)], a[(2, 2)]],
        ])
    };
    let (u, v) = (mat(u), mat(v));
    let d = (v * u.transpose()).determinant().signum();
    let rotation = v * DMat3::from_diagonal(DVec3::new(1.0, 1.0, d)) * u.transpose();
    Ok(Rigid { rotation, translation: ct - rotation * cf })
}

/// Root-mean-square distance between corresponding points.
fn rms(a: &[DVec3], b: &[DVec3]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f64>() / a.len() as f64).sqrt()
}

/// The shape distance of two meshes of one topology: the RMS distance
/// between corresponding vertices once `b` is rigidly aligned onto `a`.
/// Symmetric, zero for a mesh and any rigid motion of it.
///
/// # Errors
/// As [`procrustes`].
pub fn shape_distance(a: &[DVec3], b: &[DVec3]) -> Result<f64> {
    let m = procrustes(b, a)?;
    let moved: Vec<DVec3> = b.iter().map(|&p| m.apply(p)).collect();
    Ok(rms(a, &moved))
}

/// Settings of [`align`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignParams {
    /// Every mesh is scaled to this extent along x (its length), metres.
    pub length: f64,
    /// Rounds of generalised Procrustes analysis (align all to the mean,
    /// recompute the mean).
    pub rounds: usize,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams { length: 4.5, rounds: 5 }
    }
}

/// Meshes of one topology aligned to their mean.
#[derive(Clone, Debug)]
pub struct Aligned {
    /// Each input mesh scaled to the common length and rigidly aligned to
    /// the mean.
    pub meshes: Vec<TriMesh>,
    /// The mean shape (vertex-wise mean of the aligned meshes), rescaled
    /// to the common length and centred on its box.
    pub mean: TriMesh,
}

fn scaled_to_length(m: &TriMesh, length: f64) -> Result<Vec<DVec3>> {
    let (lo, hi) = m.bounding_box();
    let extent = hi.x - lo.x;
    if !(extent.is_finite() && extent > 0.0) {
        return Err(invalid("mesh", format!("length {extent} along x (need > 0)")));
    }
    let c = 0.5 * (lo + hi);
    Ok(m.vertices().iter().map(|&v| (v - c) * (length / extent)).collect())
}

/// Generalised Procrustes analysis of meshes of one topology (same vertex
/// count and triangles), already in the car frame (x front, z up): each
/// scaled to `params.length`, then in each round aligned onto the current
/// mean (the first mesh at the start) and the mean recomputed. The result
/// is deterministic: the order of the meshes fixes it.
///
/// # Errors
/// [`Error::InvalidParameter`] for no meshes, meshes of different
/// topologies, a mesh without length, a non-positive length; the
/// alignment's errors.
pub fn align(meshes: &[TriMesh], params: &AlignParams) -> Result<Aligned> {
    let Some(first) = meshes.first() else {
        return Err(invalid("meshes", "none given".into()));
    };
    if !(params.length.is_finite() && params.length > 0.0) {
        return Err(invalid("length", format!("{} (need > 0)", params.length)));
    }
    for (i, m) in meshes.iter().enumerate() {
        if m.vertices().len() != first.vertices().len() || m.triangles() != first.triangles() {
            return Err(invalid(
                "meshes",
                format!(
                    "mesh {i} has {} vertices and {} triangles, mesh 0 {} and {} (one topology needed)",
                    m.vertices().len(),
                    m.triangles().len(),
                    first.vertices().len(),
                    first.triangles().len()
                ),
            ));
        }
    }
    let scaled: Vec<Vec<DVec3>> =
        meshes.iter().map(|m| scaled_to_length(m, params.length)).collect::<Result<_>>()?;
    let mut current = scaled.clone();
    let mut mean = scaled[0].clone();
    for _ in 0..params.rounds.max(1) {
        for (c, s) in current.iter_mut().zip(&scaled) {
            let m = procrustes(s, &mean)?;
            *c = s.iter().map(|&p| m.apply(p)).collect();
        }
        let n = current.len() as f64;
        mean = (0..mean.len()).map(|i| current.iter().map(|c| c[i]).sum::<DVec3>() / n).collect();
    }
    let tris = first.triangles().to_vec();
    let mean_mesh = TriMesh::new(mean, tris.clone())?;
    let mean_mesh = TriMesh::new(scaled_to_length(&mean_mesh, params.length)?, tris.clone())?;
    let meshes =
        current.into_iter().map(|v| TriMesh::new(v, tris.clone())).collect::<Result<_>>()?;
    Ok(Aligned { meshes, mean: mean_mesh })
}

/// `k` medoids of `n` items given their distances (`dist[i][j]`,
/// symmetric): a greedy start (the item of least total distance, then each
/// time the item that lowers the total distance to the nearest medoid
/// most) improved by swaps of a medoid with a non-medoid while one lowers
/// it (PAM). Deterministic: ties go to the smaller index. Returns the
/// medoids in increasing order and the total distance.
///
/// # Errors
/// [`Error::InvalidParameter`] for `k` of 0 or above `n`, a non-square or
/// non-finite matrix.
pub fn k_medoids(dist: &[Vec<f64>], k: usize) -> Result<(Vec<usize>, f64)> {
    let n = dist.len();
    if k == 0 || k > n {
        return Err(invalid("k", format!("{k} medoids of {n} items (need 1..={n})")));
    }
    if dist.iter().any(|r| r.len() != n || r.iter().any(|d| !d.is_finite())) {
        return Err(invalid("distances", format!("not a finite {n}×{n} matrix")));
    }
    let cost = |meds: &[usize]| -> f64 {
        (0..n).map(|i| meds.iter().map(|&m| dist[i][m]).fold(f64::INFINITY, f64::min)).sum()
    };
    let mut meds: Vec<usize> = Vec::with_capacity(k);
    while meds.len() < k {
        let mut best = (f64::INFINITY, 0);
        for c in 0..n {
            if meds.contains(&c) {
                continue;
            }
            meds.push(c);
            let v = cost(&meds);
            meds.pop();
            if v < best.0 {
                best = (v, c);
            }
        }
        meds.push(best.1);
    }
    let mut total = cost(&meds);
    loop {
        let mut best = (total, None);
        for slot in 0..k {
            for c in 0..n {
                if meds.contains(&c) {
                    continue;
                }
                let old = meds[slot];
                meds[slot] = c;
                let v = cost(&meds);
                meds[slot] = old;
                // A swap must gain beyond rounding, or the loop could cycle.
                if v < best.0 - 1e-12 * (1.0 + best.0.abs()) {
                    best = (v, Some((slot, c)));
                }
            }
        }
        match best.1 {
            Some((slot, c)) => {
                meds[slot] = c;
                total = best.0;
            }
            None => break,
        }
    }
    meds.sort_unstable();
    Ok((meds, total))
}
