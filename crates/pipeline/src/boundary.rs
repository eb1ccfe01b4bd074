//! Pixel-accurate boundaries: the superpixel segmentation relabelled at
//! pixel level in a band around its boundary, by a contrast-sensitive
//! 8-connected graph cut (GrabCut's pairwise term) on the same energy's
//! terms, read per pixel.
//!
//! Per pixel `p` of superpixel `i`, label `l`, in units of the normalised
//! energy times `|I|`:
//!
//! - unary: `w_u · φ_i(l) / |S_i|` (the superpixel's cost, shared evenly);
//! - colour: `w_c · (−ln p(z_p | l))`, the pixel's own;
//! - shape: car costs `−w_s · H2(i) · |I| / (M · |S_i|)`;
//! - volume: car costs `−w_in` inside the projected hull, background costs
//!   `−w_out` outside it (the pixel's own);
//! - pairwise: `λ · exp(−β‖z_p − z_q‖²) / dist(p, q)` for the 8 neighbours,
//!   `β = 1 / (2⟨‖z_p − z_q‖²⟩)` over the image (RGB), and `λ =
//!   contrast · w_c` (\[DESIGN\]: GrabCut's ratio of its pairwise weight
//!   to its colour term's, 50 : 1, since the SSVM learns `w_c` on
//!   superpixels and has no pixel-level pairwise weight to learn).
//!
//! Pixels outside the car box are background; pixels farther than `band`
//! from the superpixel boundary keep their superpixel's label. The cut is
//! exact on the band given those, so the refined mask's pixel energy is
//! never above the superpixel mask's (tested). Between cuts the colour
//! mixtures are re-fitted on the refined mask (GrabCut's EM).

use appearance::{ColourModel, ColourParams};
use crf_core::BinaryEnergy;
use serde::{Deserialize, Serialize};

use crate::energy::{PoseTerms, Weights};
use crate::error::{invalid, Result};
use crate::frame::{in_box, Frame};
use crate::labels::{PixelMask, SuperpixelLabels};

/// Where the pixel-level cuts start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryStart {
    /// As GrabCut: the box is car and the colour mixtures are re-fitted on
    /// it; every pixel inside the box is free (the superpixel
    /// segmentation's pose terms and unaries stay in the energy).
    Box,
    /// From the superpixel segmentation and the frame's colour model; only
    /// the pixels within `band` of its boundary are free.
    Segmentation,
}

/// How the boundary is refined.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundaryParams {
    /// Where the cuts start.
    pub start: BoundaryStart,
    /// With [`BoundaryStart::Segmentation`], pixels within this chessboard
    /// distance of the superpixel boundary are relabelled.
    pub band: u32,
    /// GrabCut's pairwise weight relative to the colour term's (its 50).
    pub contrast: f64,
    /// Graph cuts, the colour mixtures re-fitted on each one's result
    /// before the next (GrabCut's EM).
    pub rounds: usize,
    /// The weight of the superpixel model's terms (unary, shape, volume)
    /// against the colour term at pixel level (\[DESIGN\]: 0.5, chosen on
    /// IG02 validation among 0, 0.3, 0.5 and 1; docs/experiments.md).
    pub model_weight: f64,
    /// With [`BoundaryStart::Segmentation`] and a car box (the detector's,
    /// given to [`refine_boundary_near`]): only the band's pixels within
    /// this margin of the box, a fraction of the box's width and height on
    /// each side, are relabelled; the others keep their superpixel's label.
    /// `None`: the whole band (\[DESIGN\]: the car is near its box, and a
    /// street frame's band far from it can be most of the frame;
    /// docs/benchmarks.md).
    #[serde(default = "default_near_box")]
    pub near_box: Option<f64>,
}

fn default_near_box() -> Option<f64> {
    Some(1.0)
}

impl Default for BoundaryParams {
    fn default() -> Self {
        BoundaryParams {
            start: BoundaryStart::Box,
            band: 8,
            contrast: 50.0,
            rounds: 4,
            model_weight: 0.5,
            near_box: default_near_box(),
        }
    }
}

