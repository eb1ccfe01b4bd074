//! Wavefront OBJ: `v x y z [w]` and `f i[/t][/n] …` statements; every other
//! statement (`vn`, `vt`, `g`, `o`, `s`, `usemtl`, `mtllib`, `l`, …) is
//! skipped. Indices are 1-based, negative ones count back from the last
//! vertex read so far. Polygons are fan-triangulated.

use glam::DVec3;

use super::{fan, parse_f64, MeshFormat, TriMesh};
use crate::error::{Error, Result};

const F: MeshFormat = MeshFormat::Obj;

pub(super) fn parse(s: &str) -> Result<TriMesh> {
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut poly: Vec<u32> = Vec::new();
    let mut lines = s.lines().enumerate().peekable();
    while let Some((k, raw)) = lines.next() {
        let line = k + 1;
        // A trailing backslash continues a statement on the next line.
        let mut text = raw.split('#').next().unwrap_or("").to_owned();
        while text.trim_end().ends_with('\\') {
            let t = text.trim_end();
            text = t[..t.len() - 1].to_owned();
            match lines.next() {
                Some((_, more)) => {
                    text.push(' ');
                    text.push_str(more.split('#').next().unwrap_or(""));
                }
                None => break,
            }
        }
        let mut toks = text.split_whitespace();
        match toks.next() {
            Some("v") => {
                let mut c = [0.0; 3];
                for (i, slot) in c.iter_mut().enumerate() {
                    let tok = toks.next().ok_or_else(|| Error::Parse {
                        format: F,
                        line,
                        message: format!("vertex has {i} coordinates, expected 3"),
                    })?;
                    *slot = parse_f64(F, line, tok)?;
                }
                // An optional fourth (homogeneous) coordinate: divide by it.
                if let Some(tok) = toks.next() {
                    let w = parse_f64(F, line, tok)?;
                    if w == 0.0 {
                        return Err(Error::Parse {
                            format: F,
                            line,
                            message: "vertex weight w is 0".into(),
                        });
                    }
                    // Colours after xyz (a common extension) come as 3 more
                    // numbers: only treat a lone fourth value as a weight.
                    if toks.next().is_none() {
                        c = c.map(|x| x / w);
                    }
                }
                vertices.push(DVec3::from_array(c));
            }
            Some("f") => {
                poly.clear();
                for tok in toks {
                    let idx = tok.split('/').next().unwrap_or("");
                    let i: i64 = idx.parse().map_err(|_| Error::Parse {
                        format: F,
                        line,
                        message: format!("face index `{tok}` is not an integer"),
                    })?;
                    let n = vertices.len() as i64;
                    let abs = if i > 0 { i - 1 } else { n + i };
                    if i == 0 || abs < 0 || abs >= n {
                        return Err(Error::Parse {
                            format: F,
                            line,
                            message: format!(
                                "face index {i} out of range ({n} vertices read so far)"
                            ),
                        });
                    }
                    poly.push(abs as u32);
                }
                if poly.len() < 3 {
                    return Err(Error::Parse {
                        format: F,
                        line,
                        message: format!("face has {} vertices, need at least 3", poly.len()),
                    });
                }
                fan(&poly, &mut triangles);
            }
            _ => {}
        }
    }
    if vertices.len() > u32::MAX as usize {
        return Err(Error::Parse { format: F, line: 0, message: "too many vertices".into() });
    }
    TriMesh::new(vertices, triangles)
}
