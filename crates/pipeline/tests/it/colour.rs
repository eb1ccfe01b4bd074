//! The image's own colour term, the box as a constraint and the
//! pixel-level boundary.

use appearance::ColourParams;
use image::{Rgb, RgbImage};
use pipeline::boundary::{boundary_band, PixelCut, PixelEnergy};
use pipeline::metrics::boundary_recall_counts;
use pipeline::{
    refine_boundary, refine_boundary_near, segment_given_pose, BoundaryParams, BoundaryStart,
    PixelMask, Weights,
};

use super::{tiny_frame, Rng};

const BOX: [f64; 4] = [6.0, 5.0, 37.0, 28.0];

/// The tiny frame with a red "car" block in the middle of a blue-green
/// image and its colour model fitted in [`BOX`].
fn coloured_frame(r: &mut Rng) -> pipeline::Frame {
    let mut f = tiny_frame(r);
    f.image = RgbImage::from_fn(48, 36, |x, y| {
        let n = ((x * 7 + y * 13) % 11) as u8;
        if (12..36).contains(&x) && (12..24).contains(&y) {
            Rgb([190 + n, 40, 30 + n])
        } else {
            Rgb([40 + n, 120, 150 + n])
        }
    });
    f.fit_colour(BOX, None, &ColourParams::default()).unwrap();
    f
}

#[test]
fn superpixels_mostly_outside_the_box_are_never_car() {
    let mut r = Rng(23);
    let mut f = coloured_frame(&mut r);
    // Unaries that want car everywhere.
    for u in &mut f.unaries {
        *u = [500.0, 0.0];
    }
    let c = f.colour.as_ref().unwrap();
    // Blocks of 12×12: the box [6, 37] × [5, 28] holds at least half of
    // the blocks of columns 1–2 and rows 0–2… except where it does not.
    let allowed = c.allowed.clone();
    assert!(allowed.iter().any(|&a| a) && allowed.iter().any(|&a| !a));
    let w = Weights { colour: 1.0, ..Weights::paper([1.0, 1.0, 0.0, 0.0, 0.0]) };
    let (x, _) = segment_given_pose(&f, None, &w, None).unwrap();
    for (i, (&car, &ok)) in x.iter().zip(&allowed).enumerate() {
        assert!(!car || ok, "superpixel {i} is car outside the box");
        assert_eq!(car, ok, "superpixel {i}: the unaries want car wherever allowed");
    }
    // Bad boxes are typed errors, the frame untouched.
    for b in [[f64::NAN, 0.0, 5.0, 5.0], [10.0, 0.0, 5.0, 5.0], [0.0, 0.0, 47.0, 35.0]] {
        assert!(f.fit_colour(b, None, &ColourParams::default()).is_err(), "{b:?}");
    }
    assert_eq!(f.colour.as_ref().unwrap().bbox, BOX);
    let small = PixelMask::empty(10, 10);
    assert!(f.fit_colour(BOX, Some(&small), &ColourParams::default()).is_err());
}

