//! Closed intervals of `f64` with outward-rounded arithmetic.
//!
//! Every operation returns an interval that contains the exact real result
//! for every choice of operands in the input intervals. Basic operations
//! (`+ − × ÷ √`) are correctly rounded by IEEE 754, so moving each end at
//! least one ulp outward is enough (done branch-free, by a relative step of
//! 2⁻⁵², which moves one to three ulps). The transcendental functions use exact extremum
//! analysis (where a sine or cosine reaches ±1 inside the interval) and widen
//! the computed end values by a few ulps, which covers the error of the
//! platform's `sin`/`cos`/`tan` (below one ulp on every mainstream libm).

use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::error::{Error, Result};

/// A closed interval `[lo, hi]` with `lo ≤ hi`; both ends may be infinite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 2]", into = "[f64; 2]")]
pub struct Interval {
    lo: f64,
    hi: f64,
}

impl TryFrom<[f64; 2]> for Interval {
    type Error = Error;
    fn try_from(v: [f64; 2]) -> Result<Self> {
        Interval::new(v[0], v[1])
    }
}

impl From<Interval> for [f64; 2] {
    fn from(i: Interval) -> Self {
        [i.lo, i.hi]
    }
}

/// Moves `x` down by at least one ulp (−∞ stays): `x − (|x|·2⁻⁵² + 2⁻¹⁰⁷⁴)`.
/// `|x|·2⁻⁵²` is at least the gap below `x` (for subnormal `x`, the
/// smallest subnormal is), and rounding to nearest is monotone, so the
/// result is at most `x.next_down()` — a branch-free stand-in for it,
/// which is what the interval operations spend most of their time in.
#[inline(always)]
fn dn(x: f64) -> f64 {
    x - step(x)
}

/// Moves `x` up by at least one ulp (+∞ stays); see [`dn`].
#[inline(always)]
fn up(x: f64) -> f64 {
    x + step(x)
}

/// `|x|·2⁻⁵² + 2⁻¹⁰⁷⁴`, capped at `f64::MAX` so that an infinite end stays
/// put instead of becoming NaN.
#[inline(always)]
fn step(x: f64) -> f64 {
    let s = x.abs() * f64::EPSILON;
    // A plain comparison (one `minsd`): a NaN `s` gives `MAX`, and `x`
    // stays NaN.
    (if s < f64::MAX { s } else { f64::MAX }) + f64::from_bits(1)
}

/// Widening used after `sin`, `cos` and `tan`: four ulps of the value (and at
/// least four ulps of 1), which is above the error of any common libm.
#[inline]
fn trig_slack(x: f64) -> f64 {
    4.0 * f64::EPSILON * x.abs().max(1.0)
}

impl Interval {
    /// The interval `[lo, hi]`.
    ///
    /// # Errors
    /// [`Error::NotFinite`] if an end is NaN, [`Error::InvertedInterval`] if
    /// `lo > hi`.
    pub fn new(lo: f64, hi: f64) -> Result<Self> {
        if lo.is_nan() || hi.is_nan() {
            return Err(Error::NotFinite {
                what: "interval end".into(),
                value: if lo.is_nan() { lo } else { hi },
            });
        }
        if lo > hi {
            return Err(Error::InvertedInterval { what: "interval".into(), lo, hi });
        }
        Ok(Interval { lo, hi })
    }

