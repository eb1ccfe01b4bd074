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

/// Quickshift or SLIC superpixels of an image, timed.
#[derive(clap::Parser)]
struct Args {
    /// The image.
    path: String,
    /// Quickshift's colour/space ratio.
    #[arg(long)]
    ratio: Option<f64>,
    /// Quickshift's kernel size.
    #[arg(long)]
    kernel_size: Option<f64>,
    /// Quickshift's largest link distance.
    #[arg(long)]
    max_dist: Option<f64>,
    /// Whose linking rule.
    #[arg(long, value_parser = ["vlfeat", "skimage"])]
    link: Option<String>,
    /// Split superpixels that are not connected.
    #[arg(long)]
    split: bool,
    /// SLIC's number of segments.
    #[arg(long)]
    n_segments: Option<u32>,
    /// SLIC's compactness.
    #[arg(long)]
    compactness: Option<f64>,
    /// Timed runs (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    runs: u32,
    /// The algorithm.
    #[arg(long, default_value = "quickshift", value_parser = ["quickshift", "slic"])]
    algo: String,
    /// Write the labels here (PGM).
    #[arg(long)]
    out: Option<String>,
    /// A ground-truth mask to measure against.
    #[arg(long)]
    mask: Option<String>,
}

fn run() -> Result<(), String> {
    let args: Args = clap::Parser::parse();
    let mut qs = QuickshiftParams::default();
    let mut sl = SlicParams::default();
    qs.ratio = args.ratio.unwrap_or(qs.ratio);
    qs.kernel_size = args.kernel_size.unwrap_or(qs.kernel_size);
    qs.max_dist = args.max_dist.unwrap_or(qs.max_dist);
    if let Some(l) = &args.link {
        qs.link = if l == "skimage" {
            superpixel::LinkRule::Skimage
        } else {
            superpixel::LinkRule::Vlfeat
        };
    }
    qs.split_disconnected |= args.split;
    sl.n_segments = args.n_segments.unwrap_or(sl.n_segments);
    sl.compactness = args.compactness.unwrap_or(sl.compactness);
    let (path, out, mask, runs) = (args.path, args.out, args.mask, args.runs as usize);
    let slic = args.algo == "slic";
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
