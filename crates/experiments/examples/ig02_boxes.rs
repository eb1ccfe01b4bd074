//! Prints `ID X0,Y0,X1,Y1` for the first photos of one car in an IG02
//! split list: the box of the car's visible and occluded pixels (the box
//! `peer_grabcut.py --ig02` gives GrabCut), for `cargo xtask infer --box`
//! (`.ci/run` uses it on the real data when they are there).
//!
//! ```sh
//! cargo run --release -p experiments --example ig02_boxes -- ../shared/data/real/ig02 cars_val.txt 5
//! ```
#![allow(clippy::print_stdout)]

use datasets::ig02::Ig02Root;
use std::path::PathBuf;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: IG02_DIR SPLIT_LIST COUNT";
    let dir = PathBuf::from(args.next().ok_or(usage)?);
    let list = args.next().ok_or(usage)?;
    let count: usize = args.next().ok_or(usage)?.parse().map_err(|e| format!("COUNT: {e}"))?;
    let root = Ig02Root::new(&dir);
    let info = root.info().map_err(|e| e.to_string())?;
    let mut printed = 0;
    for id in root.split(&list).map_err(|e| e.to_string())? {
        if printed == count {
            break;
        }
        let img = root.load(&id, info.get(&id)).map_err(|e| e.to_string())?;
        if img.cars.len() != 1 {
            continue;
        }
        if let Some(b) = img.full_box() {
            println!("{id} {},{},{},{}", b[0], b[1], b[2], b[3]);
            printed += 1;
        }
    }
    Ok(())
}
