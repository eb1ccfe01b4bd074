//! Triangle meshes, their three parsers, and axis/scale normalisation.

mod obj;
mod off;
mod threejs;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::Read;

use crate::error::{Error, Result};

/// The mesh file formats this crate reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MeshFormat {
    /// Wavefront OBJ (`v`, `f` statements; polygons are fan-triangulated).
    Obj,
    /// Object File Format (`OFF`, as in the PASCAL3D+ CAD models).
    Off,
    /// three.js JSON model format 3 (`vertices`, `faces` with type bitmasks).
    ThreeJs,
}

impl fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Off => "off",
            MeshFormat::ThreeJs => "three.js json",
        })
    }
}

impl MeshFormat {
    /// The format a file extension names (`obj`, `off`, `json`; any case).
    pub fn from_extension(ext: &str) -> Option<MeshFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "obj" => Some(MeshFormat::Obj),
            "off" => Some(MeshFormat::Off),
            "json" | "js" => Some(MeshFormat::ThreeJs),
            _ => None,
        }
    }
}

/// An indexed triangle mesh in `f64`.
///
/// Invariant (checked by [`TriMesh::new`] and every parser): at least one
/// triangle, every index in range, every coordinate finite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

/// A signed coordinate axis, used to say where a mesh's length and up
/// directions point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SignedAxis {
    /// +x
    PosX,
    /// −x
    NegX,
    /// +y
    PosY,
    /// −y
    NegY,
    /// +z
    PosZ,
    /// −z
    NegZ,
}

impl SignedAxis {
    /// The unit vector.
    pub fn vector(self) -> DVec3 {
        match self {
            SignedAxis::PosX => DVec3::X,
            SignedAxis::NegX => DVec3::NEG_X,
            SignedAxis::PosY => DVec3::Y,
            SignedAxis::NegY => DVec3::NEG_Y,
            SignedAxis::PosZ => DVec3::Z,
            SignedAxis::NegZ => DVec3::NEG_Z,
        }
    }

    fn base(self) -> usize {
        match self {
            SignedAxis::PosX | SignedAxis::NegX => 0,
            SignedAxis::PosY | SignedAxis::NegY => 1,
            SignedAxis::PosZ | SignedAxis::NegZ => 2,
        }
    }
}

/// Which point of the mesh becomes the origin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Origin {
    /// The area-weighted centroid of the surface (robust to uneven vertex
    /// density).
    #[default]
    SurfaceCentroid,
    /// The centre of the axis-aligned bounding box.
    BoxCentre,
}

/// How to bring a mesh into the object frame of `docs/conventions.md`
/// (x = length with the front at +x, y = left, z = up, metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormaliseParams {
    /// The input axis pointing to the car's front; becomes +x.
    pub front: SignedAxis,
    /// The input axis pointing up; becomes +z. (+y is then z × x.)
    pub up: SignedAxis,
    /// Rescale so the extent along x is this many metres (`None` keeps the scale).
    pub target_length: Option<f64>,
    /// Which point becomes the origin.
    pub origin: Origin,
}

impl Default for NormaliseParams {
    /// Axes unchanged, scale unchanged, origin at the surface centroid.
    fn default() -> Self {
        NormaliseParams {
            front: SignedAxis::PosX,
            up: SignedAxis::PosZ,
            target_length: None,
            origin: Origin::SurfaceCentroid,
        }
    }
}

impl TriMesh {
    /// A mesh from vertices and triangles, validated.
    ///
    /// # Errors
    /// [`Error::EmptyMesh`], [`Error::IndexOutOfRange`], [`Error::NotFinite`].
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<TriMesh> {
        if vertices.is_empty() || triangles.is_empty() {
            return Err(Error::EmptyMesh { vertices: vertices.len(), triangles: triangles.len() });
        }
        for (k, v) in vertices.iter().enumerate() {
            for (c, x) in v.to_array().iter().enumerate() {
                if !x.is_finite() {
                    return Err(Error::NotFinite {
                        what: format!("vertex {k} coordinate {}", ["x", "y", "z"][c]),
                        value: *x,
                    });
                }
            }
        }
        for (t, tri) in triangles.iter().enumerate() {
            for &i in tri {
                if i as usize >= vertices.len() {
                    return Err(Error::IndexOutOfRange {
                        triangle: t,
                        index: i as u64,
                        count: vertices.len(),
                    });
                }
            }
        }
        Ok(TriMesh { vertices, triangles })
    }

    /// Parses a Wavefront OBJ document.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line; the checks of [`TriMesh::new`].
    pub fn from_obj_str(s: &str) -> Result<TriMesh> {
        obj::parse(s)
    }

    /// Parses an OFF document.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line; the checks of [`TriMesh::new`].
    pub fn from_off_str(s: &str) -> Result<TriMesh> {
        off::parse(s)
    }

    /// Parses a three.js JSON (format 3) document.
    ///
    /// # Errors
    /// [`Error::Parse`] for malformed JSON (with its line),
    /// [`Error::JsonField`] for a wrong field; the checks of [`TriMesh::new`].
    pub fn from_threejs_str(s: &str) -> Result<TriMesh> {
        threejs::parse(s)
    }

    /// Parses a document of the given format.
    ///
    /// # Errors
    /// As the format's parser.
    pub fn parse(format: MeshFormat, s: &str) -> Result<TriMesh> {
        match format {
            MeshFormat::Obj => obj::parse(s),
            MeshFormat::Off => off::parse(s),
            MeshFormat::ThreeJs => threejs::parse(s),
        }
    }