/// The band's cut is the exact minimiser of the pixel energy over its free
/// pixels (brute force over 2¹⁴ labellings of a 4×4 window less corners).
#[test]
fn the_pixel_cut_is_the_brute_force_minimum() {
    let mut r = Rng(31);
    for round in 0..6 {
        let f = coloured_frame(&mut r);
        let w = Weights { colour: 0.2 + r.f64(), ..Weights::paper([r.f64(), 0.0, 0.0, 0.0, 0.0]) };
        let p = BoundaryParams { contrast: 5.0 + 60.0 * r.f64(), ..BoundaryParams::default() };
        let pe = PixelEnergy::new(&f, None, &w, &p).unwrap();
        let start: Vec<bool> = (0..48 * 36).map(|_| r.f64() < 0.5).collect();
        let start: Vec<bool> = start
            .iter()
            .enumerate()
            .map(|(i, &c)| c && pipeline::in_box(&BOX, (i % 48) as u32, (i / 48) as u32))
            .collect();
        // 14 free pixels at the car's corner (inside the box), the rest
        // fixed: one 4×4 window less two corners, or (from round 3) two
        // 2×4 windows less a corner each, apart (two graphs).
        let (x0, y0) = (10 + round, 10 + round / 2);
        let free_px: Vec<usize> = if round < 3 {
            (0..16).filter(|&k| k != 0 && k != 15).map(|k| (y0 + k / 4) * 48 + x0 + k % 4).collect()
        } else {
            [x0, x0 + 6]
                .iter()
                .flat_map(|&xa| (1..8).map(move |k| (y0 + k / 4) * 48 + xa + k % 4))
                .collect()
        };
        let mut free = vec![false; 48 * 36];
        for &p in &free_px {
            free[p] = true;
        }
        let pieces = if round < 3 { 1 } else { 2 };
        assert_eq!(PixelCut::new(&pe, &start, &free).unwrap().pieces(), pieces);
        let got = pe.cut(&start, &free).unwrap();
        for (i, (&g, &s)) in got.iter().zip(&start).enumerate() {
            assert!(free[i] || g == s, "fixed pixel {i} changed");
        }
        let mut best = f64::INFINITY;
        let mut y = start.clone();
        for m in 0..1u32 << free_px.len() {
            for (k, &p) in free_px.iter().enumerate() {
                y[p] = m >> k & 1 == 1;
            }
            best = best.min(pe.energy(&y));
        }
        let e = pe.energy(&got);
        assert!((e - best).abs() < 1e-9 * (1.0 + best.abs()), "round {round}: cut {e} vs {best}");
    }
}

/// A cut continued after a new colour model (only the terminal weights
/// change) is as low as a cut built afresh with that model, round after
/// round, from the box and from a band.
#[test]
fn a_continued_cut_equals_a_fresh_cut_after_each_refit() {
    let mut r = Rng(57);
    let mut moved = 0;
    for case in 0..6 {
        // Speckled colours (the block mostly red, the rest mostly blue), so
        // that the colour model decides many pixels and a new one moves
        // the cut.
        let mut f = coloured_frame(&mut r);
        f.image = RgbImage::from_fn(48, 36, |x, y| {
            let block = (12..36).contains(&x) && (12..24).contains(&y);
            let n = (r.f64() * 60.0) as u8;
            if (r.f64() < 0.7) == block {
                Rgb([160 + n, 40 + n, 30])
            } else {
                Rgb([40, 100 + n, 130 + n])
            }
        });
        f.fit_colour(BOX, None, &ColourParams::default()).unwrap();
        let w = Weights { colour: 0.3 + r.f64(), ..Weights::paper([r.f64(), 0.0, 0.0, 0.0, 0.0]) };
        let p = BoundaryParams { contrast: 0.5 + 3.0 * r.f64(), ..BoundaryParams::default() };
        let mut pe = PixelEnergy::new(&f, None, &w, &p).unwrap();
        let inside: Vec<bool> = (0..48 * 36)
            .map(|i| pipeline::in_box(&BOX, (i % 48) as u32, (i / 48) as u32))
            .collect();
        let start: Vec<bool> = inside.iter().map(|&i| i && r.f64() < 0.6).collect();
        // The box; a band; two windows that share no edge (two graphs).
        let free: Vec<bool> = match case % 3 {
            0 => inside.clone(),
            1 => boundary_band(&PixelMask::new(48, 36, start.clone()).unwrap(), 3),
            _ => (0..48 * 36)
                .map(|i| {
                    let (x, y) = (i % 48, i / 48);
                    (8..20).contains(&y) && ((8..18).contains(&x) || (21..34).contains(&x))
                })
                .collect(),
        };
        let mut cut = PixelCut::new(&pe, &start, &free).unwrap();
        if case % 3 == 2 {
            assert_eq!(cut.pieces(), 2);
        }
        let fresh = pe.cut(&start, &free).unwrap();
        assert!((pe.energy(cut.labels()) - pe.energy(&fresh)).abs() < 1e-9);
        let mut mask = cut.labels().to_vec();
        for round in 0..4 {
            // A colour model from a mask that is not the last cut's, so
            // that the costs move both ways.
            let from: Vec<bool> = if round % 2 == 0 && mask.iter().filter(|&&c| c).count() > 20 {
                mask.clone()
            } else {
                inside.iter().map(|&i| i && r.f64() < 0.5).collect()
            };
            let model =
                appearance::ColourModel::fit(&f.image, &from, None, &ColourParams::default())
                    .unwrap();
            pe.set_colour(&f.image, &model, w.colour, &free).unwrap();
            let fresh = pe.cut(&mask, &free).unwrap();
            let next = cut.recut(&pe).unwrap().to_vec();
            moved += usize::from(next != mask);
            mask = next;
            let (a, b) = (pe.energy(&mask), pe.energy(&fresh));
            assert!(
                (a - b).abs() < 1e-9 * (1.0 + b.abs()),
                "case {case} round {round}: {a} vs {b}"
            );
            for (i, (&m, &s)) in mask.iter().zip(&start).enumerate() {
                assert!(free[i] || m == s, "fixed pixel {i} changed");
            }
        }
    }
    assert!(moved >= 5, "the new colour models moved only {moved} of 24 cuts");
}

