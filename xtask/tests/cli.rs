//! The built `xtask` binary on bad input: non-zero exit, one clear line
//! naming the file and the problem, no panic, no partial output.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn xtask(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xtask-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn committed_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/models/default")
}

fn copy_model(to: &Path) {
    for f in ["model.json", "wireframe.json", "unary.json"] {
        std::fs::copy(committed_model().join(f), to.join(f)).unwrap();
    }
}

fn assert_clean_failure(args: &[&str], needle: &str) {
    let (ok, err) = xtask(args);
    assert!(!ok, "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let last = err.lines().last().unwrap_or("");
    assert!(last.starts_with("error: ") && last.contains(needle), "{args:?}: {err}");
}

#[test]
fn a_missing_model_folder_is_named() {
    let out = tmp("missing-model");
    let none = out.join("none");
    assert_clean_failure(
        &["eval", "--model", none.to_str().unwrap(), "--out", out.join("eval").to_str().unwrap()],
        "no such model folder",
    );
    assert!(!out.join("eval").join("metrics.json").exists(), "no partial output");
}

#[test]
fn corrupt_and_other_version_models_are_named() {
    let dir = tmp("bad-model");
    copy_model(&dir);
    let text = std::fs::read_to_string(dir.join("model.json")).unwrap();
    std::fs::write(dir.join("model.json"), text.replacen("\"version\": 1", "\"version\": 7", 1))
        .unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "model version 7");
    std::fs::write(dir.join("model.json"), &text[..text.len() / 2]).unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "model.json");
    std::fs::write(dir.join("model.json"), &text).unwrap();
    std::fs::write(dir.join("unary.json"), "{\"version\":1,").unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "unary.json");
}

#[test]
fn a_missing_dataset_folder_is_named() {
    let dir = tmp("no-data");
    let none = dir.join("VOC");
    assert_clean_failure(&["train", "--data", none.to_str().unwrap()], "no such folder");
    // A root without the expected layout: the missing folder is named.
    assert_clean_failure(&["eval", "--data", dir.to_str().unwrap()], "missing");
}

#[test]
fn bad_arguments_are_refused() {
    assert_clean_failure(&["train", "--unary-fraction", "1.5"], "--unary-fraction");
    let (ok, err) = xtask(&["eval", "--n-train", "many"]);
    assert!(!ok && err.contains("invalid value"), "{err}");
}
