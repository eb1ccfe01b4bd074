//! The toy model: the multiclass SVM of Crammer & Singer as a structural
//! SVM.

use crate::error::{Error, Result};
use crate::linalg::dot;
use crate::model::StructuredModel;

/// Multiclass classification with `classes` classes over `features`-long
/// inputs: weights are a `classes × features` matrix `W` (row-major), the
/// prediction is `argmax_y W_y·x`, the loss is 0/1.
///
/// In the energy form of [`StructuredModel`] the joint feature is
/// `Ψ(x, y) = −e_y ⊗ x` (so `wᵀΨ = −W_y·x`): the learning problem is then
/// exactly Crammer–Singer's, `λ/2‖W‖² + (1/n)Σ_i max_y [Δ(y_i, y) + W_y·x_i − W_{y_i}·x_i]`,
/// the objective `../shared/peers/peer_ssvm.py` optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Multiclass {
    classes: usize,
    features: usize,
}

/// A labelled example: features and class.
pub type Example = (Vec<f64>, usize);

impl Multiclass {
    /// A model with the given numbers of classes and features.
    ///
    /// # Errors
    /// [`Error::InvalidParams`] if either is 0.
    pub fn new(classes: usize, features: usize) -> Result<Self> {
        if classes == 0 || features == 0 {
            return Err(Error::InvalidParams {
                what: "multiclass shape",
                message: format!("{classes} classes × {features} features"),
            });
        }
        Ok(Multiclass { classes, features })
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Number of features.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Class scores `W_y·x`.
    fn scores<'a>(&'a self, w: &'a [f64], x: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        w.chunks_exact(self.features).map(move |row| dot(row, x))
    }

    /// The predicted class `argmax_y W_y·x` (ties: the smallest class).
    pub fn predict(&self, w: &[f64], x: &[f64]) -> usize {
        argmax(self.scores(w, x))
    }

    /// Fraction of examples predicted correctly.
    pub fn accuracy(&self, w: &[f64], data: &[Example]) -> f64 {
        let ok = data.iter().filter(|(x, y)| self.predict(w, x) == *y).count();
        ok as f64 / data.len().max(1) as f64
    }

    /// The primal objective at `w`, computed directly (every class tried).
    pub fn primal(&self, w: &[f64], data: &[Example], lambda: f64) -> f64 {
        let hinge: f64 = data
            .iter()
            .map(|(x, y)| {
                let s: Vec<f64> = self.scores(w, x).collect();
                let aug = (0..self.classes)
                    .map(|c| s[c] + if c == *y { 0.0 } else { 1.0 })
                    .fold(f64::NEG_INFINITY, f64::max);
                (aug - s[*y]).max(0.0)
            })
            .sum();
        0.5 * lambda * w.iter().map(|v| v * v).sum::<f64>() + hinge / data.len().max(1) as f64
    }

    /// Reads `label f1 … fd` lines (whitespace-separated; blank lines and
    /// `#` comments skipped). The class count is the largest label + 1.
    ///
    /// # Errors
    /// [`Error::Parse`] naming the line: a bad label, a bad or non-finite
    /// feature, a line with a different number of features;
    /// [`Error::EmptyData`] if there are no examples.
    pub fn read_text(text: &str) -> Result<(Multiclass, Vec<Example>)> {
        let mut data = Vec::new();
        let mut d = None;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let t = raw.split('#').next().unwrap_or("").trim();
            if t.is_empty() {
                continue;
            }
            let mut toks = t.split_whitespace();
            let lab = toks.next().unwrap_or("");
            let y: usize = lab.parse().map_err(|_| Error::Parse {
                line,
                message: format!("label `{lab}` is not a non-negative integer"),
            })?;
            let x = toks
                .enumerate()
                .map(|(j, tok)| {
                    let v: f64 = tok.parse().map_err(|_| Error::Parse {
                        line,
                        message: format!("feature {} `{tok}` is not a number", j + 1),
                    })?;
                    if v.is_finite() {
                        Ok(v)
                    } else {
                        Err(Error::Parse { line, message: format!("feature {} is {v}", j + 1) })
                    }
                })
                .collect::<Result<Vec<f64>>>()?;
            match d {
                None if x.is_empty() => {
                    return Err(Error::Parse { line, message: "no features".into() })
                }
                None => d = Some(x.len()),
                Some(d) if d != x.len() => {
                    return Err(Error::Parse {
                        line,
                        message: format!("{} features, earlier lines have {d}", x.len()),
                    })
                }
                Some(_) => {}
            }
            data.push((x, y));
        }
        let d = d.ok_or(Error::EmptyData)?;
        let classes = data.iter().map(|e| e.1).max().unwrap_or(0) + 1;
        Ok((Multiclass::new(classes, d)?, data))
    }
}

fn argmax(it: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (c, s) in it.enumerate() {
        if s > best.1 {
            best = (c, s);
        }
    }
    best.0
}

impl StructuredModel for Multiclass {
    type Error = crate::Error;
    type Input = Vec<f64>;
    type Output = usize;

    fn dim(&self) -> usize {
        self.classes * self.features
    }

    fn joint_feature(&self, x: &Vec<f64>, y: &usize, out: &mut [f64]) -> crate::Result<()> {
        out.fill(0.0);
        if *y >= self.classes {
            return Err(crate::Error::InvalidParams {
                what: "class",
                message: format!("{y} (the model has {} classes)", self.classes),
            });
        }
        let row = &mut out[y * self.features..(y + 1) * self.features];
        for (o, v) in row.iter_mut().zip(x) {
            *o = -v;
        }
        Ok(())
    }

    fn loss(&self, y_true: &usize, y: &usize) -> f64 {
        if y_true == y {
            0.0
        } else {
            1.0
        }
    }

    /// Exhaustive: `argmin_y −W_y·x − Δ(y*, y)`.
    fn oracle(&self, w: &[f64], x: &Vec<f64>, y_true: &usize) -> crate::Result<usize> {
        Ok(argmax(
            self.scores(w, x).enumerate().map(|(c, s)| s + if c == *y_true { 0.0 } else { 1.0 }),
        ))
    }
}
