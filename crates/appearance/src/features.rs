//! Superpixel features (specs/08 §4): colour (Lab mean and spread, a
//! colour-texton histogram), texture (a filter-bank texton histogram),
//! gradient (a magnitude-weighted 9-bin orientation histogram and the mean
//! magnitude), geometry (normalised centroid, area, box shape) and context
//! (the colour, texture and gradient parts averaged over the adjacent
//! superpixels, weighted by area).

use superpixel::{RegionGraph, Segmentation};

use crate::pixels::{PixelData, ORIENTATIONS};
use crate::textons::Textons;

/// The two texton dictionaries.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Dictionaries {
    pub(crate) colour: Textons,
    pub(crate) texture: Textons,
}

/// Length of the feature vector for the dictionaries' sizes.
pub(crate) fn dimension(colour: usize, texture: usize) -> usize {
    let own = 6 + colour + texture + ORIENTATIONS + 1 + 6;
    let context = 3 + colour + texture + ORIENTATIONS + 1;
    own + context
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
    let colour_id: Vec<u16> = px.lab.iter().map(|l| dict.colour.assign(l) as u16).collect();
    let texture_id: Vec<u16> = px.bank.iter().map(|b| dict.texture.assign(b) as u16).collect();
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
    (0..n)
        .map(|i| {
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
            let mut nbrs: Vec<usize> = graph.neighbours[i]
                .iter()
                .map(|&e| {
                    let a = graph.edges[e as usize];
                    if a.a as usize == i {
                        a.b as usize
                    } else {
                        a.a as usize
                    }
                })
                .collect();
            nbrs.sort_unstable_by_key(|&j| {
                (graph.centroid[j][1].to_bits(), graph.centroid[j][0].to_bits(), j)
            });
            let mut ctx = vec![0f32; 3 + nc + nt + ORIENTATIONS + 1];
            let mut total = 0f32;
            for j in nbrs {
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
            f.extend_from_slice(&ctx);
            f
        })
        .collect()
}
