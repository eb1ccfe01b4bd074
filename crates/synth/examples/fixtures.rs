//! Writes the committed fixtures that other crates' tests read (they may
//! not depend on synth): the mean sedan as OBJ and one 320×240 scene.
//!
//! `cargo run --release -p synth --example fixtures -- fixtures/synth`
//! prints last `files=… seconds=…`. The synth test `fixtures_are_current`
//! fails when the committed files differ from what this writes.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

fn main() -> ExitCode {
    let Some(dir) = std::env::args().nth(1).map(PathBuf::from) else {
        eprintln!("usage: fixtures DIR");
        return ExitCode::FAILURE;
    };
    let t = Instant::now();
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: {}: {e}", dir.display());
        return ExitCode::FAILURE;
    }
    let files = match synth::fixtures::all() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    for (name, bytes) in &files {
        let path = dir.join(name);
        if let Err(e) = std::fs::write(&path, bytes) {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    }
    println!("files={} seconds={:.3}", files.len(), t.elapsed().as_secs_f64());
    ExitCode::SUCCESS
}