    /// The degenerate interval `[x, x]`. A NaN input gives the whole real
    /// line, which is the only sound answer.
    pub fn point(x: f64) -> Self {
        if x.is_nan() {
            Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY }
        } else {
            Interval { lo: x, hi: x }
        }
    }

    /// The smallest interval holding both `a` and `b`, in any order (NaN
    /// gives the whole line).
    pub fn hull_of(a: f64, b: f64) -> Self {
        if a.is_nan() || b.is_nan() {
            return Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
        }
        Interval { lo: a.min(b), hi: a.max(b) }
    }

    /// Lower end.
    #[inline]
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// Upper end.
    #[inline]
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// `hi − lo`.
    #[inline]
    pub fn width(self) -> f64 {
        self.hi - self.lo
    }

    /// The midpoint `(lo + hi) / 2`.
    #[inline]
    pub fn mid(self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// Whether `x` lies in the closed interval.
    #[inline]
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// Whether `other` lies entirely inside `self`.
    #[inline]
    pub fn contains_interval(self, other: Interval) -> bool {
        self.lo <= other.lo && other.hi <= self.hi
    }

    /// The two halves `[lo, mid]` and `[mid, hi]`.
    pub fn bisect(self) -> (Interval, Interval) {
        let m = self.mid();
        (Interval { lo: self.lo, hi: m }, Interval { lo: m, hi: self.hi })
    }

    /// The smallest interval holding both.
    pub fn hull(self, other: Interval) -> Interval {
        Interval { lo: self.lo.min(other.lo), hi: self.hi.max(other.hi) }
    }

    /// The intersection, or `None` if they are disjoint.
    pub fn intersect(self, other: Interval) -> Option<Interval> {
        let lo = self.lo.max(other.lo);
        let hi = self.hi.min(other.hi);
        (lo <= hi).then_some(Interval { lo, hi })
    }

    /// Sum.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn add(self, o: Interval) -> Interval {
        Interval { lo: dn(self.lo + o.lo), hi: up(self.hi + o.hi) }
    }

    /// Difference `self − o`.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn sub(self, o: Interval) -> Interval {
        Interval { lo: dn(self.lo - o.hi), hi: up(self.hi - o.lo) }
    }

    /// Negation (exact).
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn neg(self) -> Interval {
        Interval { lo: -self.hi, hi: -self.lo }
    }

    /// Adds a constant.
    #[inline]
    pub fn add_scalar(self, c: f64) -> Interval {
        self.add(Interval::point(c))
    }

    /// Product.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn mul(self, o: Interval) -> Interval {
        let p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        // 0 × ∞ gives NaN; the only sound answer then is the whole line.
        if p.iter().any(|x| x.is_nan()) {
            return Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
        }
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval { lo: dn(lo), hi: up(hi) }
    }

    /// Product when `self` is known to be non-negative (`lo ≥ 0`): two
    /// multiplications instead of four. Falls back to [`Interval::mul`]
    /// otherwise, so it is always sound.
    #[inline]
    pub fn mul_nonneg(self, o: Interval) -> Interval {
        if self.lo.is_nan() || self.lo < 0.0 {
            return self.mul(o);
        }
        let lo = if o.lo >= 0.0 { self.lo * o.lo } else { self.hi * o.lo };
        let hi = if o.hi >= 0.0 { self.hi * o.hi } else { self.lo * o.hi };
        if lo.is_nan() || hi.is_nan() {
            return Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
        }
        Interval { lo: dn(lo), hi: up(hi) }
    }

    /// Product with a constant (two products instead of four).
    #[inline]
    pub fn scale(self, c: f64) -> Interval {
        let (a, b) = if c >= 0.0 { (self.lo * c, self.hi * c) } else { (self.hi * c, self.lo * c) };
        // 0 × ∞ (or a NaN constant): the whole line, as `mul` gives.
        if a.is_nan() || b.is_nan() {
            return Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
        }
        Interval { lo: dn(a), hi: up(b) }
    }

    /// `1 / self`, or `None` if the interval contains zero (two divisions
    /// instead of the four of `div`).
    #[inline]
    pub fn recip(self) -> Option<Interval> {
        if self.lo <= 0.0 && self.hi >= 0.0 || self.lo.is_nan() || self.hi.is_nan() {
            return None;
        }
        // 1/x decreases on each side of 0 (and 1/±∞ = ±0 exactly).
        Some(Interval { lo: dn(1.0 / self.hi), hi: up(1.0 / self.lo) })
    }

    /// Square `x²` (tighter than `x · x`: the two factors are the same
    /// variable).
    pub fn sqr(self) -> Interval {
        let a = self.lo * self.lo;
        let b = self.hi * self.hi;
        if self.lo <= 0.0 && self.hi >= 0.0 {
            Interval { lo: 0.0, hi: up(a.max(b)) }
        } else {
            Interval { lo: dn(a.min(b)).max(0.0), hi: up(a.max(b)) }
        }
    }

    /// Quotient `self / o`, or `None` if `o` contains zero.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn div(self, o: Interval) -> Option<Interval> {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return None;
        }
        let q = [self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi];
        if q.iter().any(|x| x.is_nan()) {
            return Some(Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY });
        }
        let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Interval { lo: dn(lo), hi: up(hi) })
    }

    /// Square root of the non-negative part (negative parts are cut off,
    /// which is sound for quantities known to be ≥ 0 such as sums of
    /// squares).
    pub fn sqrt(self) -> Interval {
        let lo = self.lo.max(0.0);
        let hi = self.hi.max(0.0);
        Interval { lo: dn(lo.sqrt()).max(0.0), hi: up(hi.sqrt()) }
    }

    /// The exact range of `sin` over the interval (widened by a few ulps).
    pub fn sin(self) -> Interval {
        trig_range(self, f64::sin, FRAC_PI_2, -FRAC_PI_2)
    }

    /// The exact range of `cos` over the interval (widened by a few ulps).
    pub fn cos(self) -> Interval {
        trig_range(self, f64::cos, 0.0, PI)
    }

    /// The range of `tan` on an interval inside `(−π/2, π/2)`, where `tan`
    /// is increasing; `None` outside that domain.
    pub fn tan(self) -> Option<Interval> {
        if self.lo <= -FRAC_PI_2 || self.hi >= FRAC_PI_2 {
            return None;
        }
        let a = self.lo.tan();
        let b = self.hi.tan();
        Some(Interval { lo: a - trig_slack(a), hi: b + trig_slack(b) })
    }
}

