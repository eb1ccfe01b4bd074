//! `exp` for the Parzen density, in a form the compiler vectorises.
//!
//! `e^x = 2^i · e^z` with `i` the integer nearest to `x·log₂e` and
//! `z = x − i·ln 2` (so `|z| ≤ ½ ln 2`), `e^z` from a degree-6 Taylor
//! polynomial (relative error below 2·10⁻⁷, the precision of `f32`) and
//! `2^i` built in the exponent bits. Only non-positive arguments occur (`−D/2σ²`); below −87
//! the result is flushed to 0 (e⁻⁸⁷ ≈ 1.6·10⁻³⁸, under any density term
//! that matters).

/// `e^x` for `x ≤ 0` (larger `x` are clamped to 0).
#[inline(always)]
pub(crate) fn exp_neg(x: f32) -> f32 {
    let x = x.clamp(-87.0, 0.0);
    let t = x * std::f32::consts::LOG2_E;
    // Round to the nearest integer with the 1.5·2²³ trick: after the
    // addition the integer sits in the low mantissa bits. Only float adds
    // and integer ops, so the loop vectorises on plain SSE2.
    const MAGIC: f32 = 12_582_912.0;
    let big = t + MAGIC;
    let r = big - MAGIC;
    let i = big.to_bits() as i32 - MAGIC.to_bits() as i32;
    // z = x − r·ln 2 with ln 2 split in two (Cody–Waite): the first part has
    // few enough bits that r·C1 is exact, so z keeps full precision even
    // for large |x|.
    const C1: f32 = 0.693_359_4;
    const C2: f32 = -2.121_944_4e-4;
    let z = (x - r * C1) - r * C2;
    let p = 1.0
        + z * (1.0
            + z * (0.5
                + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z * (1.0 / 720.0))))));
    p * f32::from_bits(((i + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    use super::exp_neg;

    #[test]
    fn matches_std_exp() {
        let mut worst = 0.0f64;
        for k in 0..=200_000 {
            let x = -(k as f32) * 87.0 / 200_000.0;
            let a = exp_neg(x) as f64;
            let b = (x as f64).exp();
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 5e-7, "relative error {worst}");
        assert_eq!(exp_neg(0.0), 1.0);
        assert_eq!(exp_neg(-1000.0), exp_neg(-87.0));
    }
}
