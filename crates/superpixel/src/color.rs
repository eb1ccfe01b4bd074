//! Colour conversions: VLFeat's RGB → XYZ (gamma 2.2, CIE primaries) → Lab
//! and Luv with white point E, and standard sRGB (D65) → Lab for SLIC.

/// VLFeat `vl_rgb2xyz` ('CIE'): gamma 2.2, then the CIE RGB primaries.
#[inline]
pub fn rgb_to_xyz_vlfeat(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(|c| c.max(0.0).powf(2.2));
    [
        0.488718 * r + 0.310680 * g + 0.200602 * b,
        0.176204 * r + 0.812985 * g + 0.0108109 * b,
        0.0102048 * g + 0.989795 * b,
    ]
}

/// VLFeat `vl_xyz2lab` with illuminant E (white X = Y = Z = 1).
#[inline]
pub fn xyz_to_lab_e(xyz: [f64; 3]) -> [f64; 3] {
    let f = |t: f64| if t > 0.00856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    let [fx, fy, fz] = xyz.map(f);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// VLFeat `vl_xyz2luv` (white point E whatever is asked for); a black pixel
/// (X + 15Y + 3Z = 0) gets the white point's chromaticity.
#[inline]
pub fn xyz_to_luv_e(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    let (uw, vw) = (4.0 / 19.0, 9.0 / 19.0);
    let den = x + 15.0 * y + 3.0 * z;
    let (u1, v1) = if den > 0.0 { (4.0 * x / den, 9.0 * y / den) } else { (uw, vw) };
    let l = if y > 0.008856 { 116.0 * y.cbrt() - 16.0 } else { 903.3 * y };
    [l, 13.0 * l * (u1 - uw), 13.0 * l * (v1 - vw)]
}

/// Standard CIE Lab of an sRGB colour (sRGB transfer curve, D65 white), as
/// scikit-image's `rgb2lab`.
#[inline]
pub fn srgb_to_lab_d65(rgb: [f64; 3]) -> [f64; 3] {
    lab_of_linear(rgb.map(srgb_linear))
}

/// The sRGB transfer curve of each 8-bit value `v` (as `v / 255`), once.
fn srgb8_linear() -> &'static [f64; 256] {
    static TABLE: std::sync::OnceLock<[f64; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|v| srgb_linear(v as f64 / 255.0)))
}

#[inline]
fn srgb_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// [`srgb_to_lab_d65`] of an 8-bit colour (each channel as `v / 255`),
/// the transfer curve read from a table: the same value to the bit.
#[inline]
pub fn srgb8_to_lab_d65(rgb: [u8; 3]) -> [f64; 3] {
    let t = srgb8_linear();
    lab_of_linear(rgb.map(|v| t[usize::from(v)]))
}

#[inline]
fn lab_of_linear([r, g, b]: [f64; 3]) -> [f64; 3] {
    let x = (0.412453 * r + 0.357580 * g + 0.180423 * b) / 0.950456;
    let y = 0.212671 * r + 0.715160 * g + 0.072169 * b;
    let z = (0.019334 * r + 0.119193 * g + 0.950227 * b) / 1.088754;
    let f = |t: f64| if t > 0.008856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    let l = if y > 0.008856 { 116.0 * fy - 16.0 } else { 903.3 * y };
    [l, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_8_bit_lab_is_the_general_one_to_the_bit() {
        for v in 0..=255u8 {
            for rgb in [[v, 0, 0], [0, v, 0], [0, 0, v], [v, v, v], [v, 255 - v, v / 3]] {
                let a = srgb8_to_lab_d65(rgb);
                let b = srgb_to_lab_d65(rgb.map(|c| f64::from(c) / 255.0));
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{rgb:?}");
            }
        }
    }

    #[test]
    fn white_and_black() {
        // White in VLFeat's CIE space maps to the E white point: L = 100.
        let lab = xyz_to_lab_e(rgb_to_xyz_vlfeat([1.0, 1.0, 1.0]));
        assert!(
            (lab[0] - 100.0).abs() < 1e-3 && lab[1].abs() < 0.1 && lab[2].abs() < 0.1,
            "{lab:?}"
        );
        let luv = xyz_to_luv_e(rgb_to_xyz_vlfeat([0.0, 0.0, 0.0]));
        assert_eq!(luv, [0.0, 0.0, 0.0]);
        let lab = srgb_to_lab_d65([1.0, 1.0, 1.0]);
        assert!(
            (lab[0] - 100.0).abs() < 1e-3 && lab[1].abs() < 1e-2 && lab[2].abs() < 1e-2,
            "{lab:?}"
        );
        // A known value: sRGB pure red is about (53.24, 80.09, 67.20).
        let red = srgb_to_lab_d65([1.0, 0.0, 0.0]);
        assert!(
            (red[0] - 53.24).abs() < 0.05
                && (red[1] - 80.09).abs() < 0.1
                && (red[2] - 67.20).abs() < 0.1,
            "{red:?}"
        );
    }
}