#[test]
fn the_refined_boundary_stays_in_the_box_and_never_raises_the_energy() {
    let mut r = Rng(41);
    let f = coloured_frame(&mut r);
    let w = Weights { colour: 0.5, ..Weights::paper([0.3, 0.1, 0.0, 0.0, 0.0]) };
    // A coarse start: the blocks under the car's centre.
    let labels: pipeline::SuperpixelLabels = (0..12).map(|i| i == 5 || i == 6).collect();
    let painted = f.paint(&labels).unwrap();
    let one = BoundaryParams {
        start: BoundaryStart::Segmentation,
        band: 6,
        rounds: 1,
        ..BoundaryParams::default()
    };
    let pe = PixelEnergy::new(&f, None, &w, &one).unwrap();
    let cp = ColourParams::default();
    let m = refine_boundary(&f, &labels, None, &w, &cp, &one).unwrap();
    let clipped: Vec<bool> = painted
        .iter()
        .enumerate()
        .map(|(i, &c)| c && pipeline::in_box(&BOX, (i % 48) as u32, (i / 48) as u32))
        .collect();
    assert!(pe.energy(&m) <= pe.energy(&clipped) + 1e-9);
    // From the box, as GrabCut: the red block is found to the pixel.
    let m = refine_boundary(&f, &labels, None, &w, &cp, &BoundaryParams::default()).unwrap();
    for (i, &c) in m.iter().enumerate() {
        let (x, y) = ((i % 48) as u32, (i / 48) as u32);
        assert!(!c || pipeline::in_box(&BOX, x, y), "car pixel ({x}, {y}) outside the box");
        let red = (12..36).contains(&x) && (12..24).contains(&y);
        assert_eq!(c, red, "pixel ({x}, {y})");
    }
    // Without a colour model, refinement is an error, not a guess.
    let mut bare = f.clone();
    bare.colour = None;
    assert!(refine_boundary(&bare, &labels, None, &w, &cp, &one).is_err());
    let bad = BoundaryParams { model_weight: -1.0, ..BoundaryParams::default() };
    assert!(PixelEnergy::new(&f, None, &w, &bad).is_err());
}

