//! Binary GentleBoost with regression stumps on binned features (Friedman,
//! Hastie & Tibshirani 2000; the binary case of TextonBoost's JointBoost,
//! specs/08 §1.4), and Platt's sigmoid calibration.

use serde::{Deserialize, Serialize};

/// `h(x) = left if x[feature] ≤ threshold else right`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Stump {
    pub(crate) feature: u32,
    pub(crate) threshold: f32,
    pub(crate) left: f32,
    pub(crate) right: f32,
}

/// The summed stump responses (the raw boosted confidence).
pub(crate) fn score(stumps: &[Stump], x: &[f32]) -> f64 {
    stumps
        .iter()
        .map(|s| if x[s.feature as usize] <= s.threshold { s.left } else { s.right } as f64)
        .sum()
}

/// Cut points of every feature: up to `bins − 1` distinct quantiles.
fn cut_points(x: &[Vec<f32>], bins: usize) -> Vec<Vec<f32>> {
    let d = x.first().map_or(0, Vec::len);
    (0..d)
        .map(|j| {
            let mut v: Vec<f32> = x.iter().map(|r| r[j]).collect();
            v.sort_by(f32::total_cmp);
            let mut cuts: Vec<f32> = (1..bins).map(|b| v[(b * (v.len() - 1)) / bins]).collect();
            cuts.dedup();
            cuts
        })
        .collect()
}

/// Trains `rounds` stumps on samples `x` with labels `y` and initial
/// weights `w`. Per round every feature's best cut is found from per-bin
/// sums of `w` and `w·z` (`z = ±1`), the stump minimising the weighted
/// squared error is kept (ties to the lower feature index), and the
/// weights become `w·exp(−z·h(x))`.
pub(crate) fn gentleboost(
    x: &[Vec<f32>],
    y: &[bool],
    w0: &[f64],
    rounds: usize,
    bins: usize,
) -> Vec<Stump> {
    let n = x.len();
    let d = x.first().map_or(0, Vec::len);
    if n == 0 || d == 0 {
        return Vec::new();
    }
    let cuts = cut_points(x, bins.clamp(2, 256));
    // bin(x) = number of cut points below x.
    let binned: Vec<Vec<u8>> = (0..d)
        .map(|j| x.iter().map(|r| cuts[j].partition_point(|&c| c < r[j]) as u8).collect())
        .collect();
    let z: Vec<f64> = y.iter().map(|&c| if c { 1.0 } else { -1.0 }).collect();
    let mut w: Vec<f64> = w0.to_vec();
    let mut stumps = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let best_of = |j: usize| -> (f64, usize, f64, f64) {
            let nb = cuts[j].len() + 1;
            let (mut sw, mut swz) = (vec![0f64; nb], vec![0f64; nb]);
            for (i, &b) in binned[j].iter().enumerate() {
                sw[b as usize] += w[i];
                swz[b as usize] += w[i] * z[i];
            }
            let (tw, twz): (f64, f64) = (sw.iter().sum(), swz.iter().sum());
            let (mut lw, mut lwz) = (0.0, 0.0);
            let mut best = (f64::NEG_INFINITY, 0, 0.0, 0.0);
            for c in 0..nb - 1 {
                lw += sw[c];
                lwz += swz[c];
                let (rw, rwz) = (tw - lw, twz - lwz);
                if lw <= 0.0 || rw <= 0.0 {
                    continue;
                }
                let gain = lwz * lwz / lw + rwz * rwz / rw;
                if gain > best.0 {
                    best = (gain, c, lwz / lw, rwz / rw);
                }
            }
            best
        };
        let per: Vec<(f64, usize, f64, f64)> = crate::par::map_range(d, best_of);
        let (j, &(gain, c, left, right)) = per.iter().enumerate().fold(
            (usize::MAX, &(f64::NEG_INFINITY, 0, 0.0, 0.0)),
            |acc, (j, b)| if b.0 > acc.1 .0 { (j, b) } else { acc },
        );
        if j == usize::MAX || !gain.is_finite() {
            break; // every feature is constant
        }
        let s = Stump {
            feature: j as u32,
            threshold: cuts[j][c],
            left: left as f32,
            right: right as f32,
        };
        for i in 0..n {
            let h = if binned[j][i] as usize <= c { s.left } else { s.right } as f64;
            w[i] *= (-z[i] * h).exp();
        }
        // Renormalise so the weights keep their scale over many rounds.
        let total: f64 = w.iter().sum();
        if total > 0.0 {
            let k = n as f64 / total;
            w.iter_mut().for_each(|v| *v *= k);
        }
        stumps.push(s);
    }
    stumps
}

/// Platt scaling: `(a, b)` of `P = 1/(1 + exp(−(a·f + b)))` maximising the
/// weighted likelihood of the labels, with Platt's smoothed targets, by
/// Newton's method.
pub(crate) fn platt(f: &[f64], y: &[bool], w: &[f64]) -> (f64, f64) {
    let (pos, neg): (f64, f64) =
        y.iter()
            .zip(w)
            .fold((0.0, 0.0), |(p, n), (&c, &wi)| if c { (p + wi, n) } else { (p, n + wi) });
    if pos <= 0.0 || neg <= 0.0 {
        return (1.0, 0.0);
    }
    let (tp, tn) = ((pos + 1.0) / (pos + 2.0), 1.0 / (neg + 2.0));
    let (mut a, mut b) = (1.0, 0.0);
    for _ in 0..100 {
        let (mut ga, mut gb, mut haa, mut hab, mut hbb) = (0.0, 0.0, 1e-9, 0.0, 1e-9);
        for ((&fi, &c), &wi) in f.iter().zip(y).zip(w) {
            let t = if c { tp } else { tn };
            let p = 1.0 / (1.0 + (-(a * fi + b)).exp());
            let r = wi * (p - t);
            ga += r * fi;
            gb += r;
            let s = wi * p * (1.0 - p);
            haa += s * fi * fi;
            hab += s * fi;
            hbb += s;
        }
        let det = haa * hbb - hab * hab;
        if det.abs() < 1e-300 {
            break;
        }
        let (da, db) = ((hbb * ga - hab * gb) / det, (haa * gb - hab * ga) / det);
        a -= da;
        b -= db;
        if da.abs() + db.abs() < 1e-10 {
            break;
        }
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stumps_learn_a_threshold_and_platt_calibrates() {
        // Label = x0 > 0.3, with x1 noise.
        let x: Vec<Vec<f32>> = (0..1000)
            .map(|i| vec![(i as f32 / 1000.0), ((i * 7919) % 1000) as f32 / 1000.0])
            .collect();
        let y: Vec<bool> = x.iter().map(|r| r[0] > 0.3).collect();
        let s = gentleboost(&x, &y, &vec![1.0; 1000], 20, 64);
        assert_eq!(s[0].feature, 0);
        assert!((s[0].threshold - 0.3).abs() < 0.02, "{}", s[0].threshold);
        let f: Vec<f64> = x.iter().map(|r| score(&s, r)).collect();
        let correct = f.iter().zip(&y).filter(|(v, &c)| (**v > 0.0) == c).count();
        assert!(correct >= 990, "{correct}");
        let (a, b) = platt(&f, &y, &vec![1.0; 1000]);
        let p = |v: f64| 1.0 / (1.0 + (-(a * v + b)).exp());
        assert!(p(f[900]) > 0.9 && p(f[100]) < 0.1);
    }
}
