//! The 3-D wireframe car model: edge primitives `(p, e, n1, n2)`
//! (specs/01 §1), extracted from a triangle mesh's feature edges, and its
//! JSON file.

use geometry::TriMesh;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use crate::error::{Error, Result};

/// One primitive: a point on an edge of the object, the edge's unit
/// direction, and the unit normals of the two surfaces that meet there
/// (equal for a boundary edge). Object frame, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EdgePrimitive {
    /// Point on the edge.
    pub p: DVec3,
    /// Unit edge direction.
    pub e: DVec3,
    /// Unit normal of the first surface.
    pub n1: DVec3,
    /// Unit normal of the second surface.
    pub n2: DVec3,
}

/// How primitives are taken from a mesh (specs/01 §1, \[DESIGN\]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtractParams {
    /// Keep mesh edges whose two face normals differ by more than this
    /// angle (radians; 30° by default), and boundary edges.
    pub feature_angle: f64,
    /// Distance between primitives along an edge, metres (7.5 cm).
    pub spacing: f64,
    /// Also keep the edges that can be on the silhouette: those where one
    /// adjacent face turns towards and the other away from the camera for
    /// some viewpoint of the paper's pose space (72 azimuths × camera
    /// heights 0, 1, 2, 3 m at 10 m). On a smooth body these are the
    /// occluding contours that a dihedral-angle test misses.
    pub silhouette: bool,
    /// A contour edge is kept only if its faces' normals differ by more
    /// than this (radians; 10° by default): the finely tessellated parts
    /// of a smooth surface would otherwise all qualify.
    pub silhouette_angle: f64,
}

impl Default for ExtractParams {
    fn default() -> Self {
        ExtractParams {
            feature_angle: 30f64.to_radians(),
            spacing: 0.075,
            silhouette: true,
            silhouette_angle: 10f64.to_radians(),
        }
    }
}

/// Camera centres of the silhouette test (object frame, metres).
fn silhouette_views() -> Vec<DVec3> {
    let mut v = Vec::with_capacity(72 * 4);
    for k in 0..72 {
        let a = (k as f64 * 5.0).to_radians();
        for b in [0.0, 1.0, 2.0, 3.0] {
            v.push(DVec3::new(10.0 * a.sin(), -10.0 * a.cos(), b));
        }
    }
    v
}

/// The model: its primitives, centred on their centre of mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wireframe {
    /// Units of `p` (always `"m"`), recorded in the file.
    pub units: String,
    /// Axes of the object frame, recorded in the file.
    pub axes: String,
    /// The primitives.
    pub primitives: Vec<EdgePrimitive>,
}

const UNITS: &str = "m";
const AXES: &str = "x front, y left, z up; origin at the centre of mass of the primitive points";

impl Wireframe {
    /// A model from primitives, moved so that their points' centre of mass
    /// is the origin.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if there are none or a value is not
    /// finite or a direction/normal is not of unit length.
    pub fn new(mut primitives: Vec<EdgePrimitive>) -> Result<Wireframe> {
        if primitives.is_empty() {
            return Err(Error::InvalidParameter {
                what: "wireframe",
                message: "no primitives".into(),
            });
        }
        for (k, q) in primitives.iter().enumerate() {
            let ok = [q.p, q.e, q.n1, q.n2].iter().all(|v| v.is_finite())
                && [q.e, q.n1, q.n2].iter().all(|v| (v.length() - 1.0).abs() < 1e-6);
            if !ok {
                return Err(Error::InvalidParameter {
                    what: "wireframe",
                    message: format!("primitive {k} has a non-finite value or a non-unit vector"),
                });
            }
        }
        let c = primitives.iter().map(|q| q.p).sum::<DVec3>() / primitives.len() as f64;
        for q in &mut primitives {
            q.p -= c;
        }
        Ok(Wireframe { units: UNITS.into(), axes: AXES.into(), primitives })
    }

