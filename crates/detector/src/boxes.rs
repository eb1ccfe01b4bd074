//! Boxes in pixels: `[x0, y0, x1, y1]`, inclusive.

/// The PASCAL VOC overlap (intersection over union) of two boxes
/// `[x0, y0, x1, y1]` in inclusive pixel coordinates (a box's width is
/// `x1 − x0 + 1`), 0 for disjoint boxes.
///
/// ```
/// assert_eq!(detector::voc_overlap([0.0, 0.0, 9.0, 9.0], [0.0, 0.0, 9.0, 9.0]), 1.0);
/// assert_eq!(detector::voc_overlap([0.0, 0.0, 4.0, 4.0], [6.0, 6.0, 9.0, 9.0]), 0.0);
/// ```
pub fn voc_overlap(a: [f64; 4], b: [f64; 4]) -> f64 {
    let iw = a[2].min(b[2]) - a[0].max(b[0]) + 1.0;
    let ih = a[3].min(b[3]) - a[1].max(b[1]) + 1.0;
    if iw <= 0.0 || ih <= 0.0 {
        return 0.0;
    }
    let area = |r: [f64; 4]| (r[2] - r[0] + 1.0) * (r[3] - r[1] + 1.0);
    let inter = iw * ih;
    inter / (area(a) + area(b) - inter)
}