#[test]
fn near_a_box_only_the_band_close_to_it_is_relabelled() {
    let mut r = Rng(43);
    let mut f = coloured_frame(&mut r);
    // The colour model of the red block against the rest.
    let red: Vec<bool> = (0..48 * 36)
        .map(|i| (12..36).contains(&(i % 48)) && (12..24).contains(&(i / 48)))
        .collect();
    f.fit_colour(BOX, Some(&PixelMask::new(48, 36, red).unwrap()), &ColourParams::default())
        .unwrap();
    let w = Weights { colour: 0.5, ..Weights::paper([0.3, 0.1, 0.0, 0.0, 0.0]) };
    // Only the left half of the red block is car: the cut should take the
    // right half's band.
    let labels: pipeline::SuperpixelLabels = (0..12).map(|i| i == 5).collect();
    let painted = f.paint(&labels).unwrap();
    let cp = ColourParams::default();
    let base = BoundaryParams {
        start: BoundaryStart::Segmentation,
        band: 6,
        rounds: 2,
        contrast: 1.0,
        ..BoundaryParams::default()
    };
    let whole = refine_boundary(&f, &labels, None, &w, &cp, &base).unwrap();
    // No box, or no margin: the whole band, as `refine_boundary`.
    for p in [&base, &BoundaryParams { near_box: None, ..base.clone() }] {
        let m = refine_boundary_near(&f, &labels, None, &w, &cp, p, None).unwrap();
        assert_eq!(m[..], whole[..]);
    }
    let m = refine_boundary_near(
        &f,
        &labels,
        None,
        &w,
        &cp,
        &BoundaryParams { near_box: None, ..base.clone() },
        Some([20.0, 14.0, 27.0, 20.0]),
    )
    .unwrap();
    assert_eq!(m[..], whole[..]);
    // A small box, no margin: pixels off the box keep their superpixel's
    // label (clipped to the colour box), and the refinement still moved
    // some of those inside it.
    let near = [20.0, 14.0, 27.0, 20.0];
    let tight = BoundaryParams { near_box: Some(0.0), ..base.clone() };
    let m = refine_boundary_near(&f, &labels, None, &w, &cp, &tight, Some(near)).unwrap();
    let mut moved = 0;
    for (i, (&c, &s)) in m.iter().zip(painted.iter()).enumerate() {
        let (x, y) = ((i % 48) as u32, (i / 48) as u32);
        let s = s && pipeline::in_box(&BOX, x, y);
        if pipeline::in_box(&near, x, y) {
            moved += usize::from(c != s);
        } else {
            assert_eq!(c, s, "pixel ({x}, {y}) off the box changed");
        }
    }
    assert!(moved > 0, "nothing inside the box was relabelled");
    // A margin of one box side each way reaches pixels the tight run kept.
    let grown = BoundaryParams { near_box: Some(1.0), ..base.clone() };
    let g = refine_boundary_near(&f, &labels, None, &w, &cp, &grown, Some(near)).unwrap();
    assert_ne!(g[..], m[..]);
    // Bad boxes and margins are typed errors.
    for b in [[f64::NAN, 0.0, 5.0, 5.0], [10.0, 0.0, 5.0, 5.0]] {
        assert!(refine_boundary_near(&f, &labels, None, &w, &cp, &base, Some(b)).is_err(), "{b:?}");
    }
    for m in [-0.5, f64::NAN, f64::INFINITY] {
        let bad = BoundaryParams { near_box: Some(m), ..base.clone() };
        assert!(refine_boundary_near(&f, &labels, None, &w, &cp, &bad, Some(near)).is_err());
    }
}