    /// Primitives from the feature edges of a mesh (already in the object
    /// frame, metres: see `geometry::TriMesh::normalised`): every edge
    /// shared by two faces whose normals differ by more than the feature
    /// angle, or used by one face only, sampled every `spacing` along its
    /// length (at least once, at its midpoint).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a bad spacing or angle, or if the
    /// mesh has no feature edge.
    pub fn from_mesh(mesh: &TriMesh, params: &ExtractParams) -> Result<Wireframe> {
        if !(params.spacing.is_finite() && params.spacing > 0.0) {
            return Err(Error::InvalidParameter {
                what: "spacing",
                message: format!("{} must be positive", params.spacing),
            });
        }
        if !(params.feature_angle.is_finite() && params.feature_angle >= 0.0) {
            return Err(Error::InvalidParameter {
                what: "feature_angle",
                message: format!("{}", params.feature_angle),
            });
        }
        let normals: Vec<DVec3> =
            mesh.face_normals().iter().map(|n| n.normalize_or_zero()).collect();
        // Undirected edge → the faces using it.
        let mut faces_of: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
        for (t, tri) in mesh.triangles().iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                faces_of.entry((a.min(b), a.max(b))).or_default().push(t);
            }
        }
        let mut keys: Vec<_> = faces_of.keys().copied().collect();
        keys.sort_unstable();
        let cos_max = params.feature_angle.cos();
        let v = mesh.vertices();
        let views = if params.silhouette { silhouette_views() } else { Vec::new() };
        let cos_contour = params.silhouette_angle.cos();
        let mut prims = Vec::new();
        for key in keys {
            let fs = &faces_of[&key];
            let n1 = normals[fs[0]];
            let n2 = if fs.len() >= 2 { normals[fs[1]] } else { n1 };
            if n1 == DVec3::ZERO || n2 == DVec3::ZERO {
                continue; // a degenerate face has no normal
            }
            let (a, b) = (v[key.0 as usize], v[key.1 as usize]);
            let feature = fs.len() == 1 || n1.dot(n2) < cos_max;
            let contour = || {
                let m = 0.5 * (a + b);
                views.iter().any(|&c| (n1.dot(c - m) > 0.0) != (n2.dot(c - m) > 0.0))
            };
            let keep = feature || (n1.dot(n2) < cos_contour && contour());
            if !keep {
                continue;
            }
            let len = a.distance(b);
            if len == 0.0 {
                continue;
            }
            let e = (b - a) / len;
            let n = ((len / params.spacing).floor() as usize).max(1);
            for k in 0..n {
                let t = (k as f64 + 0.5) / n as f64;
                prims.push(EdgePrimitive { p: a + (b - a) * t, e, n1, n2 });
            }
        }
        if prims.is_empty() {
            return Err(Error::InvalidParameter {
                what: "mesh",
                message: "no feature edge".into(),
            });
        }
        Wireframe::new(prims)
    }

    /// The model as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a wireframe of finite numbers serialises")
    }

    /// A model from its JSON.
    ///
    /// # Errors
    /// [`Error::Json`] for malformed JSON (with its line),
    /// [`Error::InvalidParameter`] for other units or bad primitives.
    pub fn from_json(s: &str) -> Result<Wireframe> {
        let w: Wireframe = serde_json::from_str(s)
            .map_err(|e| Error::Json { line: e.line(), message: e.to_string() })?;
        w.checked()
    }

    /// The checks of [`Wireframe::from_json`] on a wireframe deserialised
    /// some other way (inside another file, say): metres, finite values,
    /// unit vectors, primitives centred on their centre of mass.
    ///
    /// # Errors
    /// As [`Wireframe::from_json`], but for parsing.
    pub fn checked(self) -> Result<Wireframe> {
        let w = self;
        if w.units != UNITS {
            return Err(Error::InvalidParameter {
                what: "units",
                message: format!("`{}` is not metres (`m`)", w.units),
            });
        }
        // Re-validate (and keep the file's own origin if already centred).
        let centred = Wireframe::new(w.primitives.clone())?;
        let shift = w.primitives[0].p - centred.primitives[0].p;
        if shift.length() > 1e-9 {
            return Err(Error::InvalidParameter {
                what: "wireframe",
                message: format!(
                    "the primitives are not centred on their centre of mass (off by {:.3e} m)",
                    shift.length()
                ),
            });
        }
        Ok(Wireframe { axes: w.axes, ..centred })
    }
}
