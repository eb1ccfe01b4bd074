//! An 8-bit indexed (palette) PNG encoder: VOC's `SegmentationClass` files
//! are palette PNGs, which the `image` crate does not write.

use std::io::Write;

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut crc = flate2::Crc::new();
    crc.update(kind);
    crc.update(data);
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend_from_slice(&crc.sum().to_be_bytes());
}

/// A palette PNG of `w × h` indices (row-major) with `palette` (RGB
/// triplets, up to 256).
pub(crate) fn indexed(w: u32, h: u32, indices: &[u8], palette: &[u8]) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 3, 0, 0, 0]); // depth 8, palette, deflate, no filter, no interlace
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"PLTE", palette);
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    for row in indices.chunks(w.max(1) as usize) {
        z.write_all(&[0]).expect("writing to a Vec cannot fail"); // filter: none
        z.write_all(row).expect("writing to a Vec cannot fail");
    }
    chunk(&mut out, b"IDAT", &z.finish().expect("writing to a Vec cannot fail"));
    chunk(&mut out, b"IEND", &[]);
    out
}