/// The per-pixel energy of a frame's labelling problem (see the module's
/// documentation).
#[derive(Clone, Debug)]
pub struct PixelEnergy {
    width: u32,
    height: u32,
    /// `[bg, car]` per pixel, without the colour term.
    base: Vec<[f64; 2]>,
    /// The colour term's `[bg, car]` per pixel, weighted.
    colour: Vec<[f64; 2]>,
    /// Inside the car box.
    inside: Vec<bool>,
    /// `λ · exp(−β‖Δz‖²) / dist` to the right, down, down-right and
    /// down-left neighbours (0 off the image).
    edges: Vec<[f64; 4]>,
}

/// The forward half of the 8-neighbourhood: right, down, down-right,
/// down-left.
const FORWARD: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (-1, 1)];

impl PixelEnergy {
    /// The pixel energy of a frame with a fitted colour model, the pose's
    /// terms (or none) and the weights.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] without a fitted colour model,
    /// for a negative contrast or invalid weights.
    pub fn new(
        frame: &Frame,
        terms: Option<&PoseTerms>,
        w: &Weights,
        params: &BoundaryParams,
    ) -> Result<PixelEnergy> {
        w.validate()?;
        if !(params.contrast.is_finite() && params.contrast >= 0.0) {
            return Err(invalid("boundary contrast", format!("{} (finite, ≥ 0)", params.contrast)));
        }
        if !(params.model_weight.is_finite() && params.model_weight >= 0.0) {
            return Err(invalid(
                "boundary model_weight",
                format!("{} (finite, ≥ 0)", params.model_weight),
            ));
        }
        if let Some(m) = params.near_box.filter(|m| !(m.is_finite() && *m >= 0.0)) {
            return Err(invalid("boundary near_box", format!("{m} (finite, ≥ 0)")));
        }
        let colour = frame
            .colour
            .as_ref()
            .ok_or_else(|| invalid("frame", "no colour model fitted (refinement needs a box)"))?;
        let (width, height) = frame.image.dimensions();
        let n = frame.pixels() as f64;
        let labels = frame.segmentation.labels();
        let area = &frame.graph.area;
        let primitives = terms.map_or(1.0, |t| t.primitives.max(1) as f64);
        let base: Vec<[f64; 2]> = labels
            .iter()
            .enumerate()
            .map(|(p, &l)| {
                let i = l as usize;
                let a = f64::from(area[i].max(1));
                let u = frame.unaries[i];
                let mut e = [w.unary * u[0] / a, w.unary * u[1] / a];
                if let Some(t) = terms {
                    e[1] -= w.shape * t.h2[i] * n / (primitives * a);
                    if t.hull[p] {
                        e[1] -= w.volume_in;
                    } else {
                        e[0] -= w.volume_out;
                    }
                }
                e
            })
            .collect();
        let colour_costs = colour
            .pixel
            .iter()
            .map(|c| [w.colour * f64::from(c[0]), w.colour * f64::from(c[1])])
            .collect();
        let inside = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| in_box(&colour.bbox, x, y))
            .collect();
        let k = params.model_weight;
        let base = base.into_iter().map(|e| [k * e[0], k * e[1]]).collect();
        let edges = contrast_edges(&frame.image, params.contrast * w.colour);
        Ok(PixelEnergy { width, height, base, colour: colour_costs, inside, edges })
    }

    /// Replaces the colour term by that of another colour model, on the
    /// pixels of `within` that are inside the box (the pixels a cut may
    /// change; every other pixel's colour cost is a constant of the cut and
    /// is left at 0, as [`crate::Frame::fit_colour`] leaves the pixels no
    /// cut can change).
    ///
    /// # Errors
    /// The model's errors.
    pub fn set_colour(
        &mut self,
        image: &image::RgbImage,
        model: &ColourModel,
        w: f64,
        within: &[bool],
    ) -> Result<()> {
        let needed: Vec<bool> = within.iter().zip(&self.inside).map(|(&a, &b)| a && b).collect();
        self.colour = model
            .costs_within(image, Some(&needed))?
            .iter()
            .map(|c| [w * f64::from(c[0]), w * f64::from(c[1])])
            .collect();
        Ok(())
    }

    /// The energy of a pixel labelling (car pixels outside the box are
    /// infinite).
    pub fn energy(&self, mask: &[bool]) -> f64 {
        let w = self.width as i64;
        let mut e = 0.0;
        for (p, &l) in mask.iter().enumerate() {
            if l && !self.inside[p] {
                return f64::INFINITY;
            }
            let k = usize::from(l);
            e += self.base[p][k] + self.colour[p][k];
            let (x, y) = ((p as i64) % w, (p as i64) / w);
            for (d, &(dx, dy)) in FORWARD.iter().enumerate() {
                if let Some(q) = self.neighbour(x + dx, y + dy) {
                    if mask[q] != l {
                        e += self.edges[p][d];
                    }
                }
            }
        }
        e
    }

    fn neighbour(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height))
            .then(|| (y * i64::from(self.width) + x) as usize)
    }

    /// The exact minimiser over the pixels where `free` is true (inside
    /// the box), the others fixed at `mask`'s labels (outside the box:
    /// background).
    ///
    /// # Errors
    /// The graph cut's errors (a non-finite term).
    pub fn cut(&self, mask: &[bool], free: &[bool]) -> Result<Vec<bool>> {
        Ok(PixelCut::new(self, mask, free)?.labels)
    }

    /// The free pixels inside the box (ascending) and every pixel's label
    /// with the others fixed at `mask`'s (outside the box: background).
    fn band_vars(&self, mask: &[bool], free: &[bool]) -> Result<(Vec<usize>, Vec<bool>)> {
        let n = mask.len();
        if n != self.base.len() || free.len() != n {
            return Err(invalid(
                "boundary mask",
                format!("{} and {} pixels for a {} pixel frame", n, free.len(), self.base.len()),
            ));
        }
        let fixed: Vec<bool> = mask.iter().zip(&self.inside).map(|(&m, &i)| m && i).collect();
        let vars = (0..n).filter(|&p| free[p] && self.inside[p]).collect();
        Ok((vars, fixed))
    }

    /// The energy of one connected piece of free pixels (`vars`, ascending;
    /// `local[p]` is pixel `p`'s index in its piece, `u32::MAX` for a fixed
    /// pixel) given every other pixel at `labels`: the unary and colour
    /// terms of its pixels, the contrast term of the edges between them, and
    /// that of each edge to a fixed neighbour as a unary (no edge joins two
    /// pieces).
    fn piece_energy(&self, vars: &[usize], local: &[u32], labels: &[bool]) -> Result<BinaryEnergy> {
        let mut e = BinaryEnergy::new(vars.len());
        for (v, &p) in vars.iter().enumerate() {
            e.add_unary(
                v,
                self.base[p][0] + self.colour[p][0],
                self.base[p][1] + self.colour[p][1],
            )?;
        }
        let local = |q: usize| (local[q] != u32::MAX).then_some(local[q] as usize);
        for (v, &p) in vars.iter().enumerate() {
            let (x, y) = ((p as i64) % i64::from(self.width), (p as i64) / i64::from(self.width));
            for (d, &(dx, dy)) in FORWARD.iter().enumerate() {
                // The edge to the neighbour ahead (its weight is p's) and
                // from the neighbour behind (its weight is the neighbour's).
                if let Some(q) = self.neighbour(x + dx, y + dy) {
                    let c = self.edges[p][d];
                    match local(q) {
                        Some(u) => e.add_potts(v, u, c)?,
                        None => add_to_free(&mut e, v, labels[q], c)?,
                    }
                }
                if let Some(q) = self.neighbour(x - dx, y - dy) {
                    if local(q).is_none() {
                        add_to_free(&mut e, v, labels[q], self.edges[q][d])?;
                    }
                }
            }
        }
        Ok(e)
    }
}

