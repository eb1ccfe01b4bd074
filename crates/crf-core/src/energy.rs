//! Binary energies with unary and submodular pairwise terms, and their
//! exact minimisation through an s-t cut.

use crate::error::{Error, Result};
use crate::graph::StGraph;

/// A labelling of the sites: `true` is label 1 (in the paper, "car").
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Labeling(Vec<bool>);

impl Labeling {
    /// All sites labelled 0.
    pub fn zeros(n: usize) -> Labeling {
        Labeling(vec![false; n])
    }

    /// The label of site `i`.
    pub fn get(&self, i: usize) -> bool {
        self.0[i]
    }

    /// Sets the label of site `i`.
    pub fn set(&mut self, i: usize, label: bool) {
        self.0[i] = label;
    }

    /// Number of sites.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are no sites.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Number of sites with label 1.
    pub fn count_ones(&self) -> usize {
        self.0.iter().filter(|&&b| b).count()
    }

    /// The labels as a slice.
    pub fn as_slice(&self) -> &[bool] {
        &self.0
    }

    /// The labels as a vector.
    pub fn into_vec(self) -> Vec<bool> {
        self.0
    }
}

impl From<Vec<bool>> for Labeling {
    fn from(v: Vec<bool>) -> Self {
        Labeling(v)
    }
}

/// A pairwise cost between two sites.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PairTerm {
    /// `w · [x_i ≠ x_j]` with `w ≥ 0`.
    Potts(f64),
    /// A general table `t[x_i][x_j]`, submodular:
    /// `t[0][0] + t[1][1] ≤ t[0][1] + t[1][0]`.
    Table([[f64; 2]; 2]),
}

impl PairTerm {
    /// The cost for the labels `(x_i, x_j)`.
    #[inline]
    pub fn cost(&self, xi: bool, xj: bool) -> f64 {
        match *self {
            PairTerm::Potts(w) => {
                if xi != xj {
                    w
                } else {
                    0.0
                }
            }
            PairTerm::Table(t) => t[xi as usize][xj as usize],
        }
    }
}

/// One pairwise term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pairwise {
    /// First site.
    pub i: u32,
    /// Second site.
    pub j: u32,
    /// The cost.
    pub term: PairTerm,
}

/// A binary energy `E(x) = c + Σ_i E_i(x_i) + Σ_(i,j) E_ij(x_i, x_j)` over
/// labels `x_i ∈ {0, 1}`, with every pairwise term submodular so that the
/// exact minimum is one s-t cut away (Kolmogorov & Zabih, PAMI 2004).
///
/// Every term is validated when added: NaN, infinite, out-of-range and
/// non-submodular terms are errors, so a built energy always reduces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BinaryEnergy {
    unary: Vec<[f64; 2]>,
    pairs: Vec<Pairwise>,
    constant: f64,
}

/// The result of [`BinaryEnergy::minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// A minimising labelling.
    pub labeling: Labeling,
    /// Its energy, evaluated term by term.
    pub energy: f64,
    /// How the reduction went.
    pub info: MinimizeInfo,
}

/// Diagnostics of one minimisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinimizeInfo {
    /// The max-flow value returned by the solver.
    pub flow: f64,
    /// The constant removed by the reduction: `energy ≈ flow + constant`.
    pub constant: f64,
    /// Number of s-t edges (pairs of arcs) added.
    pub edges: usize,
}

fn check_finite(what: impl FnOnce() -> String, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::NotFinite { what: what(), value: v })
    }
}

impl BinaryEnergy {
    /// An energy over `n` sites with all costs zero.
    pub fn new(n: usize) -> BinaryEnergy {
        BinaryEnergy { unary: vec![[0.0; 2]; n], pairs: Vec::new(), constant: 0.0 }
    }

    /// Number of sites.
    pub fn len(&self) -> usize {
        self.unary.len()
    }

    /// Whether there are no sites.
    pub fn is_empty(&self) -> bool {
        self.unary.is_empty()
    }

    fn site(&self, i: usize) -> Result<()> {
        if i < self.unary.len() {
            Ok(())
        } else {
            Err(Error::SiteOutOfRange { site: i, len: self.unary.len() })
        }
    }

    /// Adds `e0` to the cost of label 0 at site `i` and `e1` to label 1.
    ///
    /// # Errors
    /// [`Error::SiteOutOfRange`], [`Error::NotFinite`].
    pub fn add_unary(&mut self, i: usize, e0: f64, e1: f64) -> Result<()> {
        self.site(i)?;
        check_finite(|| format!("unary cost of site {i}, label 0"), e0)?;
        check_finite(|| format!("unary cost of site {i}, label 1"), e1)?;
        self.unary[i][0] += e0;
        self.unary[i][1] += e1;
        Ok(())
    }

    /// Adds a constant to every labelling's energy.
    ///
    /// # Errors
    /// [`Error::NotFinite`].
    pub fn add_constant(&mut self, c: f64) -> Result<()> {
        check_finite(|| "constant".into(), c)?;
        self.constant += c;
        Ok(())
    }

    fn pair_sites(&self, i: usize, j: usize) -> Result<()> {
        self.site(i)?;
        self.site(j)?;
        if i == j {
            return Err(Error::SelfLoop { site: i });
        }
        Ok(())
    }