/// Whether some `c + k·2π` (k integer) lies in `[lo, hi]`, answering `true`
/// when rounding makes the question undecidable (always the sound side).
fn hits_mod_tau(lo: f64, hi: f64, c: f64) -> bool {
    // Smallest k with c + 2kπ ≥ lo, computed with a margin on the safe side.
    let k = ((lo - c) / TAU - 1e-12).ceil();
    c + k * TAU <= hi + 1e-12 * (1.0 + hi.abs())
}

/// Range of a 2π-periodic function with maximum 1 at `at_max` and minimum −1
/// at `at_min` (both mod 2π), monotone between them.
fn trig_range(x: Interval, f: fn(f64) -> f64, at_max: f64, at_min: f64) -> Interval {
    if !x.lo.is_finite() || !x.hi.is_finite() || x.width() >= TAU {
        return Interval { lo: -1.0, hi: 1.0 };
    }
    let a = f(x.lo);
    let b = f(x.hi);
    let mut lo = a.min(b);
    let mut hi = a.max(b);
    lo -= trig_slack(lo);
    hi += trig_slack(hi);
    if hits_mod_tau(x.lo, x.hi, at_max) {
        hi = 1.0;
    }
    if hits_mod_tau(x.lo, x.hi, at_min) {
        lo = -1.0;
    }
    Interval { lo: lo.max(-1.0), hi: hi.min(1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Knuth's MMIX linear congruential generator: the next state each call.
    fn lcg(mut seed: u64) -> impl FnMut() -> u64 {
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            seed
        }
    }

    /// The top 53 bits of a state as a number in `[0, 1)`.
    fn unit(state: u64) -> f64 {
        (state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn iv(a: f64, b: f64) -> Interval {
        Interval::new(a, b).unwrap()
    }

    #[test]
    fn rejects_inverted_and_nan() {
        assert!(matches!(Interval::new(2.0, 1.0), Err(Error::InvertedInterval { .. })));
        assert!(matches!(Interval::new(f64::NAN, 1.0), Err(Error::NotFinite { .. })));
    }

    #[test]
    fn sin_cos_extrema() {
        let s = iv(0.0, PI).sin();
        assert_eq!(s.hi(), 1.0);
        assert!(s.lo() <= 0.0 && s.lo() > -1e-12);
        let c = iv(3.0, 3.5).cos();
        assert_eq!(c.lo(), -1.0);
        let c = iv(0.1, 0.2).cos();
        assert!(c.contains(0.15f64.cos()) && c.hi() < 1.0);
        // Interior extremum across the wrap at ±π.
        let s = iv(-7.0 * PI / 2.0 - 0.1, -7.0 * PI / 2.0 + 0.1).sin();
        assert_eq!(s.hi(), 1.0);
    }

    #[test]
    fn trig_contains_samples() {
        let mut next = lcg(12345);
        for _ in 0..20_000 {
            let a = (unit(next()) - 0.5) * 20.0;
            let w = unit(next()) * 4.0;
            let x = iv(a, a + w);
            let (s, c) = (x.sin(), x.cos());
            for k in 0..=16 {
                let t = a + w * k as f64 / 16.0;
                assert!(s.contains(t.sin()), "sin {t} not in {s:?}");
                assert!(c.contains(t.cos()), "cos {t} not in {c:?}");
            }
        }
    }

    #[test]
    fn mul_nonneg_matches_mul() {
        let mut next = lcg(7);
        let mut r = move || unit(next()) * 20.0 - 10.0;
        for _ in 0..10_000 {
            let (a, b) = (r().abs(), r().abs());
            let p = iv(a.min(b), a.max(b));
            let (c, d) = (r(), r());
            let q = iv(c.min(d), c.max(d));
            let (m, n) = (p.mul(q), p.mul_nonneg(q));
            assert!(
                n.lo() <= m.lo().next_up() && n.hi() >= m.hi().next_down(),
                "{p:?} {q:?}: {n:?} vs {m:?}"
            );
            assert!((n.lo() - m.lo()).abs() <= 1e-12 * (1.0 + m.lo().abs()));
            assert!((n.hi() - m.hi()).abs() <= 1e-12 * (1.0 + m.hi().abs()));
        }
        // Falls back when the left factor can be negative.
        assert_eq!(iv(-1.0, 2.0).mul_nonneg(iv(-3.0, 1.0)), iv(-1.0, 2.0).mul(iv(-3.0, 1.0)));
    }

    #[test]
    fn rounding_steps_are_at_least_one_ulp_and_few() {
        let mut xs = vec![0.0, -0.0, f64::MIN_POSITIVE, f64::from_bits(1), f64::MAX, 1.0, 3.0];
        for e in -1074..1024 {
            let p = 2f64.powi(e);
            xs.extend([p, p.next_up(), p.next_down(), 1.5 * p]);
        }
        let mut next = lcg(9);
        for _ in 0..20_000 {
            xs.push(f64::from_bits(next() >> 1));
        }
        for x in xs.iter().flat_map(|&x| [x, -x]).filter(|x| x.is_finite()) {
            assert!(up(x) >= x.next_up(), "{x:e}: up {:e}", up(x));
            assert!(dn(x) <= x.next_down(), "{x:e}: dn {:e}", dn(x));
            // At most a few ulps (and a few subnormals near 0).
            let gap = (x.abs() * f64::EPSILON).max(f64::from_bits(1));
            if x.abs() < f64::MAX {
                assert!(up(x) - x <= 3.0 * gap && x - dn(x) <= 3.0 * gap, "{x:e}: too far");
            }
        }
        assert_eq!(up(f64::INFINITY), f64::INFINITY);
        assert_eq!(dn(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(up(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(dn(f64::INFINITY), f64::INFINITY);
        assert!(up(f64::NAN).is_nan());
    }

    #[test]
    fn scale_and_recip_match_mul_and_div() {
        let mut next = lcg(4);
        let mut r = move || unit(next()) * 20.0 - 10.0;
        for _ in 0..10_000 {
            let (a, b, c) = (r(), r(), r());
            let p = iv(a.min(b), a.max(b));
            let (s, m) = (p.scale(c), p.mul(Interval::point(c)));
            assert!(s.lo() <= p.lo() * c && s.lo() <= p.hi() * c);
            assert!(s.hi() >= p.lo() * c && s.hi() >= p.hi() * c);
            assert!((s.lo() - m.lo()).abs() <= 1e-12 * (1.0 + m.lo().abs()), "{p:?}·{c}");
            assert!((s.hi() - m.hi()).abs() <= 1e-12 * (1.0 + m.hi().abs()), "{p:?}·{c}");
            match (p.recip(), Interval::point(1.0).div(p)) {
                (None, None) => {}
                (Some(q), Some(d)) => {
                    assert!(q.lo() <= 1.0 / p.hi() && q.hi() >= 1.0 / p.lo());
                    assert!((q.lo() - d.lo()).abs() <= 1e-12 * (1.0 + d.lo().abs()));
                    assert!((q.hi() - d.hi()).abs() <= 1e-12 * (1.0 + d.hi().abs()));
                }
                (q, d) => panic!("{p:?}: recip {q:?}, div {d:?}"),
            }
        }
        assert!(iv(0.0, 1.0).recip().is_none() && iv(-1.0, -0.0).recip().is_none());
        let w = iv(1.0, f64::INFINITY).scale(0.0);
        assert!(w.lo() == f64::NEG_INFINITY && w.hi() == f64::INFINITY, "0 × ∞");
    }

    #[test]
    fn arithmetic_is_outward() {
        let x = iv(0.1, 0.2).add(iv(0.2, 0.3));
        assert!(x.lo() <= 0.3 && x.hi() >= 0.5 && x.lo() < 0.1 + 0.2);
        let p = iv(-1.0, 2.0).mul(iv(-3.0, 1.0));
        assert!(p.lo() <= -6.0 && p.hi() >= 3.0);
        assert!(iv(1.0, 2.0).div(iv(-1.0, 1.0)).is_none());
        let q = iv(1.0, 2.0).div(iv(4.0, 8.0)).unwrap();
        assert!(q.lo() <= 0.125 && q.hi() >= 0.5);
        assert_eq!(iv(-2.0, 1.0).sqr().lo(), 0.0);
    }
}