/// [`PixelEnergy::cut`] kept between the rounds of a refinement. The free
/// pixels fall apart into 8-connected pieces that share no edge, so each
/// piece is its own graph, and the pieces are cut in parallel. A new colour
/// model changes only the free pixels' unary costs, that is the graphs'
/// terminal weights: [`PixelCut::recut`] adds the change to them and
/// continues each max-flow from its residual graph (Kohli and Torr's
/// dynamic graph cuts, ICCV 2005) instead of building and solving the graph
/// again. Each cut is an exact minimiser of the energy with the colour
/// costs it was given, as a fresh [`PixelEnergy::cut`] with them (the two
/// may differ where several labellings have the same energy).
///
/// # Example
/// ```no_run
/// # fn demo(pe: &mut pipeline::boundary::PixelEnergy, image: &image::RgbImage,
/// #         model: &appearance::ColourModel, mask: &[bool], free: &[bool])
/// #         -> pipeline::Result<()> {
/// let mut cut = pipeline::boundary::PixelCut::new(pe, mask, free)?;
/// pe.set_colour(image, model, 0.5, free)?; // a re-fitted colour model
/// let refined = cut.recut(pe)?.to_vec();
/// # Ok(()) }
/// ```
#[derive(Clone, Debug)]
pub struct PixelCut {
    /// One graph per connected piece of the free pixels.
    pieces: Vec<Piece>,
    /// Every pixel's label after the last cut.
    labels: Vec<bool>,
}