    /// Adds the Potts term `w · [x_i ≠ x_j]`.
    ///
    /// # Errors
    /// [`Error::SiteOutOfRange`], [`Error::SelfLoop`], [`Error::NotFinite`],
    /// [`Error::NegativeWeight`].
    pub fn add_potts(&mut self, i: usize, j: usize, w: f64) -> Result<()> {
        self.pair_sites(i, j)?;
        check_finite(|| format!("Potts weight of ({i}, {j})"), w)?;
        if w < 0.0 {
            return Err(Error::NegativeWeight { i, j, weight: w });
        }
        self.pairs.push(Pairwise { i: i as u32, j: j as u32, term: PairTerm::Potts(w) });
        Ok(())
    }

    /// Adds a general pairwise table `t[x_i][x_j]`.
    ///
    /// # Errors
    /// [`Error::SiteOutOfRange`], [`Error::SelfLoop`], [`Error::NotFinite`],
    /// [`Error::NotSubmodular`] if `t[0][0] + t[1][1] > t[0][1] + t[1][0]`.
    pub fn add_pairwise(&mut self, i: usize, j: usize, t: [[f64; 2]; 2]) -> Result<()> {
        self.pair_sites(i, j)?;
        for (a, row) in t.iter().enumerate() {
            for (b, &v) in row.iter().enumerate() {
                check_finite(|| format!("pairwise cost E{a}{b} of ({i}, {j})"), v)?;
            }
        }
        let excess = t[0][0] + t[1][1] - t[0][1] - t[1][0];
        if excess > 0.0 {
            return Err(Error::NotSubmodular { i, j, excess });
        }
        self.pairs.push(Pairwise { i: i as u32, j: j as u32, term: PairTerm::Table(t) });
        Ok(())
    }

    /// The unary costs `[E_i(0), E_i(1)]` of every site.
    pub fn unaries(&self) -> &[[f64; 2]] {
        &self.unary
    }

    /// The pairwise terms.
    pub fn pairwise(&self) -> &[Pairwise] {
        &self.pairs
    }

    /// The constant term.
    pub fn constant(&self) -> f64 {
        self.constant
    }

    /// The energy of a labelling.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if the labelling has the wrong length.
    pub fn energy(&self, x: &Labeling) -> Result<f64> {
        if x.len() != self.len() {
            return Err(Error::LengthMismatch { expected: self.len(), got: x.len() });
        }
        let mut e = self.constant;
        for (u, &xi) in self.unary.iter().zip(x.as_slice()) {
            e += u[xi as usize];
        }
        for p in &self.pairs {
            e += p.term.cost(x.get(p.i as usize), x.get(p.j as usize));
        }
        Ok(e)
    }

    /// Writes the s-t graph of the energy into `g` and returns the constant
    /// `c` such that, for every labelling `x`, `E(x) = c + cut(x)`, where
    /// `cut(x)` is the capacity of the cut with the label-1 sites on the
    /// sink side. All capacities written are non-negative.
    ///
    /// Each pairwise table `(A, B, C, D) = (E00, E01, E10, E11)` is split as
    /// `A + (C − A)·x_i + (D − C)·x_j + (B + C − A − D)·(1 − x_i)·x_j`: two
    /// unaries and one arc `i → j` of capacity `B + C − A − D ≥ 0`. A Potts
    /// term becomes the arc pair `i ⇄ j` of capacity `w`. Each site's total
    /// unary `E_i(0) + Δ·x_i` becomes a source arc of capacity `Δ` (Δ ≥ 0) or
    /// a sink arc of capacity `−Δ` (Δ < 0).
    ///
    /// # Complexity
    /// O(sites + pairs).
    pub fn build_graph<G: StGraph + ?Sized>(&self, g: &mut G) -> (f64, usize) {
        let n = self.len();
        g.reset(n);
        let mut delta: Vec<f64> = self.unary.iter().map(|u| u[1] - u[0]).collect();
        let mut constant = self.constant + self.unary.iter().map(|u| u[0]).sum::<f64>();
        let mut edges = 0;
        for p in &self.pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            match p.term {
                PairTerm::Potts(w) => {
                    if w > 0.0 {
                        g.add_edge(i, j, w, w);
                        edges += 1;
                    }
                }
                PairTerm::Table([[a, b], [c, d]]) => {
                    constant += a;
                    delta[i] += c - a;
                    delta[j] += d - c;
                    let k = b + c - a - d;
                    if k > 0.0 {
                        g.add_edge(i, j, k, 0.0);
                        edges += 1;
                    }
                }
            }
        }
        for (i, &d) in delta.iter().enumerate() {
            if d > 0.0 {
                g.add_tweights(i, d, 0.0);
            } else if d < 0.0 {
                g.add_tweights(i, 0.0, -d);
                constant += d;
            }
        }
        (constant, edges)
    }

    /// The exact minimum of the energy, by one max-flow in `g`.
    ///
    /// # Errors
    /// [`Error::SolverFailed`] if the solver returns a non-finite flow.
    ///
    /// # Example
    /// See the crate documentation.
    pub fn minimize<G: StGraph + ?Sized>(&self, g: &mut G) -> Result<Minimum> {
        let (constant, edges) = self.build_graph(g);
        let flow = g.maxflow();
        if !flow.is_finite() {
            return Err(Error::SolverFailed { flow });
        }
        let labeling = Labeling((0..self.len()).map(|i| g.is_sink(i)).collect());
        let energy = self.energy(&labeling)?;
        Ok(Minimum { labeling, energy, info: MinimizeInfo { flow, constant, edges } })
    }
}
