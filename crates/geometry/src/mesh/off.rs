//! Object File Format: an `OFF` header (optionally with the vertex count
//! glued to it, as in some ModelNet files), `nv nf ne`, `nv` vertices
//! `x y z`, then `nf` faces `n i1 … in [colour…]` with 0-based indices; any
//! colour values after the indices on a face's line are skipped. `#` starts
//! a comment.

use glam::DVec3;

use super::{fan, parse_f64, MeshFormat, TriMesh};
use crate::error::{Error, Result};

const F: MeshFormat = MeshFormat::Off;

/// The tokens of the document with their 1-based line numbers.
struct Tokens<'a> {
    toks: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn new(s: &'a str) -> Self {
        let toks = s
            .lines()
            .enumerate()
            .flat_map(|(k, l)| {
                l.split('#').next().unwrap_or("").split_whitespace().map(move |t| (k + 1, t))
            })
            .collect();
        Tokens { toks, pos: 0 }
    }

    fn next(&mut self, what: &str) -> Result<(usize, &'a str)> {
        match self.toks.get(self.pos) {
            Some(&t) => {
                self.pos += 1;
                Ok(t)
            }
            None => Err(Error::Parse {
                format: F,
                line: self.toks.last().map_or(0, |t| t.0),
                message: format!("file ends early: expected {what}"),
            }),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        let (line, tok) = self.next(what)?;
        tok.parse().map_err(|_| Error::Parse {
            format: F,
            line,
            message: format!("{what} `{tok}` is not a non-negative integer"),
        })
    }

    /// Skips the remaining tokens of `line`.
    fn skip_line(&mut self, line: usize) {
        while self.toks.get(self.pos).is_some_and(|t| t.0 == line) {
            self.pos += 1;
        }
    }
}

pub(super) fn parse(s: &str) -> Result<TriMesh> {
    let mut toks = Tokens::new(s);
    let (line, head) = toks.next("the OFF header")?;
    let rest = head.strip_prefix("OFF").ok_or_else(|| Error::Parse {
        format: F,
        line,
        message: format!("expected the `OFF` header, found `{head}`"),
    })?;
    let nv = if rest.is_empty() {
        toks.count("the vertex count")?
    } else {
        rest.parse().map_err(|_| Error::Parse {
            format: F,
            line,
            message: format!("bad header `{head}`"),
        })?
    };
    let nf = toks.count("the face count")?;
    let _edges = toks.count("the edge count")?;
    if nv > u32::MAX as usize {
        return Err(Error::Parse {
            format: F,
            line,
            message: format!("{nv} vertices is too many"),
        });
    }
    // Each vertex needs three tokens: a count larger than the file can hold
    // is reported as truncation below rather than allocated up front.
    let mut vertices = Vec::with_capacity(nv.min(toks.toks.len() / 3 + 1));
    for k in 0..nv {
        let mut c = [0.0; 3];
        for slot in &mut c {
            let (line, tok) = toks.next(&format!("the coordinates of vertex {k}"))?;
            *slot = parse_f64(F, line, tok)?;
        }
        vertices.push(DVec3::from_array(c));
    }
    let mut triangles = Vec::with_capacity(nf.min(toks.toks.len() / 4 + 1));
    let mut poly = Vec::new();
    for k in 0..nf {
        let (line, tok) = toks.next(&format!("the size of face {k}"))?;
        let n: usize = tok.parse().map_err(|_| Error::Parse {
            format: F,
            line,
            message: format!("face size `{tok}` is not a non-negative integer"),
        })?;
        if n < 3 {
            return Err(Error::Parse {
                format: F,
                line,
                message: format!("face {k} has {n} vertices, need at least 3"),
            });
        }
        poly.clear();
        for _ in 0..n {
            let (l, tok) = toks.next(&format!("an index of face {k}"))?;
            let i: usize = tok.parse().map_err(|_| Error::Parse {
                format: F,
                line: l,
                message: format!("face index `{tok}` is not a non-negative integer"),
            })?;
            if i >= nv {
                return Err(Error::Parse {
                    format: F,
                    line: l,
                    message: format!("face index {i} out of range ({nv} vertices)"),
                });
            }
            poly.push(i as u32);
        }
        toks.skip_line(line);
        fan(&poly, &mut triangles);
    }
    TriMesh::new(vertices, triangles)
}
