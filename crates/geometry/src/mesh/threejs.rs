//! three.js JSON model format 3: `{"vertices": [x, y, z, …], "faces": […]}`
//! with an optional `"scale"` (vertices are divided by it) and
//! `"metadata": {"formatVersion": 3}`.
//!
//! Each face starts with a type bitmask: bit 0 quad (4 indices, else 3),
//! bit 1 material index, bit 2 face UV, bit 3 vertex UVs, bit 4 face normal,
//! bit 5 vertex normals, bit 6 face colour, bit 7 vertex colours. After the
//! vertex indices come the optional entries in that order; UV entries repeat
//! once per UV layer (the non-empty arrays of `"uvs"`). So a plain triangle
//! is `0, a, b, c` and a plain quad `1, a, b, c, d`.

use glam::DVec3;
use serde_json::Value;

use super::{fan, MeshFormat, TriMesh};
use crate::error::{Error, Result};

fn field(name: impl Into<String>, msg: impl Into<String>) -> Error {
    Error::JsonField { field: name.into(), message: msg.into() }
}

pub(super) fn parse(s: &str) -> Result<TriMesh> {
    let doc: Value = serde_json::from_str(s).map_err(|e| Error::Parse {
        format: MeshFormat::ThreeJs,
        line: e.line(),
        message: format!("{e}"),
    })?;
    let obj = doc.as_object().ok_or_else(|| field("(root)", "expected a JSON object"))?;
    if let Some(meta) = obj.get("metadata") {
        if let Some(v) = meta.get("formatVersion") {
            let v = v.as_f64().ok_or_else(|| field("metadata.formatVersion", "not a number"))?;
            if v.trunc() != 3.0 {
                return Err(field("metadata.formatVersion", format!("{v} is not supported (3)")));
            }
        }
    }
    let scale = match obj.get("scale") {
        None => 1.0,
        Some(v) => {
            let x = v.as_f64().ok_or_else(|| field("scale", "not a number"))?;
            if !(x.is_finite() && x != 0.0) {
                return Err(field("scale", format!("must be finite and non-zero, got {x}")));
            }
            x
        }
    };
    let verts = obj
        .get("vertices")
        .ok_or_else(|| field("vertices", "missing"))?
        .as_array()
        .ok_or_else(|| field("vertices", "expected an array of numbers"))?;
    if verts.len() % 3 != 0 {
        return Err(field("vertices", format!("length {} is not a multiple of 3", verts.len())));
    }
    let mut vertices = Vec::with_capacity(verts.len() / 3);
    for (k, c) in verts.chunks_exact(3).enumerate() {
        let mut p = [0.0; 3];
        for (i, v) in c.iter().enumerate() {
            let x = v
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| field(format!("vertices[{}]", 3 * k + i), "not a finite number"))?;
            p[i] = x / scale;
        }
        vertices.push(DVec3::from_array(p));
    }
    let uv_layers = match obj.get("uvs") {
        Some(Value::Array(layers)) => {
            layers.iter().filter(|l| l.as_array().is_some_and(|a| !a.is_empty())).count()
        }
        _ => 0,
    };
    let faces = obj
        .get("faces")
        .ok_or_else(|| field("faces", "missing"))?
        .as_array()
        .ok_or_else(|| field("faces", "expected an array of integers"))?;
    let int_at = |i: usize| -> Result<u64> {
        let v = faces.get(i).ok_or_else(|| field("faces", format!("ends early at entry {i}")))?;
        v.as_u64().ok_or_else(|| field(format!("faces[{i}]"), "not a non-negative integer"))
    };
    let nv = vertices.len();
    let mut triangles = Vec::new();
    let mut i = 0usize;
    let mut poly = Vec::with_capacity(4);
    while i < faces.len() {
        let ty = int_at(i)?;
        if ty > 255 {
            return Err(field(format!("faces[{i}]"), format!("face type {ty} is not a bitmask")));
        }
        let corners = if ty & 1 != 0 { 4 } else { 3 };
        i += 1;
        poly.clear();
        for _ in 0..corners {
            let v = int_at(i)?;
            if v as usize >= nv {
                return Err(field(
                    format!("faces[{i}]"),
                    format!("vertex index {v} out of range ({nv} vertices)"),
                ));
            }
            poly.push(v as u32);
            i += 1;
        }
        let mut skip = 0;
        if ty & 2 != 0 {
            skip += 1;
        }
        if ty & 4 != 0 {
            skip += uv_layers;
        }
        if ty & 8 != 0 {
            skip += uv_layers * corners;
        }
        if ty & 16 != 0 {
            skip += 1;
        }
        if ty & 32 != 0 {
            skip += corners;
        }
        if ty & 64 != 0 {
            skip += 1;
        }
        if ty & 128 != 0 {
            skip += corners;
        }
        for _ in 0..skip {
            int_at(i)?;
            i += 1;
        }
        fan(&poly, &mut triangles);
    }
    TriMesh::new(vertices, triangles)
}
