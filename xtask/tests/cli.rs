//! The built `xtask` binary on bad input: non-zero exit, one clear line
//! naming the file and the problem, no panic, no partial output.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn xtask(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `xtask infer --image PHOTO --model MODEL EXTRA… --out OUT`.
fn infer(photo: &Path, model: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let (p, m, o) = (photo.to_str().unwrap(), model.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["infer", "--image", p, "--model", m];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", o]);
    xtask(&args)
}

/// A JSON file the command wrote.
fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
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
    for f in ["model.json", "wireframe.json", "unary.json", "detector.json"] {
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
    std::fs::write(dir.join("model.json"), text.replacen("\"version\": 2", "\"version\": 7", 1))
        .unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "model version 7");
    std::fs::write(dir.join("model.json"), &text[..text.len() / 2]).unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "model.json");
    std::fs::write(dir.join("model.json"), &text).unwrap();
    std::fs::write(dir.join("unary.json"), "{\"version\":1,").unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "unary.json");
    copy_model(&dir);
    let det = std::fs::read_to_string(dir.join("detector.json")).unwrap();
    std::fs::write(dir.join("detector.json"), det.replacen("\"version\":1", "\"version\":9", 1))
        .unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "detector.json");
    std::fs::remove_file(dir.join("detector.json")).unwrap();
    assert_clean_failure(&["eval", "--model", dir.to_str().unwrap()], "detector.json");
}

#[test]
fn a_missing_dataset_folder_is_named() {
    let dir = tmp("no-data");
    let none = dir.join("VOC");
    assert_clean_failure(&["train", "--data", none.to_str().unwrap()], "no such folder");
    // A root without the expected layout: the missing folder is named.
    assert_clean_failure(&["eval", "--data", dir.to_str().unwrap()], "missing");
    // A real-photo folder that is not there is named before any work.
    for flag in ["--kitti", "--ig02", "--stanford-cars-3d"] {
        assert_clean_failure(&["eval", flag, none.to_str().unwrap()], flag);
    }
}