/// A connected piece of a [`PixelCut`].
#[derive(Clone, Debug)]
struct Piece {
    /// The pixel of each variable (ascending).
    vars: Vec<usize>,
    /// The graph after the last max-flow.
    graph: maxflow::Graph<f64>,
    /// Each variable's colour share of its terminal weight, `c₁ − c₀`.
    colour: Vec<f64>,
}

impl Piece {
    fn solve(&mut self) -> Result<()> {
        let flow = self.graph.maxflow();
        if !flow.is_finite() {
            return Err(crf_core::Error::SolverFailed { flow }.into());
        }
        Ok(())
    }

    /// Adds the change of the colour costs to the terminal weights.
    fn update(&mut self, pe: &PixelEnergy) -> Result<()> {
        for (v, &p) in self.vars.iter().enumerate() {
            let c = pe.colour[p][1] - pe.colour[p][0];
            if !c.is_finite() {
                return Err(invalid("colour cost", format!("{c} at pixel {p}")));
            }
            let change = c - self.colour[v];
            if change != 0.0 {
                // Label 1 (car) is the sink side: its cost is the source
                // arc's capacity.
                let (s, t) = if change > 0.0 { (change, 0.0) } else { (0.0, -change) };
                crf_core::StGraph::add_tweights(&mut self.graph, v, s, t);
                self.colour[v] = c;
            }
        }
        Ok(())
    }
}

impl PixelCut {
    /// The first cut, as [`PixelEnergy::cut`]`(mask, free)`.
    ///
    /// # Errors
    /// As [`PixelEnergy::cut`].
    pub fn new(pe: &PixelEnergy, mask: &[bool], free: &[bool]) -> Result<PixelCut> {
        let (vars, labels) = pe.band_vars(mask, free)?;
        let (w, h) = (pe.width as usize, pe.height as usize);
        // The pieces: 8-connected components of the variables, each
        // listed in ascending pixel order.
        let mut piece_of = vec![u32::MAX; labels.len()];
        for &p in &vars {
            piece_of[p] = u32::MAX - 1;
        }
        let mut members: Vec<Vec<usize>> = Vec::new();
        let mut stack = Vec::new();
        for &p in &vars {
            if piece_of[p] != u32::MAX - 1 {
                continue;
            }
            let id = members.len() as u32;
            let mut list = Vec::new();
            piece_of[p] = id;
            stack.push(p);
            while let Some(q) = stack.pop() {
                list.push(q);
                let (x, y) = (q % w, q / w);
                for (dx, dy) in NEIGHBOURS {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let r = ny as usize * w + nx as usize;
                    if piece_of[r] == u32::MAX - 1 {
                        piece_of[r] = id;
                        stack.push(r);
                    }
                }
            }
            list.sort_unstable();
            members.push(list);
        }
        // Each variable's index in its piece (every variable neighbour of a
        // variable is in its piece; `u32::MAX` marks the fixed pixels).
        let mut local = vec![u32::MAX; labels.len()];
        for list in &members {
            for (v, &p) in list.iter().enumerate() {
                local[p] = v as u32;
            }
        }
        let build = |vars: Vec<usize>| -> Result<Piece> {
            let e = pe.piece_energy(&vars, &local, &labels)?;
            let mut graph = maxflow::Graph::<f64>::with_capacity(vars.len(), 4 * vars.len());
            e.build_graph(&mut graph);
            let colour = vars.iter().map(|&p| pe.colour[p][1] - pe.colour[p][0]).collect();
            let mut piece = Piece { vars, graph, colour };
            piece.solve()?;
            Ok(piece)
        };
        #[cfg(feature = "parallel")]
        let pieces: Result<Vec<Piece>> = {
            use rayon::prelude::*;
            members.into_par_iter().map(build).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let pieces: Result<Vec<Piece>> = members.into_iter().map(build).collect();
        let mut cut = PixelCut { pieces: pieces?, labels };
        cut.read_labels();
        Ok(cut)
    }

    /// Every pixel's label after the last cut (car = true).
    pub fn labels(&self) -> &[bool] {
        &self.labels
    }

    /// The number of independent graphs (connected pieces of free pixels).
    pub fn pieces(&self) -> usize {
        self.pieces.len()
    }

    /// The cut again with `pe`'s current colour costs (`pe` is the energy
    /// this cut was made from, its colour model since replaced by
    /// [`PixelEnergy::set_colour`]).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if `pe` is not of this cut's
    /// frame or has a non-finite colour cost;
    /// [`crf_core::Error::SolverFailed`] for a non-finite flow.
    pub fn recut(&mut self, pe: &PixelEnergy) -> Result<&[bool]> {
        if pe.colour.len() != self.labels.len() {
            return Err(invalid(
                "pixel energy",
                format!("{} pixels for a cut of {}", pe.colour.len(), self.labels.len()),
            ));
        }
        let job = |piece: &mut Piece| -> Result<()> {
            piece.update(pe)?;
            piece.solve()
        };
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            self.pieces.par_iter_mut().try_for_each(job)?;
        }
        #[cfg(not(feature = "parallel"))]
        self.pieces.iter_mut().try_for_each(job)?;
        self.read_labels();
        Ok(&self.labels)
    }