    /// Reads a whole document of the given format from a reader.
    ///
    /// # Errors
    /// [`Error::Io`] if reading fails or the bytes are not UTF-8, otherwise
    /// as the format's parser.
    pub fn read(format: MeshFormat, mut r: impl Read) -> Result<TriMesh> {
        let mut s = String::new();
        r.read_to_string(&mut s).map_err(|source| Error::Io { format, source })?;
        TriMesh::parse(format, &s)
    }

    /// The vertices.
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices
    }

    /// The triangles (indices into [`TriMesh::vertices`]).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The corners of one triangle.
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// The (unnormalised) normal `(b − a) × (c − a)` of each triangle; its
    /// length is twice the area.
    pub fn face_normals(&self) -> Vec<DVec3> {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                (b - a).cross(c - a)
            })
            .collect()
    }

    /// Total surface area.
    pub fn surface_area(&self) -> f64 {
        self.face_normals().iter().map(|n| 0.5 * n.length()).sum()
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        self.vertices
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            })
    }

    /// Area-weighted centroid of the surface (the vertex mean if every
    /// triangle is degenerate).
    pub fn surface_centroid(&self) -> DVec3 {
        let mut acc = DVec3::ZERO;
        let mut area = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let w = 0.5 * (b - a).cross(c - a).length();
            acc += w * (a + b + c) / 3.0;
            area += w;
        }
        if area > 0.0 {
            acc / area
        } else {
            self.vertices.iter().sum::<DVec3>() / self.vertices.len() as f64
        }
    }

    /// Rotates the mesh into the conventional axes, moves the chosen origin
    /// to 0 and optionally rescales to a target length.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `front` and `up` share an axis, the
    /// target length is not positive and finite, or the mesh has no extent
    /// along its length.
    pub fn normalised(&self, params: &NormaliseParams) -> Result<TriMesh> {
        if params.front.base() == params.up.base() {
            return Err(Error::InvalidParameter {
                what: "normalisation axes".into(),
                message: format!("front {:?} and up {:?} share an axis", params.front, params.up),
            });
        }
        let fx = params.front.vector();
        let fz = params.up.vector();
        let fy = fz.cross(fx);
        // Rows are the new axes written in the old frame. It is a proper
        // rotation because y = z × x, so the handedness of the mesh is kept.
        let rotate = |v: DVec3| DVec3::new(fx.dot(v), fy.dot(v), fz.dot(v));
        let mut vertices: Vec<DVec3> = self.vertices.iter().map(|&v| rotate(v)).collect();
        let rotated = TriMesh { vertices: vertices.clone(), triangles: self.triangles.clone() };
        let origin = match params.origin {
            Origin::SurfaceCentroid => rotated.surface_centroid(),
            Origin::BoxCentre => {
                let (lo, hi) = rotated.bounding_box();
                0.5 * (lo + hi)
            }
        };
        let mut scale = 1.0;
        if let Some(len) = params.target_length {
            if !(len.is_finite() && len > 0.0) {
                return Err(Error::InvalidParameter {
                    what: "target length".into(),
                    message: format!("must be positive and finite, got {len}"),
                });
            }
            let (lo, hi) = rotated.bounding_box();
            let extent = hi.x - lo.x;
            if extent.is_nan() || extent <= 0.0 {
                return Err(Error::InvalidParameter {
                    what: "mesh length".into(),
                    message: "the mesh has no extent along its front axis".into(),
                });
            }
            scale = len / extent;
        }
        for v in &mut vertices {
            *v = (*v - origin) * scale;
        }
        TriMesh::new(vertices, self.triangles.clone())
    }

    /// Writes the mesh as OBJ text (1-based indices, 17 significant digits,
    /// so that parsing the text gives the same mesh back).
    pub fn to_obj_string(&self) -> String {
        use std::fmt::Write;
        let mut s = String::with_capacity(self.vertices.len() * 40 + self.triangles.len() * 20);
        for v in &self.vertices {
            let _ = writeln!(s, "v {:?} {:?} {:?}", v.x, v.y, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }

    /// Writes the mesh as OFF text (round-trips through [`TriMesh::from_off_str`]).
    pub fn to_off_string(&self) -> String {
        use std::fmt::Write;
        let mut s = format!("OFF\n{} {} 0\n", self.vertices.len(), self.triangles.len());
        for v in &self.vertices {
            let _ = writeln!(s, "{:?} {:?} {:?}", v.x, v.y, v.z);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
        }
        s
    }
}

/// Parses one floating-point token of a text format, rejecting NaN and ∞.
pub(crate) fn parse_f64(format: MeshFormat, line: usize, tok: &str) -> Result<f64> {
    let x: f64 = tok.parse().map_err(|_| Error::Parse {
        format,
        line,
        message: format!("`{tok}` is not a number"),
    })?;
    if !x.is_finite() {
        return Err(Error::Parse { format, line, message: format!("`{tok}` is not finite") });
    }
    Ok(x)
}

/// Splits a polygon into a triangle fan `(v0, vk, vk+1)`.
pub(crate) fn fan(poly: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..poly.len().saturating_sub(1) {
        out.push([poly[0], poly[k], poly[k + 1]]);
    }
}
