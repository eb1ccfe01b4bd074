//! 8-bit indexed (palette) PNGs: VOC's `SegmentationClass` files are
//! palette PNGs, which the `image` crate reads but does not write; the `png`
//! crate (the one `image` itself uses) writes them.

/// A palette PNG of `w × h` indices (row-major) with `palette` (RGB
/// triplets, up to 256).
///
/// # Panics
/// Never for `indices` of `w × h` values and a palette of at most 256
/// triplets (the callers' invariants); encoding into memory cannot fail
/// otherwise.
pub(crate) fn indexed(w: u32, h: u32, indices: &[u8], palette: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_palette(palette.to_vec());
        let mut writer = enc.write_header().expect("a valid palette PNG header");
        writer.write_image_data(indices).expect("w × h indices encode into memory");
        writer.finish().expect("writing to a Vec cannot fail");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file is a palette PNG (colour type 3 in its header) and decodes
    /// to the palette's colours at every index.
    #[test]
    fn a_palette_png_round_trips() {
        let (w, h) = (7u32, 5u32);
        let palette: Vec<u8> = (0..4u8).flat_map(|k| [k * 60, 255 - k * 60, k * 10]).collect();
        let indices: Vec<u8> = (0..w * h).map(|i| (i % 4) as u8).collect();
        let bytes = indexed(w, h, &indices, &palette);
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(bytes[25], 3, "colour type: palette");
        let rgb = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(rgb.dimensions(), (w, h));
        for (i, p) in rgb.pixels().enumerate() {
            let k = indices[i] as usize * 3;
            assert_eq!(p.0, [palette[k], palette[k + 1], palette[k + 2]], "pixel {i}");
        }
    }
}
