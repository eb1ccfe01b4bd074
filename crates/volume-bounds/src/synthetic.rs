//! Synthetic car-like point sets, for tests, benchmarks and examples that
//! must run without the real meshes.

use glam::DVec3;

use crate::{Error, Result};

/// The edges of a two-box car (a 4.6 × 1.8 × 0.75 m body and a cabin on
/// top; metres, x = length, z = up), each sampled every `step` metres or
/// closer, end points included.
///
/// ```
/// let pts = volume_bounds::synthetic::box_car_points(0.5)?;
/// assert!(pts.iter().all(|p| p.x.abs() <= 2.3 && p.y.abs() <= 0.9));
/// // 24 edges, each with at least its two end points.
/// assert!(pts.len() >= 48);
/// assert!(volume_bounds::synthetic::box_car_points(0.0).is_err());
/// # Ok::<(), volume_bounds::Error>(())
/// ```
///
/// # Errors
/// [`Error::NotFinite`] or [`Error::InvalidParameter`] unless `step` is
/// finite and at least 1 mm (finer sampling than that is never useful and
/// would only exhaust memory).
pub fn box_car_points(step: f64) -> Result<Vec<DVec3>> {
    if !step.is_finite() {
        return Err(Error::NotFinite { what: "box_car_points step", value: step });
    }
    if step < 1e-3 {
        return Err(Error::InvalidParameter {
            what: "box_car_points step",
            message: format!("must be at least 0.001 m, got {step}"),
        });
    }
    let boxes = [([-2.3, -0.9, -0.7], [2.3, 0.9, 0.05]), ([-1.2, -0.8, 0.05], [1.0, 0.8, 0.7])];
    let mut pts = Vec::new();
    for (lo, hi) in boxes {
        let corner = |i: usize| {
            DVec3::new(
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            )
        };
        // Each box edge joins a corner to the one that differs in one bit.
        for i in 0..8 {
            for bit in [1, 2, 4] {
                if i & bit == 0 {
                    let (a, b) = (corner(i), corner(i | bit));
                    let n = ((b - a).length() / step).ceil() as usize;
                    pts.extend((0..=n).map(|k| a + (b - a) * (k as f64 / n as f64)));
                }
            }
        }
    }
    Ok(pts)
}