    fn read_labels(&mut self) {
        for piece in &self.pieces {
            for (v, &p) in piece.vars.iter().enumerate() {
                self.labels[p] = piece.graph.what_segment(v) == maxflow::Segment::Sink;
            }
        }
    }
}

/// The 8 neighbours of a pixel.
const NEIGHBOURS: [(i64, i64); 8] =
    [(1, 0), (0, 1), (1, 1), (-1, 1), (-1, 0), (0, -1), (-1, -1), (1, -1)];

/// A cut edge to a fixed neighbour of label `other`: the free pixel pays
/// `c` for the other label.
fn add_to_free(e: &mut BinaryEnergy, v: usize, other: bool, c: f64) -> Result<()> {
    if other {
        e.add_unary(v, c, 0.0)?;
    } else {
        e.add_unary(v, 0.0, c)?;
    }
    Ok(())
}

/// `λ · exp(−β‖Δz‖²) / dist` to each forward neighbour, `β` from the
/// image's mean squared neighbour difference (RGB, 0–255).
fn contrast_edges(image: &image::RgbImage, lambda: f64) -> Vec<[f64; 4]> {
    let (w, h) = (i64::from(image.width()), i64::from(image.height()));
    let px = |x: i64, y: i64| image.get_pixel(x as u32, y as u32).0.map(f64::from);
    let d2 = |a: [f64; 3], b: [f64; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };
    let (mut sum, mut count) = (0.0, 0u64);
    let mut raw = vec![[f64::NAN; 4]; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let a = px(x, y);
            for (d, &(dx, dy)) in FORWARD.iter().enumerate() {
                let (qx, qy) = (x + dx, y + dy);
                if qx >= 0 && qy >= 0 && qx < w && qy < h {
                    let v = d2(a, px(qx, qy));
                    raw[(y * w + x) as usize][d] = v;
                    sum += v;
                    count += 1;
                }
            }
        }
    }
    let mean = if count == 0 { 0.0 } else { sum / count as f64 };
    let beta = if mean > 0.0 { 0.5 / mean } else { 0.0 };
    raw.iter()
        .map(|r| {
            std::array::from_fn(|d| {
                let dist = if FORWARD[d].0 != 0 && FORWARD[d].1 != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                if r[d].is_nan() {
                    0.0
                } else {
                    lambda * (-beta * r[d]).exp() / dist
                }
            })
        })
        .collect()
}