#[test]
fn boundary_recall_and_the_band_by_hand() {
    // A 10×8 mask with a 4×4 square at (3, 2).
    let sq = |x0: u32| {
        let px = (0..80).map(|i| (x0..x0 + 4).contains(&(i % 10)) && (2..6).contains(&(i / 10)));
        PixelMask::new(10, 8, px.collect()).unwrap()
    };
    let truth = sq(3);
    // Its boundary: the 12 square pixels on its rim and the 16 outside
    // pixels 4-adjacent to it.
    assert_eq!(boundary_recall_counts(&truth, &truth, None, 0).unwrap(), [28, 28]);
    // Shifted by 2: within 0 px some rim pixels coincide, within 2 all.
    let moved = sq(5);
    let [hit0, n] = boundary_recall_counts(&moved, &truth, None, 0).unwrap();
    assert_eq!(n, 28);
    assert!(hit0 < 28);
    assert_eq!(boundary_recall_counts(&moved, &truth, None, 2).unwrap(), [28, 28]);
    // Void pixels are not boundary.
    let void: Vec<bool> = (0..80).map(|i| i % 10 < 5).collect();
    let [_, nv] = boundary_recall_counts(&truth, &truth, Some(&void), 0).unwrap();
    assert!(nv < 28 && nv > 0);
    assert!(boundary_recall_counts(&truth, &truth[1..], None, 0).is_err());
    // The band: the rim and its neighbours within 1.
    let band = boundary_band(&truth, 1);
    assert!(band[3 * 10 + 4] && !band[0] && !band[7 * 10 + 9]);
}

/// The colour model fitted from the unaries' cut inside a box
/// (`ColourStageParams::detector_reach`'s grown box): superpixels mostly
/// outside it are never car, although the unaries want one there; over the
/// whole image nothing is forbidden; a cut with no car inside the box
/// leaves the frame without a colour model (no error). `grown_box` grows
/// and clamps, and refuses what is not a box or a reach.
#[test]
fn the_colour_model_from_the_unaries_inside_a_box_forbids_what_lies_outside() {
    let mut r = Rng(29);
    let mut f = coloured_frame(&mut r);
    f.colour = None;
    // 12×12 blocks, 4 a row: the unaries want car in blocks 0, 5 and 6.
    for (i, u) in f.unaries.iter_mut().enumerate() {
        *u = if [0, 5, 6].contains(&i) { [500.0, 0.0] } else { [0.0, 500.0] };
    }
    let w = Weights { colour: 1.0, ..Weights::paper([1.0, 0.0, 0.0, 0.0, 0.0]) };
    let p = pipeline::ColourStageParams::default();
    let inner = [12.0, 12.0, 35.0, 23.0]; // blocks 5 and 6
    pipeline::fit_colour_from_unaries_in(&mut f, inner, &w, &p).unwrap();
    let allowed = f.colour.as_ref().unwrap().allowed.clone();
    let want: Vec<bool> = (0..12).map(|i| i == 5 || i == 6).collect();
    assert_eq!(allowed, want);
    let (x, _) = segment_given_pose(&f, None, &w, None).unwrap();
    assert!(!x[0], "block 0 lies outside the box");
    assert!(x[5] && x[6]);
    pipeline::fit_colour_from_unaries(&mut f, &w, &p).unwrap();
    assert!(f.colour.as_ref().unwrap().allowed.iter().all(|&a| a));
    let (x, _) = segment_given_pose(&f, None, &w, None).unwrap();
    assert!(x[0], "over the whole image block 0 may be car");
    // No car of the cut inside the box: no colour model, no error.
    pipeline::fit_colour_from_unaries_in(&mut f, [36.0, 24.0, 47.0, 35.0], &w, &p).unwrap();
    assert!(f.colour.is_none());
    assert_eq!(
        pipeline::grown_box([10.0, 10.0, 19.0, 19.0], 1.0, 100, 100),
        Some([0.0, 0.0, 29.0, 29.0])
    );
    assert_eq!(
        pipeline::grown_box([10.0, 10.0, 19.0, 19.0], 0.5, 24, 100),
        Some([5.0, 5.0, 23.0, 24.0])
    );
    assert_eq!(pipeline::grown_box([10.0, 10.0, 19.0, 19.0], -0.1, 100, 100), None);
    assert_eq!(pipeline::grown_box([10.0, 10.0, 19.0, 19.0], f64::NAN, 100, 100), None);
    assert_eq!(pipeline::grown_box([20.0, 10.0, 19.0, 19.0], 1.0, 100, 100), None);
}
