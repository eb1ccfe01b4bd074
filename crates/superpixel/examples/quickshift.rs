//! Superpixels of a PNG image, timed like the scikit-image peer
//! (`../shared/peers/peer_quickshift.py`): decoding untimed, the median of
//! `--runs` segmentations printed.
//!
//! ```text
//! cargo run --release -p superpixel --example quickshift -- IMG.png \
//!     [--ratio R] [--kernel-size K] [--max-dist D] [--algo quickshift|slic] \
//!     [--link vlfeat|skimage] [--split] [--n-segments N] [--compactness C] \
//!     [--out labels.pgm] [--mask GT.png] [--runs N]
//! ```
//! With `--mask` (a grey or RGB PNG, non-zero = object) it also prints the
//! boundary recall at 2 px. Last line: `segments=<n> seconds=<time>`.
#![allow(clippy::print_stdout)]

use std::process::ExitCode;
use std::time::Instant;

use superpixel::{segment, Algorithm, QuickshiftParams, SlicParams};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
    let v = v.ok_or(format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: `{v}` is not valid"))
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut path, mut out, mut mask) = (None, None, None);
    let mut qs = QuickshiftParams::default();
    let mut sl = SlicParams::default();
    let mut slic = false;
    let mut runs = 5usize;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--ratio" => qs.ratio = value(&a, args.next())?,
            "--kernel-size" => qs.kernel_size = value(&a, args.next())?,
            "--max-dist" => qs.max_dist = value(&a, args.next())?,
            "--link" => {
                qs.link = match args.next().as_deref() {
                    Some("vlfeat") => superpixel::LinkRule::Vlfeat,
                    Some("skimage") => superpixel::LinkRule::Skimage,
                    other => return Err(format!("--link: {other:?} is not vlfeat or skimage")),
                }
            }
            "--split" => qs.split_disconnected = true,
            "--n-segments" => sl.n_segments = value(&a, args.next())?,
            "--compactness" => sl.compactness = value(&a, args.next())?,
            "--runs" => runs = value::<usize>(&a, args.next())?.max(1),
            "--algo" => {
                slic = match args.next().as_deref() {
                    Some("quickshift") => false,
                    Some("slic") => true,
                    other => return Err(format!("--algo: {other:?} is not quickshift or slic")),
                }
            }
            "--out" => out = Some(args.next().ok_or("--out needs a path")?),
            "--mask" => mask = Some(args.next().ok_or("--mask needs a path")?),
            "-h" | "--help" => {
                println!(
                    "usage: quickshift IMG.png [--ratio R] [--kernel-size K] [--max-dist D] \
                     [--algo quickshift|slic] [--n-segments N] [--compactness C] [--out labels.pgm] \
                     [--mask GT.png] [--runs N]"
                );
                return Ok(());
            }
            _ if path.is_none() => path = Some(a),
            _ => return Err(format!("unexpected argument `{a}`")),
        }
    }
    let path = path.ok_or("usage: quickshift IMG.png [options] (see --help)")?;
    let img = image::open(&path).map_err(|e| format!("{path}: {e}"))?.to_rgb8();
    let algo = if slic { Algorithm::Slic(sl) } else { Algorithm::Quickshift(qs) };
    // One untimed run first (page faults, thread pool start-up), as the peer.
    let mut seg = segment(&img, &algo).map_err(|e| e.to_string())?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t0 = Instant::now();
        seg = segment(&img, &algo).map_err(|e| e.to_string())?;
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    if let Some(mask) = mask {
        let m = image::open(&mask).map_err(|e| format!("{mask}: {e}"))?.to_luma8();
        let bits: Vec<bool> = m.pixels().map(|p| p[0] > 0).collect();
        let r = seg.boundary_recall(&bits, 2).map_err(|e| format!("{mask}: {e}"))?;
        println!("info: boundary_recall_2px={r:.4}");
    }
    if let Some(out) = out {
        let tmp = format!("{out}.tmp");
        std::fs::write(&tmp, seg.to_pgm16()).map_err(|e| format!("{tmp}: {e}"))?;
        std::fs::rename(&tmp, &out).map_err(|e| format!("{out}: {e}"))?;
    }
    println!(
        "info: algo={} size={}x{} runs={runs} min={:.4} max={:.4}",
        if slic { "slic" } else { "quickshift" },
        img.width(),
        img.height(),
        times[0],
        times[times.len() - 1]
    );
    println!("segments={} seconds={:.6}", seg.count(), times[times.len() / 2]);
    Ok(())
}