/// Pixels within chessboard distance `band` of a pixel whose 4-neighbour
/// has the other label.
pub fn boundary_band(mask: &PixelMask, band: u32) -> Vec<bool> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let mut dist = vec![u32::MAX; w * h];
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            let l = mask[p];
            let differs = (x + 1 < w && mask[p + 1] != l)
                || (x > 0 && mask[p - 1] != l)
                || (y + 1 < h && mask[p + w] != l)
                || (y > 0 && mask[p - w] != l);
            if differs {
                dist[p] = 0;
            }
        }
    }
    // Two-pass chessboard distance transform.
    let relax = |d: &mut Vec<u32>, p: usize, q: usize| {
        let v = d[q].saturating_add(1);
        if v < d[p] {
            d[p] = v;
        }
    };
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            if x > 0 {
                relax(&mut dist, p, p - 1);
            }
            if y > 0 {
                relax(&mut dist, p, p - w);
                if x > 0 {
                    relax(&mut dist, p, p - w - 1);
                }
                if x + 1 < w {
                    relax(&mut dist, p, p - w + 1);
                }
            }
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let p = y * w + x;
            if x + 1 < w {
                relax(&mut dist, p, p + 1);
            }
            if y + 1 < h {
                relax(&mut dist, p, p + w);
                if x + 1 < w {
                    relax(&mut dist, p, p + w + 1);
                }
                if x > 0 {
                    relax(&mut dist, p, p + w - 1);
                }
            }
        }
    }
    dist.iter().map(|&d| d <= band).collect()
}

/// The refined car mask of a superpixel labelling: `params.rounds` graph
/// cuts on the band around its boundary (see the module's documentation),
/// the frame's colour mixtures re-fitted on the refined mask between them
/// with `colour`.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] without a fitted colour model or for
/// a labelling of the wrong length; the cuts' and fits' errors.
pub fn refine_boundary(
    frame: &Frame,
    labels: &SuperpixelLabels,
    terms: Option<&PoseTerms>,
    w: &Weights,
    colour: &ColourParams,
    params: &BoundaryParams,
) -> Result<PixelMask> {
    refine_boundary_near(frame, labels, terms, w, colour, params, None)
}

/// [`refine_boundary`] with the car's box (`[x0, y0, x1, y1]`, pixels,
/// inclusive) when one is known: with [`BoundaryStart::Segmentation`] and
/// [`BoundaryParams::near_box`], the band is cut only near that box.
///
/// # Errors
/// As [`refine_boundary`]; a box that is not finite or is inverted.
pub fn refine_boundary_near(
    frame: &Frame,
    labels: &SuperpixelLabels,
    terms: Option<&PoseTerms>,
    w: &Weights,
    colour: &ColourParams,
    params: &BoundaryParams,
    near: Option<[f64; 4]>,
) -> Result<PixelMask> {
    if let Some(b) = near {
        if !(b.iter().all(|v| v.is_finite()) && b[0] <= b[2] && b[1] <= b[3]) {
            return Err(invalid("boundary box", format!("{b:?} (finite, x0 ≤ x1, y0 ≤ y1)")));
        }
    }
    let start = frame.paint(labels)?;
    let mut pe = PixelEnergy::new(frame, terms, w, params)?;
    let (width, height) = frame.image.dimensions();
    let inside = pe.inside.clone();
    // Outside the box is background before anything else.
    let mut mask: Vec<bool> = start.iter().zip(&inside).map(|(&m, &i)| m && i).collect();
    let free = match params.start {
        BoundaryStart::Box => {
            // GrabCut's start: the box is car, the colour mixtures fitted
            // on it; every pixel inside the box is free.
            let model = ColourModel::fit(&frame.image, &inside, None, colour)?;
            pe.set_colour(&frame.image, &model, w.colour, &inside)?;
            mask.clone_from(&inside);
            inside.clone()
        }
        BoundaryStart::Segmentation => {
            let mut band = boundary_band(&start, params.band);
            if let (Some(b), Some(m)) = (near, params.near_box) {
                let (mx, my) = (m * (b[2] - b[0] + 1.0), m * (b[3] - b[1] + 1.0));
                let grown = [b[0] - mx, b[1] - my, b[2] + mx, b[3] + my];
                for (p, f) in band.iter_mut().enumerate() {
                    *f &= in_box(&grown, p as u32 % width, p as u32 / width);
                }
            }
            band
        }
    };
    // Round 0 cuts from the start; each later round re-fits the colour
    // model on the last cut and continues its max-flow (after a cut of one
    // label only, the model and so the cut stay).
    if params.rounds > 0 {
        let mut cut = PixelCut::new(&pe, &mask, &free)?;
        for _ in 1..params.rounds {
            let last = cut.labels();
            if last.iter().any(|&c| c) && last.iter().any(|&c| !c) {
                let model = ColourModel::fit(&frame.image, last, None, colour)?;
                pe.set_colour(&frame.image, &model, w.colour, &free)?;
                cut.recut(&pe)?;
            }
        }
        mask = cut.labels;
    }
    PixelMask::new(width, height, mask)
}
