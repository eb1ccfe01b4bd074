//! Toy objectives with sound, monotone bounds.

use bnb_pose::Objective;
use geometry::{Dim, Interval, Pose, PoseCell, PoseSpace};
use std::f64::consts::{PI, TAU};

/// Implements [`Objective`] for a toy with infallible `s` (score) and `b`
/// (bound) methods.
macro_rules! toy_objective {
    ($t:ty) => {
        impl Objective for $t {
            type Error = bnb_pose::Error;
            fn score(&self, p: &Pose) -> bnb_pose::Result<f64> {
                Ok(self.s(p))
            }
            fn bound(&self, cell: &PoseCell) -> bnb_pose::Result<f64> {
                Ok(self.b(cell))
            }
        }
    };
}

/// xorshift64*.
pub(crate) struct Rng(pub(crate) u64);
impl Rng {
    pub(crate) fn f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
}

/// Circular distance between two angles.
pub(crate) fn circ(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

/// Circular distance from angle `c` to the arc `iv` (0 inside).
fn circ_to(iv: Interval, c: f64) -> f64 {
    if iv.width() >= TAU {
        return 0.0;
    }
    let k = ((iv.lo() - c) / TAU).ceil();
    if c + k * TAU <= iv.hi() {
        return 0.0;
    }
    circ(c, iv.lo()).min(circ(c, iv.hi()))
}

/// Distance from `c` to the interval (0 inside).
fn lin_to(iv: Interval, c: f64) -> f64 {
    (c.clamp(iv.lo(), iv.hi()) - c).abs()
}

/// A small space of `2^10` azimuth leaves with every other parameter a
/// single leaf: the 1-D problem.
pub(crate) fn space_1d() -> PoseSpace {
    let d = PoseSpace::default();
    let mut res = d.resolution();
    res[Dim::Azimuth as usize] = TAU / 1024.0;
    let root = d
        .root()
        .with(Dim::Elevation, Interval::new(1.0, 1.5).unwrap())
        .with(Dim::Depth, Interval::new(8.0, 9.0).unwrap())
        .with(Dim::U, Interval::new(0.0, 0.05).unwrap())
        .with(Dim::V, Interval::new(0.0, 0.05).unwrap());
    PoseSpace::new(root, res).unwrap()
}

/// A 6-D space with `16 × 4 × 1 × 8 × 8 × 8` = 32 768 leaves.
pub(crate) fn space_6d() -> PoseSpace {
    let d = PoseSpace::default();
    let mut res = d.resolution();
    res[Dim::Azimuth as usize] = TAU / 16.0;
    res[Dim::Depth as usize] = 46.0 / 8.0;
    res[Dim::U as usize] = 55f64.to_radians() / 8.0;
    res[Dim::V as usize] = 55f64.to_radians() / 8.0;
    PoseSpace::new(d.root(), res).unwrap()
}

/// `max_k h_k · exp(−(d(a, c_k)/s_k)²)` over the azimuth: multimodal, with
/// an exact bound (each bump's maximum over an arc is at its nearest point).
pub(crate) struct Bumps1d {
    bumps: Vec<(f64, f64, f64)>,
}

impl Bumps1d {
    pub(crate) fn random(rng: &mut Rng) -> Self {
        let n = 2 + (rng.f64() * 6.0) as usize;
        let bumps = (0..n)
            .map(|_| (rng.range(0.2, 1.0), rng.range(-PI, PI), rng.range(0.05, 0.8)))
            .collect();
        Bumps1d { bumps }
    }
}

toy_objective!(Bumps1d);

impl Bumps1d {
    pub(crate) fn s(&self, p: &Pose) -> f64 {
        self.bumps
            .iter()
            .map(|&(h, c, s)| h * (-(circ(p.azimuth, c) / s).powi(2)).exp())
            .fold(f64::NEG_INFINITY, f64::max)
    }
    pub(crate) fn b(&self, cell: &PoseCell) -> f64 {
        let a = cell.get(Dim::Azimuth);
        self.bumps
            .iter()
            .map(|&(h, c, s)| h * (-(circ_to(a, c) / s).powi(2)).exp())
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// `Σ_d h_d · exp(−(dist_d/s_d)²)`: separable, with an exact bound.
pub(crate) struct Separable {
    terms: [(f64, f64, f64); 6],
}

impl Separable {
    pub(crate) fn random(rng: &mut Rng, space: &PoseSpace) -> Self {
        let root = space.root();
        let terms = Dim::ALL.map(|d| {
            let iv = root.get(d);
            let c = rng.range(iv.lo(), iv.hi());
            let s = (0.1 + rng.f64()) * iv.width().max(0.1) * 0.3;
            (rng.range(0.1, 1.0), c, s)
        });
        Separable { terms }
    }
}

toy_objective!(Separable);

impl Separable {
    pub(crate) fn s(&self, p: &Pose) -> f64 {
        Dim::ALL
            .iter()
            .map(|&d| {
                let (h, c, s) = self.terms[d as usize];
                let x = p.get(d);
                let dist = if d == Dim::Azimuth { circ(x, c) } else { (x - c).abs() };
                h * (-(dist / s).powi(2)).exp()
            })
            .sum()
    }
    pub(crate) fn b(&self, cell: &PoseCell) -> f64 {
        Dim::ALL
            .iter()
            .map(|&d| {
                let (h, c, s) = self.terms[d as usize];
                let iv = cell.get(d);
                let dist = if d == Dim::Azimuth { circ_to(iv, c) } else { lin_to(iv, c) };
                h * (-(dist / s).powi(2)).exp()
            })
            .sum()
    }
}

/// `−‖A z‖² + γ·cos(3a)` with `z` the pose normalised to the root box:
/// non-separable (a random coupling matrix), multimodal in the azimuth; the
/// bound comes from interval arithmetic (sound and monotone, not exact).
pub(crate) struct Coupled {
    a: [[f64; 6]; 6],
    centre: [f64; 6],
    scale: [f64; 6],
    gamma: f64,
}

impl Coupled {
    pub(crate) fn random(rng: &mut Rng, space: &PoseSpace) -> Self {
        let root = space.root();
        let mut a = [[0.0; 6]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = if i == j { rng.range(0.5, 1.5) } else { rng.range(-0.6, 0.6) };
            }
        }
        let centre = Dim::ALL.map(|d| rng.range(root.get(d).lo(), root.get(d).hi()));
        let scale = Dim::ALL.map(|d| 1.0 / root.get(d).width().max(0.1));
        Coupled { a, centre, scale, gamma: rng.range(0.0, 0.5) }
    }
}

toy_objective!(Coupled);

impl Coupled {
    pub(crate) fn s(&self, p: &Pose) -> f64 {
        let x = p.to_array();
        let z: Vec<f64> = (0..6).map(|k| (x[k] - self.centre[k]) * self.scale[k]).collect();
        let q: f64 = self
            .a
            .iter()
            .map(|row| row.iter().zip(&z).map(|(a, z)| a * z).sum::<f64>().powi(2))
            .sum();
        -q + self.gamma * (3.0 * p.azimuth).cos()
    }
    pub(crate) fn b(&self, cell: &PoseCell) -> f64 {
        let z: Vec<Interval> =
            (0..6).map(|k| cell.dims[k].add_scalar(-self.centre[k]).scale(self.scale[k])).collect();
        let mut q = Interval::point(0.0);
        for row in &self.a {
            let mut y = Interval::point(0.0);
            for (a, z) in row.iter().zip(&z) {
                y = y.add(z.scale(*a));
            }
            q = q.add(y.sqr());
        }
        let c = cell.get(Dim::Azimuth).scale(3.0).cos();
        -q.lo() + self.gamma * c.hi()
    }
}

/// A bound that is too low on part of the space (wrong on purpose).
pub(crate) struct Unsound<O>(pub(crate) O);

impl<O: Objective<Error = bnb_pose::Error>> Objective for Unsound<O> {
    type Error = bnb_pose::Error;
    fn score(&self, p: &Pose) -> bnb_pose::Result<f64> {
        self.0.score(p)
    }
    fn bound(&self, cell: &PoseCell) -> bnb_pose::Result<f64> {
        let b = self.0.bound(cell)?;
        Ok(if cell.get(Dim::Azimuth).lo() >= 0.0 { b - 10.0 } else { b })
    }
}

/// A cheap, Lipschitz objective whose bound `f(centre) + Σ L_k·w_k/2` is
/// loose, so the search expands many cells (the benchmark includes this
/// file for it).
pub(crate) struct Lipschitz {
    pub(crate) c: [f64; 6],
    pub(crate) l: [f64; 6],
}

toy_objective!(Lipschitz);

impl Lipschitz {
    pub(crate) fn s(&self, p: &Pose) -> f64 {
        let x = p.to_array();
        -(0..6).map(|k| self.l[k] * (x[k] - self.c[k]).abs()).sum::<f64>()
    }
    pub(crate) fn b(&self, cell: &PoseCell) -> f64 {
        let w = cell.widths();
        self.s(&cell.centre()) + (0..6).map(|k| self.l[k] * w[k] / 2.0).sum::<f64>()
    }
}