#[test]
fn bad_arguments_are_refused() {
    assert_clean_failure(&["train", "--unary-fraction", "1.5"], "--unary-fraction");
    let (ok, err) = xtask(&["eval", "--n-train", "many"]);
    assert!(!ok && err.contains("invalid value"), "{err}");
    let (ok, err) = xtask(&["eval", "--volume-hull", "round"]);
    assert!(!ok && err.contains("invalid value 'round'"), "{err}");
    for (cmd, v) in [("eval", "--segment-inset=-1"), ("train", "--segment-inset=nan")] {
        let (ok, err) = xtask(&[cmd, v]);
        assert!(!ok && err.contains("--segment-inset") && err.contains("≥ 0"), "{err}");
    }
    // `--pose-only` keeps the unaries and the detector: their settings are
    // refused beside it, and a folder that is not a model is named.
    let (ok, err) = xtask(&["train", "--pose-only", "fixtures/models/default", "--rounds", "5"]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
    let dir = tmp("pose-only");
    let none = dir.join("none");
    let (ok, err) = xtask(&[
        "train",
        "--pose-only",
        none.to_str().unwrap(),
        "--n-train",
        "2",
        "--n-val",
        "1",
        "--no-turntable",
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("no such model folder"), "{err}");
}

#[test]
fn infer_refuses_bad_images_masks_and_poses() {
    let dir = tmp("infer");
    let img = dir.join("img.png");
    image::RgbImage::from_pixel(40, 30, image::Rgb([90, 90, 90])).save(&img).unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let i = img.to_str().unwrap();
    assert_clean_failure(
        &["infer", "--image", dir.join("none.png").to_str().unwrap(), "--out", o],
        "none.png",
    );
    std::fs::write(dir.join("empty.png"), b"").unwrap();
    assert_clean_failure(
        &["infer", "--image", dir.join("empty.png").to_str().unwrap(), "--out", o],
        "empty file",
    );
    std::fs::write(dir.join("text.png"), b"not an image").unwrap();
    assert_clean_failure(
        &["infer", "--image", dir.join("text.png").to_str().unwrap(), "--out", o],
        "not an image",
    );
    let small = dir.join("small.png");
    image::GrayImage::from_pixel(10, 10, image::Luma([255])).save(&small).unwrap();
    assert_clean_failure(
        &["infer", "--image", i, "--mask", small.to_str().unwrap(), "--out", o],
        "mask is 10x10",
    );
    let grey = dir.join("grey.png");
    image::GrayImage::from_pixel(40, 30, image::Luma([128])).save(&grey).unwrap();
    assert_clean_failure(
        &["infer", "--image", i, "--mask", grey.to_str().unwrap(), "--out", o],
        "not binary",
    );
    for b in ["1,2,3", "1,2,x,4", "30,2,10,20", "nan,0,10,10"] {
        assert_clean_failure(&["infer", "--image", i, "--box", b, "--out", o], "--box");
    }
    let pose = dir.join("pose.json");
    std::fs::write(&pose, "{\"azimuth_deg\": 10}").unwrap();
    assert_clean_failure(
        &["infer", "--image", i, "--pose", pose.to_str().unwrap(), "--out", o],
        "pose.json",
    );
    std::fs::write(&pose, "{\"azimuth_deg\":0,\"elevation_m\":1,\"tilt_deg\":0,\"depth_m\":-3,\"u_deg\":0,\"v_deg\":0}").unwrap();
    assert_clean_failure(
        &["infer", "--image", i, "--pose", pose.to_str().unwrap(), "--out", o],
        "pose.json",
    );
    assert!(!out.join("mask.png").exists() && !out.join("pose.json").exists(), "no partial output");
}

/// `infer` with a real camera: `--calib` takes a KITTI calibration's `P2`,
/// `--focal` and `--hfov` a pinhole at the image's centre; `pose.json` says
/// which camera it used. Bad values and broken files are named.
#[test]
fn infer_uses_the_camera_it_is_given() {
    let dir = tmp("camera");
    let img = dir.join("img.png");
    image::RgbImage::from_fn(96, 48, |x, y| image::Rgb([(x * 2) as u8, (y * 5) as u8, 90]))
        .save(&img)
        .unwrap();
    let i = img.to_str().unwrap();
    let p = |tx: f64| format!("70.5 0 40.25 {tx} 0 71 20.5 0 0 0 1 0");
    let calib = format!(
        "P0: {}\nP1: {}\nP2: {}\nP3: {}\nR0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: 1 0 0 0 0 1 0 0 0 0 1 0\n",
        p(0.0),
        p(-38.0),
        p(4.5),
        p(-33.0)
    );
    let cpath = dir.join("calib.txt");
    std::fs::write(&cpath, &calib).unwrap();
    let read_camera = |out: &Path| -> serde_json::Value {
        let text = std::fs::read_to_string(out.join("pose.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["camera"].clone()
    };
    for (flag, value, want) in [
        ("--calib", cpath.to_str().unwrap().to_string(), [70.5, 71.0, 40.25, 20.5, 0.0]),
        ("--focal", "100".to_string(), [100.0, 100.0, 48.0, 24.0, 1.0]),
        ("--hfov", "90".to_string(), [48.0, 48.0, 48.0, 24.0, 2.0]),
    ] {
        let out = dir.join(flag.trim_start_matches('-'));
        let (ok, err) = xtask(&[
            "infer",
            "--image",
            i,
            flag,
            &value,
            "--no-box",
            "--max-expansions",
            "200",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{flag}: {err}");
        let c = read_camera(&out);
        for (k, key) in ["fx", "fy", "cx", "cy"].iter().enumerate() {
            let v = c[key].as_f64().unwrap();
            assert!((v - want[k]).abs() < 1e-9, "{flag}: {key} = {v}, want {}", want[k]);
        }
        assert_eq!(c["from"], ["calib", "focal", "hfov"][want[4] as usize]);
    }
    let o = dir.join("bad").to_str().unwrap().to_string();
    assert_clean_failure(&["infer", "--image", i, "--focal", "0", "--out", &o], "--focal 0");
    assert_clean_failure(&["infer", "--image", i, "--hfov", "180", "--out", &o], "--hfov 180");
    std::fs::write(&cpath, calib.replace("P2: ", "P2: 1 ")).unwrap();
    assert_clean_failure(
        &["infer", "--image", i, "--calib", cpath.to_str().unwrap(), "--out", &o],
        "calib.txt",
    );
    let (ok, err) =
        xtask(&["infer", "--image", i, "--calib", "x.txt", "--focal", "3", "--out", &o]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
}

/// The same `metrics.json` (timings aside) with one thread or two, on a
/// tiny synthetic set and the committed model.
#[test]
fn eval_gives_the_same_metrics_on_one_thread_or_two() {
    let dir = tmp("threads");
    let data = dir.join("data");
    let run = |threads: &str, out: &Path| -> serde_json::Value {
        let status = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(["--threads", threads])
            .args(tiny_eval_with("77", "1"))
            .args(["--out", out.to_str().unwrap()])
            .env("CARSEG3D_DATA_DIR", &data)
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        let mut m = read_json(&out.join("metrics.json"));
        m.as_object_mut().unwrap().remove("timing");
        m
    };
    let a = run("1", &dir.join("one"));
    let b = run("2", &dir.join("two"));
    assert_eq!(a, b);
    assert!(a["seg_given_gt_pose"]["volume"]["car"].as_f64().unwrap() >= 0.0);
    // The report shows its plots, each an SVG with its title and axis
    // names (Table 3 did not run: no confusion matrix).
    let html = std::fs::read_to_string(dir.join("one/index.html")).unwrap();
    for (file, words) in [
        ("detection_accuracy.svg", ["IoU threshold", "volume_box"]),
        ("ap.svg", ["IoU threshold", "average precision (%)"]),
        ("azimuth_errors.svg", ["azimuth error (°)", "volume (2 images)"]),
        ("cells_expanded.svg", ["validation image", "cells expanded (log)"]),
        ("iou_per_image.svg", ["car I/U (%)", "unary_pairwise"]),
    ] {
        assert!(html.contains(&format!("src=\"{file}\"")), "index.html shows {file}");
        let svg = std::fs::read_to_string(dir.join("one").join(file)).unwrap();
        for w in words {
            assert!(svg.contains(w), "{file} says {w}");
        }
    }
    assert!(!dir.join("one/azimuth8_confusion.svg").exists());
}

/// A tiny evaluation's arguments (the committed model, three images).
fn tiny_eval() -> Vec<&'static str> {
    tiny_eval_with("78", "2")
}

/// [`tiny_eval`] on the data of `seed`, drawing `overlays` overlays.
fn tiny_eval_with(seed: &'static str, overlays: &'static str) -> Vec<&'static str> {
    vec![
        "eval",
        "--n-train",
        "2",
        "--n-val",
        "3",
        "--seed",
        seed,
        "--no-turntable",
        "--overlays",
        overlays,
        "--pose-images",
        "2",
        "--joint-images",
        "1",
        "--max-expansions",
        "150",
    ]
}

fn run_ok(args: &[&str], data: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .env("CARSEG3D_DATA_DIR", data)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?}: {err}");
    err
}

fn metrics_without_timing(dir: &Path) -> serde_json::Value {
    let mut m = read_json(&dir.join("metrics.json"));
    m.as_object_mut().unwrap().remove("timing");
    m
}

/// An evaluation with `--volume-hull convex` (and the exact leaves and
/// centre bounds it is meant with) runs, records it in the metrics and
/// names it in the report.
#[test]
fn eval_searches_with_the_volume_it_is_given() {
    let dir = tmp("hull");
    let data = dir.join("data");
    let out = dir.join("convex");
    let mut args = tiny_eval_with("78", "0");
    args.extend(["--volume-hull", "convex", "--leaf-value", "exact", "--centre-bounds"]);
    args.extend(["--out", out.to_str().unwrap()]);
    run_ok(&args, &data);
    let m = read_json(&out.join("metrics.json"));
    assert_eq!(m["settings"]["volume_hull"], "convex", "{}", m["settings"]);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("the convex hull of the model's points"), "{report}");
}

/// Two shards merged give the metrics of one run; the overlays come along;
/// a missing, repeated or foreign shard is refused.
#[test]
fn shards_merge_into_the_single_run() {
    let dir = tmp("shards");
    let data = dir.join("data");
    let path = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let with = |extra: &[&str]| -> Vec<String> {
        tiny_eval()
            .iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let call = |a: Vec<String>| run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>(), &data);
    call(with(&["--out", &path("one")]));
    call(with(&["--shard", "1/2", "--out", &path("s1")]));
    call(with(&["--shard", "2/2", "--out", &path("s2")]));
    assert!(!dir.join("s1/metrics.json").exists(), "a shard writes only its partial results");
    call(with(&["--merge", &path("s1"), &path("s2"), "--out", &path("merged")]));
    let (a, b) =
        (metrics_without_timing(&dir.join("one")), metrics_without_timing(&dir.join("merged")));
    assert_eq!(a, b);
    assert!(a["pose_given_gt_seg"]["volume_box"]["oriented_accuracy"].is_number(), "{a}");
    assert!(a["joint"]["am_volume"]["car"].is_number(), "{a}");
    let overlays = |d: &str| {
        let mut v: Vec<_> = std::fs::read_dir(dir.join(d).join("overlays"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    assert_eq!(overlays("one"), overlays("merged"));
    // The same merge on hand-written records: the tables it reports are the
    // ones worked out by hand (pooled I/U, oriented accuracy at its edges,
    // the (upper) median of an even count, detection accuracy and VOC AP with a
    // false positive, the joint table).
    let hand = |shard: &str| -> String {
        let mut v = read_json(&dir.join(shard).join("partial.json"));
        for img in v["partial"]["images"].as_array_mut().unwrap() {
            let i = img["index"].as_u64().unwrap() as usize;
            let (inter, union) =
                [([900, 30], [910, 40]), ([800, 10], [850, 60]), ([500, 50], [600, 50])][i];
            for c in img["seg"].as_object_mut().unwrap().values_mut() {
                *c = serde_json::json!({ "intersection": inter, "union": union });
            }
            // (overlap, azimuth error, score, cells) of images 0 and 1.
            let pose = [(0.8, 10.0, 2.0, 100), (0.4, 30.0, 1.0, 300), (0.0, 0.0, 0.0, 0)][i];
            for r in img["pose"].as_object_mut().unwrap().values_mut() {
                r["overlap"] = pose.0.into();
                r["azimuth_error_deg"] = pose.1.into();
                r["score"] = pose.2.into();
                r["expanded"] = pose.3.into();
            }
            for r in img["joint"].as_object_mut().unwrap().values_mut() {
                r["counts"] = serde_json::json!({ "intersection": [100, 20], "union": [120, 40] });
                r["overlap"] = 0.7.into();
                r["azimuth_error_deg"] = 19.9.into();
                r["iterations"] = 3.into();
            }
        }
        let out = dir.join(format!("hand-{shard}"));
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("partial.json"), v.to_string()).unwrap();
        out.to_str().unwrap().to_string()
    };
    call(vec![
        "eval".into(),
        "--merge".into(),
        hand("s1"),
        hand("s2"),
        "--out".into(),
        path("hand"),
    ]);
    let m = read_json(&dir.join("hand/metrics.json"));
    let near = |v: &serde_json::Value, want: f64, what: &str| {
        let got = v.as_f64().unwrap_or_else(|| panic!("{what} missing: {v}"));
        assert!((got - want).abs() < 1e-9, "{what}: {got}, worked out {want}");
    };
    let seg = &m["seg_given_gt_pose"]["volume"];
    near(&seg["car"], 100.0 * 90.0 / 150.0, "pooled car I/U");
    near(&seg["bg"], 100.0 * 2200.0 / 2360.0, "pooled background I/U");
    near(&seg["mean"], 50.0 * (90.0 / 150.0 + 2200.0 / 2360.0), "mean I/U");
    for run in ["volume", "shape_box", "no_seg"] {
        let pose = &m["pose_given_gt_seg"][run];
        near(&pose["images"], 2.0, "pose images");
        near(&pose["oriented_accuracy"], 50.0, "oriented accuracy");
        near(&pose["azimuth_median_error_deg"], 30.0, "upper median of 10 and 30");
        near(&pose["detection_accuracy"]["0.5"], 50.0, "detection accuracy @0.5");
        near(&pose["detection_accuracy"]["0.3"], 100.0, "detection accuracy @0.3");
        near(&pose["ap"]["0.5"], 50.0, "AP @0.5 (a true positive, then a false one)");
        near(&pose["ap"]["0.9"], 0.0, "AP @0.9");
        near(&pose["expanded_median"], 300.0, "upper median of the cells");
    }
    let joint = &m["joint"]["am_volume"];
    near(&joint["car"], 50.0, "joint car I/U");
    near(&joint["bg"], 100.0 * 100.0 / 120.0, "joint background I/U");
    near(&joint["oriented"], 100.0, "oriented below 20°");
    near(&joint["iterations_mean"], 3.0, "steps");
    // Refusals.
    let m = path("bad");
    assert_clean_failure(&["eval", "--merge", &path("s1"), "--out", &m], "shard 2/2 is missing");
    assert_clean_failure(
        &["eval", "--merge", &path("s1"), &path("s1"), "--out", &m],
        "given twice",
    );
    call(with(&["--shard", "2/2", "--joint-iterations", "2", "--out", &path("other")]));
    assert_clean_failure(
        &["eval", "--merge", &path("s1"), &path("other"), "--out", &m],
        "not a shard of the same evaluation",
    );
    assert_clean_failure(&["eval", "--merge", &path("nowhere"), "--out", &m], "partial.json");
    for bad in ["0/2", "3/2", "x", "1/0"] {
        assert_clean_failure(&["eval", "--shard", bad, "--out", &m], "--shard");
    }
    assert!(!dir.join("bad/metrics.json").exists(), "no partial output");
}

/// `train` killed after its first stages resumes from them and makes the
/// model an uninterrupted run makes.
#[test]
fn a_killed_train_resumes() {
    use std::io::BufRead;
    let dir = tmp("resume");
    let data = dir.join("data");
    let args = |out: &Path| -> Vec<String> {
        [
            "train",
            "--n-train",
            "6",
            "--n-val",
            "2",
            "--seed",
            "79",
            "--no-turntable",
            "--rounds",
            "5",
            "--passes",
            "2",
            "--pose-examples",
            "1",
            "--pose-passes",
            "1",
            "--pose-budget",
            "60",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain(["--out".to_string(), out.to_str().unwrap().to_string()])
        .collect()
    };
    let whole = dir.join("whole");
    let a = args(&whole);
    run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>(), &data);
    assert!(!whole.join("stages").exists(), "stages are removed once the model is written");
    // Kill a second run once the detector is trained.
    let part = dir.join("part");
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args(&part))
        .env("CARSEG3D_DATA_DIR", &data)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    for line in std::io::BufReader::new(stderr).lines() {
        if line.unwrap().contains("train: detector") {
            child.kill().unwrap();
            break;
        }
    }
    let _ = child.wait();
    assert!(part.join("stages/detector.json").exists() && !part.join("model.json").exists());
    let b = args(&part);
    let err = run_ok(&b.iter().map(String::as_str).collect::<Vec<_>>(), &data);
    assert!(
        err.contains("resuming: unary.json") && err.contains("resuming: detector.json"),
        "{err}"
    );
    for f in ["unary.json", "detector.json", "wireframe.json"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
            "{f}"
        );
    }
    let weights = |d: &Path| {
        let m = read_json(&d.join("model.json"));
        (m["weights"].clone(), m["pose_weights"].clone())
    };
    assert_eq!(weights(&whole), weights(&part));
    // `--pose-only`: the same pose stage with other leaves for Volume, every
    // other part of the model the given folder's, byte for byte.
    let only = dir.join("only");
    // Without the unaries' and segmentation weights' settings, which
    // `--pose-only` refuses.
    let mut c: Vec<String> = Vec::new();
    let mut it = args(&only).into_iter();
    while let Some(a) = it.next() {
        if a == "--rounds" || a == "--passes" {
            it.next();
        } else {
            c.push(a);
        }
    }
    c.extend(
        ["--pose-only", whole.to_str().unwrap(), "--volume-pose-leaf-value", "exact"]
            .map(String::from),
    );
    run_ok(&c.iter().map(String::as_str).collect::<Vec<_>>(), &data);
    for f in ["unary.json", "detector.json", "wireframe.json"] {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(only.join(f)).unwrap(),
            "{f}"
        );
    }
    let (m, w) = (read_json(&only.join("model.json")), read_json(&whole.join("model.json")));
    assert_eq!((&m["weights"], &m["frame"]), (&w["weights"], &w["frame"]));
    assert_eq!(
        m["pose_weights"]["shape"], w["pose_weights"]["shape"],
        "Shape's oracle is unchanged"
    );
    assert_eq!(m["pose_leaf_values"]["volume"], "CentreScore");
    assert!(w.get("pose_leaf_values").is_none());
    assert!(m["training"]["pose_only"]["from"].as_str().is_some_and(|c| c.contains("train")));
    assert!(!only.join("stages").exists());
    // From a folder with a mixture: the oracle searches its models, the
    // report counts the examples' truth models, the mixture is kept.
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    for f in ["model.json", "unary.json", "detector.json", "wireframe.json"] {
        std::fs::copy(whole.join(f), mixed.join(f)).unwrap();
    }
    run_ok(&["model", "--blueprints", "--out", mixed.to_str().unwrap()], &data);
    let only_mixed = dir.join("only-mixed");
    let mut c: Vec<String> = c.into_iter().take_while(|a| a != "--pose-only").collect();
    if let Some(i) = c.iter().position(|a| a == "--out") {
        c[i + 1] = only_mixed.to_str().unwrap().to_string();
    }
    c.extend(["--pose-only", mixed.to_str().unwrap()].map(String::from));
    run_ok(&c.iter().map(String::as_str).collect::<Vec<_>>(), &data);
    assert_eq!(
        std::fs::read(mixed.join("mixture.json")).unwrap(),
        std::fs::read(only_mixed.join("mixture.json")).unwrap()
    );
    let m = read_json(&only_mixed.join("model.json"));
    let counts = &m["training"]["pose_bcfw"]["volume"]["truth_models"];
    let counts: Vec<u64> = counts.as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(counts.len(), 4, "{counts:?}");
    assert_eq!(
        counts.iter().sum::<u64>(),
        m["training"]["pose_bcfw"]["volume"]["examples"].as_u64().unwrap()
    );
}

/// An IG02 folder of synthetic street scenes: `n_train` training and
/// `n_val` validation photos, one car each (red visible, green occluded).
fn ig02_folder(dir: &Path, n_train: usize, n_val: usize) {
    use datasets::ig02::{write_info, CarFlags, ImageInfo};
    std::fs::create_dir_all(dir.join("cars")).unwrap();
    let params = synth::SceneParams { width: 320, height: 240, ..synth::SceneParams::default() };
    let mut info = std::collections::BTreeMap::new();
    let (mut train, mut val) = (String::new(), String::new());
    for k in 0..n_train + n_val {
        let s = synth::render_scene(&params, 900 + k as u64).unwrap();
        let id = format!("carsgraz_{:03}", k + 1);
        s.image.save(dir.join(format!("cars/{id}.image.png"))).unwrap();
        let m = image::RgbImage::from_fn(320, 240, |x, y| {
            let i = (y * 320 + x) as usize;
            match (s.mask[i], s.amodal[i]) {
                (true, _) => image::Rgb([255, 0, 0]),
                (false, true) => image::Rgb([0, 255, 0]),
                _ => image::Rgb([0, 0, 0]),
            }
        });
        m.save(dir.join(format!("cars/{id}.mask.0.png"))).unwrap();
        let training = k < n_train;
        info.insert(
            id.clone(),
            ImageInfo { training, testing: !training, cars: [(0, CarFlags::default())].into() },
        );
        if training { &mut train } else { &mut val }.push_str(&format!("{id}\n"));
    }
    std::fs::write(dir.join("cars_info.txt"), write_info(&info)).unwrap();
    std::fs::write(dir.join("cars_train.txt"), train).unwrap();
    std::fs::write(dir.join("cars_val.txt"), val).unwrap();
}

/// `train --ig02` makes a model from an IG02 folder that `infer` and
/// `eval --ig02` read; a folder that is not there is named.
#[test]
fn train_learns_from_an_ig02_folder() {
    let dir = tmp("train-ig02");
    let ig02 = dir.join("ig02");
    ig02_folder(&ig02, 10, 3);
    let out = dir.join("model");
    let (ok, err) = xtask(&[
        "train",
        "--ig02",
        ig02.to_str().unwrap(),
        "--rounds",
        "5",
        "--passes",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(err.contains("train: prior shift") && err.contains("no-car threshold"), "{err}");
    for f in ["model.json", "wireframe.json", "unary.json", "detector.json"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(!out.join("stages").exists());
    let m = read_json(&out.join("model.json"));
    assert_eq!(m["training"]["recipe"], "real photos");
    assert_eq!(m["training"]["ig02_unary_images"], 6);
    assert!(m["weights"]["volume"].is_object() || m["weights"]["volume"].is_array());
    let photo = ig02.join("cars/carsgraz_011.image.png");
    let io = dir.join("infer");
    let (ok, err) = infer(&photo, &out, &io, &["--max-expansions", "200"]);
    assert!(ok, "{err}");
    let pose = read_json(&io.join("pose.json"));
    assert!(pose["car"].is_boolean());
    assert_clean_failure(
        &["train", "--ig02", dir.join("nowhere").to_str().unwrap(), "--out", out.to_str().unwrap()],
        "no such folder",
    );
}

/// A detector whose threshold no box reaches: `infer` says no car — an
/// empty mask, `pose.json` with `car: false` and the best score, a last
/// line `car=false …` — and exits 0.
#[test]
fn infer_says_when_there_is_no_car() {
    let dir = tmp("no-car");
    let model = dir.join("model");
    std::fs::create_dir_all(&model).unwrap();
    copy_model(&model);
    let d = std::fs::read_to_string(model.join("detector.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&d).unwrap();
    v["threshold"] = serde_json::json!(1e9);
    std::fs::write(model.join("detector.json"), v.to_string()).unwrap();
    let img = dir.join("img.png");
    image::RgbImage::from_fn(160, 120, |x, y| image::Rgb([(x + y) as u8, 120, 90]))
        .save(&img)
        .unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["infer", "--image", img.to_str().unwrap(), "--model", model.to_str().unwrap()])
        .args(["--max-expansions", "200", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.lines().last().unwrap().starts_with("car=false score="), "{stdout}");
    let pose = read_json(&out.join("pose.json"));
    assert_eq!(pose["car"], false);
    assert!(pose["detection"][1].as_f64().unwrap() < 1e9);
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    assert!(mask.pixels().all(|p| p[0] == 0));
}

/// `infer --box` with the committed real model (whose colour weight is
/// above 0): the photo's own colour model, the box as a constraint and the
/// pixel-level boundary — no car pixel outside the box, the car found
/// inside it; bad boxes are named.
#[test]
fn infer_with_a_box_keeps_the_car_inside_it() {
    let dir = tmp("infer-box");
    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/models/real");
    let m = read_json(&real.join("model.json"));
    assert!(m["weights"]["volume"]["colour"].as_f64().unwrap() > 0.0);
    let params = synth::SceneParams {
        width: 320,
        height: 240,
        occluder_probability: 0.0,
        truncation_probability: 0.0,
        min_car_pixels: 3000,
        ..synth::SceneParams::default()
    };
    let s = synth::render_scene(&params, 77).unwrap();
    let img = dir.join("scene.png");
    s.image.save(&img).unwrap();
    let truth = s.mask.clone();
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for (i, _) in truth.iter().enumerate().filter(|(_, &c)| c) {
        let (x, y) = ((i % 320) as u32, (i / 320) as u32);
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    let bx = format!("{x0},{y0},{x1},{y1}");
    let out = dir.join("out");
    let (ok, err) = infer(&img, &real, &out, &["--box", &bx, "--max-expansions", "300"]);
    assert!(ok, "{err}");
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    let (mut inter, mut union, mut car) = (0u64, 0u64, 0u64);
    for (x, y, p) in mask.enumerate_pixels() {
        let ours = p[0] > 127;
        let t = truth[(y * 320 + x) as usize];
        assert!(!ours || (x0..=x1).contains(&x) && (y0..=y1).contains(&y), "car at ({x}, {y})");
        car += u64::from(ours);
        inter += u64::from(ours && t);
        union += u64::from(ours || t);
    }
    // A rendered car on a rendered street is not what the real model learnt
    // (its grey body is the road's colour; measured I/U 0.39): part of it
    // is found, nothing outside the box.
    let iou = inter as f64 / union as f64;
    assert!(car > 0 && iou > 0.3, "car pixels {car}, I/U {iou:.3}");
    // The real model's viewpoint classifier spoke for the box: one
    // probability per sector, summing to 1.
    assert!(real.join("view.json").is_file());
    let pose = read_json(&out.join("pose.json"));
    let p: Vec<f64> = pose["view_probabilities"]
        .as_array()
        .expect("view_probabilities")
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(p.len(), 8);
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9 && p.iter().all(|&q| q >= 0.0), "{p:?}");
    for bad in ["10,10,5,50", "0,0,NaN,9", "1,2,3"] {
        assert_clean_failure(
            &[
                "infer",
                "--image",
                img.to_str().unwrap(),
                "--box",
                bad,
                "--out",
                out.to_str().unwrap(),
            ],
            "--box",
        );
    }
    for bad in ["--view-weight=-1", "--view-weight=NaN"] {
        assert_clean_failure(
            &[
                "infer",
                "--image",
                img.to_str().unwrap(),
                "--box",
                &bx,
                bad,
                "--out",
                out.to_str().unwrap(),
            ],
            "view_weight",
        );
    }
}

/// `infer --images`: a folder of photos, one of them not an image — each
/// photo gets its folder and a line of `results.jsonl` (the bad one its
/// error, naming the file), the run exits non-zero with the count, and a
/// second run with the same arguments skips what is done.
#[test]
fn infer_runs_a_folder_of_photos_and_resumes() {
    let dir = tmp("infer-many");
    let photos = dir.join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    let params = synth::SceneParams { width: 160, height: 120, ..synth::SceneParams::default() };
    for k in 0..2u64 {
        let s = synth::render_scene(&params, 40 + k).unwrap();
        s.image.save(photos.join(format!("street{k}.png"))).unwrap();
    }
    std::fs::write(photos.join("broken.jpg"), b"not a jpeg").unwrap();
    std::fs::write(photos.join("notes.txt"), b"skipped: not an image name").unwrap();
    let out = dir.join("out");
    let model = committed_model();
    let args = [
        "infer",
        "--images",
        photos.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--max-expansions",
        "200",
        "--threads",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let (ok, err) = xtask(&args);
    assert!(!ok, "a bad photo must fail the run");
    assert!(err.lines().last().unwrap().contains("1 of 3 images failed"), "{err}");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0]["file"].as_str().unwrap().ends_with("broken.jpg"));
    assert!(lines[0]["error"].as_str().unwrap().contains("broken.jpg"));
    for l in &lines[1..] {
        assert!(l["error"].is_null() && l["car"].is_boolean(), "{l}");
        let name = l["name"].as_str().unwrap();
        for f in ["mask.png", "pose.json", "overlay.png", "result.json"] {
            assert!(out.join(name).join(f).exists(), "{name}/{f}");
        }
    }
    // Again: the two done are skipped (their result files untouched), the
    // bad one fails again.
    let stamp =
        |n: &str| std::fs::metadata(out.join(n).join("mask.png")).unwrap().modified().unwrap();
    let before = stamp("street0");
    let (ok, _) = xtask(&args);
    assert!(!ok);
    assert_eq!(stamp("street0"), before);
    // Without the bad photo, and one result removed: redone, exit 0.
    std::fs::remove_file(photos.join("broken.jpg")).unwrap();
    std::fs::remove_file(out.join("street1").join("result.json")).unwrap();
    let (ok, err) = xtask(&args);
    assert!(ok, "{err}");
    assert!(out.join("street1").join("result.json").exists());
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 2);
    assert_clean_failure(&["infer", "--images", dir.join("nowhere").to_str().unwrap()], "no such");
}

/// A JPEG with an EXIF block: orientation `orientation` and a 35 mm
/// equivalent focal length `f35` (the APP1 segment written by hand:
/// IFD0 with the orientation and the Exif IFD pointer, the Exif IFD with
/// `FocalLengthIn35mmFilm`).
fn jpeg_with_exif(img: &image::RgbImage, orientation: u16, f35: u16) -> Vec<u8> {
    let mut jpeg = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg).unwrap();
    let entry = |tag: u16, kind: u16, value: u32| {
        let mut e = Vec::new();
        e.extend(tag.to_le_bytes());
        e.extend(kind.to_le_bytes());
        e.extend(1u32.to_le_bytes());
        e.extend(value.to_le_bytes());
        e
    };
    let mut tiff = b"II\x2a\x00\x08\x00\x00\x00".to_vec();
    tiff.extend(2u16.to_le_bytes());
    tiff.extend(entry(0x0112, 3, u32::from(orientation)));
    tiff.extend(entry(0x8769, 4, 38));
    tiff.extend(0u32.to_le_bytes());
    tiff.extend(1u16.to_le_bytes());
    tiff.extend(entry(0xa405, 3, u32::from(f35)));
    tiff.extend(0u32.to_le_bytes());
    let mut app1 = b"Exif\x00\x00".to_vec();
    app1.extend(tiff);
    let mut out = jpeg[..2].to_vec();
    out.extend([0xff, 0xe1]);
    out.extend(((app1.len() + 2) as u16).to_be_bytes());
    out.extend(app1);
    out.extend(&jpeg[2..]);
    out
}

/// A phone's portrait JPEG (stored sideways, EXIF orientation 6) comes
/// out upright, and its EXIF focal length is the camera `pose.json`
/// names; `--hfov` still wins over it.
#[test]
fn infer_turns_exif_photos_upright_and_uses_their_focal_length() {
    let dir = tmp("exif");
    // Stored 96×64: the left half red, the right half blue.
    let img = image::RgbImage::from_fn(96, 64, |x, _| {
        if x < 48 {
            image::Rgb([220, 30, 30])
        } else {
            image::Rgb([30, 30, 220])
        }
    });
    let photo = dir.join("portrait.jpg");
    std::fs::write(&photo, jpeg_with_exif(&img, 6, 28)).unwrap();
    let out = dir.join("out");
    let model = committed_model();
    let run = |extra: &[&str]| {
        let mut a = vec![
            "infer",
            "--image",
            photo.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--max-expansions",
            "100",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let (ok, err) = xtask(&a);
        assert!(ok, "{err}");
        let pose = read_json(&out.join("pose.json"));
        pose["camera"].clone()
    };
    let cam = run(&[]);
    // Upright: 64 wide, 96 tall; the stored left (red) half is now on top.
    let mask = image::open(out.join("mask.png")).unwrap();
    assert_eq!((mask.width(), mask.height()), (64, 96));
    let ov = image::open(out.join("overlay.png")).unwrap().to_rgb8();
    assert_eq!(ov.dimensions(), (64, 96));
    let (top, bottom) = (ov.get_pixel(2, 2).0, ov.get_pixel(2, 93).0);
    assert!(top[0] > top[2] && bottom[2] > bottom[0], "top {top:?}, bottom {bottom:?}");
    assert_eq!(cam["from"], "exif");
    let want = 28.0 / 36f64.hypot(24.0) * 64f64.hypot(96.0);
    assert!((cam["fx"].as_f64().unwrap() - want).abs() < 1e-9, "{cam}");
    assert_eq!((cam["cx"].as_f64().unwrap(), cam["cy"].as_f64().unwrap()), (32.0, 48.0));
    let cam = run(&["--hfov", "60"]);
    assert_eq!(cam["from"], "hfov");
    // Without EXIF: the model's camera, the image as stored.
    let plain = dir.join("plain.png");
    img.save(&plain).unwrap();
    let (ok, err) = infer(&plain, &model, &out, &["--max-expansions", "100"]);
    assert!(ok, "{err}");
    let pose = read_json(&out.join("pose.json"));
    assert_eq!(pose["camera"]["from"], "model");
    assert_eq!(image::open(out.join("mask.png")).unwrap().width(), 96);
}

/// A photo larger than `--max-side` (or `--max-pixels`) is processed at
/// the working size and written at its own: the mask and overlay at the input's size, the
/// camera in `pose.json` the full-size one, a `--box` in the input's
/// pixels (the real model, whose colour term makes the box a constraint).
#[test]
fn infer_works_at_a_working_size_and_writes_at_the_inputs() {
    let dir = tmp("max-side");
    let params = synth::SceneParams { width: 320, height: 240, ..synth::SceneParams::default() };
    let s = synth::render_scene(&params, 5).unwrap();
    let big = image::imageops::resize(&s.image, 960, 720, image::imageops::FilterType::Triangle);
    let photo = dir.join("big.png");
    big.save(&photo).unwrap();
    let out = dir.join("out");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/models/real");
    let (ok, err) = infer(
        &photo,
        &model,
        &out,
        &["--max-side", "320", "--box", "300,240,659,539", "--max-expansions", "200"],
    );
    assert!(ok, "{err}");
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    assert_eq!(mask.dimensions(), (960, 720));
    assert_eq!(image::open(out.join("overlay.png")).unwrap().width(), 960);
    // Every car pixel inside the box (up to a working pixel, 3 px here).
    for (x, y, p) in mask.enumerate_pixels() {
        if p[0] == 255 {
            assert!((297..=662).contains(&x) && (237..=542).contains(&y), "car at ({x}, {y})");
        }
    }
    let pose = read_json(&out.join("pose.json"));
    let cam = &pose["camera"];
    // The model's camera (55° across) of the 960-pixel-wide input.
    let want = 480.0 / (27.5f64).to_radians().tan();
    assert!((cam["fx"].as_f64().unwrap() - want).abs() < 1e-6, "{cam}");
    assert_eq!((cam["cx"].as_f64().unwrap(), cam["cy"].as_f64().unwrap()), (480.0, 360.0));
    // The same working size (320×240) by pixel count: the same mask.
    let by_pixels = dir.join("out-pixels");
    let (ok, err) = infer(
        &photo,
        &model,
        &by_pixels,
        &["--max-pixels", "76800", "--box", "300,240,659,539", "--max-expansions", "200"],
    );
    assert!(ok, "{err}");
    assert_eq!(image::open(by_pixels.join("mask.png")).unwrap().to_luma8(), mask);
    let (ok, err) = xtask(&["infer", "--image", photo.to_str().unwrap(), "--max-side", "10"]);
    assert!(!ok && err.contains("--max-side") && !err.contains("panicked"), "{err}");
    let (ok, err) = xtask(&["infer", "--image", photo.to_str().unwrap(), "--max-pixels", "10"]);
    assert!(!ok && err.contains("--max-pixels") && !err.contains("panicked"), "{err}");
}

/// Grayscale, RGBA and 16-bit PNGs and a lossless WebP are read (as RGB);
/// a truncated WebP is an error naming the file.
/// `infer` on a photo with the committed model, the whole pose space and a
/// small budget, outputs in `out`: (success, stderr, out).
fn quick_infer(photo: &Path, out: &Path) -> (bool, String, PathBuf) {
    let (ok, err) = infer(photo, &committed_model(), out, &["--no-box", "--max-expansions", "100"]);
    (ok, err, out.to_path_buf())
}

#[test]
fn infer_reads_grey_rgba_16_bit_and_webp_photos() {
    let dir = tmp("formats");
    let params = synth::SceneParams { width: 160, height: 120, ..synth::SceneParams::default() };
    let rgb = synth::render_scene(&params, 11).unwrap().image;
    let dynamic = image::DynamicImage::ImageRgb8(rgb);
    let files = [
        ("grey.png", dynamic.to_luma8().into()),
        ("rgba.png", dynamic.to_rgba8().into()),
        ("deep.png", dynamic.to_rgb16().into()),
    ];
    let run = |photo: &Path| quick_infer(photo, &dir.join(photo.file_stem().unwrap()));
    for (name, img) in files {
        let img: image::DynamicImage = img;
        let p = dir.join(name);
        img.save(&p).unwrap();
        let (ok, err, out) = run(&p);
        assert!(ok, "{name}: {err}");
        assert_eq!(image::open(out.join("mask.png")).unwrap().width(), 160, "{name}");
    }
    let mut webp = Vec::new();
    image::codecs::webp::WebPEncoder::new_lossless(&mut webp)
        .encode(dynamic.as_bytes(), 160, 120, image::ExtendedColorType::Rgb8)
        .unwrap();
    let p = dir.join("photo.webp");
    std::fs::write(&p, &webp).unwrap();
    let (ok, err, out) = run(&p);
    assert!(ok, "webp: {err}");
    assert_eq!(image::open(out.join("mask.png")).unwrap().height(), 120);
    let cut = dir.join("cut.webp");
    std::fs::write(&cut, &webp[..webp.len() / 2]).unwrap();
    let (ok, err, _) = run(&cut);
    assert!(!ok && err.contains("cut.webp") && !err.contains("panicked"), "{err}");
}

/// `infer --all-cars` on a KITTI frame: at least two cars, an instance
/// mask at the input's size whose labels are the cars of `cars.json`, each
/// car's pixel count its label's, and no two kept boxes overlapping by
/// more than 0.3.
#[test]
fn infer_finds_every_car_of_a_frame() {
    let dir = tmp("all-cars");
    // The attributed KITTI sample frame (fixtures/kitti): cars at several
    // depths on both sides of the street.
    let kitti = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/kitti/training");
    let photo = kitti.join("image_2/000010.png");
    let calib = kitti.join("calib/000010.txt");
    let out = dir.join("out");
    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/models/real");
    let c = calib.to_str().unwrap();
    let (ok, err) =
        infer(&photo, &real, &out, &["--all-cars", "--calib", c, "--max-expansions", "200"]);
    assert!(ok, "{err}");
    let cars = read_json(&out.join("cars.json"));
    let cars = cars["cars"].as_array().unwrap().clone();
    assert!(cars.len() >= 2, "{cars:?}");
    // Every kept box scores at least the model's own threshold.
    let threshold = read_json(&real.join("detector.json"))["threshold"].as_f64().unwrap();
    let inst = image::open(out.join("instances.png")).unwrap().to_luma8();
    assert_eq!(inst.dimensions(), (1242, 375));
    let mut counts = vec![0usize; 256];
    for p in inst.pixels() {
        counts[usize::from(p[0])] += 1;
    }
    assert!(counts[cars.len() + 1..].iter().all(|&c| c == 0), "labels beyond the cars");
    for c in &cars {
        let k = c["k"].as_u64().unwrap() as usize;
        assert_eq!(c["car_pixels"].as_u64().unwrap() as usize, counts[k], "car {k}");
        assert!(c["score"].as_f64().unwrap() >= threshold, "{c} below {threshold}");
    }
    let b = |c: &serde_json::Value| -> [f64; 4] {
        std::array::from_fn(|i| c["box"][i].as_f64().unwrap())
    };
    for (i, a) in cars.iter().enumerate() {
        for c in &cars[i + 1..] {
            assert!(detector::voc_overlap(b(a), b(c)) <= 0.3);
        }
    }
    assert!(out.join("overlay.png").exists());
}

/// A 16×16 baseline JPEG of four components (CMYK, with an Adobe APP14
/// marker, as Photoshop writes them), every block flat: written here byte
/// by byte, since the `image` crate encodes only grey and RGB JPEGs.
fn cmyk_jpeg() -> Vec<u8> {
    let mut j = vec![0xFF, 0xD8];
    // APP14 "Adobe": version 100, no flags, transform 0 (CMYK as stored).
    j.extend([0xFF, 0xEE, 0x00, 0x0E]);
    j.extend(b"Adobe");
    j.extend([0x00, 0x64, 0x00, 0x00, 0x00, 0x00, 0x00]);
    // One quantisation table of ones.
    j.extend([0xFF, 0xDB, 0x00, 0x43, 0x00]);
    j.extend([1u8; 64]);
    // SOF0: 8 bits, 16×16, four components sampled 1×1, table 0.
    j.extend([0xFF, 0xC0, 0x00, 0x14, 0x08, 0x00, 0x10, 0x00, 0x10, 0x04]);
    for id in 1..=4u8 {
        j.extend([id, 0x11, 0x00]);
    }
    // DC table 0: the standard luminance table (category 0 is `00`).
    j.extend([0xFF, 0xC4, 0x00, 0x1F, 0x00]);
    j.extend([0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0]);
    j.extend(0..12u8);
    // AC table 0: one code, `00`, end of block.
    j.extend([0xFF, 0xC4, 0x00, 0x14, 0x10]);
    j.extend([0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    j.push(0x00);
    // SOS: the four components, full spectrum.
    j.extend([0xFF, 0xDA, 0x00, 0x0E, 0x04]);
    for id in 1..=4u8 {
        j.extend([id, 0x00]);
    }
    j.extend([0x00, 0x3F, 0x00]);
    // 4 MCUs × 4 blocks × (DC `00` + EOB `00`) = 64 zero bits.
    j.extend([0u8; 8]);
    j.extend([0xFF, 0xD9]);
    j
}

/// A CMYK JPEG and a palette PNG are read (as RGB) and processed; a CMYK
/// JPEG cut short is an error naming the file.
#[test]
fn infer_reads_cmyk_jpegs_and_palette_pngs() {
    let dir = tmp("cmyk-palette");
    let run = |photo: &Path| {
        let stem = photo.file_stem().unwrap().to_string_lossy();
        quick_infer(photo, &dir.join(format!("out-{stem}")))
    };
    let jpeg = cmyk_jpeg();
    // The file is what it says: four components, decoded to RGB.
    let decoded = image::load_from_memory(&jpeg).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (16, 16));
    let p = dir.join("cmyk.jpg");
    std::fs::write(&p, &jpeg).unwrap();
    let (ok, err, out) = run(&p);
    assert!(ok, "cmyk: {err}");
    let mask = image::open(out.join("mask.png")).unwrap();
    assert_eq!((mask.width(), mask.height()), (16, 16));
    let cut = dir.join("cmyk-cut.jpg");
    std::fs::write(&cut, &jpeg[..jpeg.len() - 12]).unwrap();
    let (ok, err, _) = run(&cut);
    assert!(!ok && err.contains("cmyk-cut.jpg") && !err.contains("panicked"), "{err}");
    // A palette PNG: the VOC colour map, a "car" block (class 7) on
    // background (0) and road-like class 15.
    let (w, h) = (96usize, 72usize);
    let labels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (24..72).contains(&x) && (30..54).contains(&y) {
                7
            } else if y >= 54 {
                15
            } else {
                0
            }
        })
        .collect();
    let png = datasets::voc::LabelMap { width: w, height: h, labels }.to_png();
    let p = dir.join("palette.png");
    std::fs::write(&p, &png).unwrap();
    assert_eq!(image::load_from_memory(&png).unwrap().color(), image::ColorType::Rgb8);
    let (ok, err, out) = run(&p);
    assert!(ok, "palette: {err}");
    let overlay = image::open(out.join("overlay.png")).unwrap().to_rgb8();
    assert_eq!(overlay.dimensions(), (96, 72));
    // The overlay is the photo's colours where no car is drawn: the VOC
    // colour of class 15 (192, 128, 128) in the bottom rows somewhere.
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    let kept = (54..72u32)
        .flat_map(|y| (0..96u32).map(move |x| (x, y)))
        .any(|(x, y)| mask.get_pixel(x, y)[0] == 0 && overlay.get_pixel(x, y).0 == [192, 128, 128]);
    assert!(kept, "the palette's colours are read");
}

/// The success paths of `--mask` and `--pose` on a rendered scene: given
/// the true mask, the pose found puts the model's box on the car's and
/// `pose.json` carries its score; given that pose back, the mask found
/// overlaps the true one; given the true pose itself (written as infer
/// writes poses), the mask overlaps it better than an empty guess would.
#[test]
fn infer_estimates_the_pose_given_a_mask_and_the_mask_given_a_pose() {
    let dir = tmp("mask-pose");
    let params = synth::SceneParams { width: 200, height: 150, ..synth::SceneParams::default() };
    let scene = synth::render_scene(&params, 3).unwrap();
    let photo = dir.join("scene.png");
    scene.image.save(&photo).unwrap();
    let mask = dir.join("mask.png");
    image::GrayImage::from_fn(200, 150, |x, y| {
        image::Luma([if scene.mask[(y * 200 + x) as usize] { 255 } else { 0 }])
    })
    .save(&mask)
    .unwrap();
    let model = committed_model();
    let iou = |found: &Path| {
        let f = image::open(found).unwrap().to_luma8();
        let (mut i, mut u) = (0usize, 0usize);
        for (k, px) in f.pixels().enumerate() {
            let (a, b) = (px[0] == 255, scene.mask[k]);
            i += usize::from(a && b);
            u += usize::from(a || b);
        }
        i as f64 / u.max(1) as f64
    };
    // `infer` on the scene with one given thing (`--mask F` or `--pose F`),
    // its outputs in `dir/out`.
    let given = |flag: &str, file: &Path, out: &str| {
        let out = dir.join(out);
        let (ok, err) = infer(&photo, &model, &out, &[flag, file.to_str().unwrap()]);
        assert!(ok, "{flag} {}: {err}", file.display());
        out
    };
    let given_mask = given("--mask", &mask, "given-mask");
    let pose = read_json(&given_mask.join("pose.json"));
    assert!(pose["score"].as_f64().is_some_and(f64::is_finite), "{pose}");
    assert_eq!(pose["car"], serde_json::Value::Bool(true));
    // The mask written is the given one (estimating the pose changes no
    // pixel's label beyond the superpixels' majority).
    assert!(iou(&given_mask.join("mask.png")) > 0.8);
    // The pose's depth within the search's range and near the truth's.
    let depth = pose["depth_m"].as_f64().unwrap();
    assert!(
        (depth - scene.pose.depth).abs() < 0.5 * scene.pose.depth,
        "{depth} vs {}",
        scene.pose.depth
    );
    // The pose back: segmentation given it.
    let given_pose = given("--pose", &given_mask.join("pose.json"), "given-pose");
    assert!(iou(&given_pose.join("mask.png")) > 0.4, "{}", iou(&given_pose.join("mask.png")));
    // The true pose, in infer's pose file format.
    let t = scene.pose;
    let truth = dir.join("truth.json");
    let json = serde_json::json!({
        "azimuth_deg": t.azimuth.to_degrees(), "elevation_m": t.elevation,
        "tilt_deg": t.tilt.to_degrees(), "depth_m": t.depth,
        "u_deg": t.u.to_degrees(), "v_deg": t.v.to_degrees(),
    });
    std::fs::write(&truth, json.to_string()).unwrap();
    let given_truth = given("--pose", &truth, "given-truth");
    eprintln!(
        "I/U given the mask {:.3}, its pose {:.3}, the true pose {:.3}; depth {depth:.2} (true {:.2})",
        iou(&given_mask.join("mask.png")),
        iou(&given_pose.join("mask.png")),
        iou(&given_truth.join("mask.png")),
        scene.pose.depth
    );
    assert!(iou(&given_truth.join("mask.png")) > 0.5, "{}", iou(&given_truth.join("mask.png")));
}

/// A box car in ApolloCar3D's axes (x width, y down, z length), stretched.
fn box_car_obj(length: f64, height: f64) -> String {
    let mut s = String::new();
    for i in 0..8 {
        let x = if i & 1 == 0 { -0.9 } else { 0.9 };
        let y = if i & 2 == 0 { 0.0 } else { -height };
        let z = if i & 4 == 0 { -length / 2.0 } else { length / 2.0 };
        s += &format!("v {x} {y} {z}\n");
    }
    for f in [
        [1, 2, 4],
        [1, 4, 3],
        [5, 7, 8],
        [5, 8, 6],
        [1, 5, 6],
        [1, 6, 2],
        [3, 4, 8],
        [3, 8, 7],
        [1, 3, 7],
        [1, 7, 5],
        [2, 6, 8],
        [2, 8, 4],
    ] {
        s += &format!("f {} {} {}\n", f[0], f[1], f[2]);
    }
    s
}

#[test]
fn model_builds_a_mixture_that_eval_reads_and_refuses_bad_meshes() {
    let dir = tmp("model");
    let meshes = dir.join("meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    for (k, (l, h)) in [(4.0, 1.4), (4.2, 1.5), (4.6, 1.4), (4.4, 1.9)].iter().enumerate() {
        std::fs::write(meshes.join(format!("{k}.obj")), box_car_obj(*l, *h)).unwrap();
    }
    let out = dir.join("m");
    std::fs::create_dir_all(&out).unwrap();
    copy_model(&out);
    let (m, o) = (meshes.to_str().unwrap(), out.to_str().unwrap());
    let (ok, err) = xtask(&["model", "--meshes", m, "--k", "2", "--out", o]);
    assert!(ok, "{err}");
    let mix = read_json(&out.join("mixture.json"));
    let names: Vec<&str> =
        mix["models"].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 3, "the mean and two exemplars: {names:?}");
    assert_eq!(names[0], "mean");
    // The same meshes give the same file (a deterministic build).
    let first = std::fs::read(out.join("mixture.json")).unwrap();
    assert!(xtask(&["model", "--meshes", m, "--k", "2", "--out", o]).0);
    assert_eq!(std::fs::read(out.join("mixture.json")).unwrap(), first);
    // The folder, mixture and all, is a model infer and eval read.
    let photo = dir.join("photo.png");
    image::RgbImage::from_fn(96, 72, |x, y| image::Rgb([(x * 2) as u8, (y * 3) as u8, 90]))
        .save(&photo)
        .unwrap();
    let (ok, err) = infer(&photo, &out, &dir.join("inferred"), &["--no-box"]);
    assert!(ok, "{err}");
    // Bad input: more exemplars than meshes, another topology, a corrupt
    // mixture file.
    assert_clean_failure(&["model", "--meshes", m, "--k", "9", "--out", o], "only 4 meshes");
    std::fs::write(meshes.join("9.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 1\nf 1 2 3\n").unwrap();
    assert_clean_failure(&["model", "--meshes", m, "--out", o], "one topology needed");
    std::fs::write(out.join("mixture.json"), "{\"models\": [").unwrap();
    let (ok, err) = infer(&photo, &out, &dir.join("bad"), &["--no-box"]);
    assert!(!ok && err.contains("mixture.json"), "{err}");
    let (ok, err) = xtask(&["model", "--out", o]);
    assert!(!ok && err.contains("--meshes"), "{err}");
}

/// `train --pose-only FROM --kitti DIR`: the pose weights from the KITTI
/// sample's cars, every other file of FROM byte for byte, the model
/// re-searching its pose after joint inference; a KITTI folder that is not
/// there is named.
#[test]
fn pose_only_learns_the_pose_weights_from_kitti() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let real = root.join("fixtures/models/real");
    let kitti = root.join("fixtures/kitti");
    let out = tmp("pose-only-kitti").join("model");
    let (from, k, o) = (real.to_str().unwrap(), kitti.to_str().unwrap(), out.to_str().unwrap());
    let (ok, err) =
        xtask(&["train", "--pose-only", from, "--kitti", k, "--pose-budget", "60", "--out", o]);
    assert!(ok, "{err}");
    for f in ["unary.json", "detector.json", "wireframe.json", "view.json"] {
        assert_eq!(
            std::fs::read(real.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f}"
        );
    }
    let (m, r) = (read_json(&out.join("model.json")), read_json(&real.join("model.json")));
    assert_eq!((&m["weights"], &m["frame"]), (&r["weights"], &r["frame"]));
    assert_eq!(m["repose"], true);
    let volume = &m["training"]["volume_kitti_poses"]["volume"];
    assert!(volume["kitti_poses"].as_u64().is_some_and(|n| n > 0), "{volume}");
    assert!(m["training"]["pose_only"]["kitti"].as_str().is_some());
    assert!(!out.join("stages").exists());
    let nowhere = root.join("fixtures/no-such-kitti");
    let (ok, err) =
        xtask(&["train", "--pose-only", from, "--kitti", nowhere.to_str().unwrap(), "--out", o]);
    assert!(!ok && err.contains("no-such-kitti") && err.contains("no such folder"), "{err}");
}
