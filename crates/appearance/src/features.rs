//! Superpixel features (specs/08 §4): colour (Lab mean and spread, a
//! colour-texton histogram), texture (a filter-bank texton histogram),
//! gradient (a magnitude-weighted 9-bin orientation histogram and the mean
//! magnitude), geometry (normalised centroid, area, box shape) and context
//! (the colour, texture and gradient parts averaged over the adjacent
//! superpixels, weighted by area; with `rings` > 1 also over every
//! superpixel within 2, 3, … hops of the graph, the neighbourhood
//! histograms of Fulkerson, Vedaldi and Soatto, ICCV 2009).

use superpixel::{RegionGraph, Segmentation};

use crate::par::{map, map_range};
use crate::pixels::{PixelData, ORIENTATIONS};
use crate::textons::Textons;

/// The two texton dictionaries.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Dictionaries {
    pub(crate) colour: Textons,
    pub(crate) texture: Textons,
}

/// Length of the feature vector for the dictionaries' sizes and the
/// context rings.
pub(crate) fn dimension(colour: usize, texture: usize, rings: usize) -> usize {
    let own = 6 + colour + texture + ORIENTATIONS + 1 + 6;
    let context = 3 + colour + texture + ORIENTATIONS + 1;
    own + rings.max(1) * context
}

/// The half-resolution sample that stands for full-resolution pixel
/// `(x, y)`.
fn sample_of(px: &PixelData, x: usize, y: usize) -> usize {
    (y / 2).min(px.h - 1) * px.w + (x / 2).min(px.w - 1)
}

/// The features of every superpixel of one image.
pub(crate) fn superpixel_features(
    px: &PixelData,
    seg: &Segmentation,
    graph: &RegionGraph,
    dict: &Dictionaries,
    rings: usize,
) -> Vec<Vec<f32>> {
    let n = seg.count() as usize;
    let (nc, nt) = (dict.colour.len(), dict.texture.len());
    let (w, h) = (seg.width() as usize, seg.height() as usize);
    // Which samples belong to which superpixel: the label of the sample's
    // top-left full-resolution pixel.
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); n];
    for sy in 0..px.h {
        for sx in 0..px.w {
            let (x, y) = ((2 * sx).min(w - 1), (2 * sy).min(h - 1));
            members[seg.labels()[y * w + x] as usize].push((sy * px.w + sx) as u32);
        }
    }
    // A superpixel too small to own a sample borrows the one at its centroid.
    for (i, m) in members.iter_mut().enumerate() {
        if m.is_empty() {
            let [cx, cy] = graph.centroid[i];
            m.push(sample_of(px, cx as usize, cy as usize) as u32);
        }
    }
    // Per-sample textons, once.
    let colour_id: Vec<u16> = map(&px.lab, |_, l| dict.colour.assign(l) as u16);
    let texture_id: Vec<u16> = map(&px.bank, |_, b| dict.texture.assign(b) as u16);
    // Own parts: [lab mean 3, lab std 3, colour hist, texture hist, grad 9 + 1].
    let own: Vec<Vec<f32>> = members
        .iter()
        .map(|m| {
            let k = m.len() as f32;
            let mut v = vec![0f32; 6 + nc + nt + ORIENTATIONS + 1];
            for &s in m {
                let s = s as usize;
                for c in 0..3 {
                    v[c] += px.lab[s][c];
                    v[3 + c] += px.lab[s][c] * px.lab[s][c];
                }
                v[6 + colour_id[s] as usize] += 1.0;
                v[6 + nc + texture_id[s] as usize] += 1.0;
                let (bin, mag) = px.grad[s];
                v[6 + nc + nt + bin as usize] += mag;
                v[6 + nc + nt + ORIENTATIONS] += mag;
            }
            for c in 0..3 {
                v[c] /= k;
                v[3 + c] = (v[3 + c] / k - v[c] * v[c]).max(0.0).sqrt();
            }
            for x in &mut v[6..] {
                *x /= k;
            }
            v
        })
        .collect();
    let (iw, ih) = (w as f32, h as f32);
    // Each superpixel's features depend on the shared tables only: computed
    // in parallel, collected in order.
    let one = |i: usize| {
        let mut f = own[i].clone();
        let [x0, y0, x1, y1] = graph.bbox[i];
        let (bw, bh) = ((x1 - x0).max(1) as f32, (y1 - y0).max(1) as f32);
        let [cx, cy] = graph.centroid[i];
        f.extend_from_slice(&[
            cx as f32 / iw,
            cy as f32 / ih,
            graph.area[i] as f32 / (iw * ih),
            (bw / bh).ln(),
            bw / iw,
            bh / ih,
        ]);
        // Context: neighbours' Lab mean, histograms and gradients,
        // area-weighted (summed in the order of the neighbours' labels,
        // so the result does not depend on how the labels are numbered
        // beyond rounding).
        // Ring r: every superpixel within r hops (not the superpixel
        // itself), found breadth first.
        let mut within: Vec<usize> = Vec::new();
        let mut frontier = vec![i];
        let mut seen = std::collections::HashSet::from([i]);
        for _ in 0..rings.max(1) {
            let mut next = Vec::new();
            for &u in &frontier {
                for &e in &graph.neighbours[u] {
                    let a = graph.edges[e as usize];
                    let v = if a.a as usize == u { a.b as usize } else { a.a as usize };
                    if seen.insert(v) {
                        next.push(v);
                    }
                }
            }
            within.extend_from_slice(&next);
            let mut nbrs = within.clone();
            nbrs.sort_unstable_by_key(|&j| {
                (graph.centroid[j][1].to_bits(), graph.centroid[j][0].to_bits(), j)
            });
            f.extend_from_slice(&context(&nbrs, &own, graph, nc + nt + ORIENTATIONS + 1));
            frontier = next;
        }
        f
    };
    map_range(n, one)
}

/// The area-weighted mean of the superpixels `nbrs`' Lab mean, histograms
/// and gradients (`rest` values after the Lab statistics), summed in the
/// given order.
fn context(nbrs: &[usize], own: &[Vec<f32>], graph: &RegionGraph, rest: usize) -> Vec<f32> {
    let mut ctx = vec![0f32; 3 + rest];
    let mut total = 0f32;
    for &j in nbrs {
        let a = graph.area[j] as f32;
        total += a;
        for c in 0..3 {
            ctx[c] += a * own[j][c];
        }
        for (k, x) in own[j][6..].iter().enumerate() {
            ctx[3 + k] += a * x;
        }
    }
    if total > 0.0 {
        ctx.iter_mut().for_each(|x| *x /= total);
    }
    ctx
}
