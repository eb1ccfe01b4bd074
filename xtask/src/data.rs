//! `cargo xtask synth` and the loading of a dataset for `train` / `eval`.

use std::path::{Path, PathBuf};

use clap::Args;
use datasets::{self, DatasetRoots, PoseConversion, Sample, Split, WriteParams};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use synth::{self, SceneParams, TurntableParams};

use crate::common::{bar, workspace_root, write_atomic, Result};

/// Where the data come from (`--data`, or the three folders, or the
/// default synthetic set).
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct DataArgs {
    /// A root holding VOCdevkit/VOC2011, benchmark_RELEASE/dataset and
    /// PASCAL3D+_release1.1 (see docs/datasets.md).
    #[arg(long)]
    pub(crate) data: Option<PathBuf>,
    /// VOCdevkit/VOC2011 folder (with --sbd and --pascal3d).
    #[arg(long, requires_all = ["sbd", "pascal3d"])]
    pub(crate) voc: Option<PathBuf>,
    /// SBD benchmark_RELEASE/dataset folder.
    #[arg(long, requires_all = ["voc", "pascal3d"])]
    pub(crate) sbd: Option<PathBuf>,
    /// PASCAL3D+_release1.1 folder.
    #[arg(long, requires_all = ["voc", "sbd"])]
    pub(crate) pascal3d: Option<PathBuf>,
    /// Metres per PASCAL3D+ CAD unit (real data only; 1 for ours).
    #[arg(long, default_value_t = 1.0)]
    pub(crate) cad_scale: f64,
    /// Size of the default synthetic set: training scenes.
    #[arg(long, default_value_t = 300)]
    pub(crate) n_train: usize,
    /// … validation scenes.
    #[arg(long, default_value_t = 150)]
    pub(crate) n_val: usize,
    /// Seed of the synthetic set.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Skip the 480-image turntable set of the synthetic data.
    #[arg(long)]
    pub(crate) no_turntable: bool,
}

/// `cargo xtask synth`.
#[derive(Args, Clone, Debug)]
pub(crate) struct SynthArgs {
    #[command(flatten)]
    pub(crate) data: DataArgs,
    /// Write here instead of the cache under target/.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Render these meshes (OBJ/OFF/three.js files in a folder, ApolloCar3D
    /// axes: x width, y down, z length) instead of blueprint cars.
    #[arg(long)]
    pub(crate) meshes: Option<PathBuf>,
    /// Which of the meshes (sorted by file name) are rendered: with `odd`,
    /// the half that `cargo xtask model --split even` did not build from.
    #[arg(long, value_enum, default_value_t = MeshSplit::All, requires = "meshes")]
    pub(crate) mesh_split: MeshSplit,
}

/// What a synthetic set is; written last, so its presence means the set is
/// complete (the cache check).
#[derive(Clone, Serialize, Deserialize, PartialEq, Debug)]
struct Manifest {
    version: u32,
    n_train: usize,
    n_val: usize,
    seed: u64,
    turntable: bool,
    meshes: Option<String>,
    #[serde(default, skip_serializing_if = "MeshSplit::is_all")]
    mesh_split: MeshSplit,
}

impl Manifest {
    /// Whether a set rendered as `self` serves a request for `want`: the
    /// same set, or the same set with its turntable when the request has
    /// none (`--no-turntable` then reads the streets without rendering
    /// them again).
    fn covers(&self, want: &Manifest) -> bool {
        self.turntable >= want.turntable
            && *self == Manifest { turntable: self.turntable, ..want.clone() }
    }
}

fn default_dir(d: &DataArgs) -> PathBuf {
    workspace_root()
        .join("target")
        .join("carseg3d")
        .join(format!("synthetic-v1-{}-{}-s{}", d.n_train, d.n_val, d.seed))
}

fn to_sample(id: String, s: synth::Scene) -> Sample {
    let bbox = s.bbox.map_or([0.0; 4], |b| b.map(f64::from));
    Sample {
        id,
        image: s.image,
        mask: s.mask,
        pose: s.pose,
        bbox,
        truncated: s.truncated,
        occluded: s.occluded,
        difficult: false,
    }
}

/// Which meshes of a folder (sorted by file name) are used: all, or every
/// other one, so that models built from one half can be measured on
/// scenes rendered from the other.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) enum MeshSplit {
    /// Every mesh.
    #[default]
    All,
    /// The 1st, 3rd, 5th, … mesh.
    Even,
    /// The 2nd, 4th, 6th, … mesh.
    Odd,
}

impl MeshSplit {
    fn is_all(&self) -> bool {
        *self == MeshSplit::All
    }

    fn keeps(self, i: usize) -> bool {
        match self {
            MeshSplit::All => true,
            MeshSplit::Even => i % 2 == 0,
            MeshSplit::Odd => i % 2 == 1,
        }
    }
}

/// The meshes of a folder (OBJ/OFF/three.js, ApolloCar3D's axes: x width,
/// y down, z length, brought to the car frame at 4.5 m long), sorted by
/// file name, with their names, the split's half only.
pub(crate) fn load_named_meshes(
    dir: &Path,
    split: MeshSplit,
) -> Result<Vec<(String, synth::CarModel)>> {
    let norm = geometry::NormaliseParams {
        front: geometry::SignedAxis::PosZ,
        up: geometry::SignedAxis::NegY,
        target_length: Some(4.5),
        ..Default::default()
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("obj" | "off" | "json")))
        .collect();
    files.sort();
    let files: Vec<PathBuf> =
        files.into_iter().enumerate().filter(|(i, _)| split.keeps(*i)).map(|(_, f)| f).collect();
    if files.is_empty() {
        return Err(format!("{}: no .obj, .off or .json meshes ({split:?})", dir.display()));
    }
    files
        .iter()
        .map(|f| {
            let name = f.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh").to_string();
            synth::CarModel::load(f, &norm).map(|m| (name, m)).map_err(|e| e.to_string())
        })
        .collect()
}

/// Renders the synthetic set (unless it is cached) and returns its root.
pub(crate) fn synth(args: &SynthArgs) -> Result<PathBuf> {
    let d = &args.data;
    let dir = args.out.clone().unwrap_or_else(|| default_dir(d));
    let manifest = Manifest {
        version: 1,
        n_train: d.n_train,
        n_val: d.n_val,
        seed: d.seed,
        turntable: !d.no_turntable,
        meshes: args.meshes.as_ref().map(|m| m.display().to_string()),
        mesh_split: args.mesh_split,
    };
    let cached = read_manifest(&dir);
    if cached.as_ref().is_some_and(|m| m.covers(&manifest)) {
        eprintln!("synth: {} is up to date", dir.display());
        return Ok(dir);
    }
    if d.n_train == 0 || d.n_val == 0 {
        return Err("synth: --n-train and --n-val must be at least 1".into());
    }
    // Before any rendering: a folder the set may not replace.
    check_replaceable(&dir)?;
    let mut params = SceneParams::default();
    if let Some(m) = &args.meshes {
        let models = load_named_meshes(m, args.mesh_split)?.into_iter().map(|(_, c)| c).collect();
        params.cars = synth::CarSource::Models(std::sync::Arc::new(models));
    }
    // The cached set lacks only its turntable: the streets are the same
    // (rendering is deterministic), so only the turntable is rendered and
    // put beside them, and a run reading the streets meanwhile is not
    // disturbed.
    let streets_only = Manifest { turntable: false, ..manifest.clone() };
    if cached.is_some_and(|m| m == streets_only) {
        let root = dir.join("3DObject");
        // A run that added it first may be reading it: it is not replaced.
        let done = || read_manifest(&dir).is_some_and(|m| m.covers(&manifest));
        if add_folder(&root, |tmp| render_turntable(&params, d.seed, tmp), done)? {
            write_manifest(&dir, &manifest)?;
            eprintln!("synth: added the turntable to {}", dir.display());
        } else {
            eprintln!(
                "synth: the turntable of {} was added meanwhile by another run",
                dir.display()
            );
        }
        return Ok(dir);
    }
    let base = d.seed.wrapping_mul(10_000_000);
    let render = |n: usize, offset: u64, name: &str, prefix: &str| -> Result<Vec<Sample>> {
        let b = bar(n, name);
        let out: std::result::Result<Vec<Sample>, String> = (0..n)
            .into_par_iter()
            .map(|k| {
                let s = synth::render_scene(&params, base + offset + k as u64)
                    .map_err(|e| format!("synth: scene {k}: {e}"))?;
                b.inc(1);
                Ok(to_sample(format!("{prefix}_{k:06}"), s))
            })
            .collect();
        b.finish_and_clear();
        out
    };
    let train = render(d.n_train, 0, "train scenes", "2011")?;
    let val = render(d.n_val, synth::VAL_SEED_BASE, "val scenes", "2012")?;
    let cad = synth::CarParams::mean_sedan().build().map_err(|e| e.to_string())?;
    // The CAD model of the records, in PASCAL3D+'s axes (front −y).
    let verts: Vec<_> =
        cad.mesh.vertices().iter().map(|v| pipeline::glam::DVec3::new(v.y, -v.x, v.z)).collect();
    let cad_mesh =
        geometry::TriMesh::new(verts, cad.mesh.triangles().to_vec()).map_err(|e| e.to_string())?;
    eprintln!("synth: writing {} + {} samples under {}", train.len(), val.len(), dir.display());
    // Everything is written into a folder of its own beside `dir` and put
    // in place at the end, so that a run reading `dir` meanwhile, or a
    // second run rendering it at the same time, never sees a set half
    // replaced.
    let installed = install_folder(&dir, &manifest, |tmp| {
        datasets::write_dataset(tmp, &train, &val, Some(&cad_mesh), &WriteParams::default())
            .map_err(|e| e.to_string())?;
        if manifest.turntable {
            render_turntable(&params, d.seed, &tmp.join("3DObject"))?;
        }
        write_manifest(tmp, &manifest)
    })?;
    if installed {
        eprintln!("synth: done ({})", dir.display());
    } else {
        eprintln!("synth: {} was rendered meanwhile by another run", dir.display());
    }
    Ok(dir)
}

/// The manifest of the set in `dir`, if it has a readable one.
fn read_manifest(dir: &Path) -> Option<Manifest> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).ok()?;
    serde_json::from_str(&text).ok()
}

fn write_manifest(dir: &Path, manifest: &Manifest) -> Result<()> {
    write_atomic(
        &dir.join("manifest.json"),
        serde_json::to_string_pretty(manifest).map_err(|e| e.to_string())?.as_bytes(),
    )
}

/// Renders the turntable set (3DObject layout) into `root`.
fn render_turntable(params: &SceneParams, seed: u64, root: &Path) -> Result<()> {
    // With --meshes the turntable's cars are the meshes too.
    let base = TurntableParams::default();
    let scene = SceneParams { cars: params.cars.clone(), ..base.scene.clone() };
    let t = TurntableParams { seed, scene, ..base };
    let views = t.views();
    let b = bar(views.len(), "turntable");
    views.par_iter().try_for_each(|&v| -> Result<()> {
        let s = t.render(v).map_err(|e| format!("synth: turntable {v:?}: {e}"))?;
        datasets::object3d::write_view(
            root,
            (v.instance, v.azimuth, v.elevation, v.distance),
            &s.image,
            &s.mask,
        )
        .map_err(|e| e.to_string())?;
        b.inc(1);
        Ok(())
    })?;
    b.finish_and_clear();
    Ok(())
}

/// A fresh name beside `path` for a folder being written (`tag`: what
/// it is for), unique to this process and moment.
fn sibling(path: &Path, tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |t| t.subsec_nanos());
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("set");
    let host = host().unwrap_or_default();
    path.with_file_name(format!(".{name}.{tag}-{}-{nanos}-{host}", std::process::id()))
}

/// This machine's name, where `/proc` gives it: a folder on shared storage
/// may be another machine's, whose processes this one cannot see.
fn host() -> Option<String> {
    let h = std::fs::read_to_string("/proc/sys/kernel/hostname").ok()?;
    Some(h.trim().to_string()).filter(|h| !h.is_empty())
}

/// Removes what killed runs left beside `path`: `sibling` folders
/// (`.{name}.{tag}-{pid}-{ns}-{host}`) of this machine whose process is no
/// longer running. Only where `/proc` tells which processes run (Linux);
/// elsewhere, for another machine's folder (shared storage) and for a
/// name that does not parse, nothing is removed. A process id reused
/// since keeps its folder: the safe side.
fn remove_stale_siblings(path: &Path) {
    let proc = Path::new("/proc");
    let (Some(parent), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str()))
    else {
        return;
    };
    let Some(me) = host().filter(|_| proc.join("self").is_dir()) else { return };
    let parent = if parent.as_os_str().is_empty() { Path::new(".") } else { parent };
    let Ok(entries) = std::fs::read_dir(parent) else { return };
    let prefix = format!(".{name}.");
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else { continue };
        // `{tag}-{pid}-{ns}-{host}` with a tag of this module's (a host
        // name may hold '-').
        let mut parts = rest.splitn(4, '-');
        let (Some(tag), Some(pid), Some(ns), Some(host)) =
            (parts.next(), parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        if host != me {
            continue;
        }
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if !["part", "old"].contains(&tag) || ns.parse::<u64>().is_err() {
            continue;
        }
        if pid != std::process::id() && !proc.join(pid.to_string()).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Writes a whole set through `write` into a folder beside `dir`, then
/// puts it in place of `dir` (two renames). If, once written, `dir`
/// already holds a set covering `manifest` (another run finished first),
/// the new folder is dropped and `dir` left alone: `Ok(false)`. A failed
/// write leaves `dir` as it was and removes the new folder.
fn install_folder(
    dir: &Path,
    manifest: &Manifest,
    write: impl FnOnce(&Path) -> Result<()>,
) -> Result<bool> {
    check_replaceable(dir)?;
    add_folder(dir, write, || read_manifest(dir).is_some_and(|m| m.covers(manifest)))
}

/// What a synthetic set's folder holds (`datasets::write_dataset`'s three
/// roots, the turntable and the manifest).
const SET_ENTRIES: [&str; 5] =
    ["VOCdevkit", "benchmark_RELEASE", "PASCAL3D+_release1.1", "3DObject", "manifest.json"];

/// Refuses to replace a folder that holds anything but a synthetic set
/// (`synth --out` given a folder of other files): it would be removed.
fn check_replaceable(dir: &Path) -> Result<()> {
    // The set is renamed into place: `.`, `..` or `/` cannot be.
    if dir.file_name().is_none() {
        return Err(format!("synth: {}: give the set's folder by name", dir.display()));
    }
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(format!("{}: {e}", dir.display())),
    };
    for entry in entries {
        let entry = entry.map_err(|e| format!("{}: {e}", dir.display()))?;
        let name = entry.file_name();
        // Besides the set, only this module's own temporaries (an
        // interrupted run's `.3DObject.part-…`).
        let ours = name.to_str().is_some_and(|n| {
            SET_ENTRIES.iter().any(|s| name == *s || n.starts_with(&format!(".{s}.")))
        });
        if !ours {
            return Err(format!(
                "synth: {} holds {} besides a synthetic set; give an empty or new folder",
                dir.display(),
                name.to_string_lossy()
            ));
        }
    }
    Ok(())
}

/// Writes a folder through `write` beside `root` and puts it in place of
/// `root` (which may exist, e.g. left half-written by an interrupted run),
/// unless `done()` says, once it is written, that another run put it
/// there meanwhile: then the new folder is dropped and `Ok(false)`.
fn add_folder(
    root: &Path,
    write: impl FnOnce(&Path) -> Result<()>,
    done: impl FnOnce() -> bool,
) -> Result<bool> {
    remove_stale_siblings(root);
    let tmp = sibling(root, "part");
    let cleanup = |e: String| {
        let _ = std::fs::remove_dir_all(&tmp);
        e
    };
    std::fs::create_dir_all(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    write(&tmp).map_err(cleanup)?;
    if done() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Ok(false);
    }
    swap_into(&tmp, root).map_err(cleanup)?;
    Ok(true)
}

/// Renames `from` to `to`, first moving an existing `to` aside (and then
/// removing it).
fn swap_into(from: &Path, to: &Path) -> Result<()> {
    let old = sibling(to, "old");
    let moved = match std::fs::rename(to, &old) {
        Ok(()) => true,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) => return Err(format!("{}: {e}", to.display())),
    };
    if let Err(e) = std::fs::rename(from, to) {
        if moved {
            let _ = std::fs::rename(&old, to);
        }
        return Err(format!("{}: {e}", to.display()));
    }
    if moved {
        let _ = std::fs::remove_dir_all(&old);
    }
    Ok(())
}

/// The dataset roots of the arguments (rendering the default synthetic set
/// first when no dataset is given).
pub(crate) fn roots(d: &DataArgs) -> Result<(DatasetRoots, PoseConversion, String)> {
    let conv = PoseConversion { metres_per_cad_unit: d.cad_scale, ..PoseConversion::default() };
    if let (Some(voc), Some(sbd), Some(p3d)) = (&d.voc, &d.sbd, &d.pascal3d) {
        return Ok((
            DatasetRoots { voc: voc.clone(), sbd: sbd.clone(), pascal3d: p3d.clone() },
            conv,
            format!("VOC {}", voc.display()),
        ));
    }
    if let Some(root) = &d.data {
        if !root.is_dir() {
            return Err(format!("{}: no such folder (--data)", root.display()));
        }
        return Ok((DatasetRoots::under(root), conv, root.display().to_string()));
    }
    let dir =
        synth(&SynthArgs { data: d.clone(), out: None, meshes: None, mesh_split: MeshSplit::All })?;
    Ok((DatasetRoots::under(&dir), conv, format!("synthetic ({})", dir.display())))
}

/// The samples of a split, decoded in parallel, with the join's counts.
pub(crate) fn load(
    roots: &DatasetRoots,
    conv: &PoseConversion,
    split: Split,
) -> Result<(Vec<Sample>, datasets::JoinCounts)> {
    let (refs, counts) = datasets::paper_split(roots, split, conv).map_err(|e| e.to_string())?;
    if refs.is_empty() {
        return Err(format!(
            "{}: no {} samples pass the filter ({counts:?})",
            roots.voc.display(),
            split.name()
        ));
    }
    let b = bar(refs.len(), &format!("load {}", split.name()));
    let out: std::result::Result<Vec<Sample>, String> = refs
        .par_iter()
        .map(|r| {
            let s = r.load().map_err(|e| e.to_string());
            b.inc(1);
            s
        })
        .collect();
    b.finish_and_clear();
    Ok((out?, counts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(turntable: bool) -> Manifest {
        Manifest {
            version: 1,
            n_train: 300,
            n_val: 150,
            seed: 1,
            turntable,
            meshes: None,
            mesh_split: MeshSplit::default(),
        }
    }

    /// A fresh, empty folder under the system's temporary one.
    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("xtask-data-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// A stand-in for a set's writer: one file of the layout and the
    /// manifest.
    fn write_set(dir: &Path, m: &Manifest, tag: &str) -> Result<()> {
        std::fs::create_dir_all(dir.join("VOCdevkit")).unwrap();
        std::fs::write(dir.join("VOCdevkit").join("tag"), tag).unwrap();
        write_manifest(dir, m)
    }

    /// A set is put in place whole: over nothing, over an older set (which
    /// goes), and not over one that another run put there meanwhile; a
    /// failed write leaves the folder as it was. No temporary is left.
    #[test]
    fn a_set_is_installed_whole_or_not_at_all() {
        let root = scratch("install");
        let dir = root.join("set");
        let (old, new) = (manifest(false), Manifest { seed: 9, ..manifest(false) });
        assert!(install_folder(&dir, &old, |t| write_set(t, &old, "first")).unwrap());
        assert_eq!(read_manifest(&dir), Some(old.clone()));
        assert!(install_folder(&dir, &new, |t| write_set(t, &new, "second")).unwrap());
        assert_eq!(read_manifest(&dir), Some(new.clone()));
        assert_eq!(std::fs::read_to_string(dir.join("VOCdevkit/tag")).unwrap(), "second");
        // Another run finishes the same set while this one writes.
        let other = Manifest { seed: 5, ..manifest(false) };
        let installed = install_folder(&dir, &other, |t| {
            swap_into(
                &{
                    let d = root.join("theirs");
                    write_set(&d, &other, "theirs").unwrap();
                    d
                },
                &dir,
            )?;
            write_set(t, &other, "ours")
        })
        .unwrap();
        assert!(!installed);
        assert_eq!(std::fs::read_to_string(dir.join("VOCdevkit/tag")).unwrap(), "theirs");
        // A failing writer.
        let err = install_folder(&dir, &new, |_| Err("disk full".to_string())).unwrap_err();
        assert!(err.contains("disk full"), "{err}");
        assert_eq!(std::fs::read_to_string(dir.join("VOCdevkit/tag")).unwrap(), "theirs");
        assert_eq!(names(&root), vec!["set".to_string()]);
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// The temporaries of a killed run (no such process) go when a set is
    /// next written beside them; a running process's, and folders of
    /// other names, stay.
    #[test]
    fn what_killed_runs_left_is_removed_and_a_live_runs_kept() {
        let root = scratch("stale");
        let dir = root.join("set");
        // No process has the largest id (Linux's `pid_max` is at most 2²²).
        let me = host().unwrap_or_default();
        let dead = [format!(".set.part-4294967295-12-{me}"), format!(".set.old-4294967295-7-{me}")];
        let live = format!(".set.part-{}-3-{me}", std::process::id());
        // Bad numbers, another tag, another folder, another machine, and
        // the name without a host.
        let other = [
            format!(".set.part-4294967295-x-{me}"),
            format!(".set.note-4294967295-1-{me}"),
            format!(".other.part-4294967295-1-{me}"),
            format!(".set.part-4294967295-1-{me}-elsewhere"),
            ".set.part-4294967295-1".to_string(),
        ];
        for n in dead.iter().chain(&other).cloned().chain([live.clone()]) {
            std::fs::create_dir_all(root.join(&n).join("VOCdevkit")).unwrap();
        }
        let m = manifest(false);
        assert!(install_folder(&dir, &m, |t| write_set(t, &m, "x")).unwrap());
        let left = names(&root);
        let mut want: Vec<String> =
            other.iter().cloned().chain([live, "set".to_string()]).collect();
        if !Path::new("/proc/self").is_dir() || host().is_none() {
            // Without `/proc` nothing is taken for dead.
            want.extend(dead.iter().cloned());
        }
        want.sort();
        assert_eq!(left, want);
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A folder holding other files is never replaced, and is named.
    #[test]
    fn a_folder_of_other_files_is_refused_and_kept() {
        let dir = scratch("foreign");
        std::fs::write(dir.join("thesis.tex"), "mine").unwrap();
        let m = manifest(false);
        let err = install_folder(&dir, &m, |t| write_set(t, &m, "x")).unwrap_err();
        assert!(err.contains("thesis.tex") && err.contains(&dir.display().to_string()), "{err}");
        assert_eq!(std::fs::read_to_string(dir.join("thesis.tex")).unwrap(), "mine");
        assert_eq!(
            names(dir.parent().unwrap()).iter().filter(|n| n.contains("foreign")).count(),
            1
        );
        // A folder without a name cannot be renamed into place.
        let err = install_folder(Path::new("."), &m, |t| write_set(t, &m, "x")).unwrap_err();
        assert!(err.contains("by name"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The turntable goes in beside the streets, in place of a half-written
    /// one, and nothing else in the set changes.
    #[test]
    fn a_turntable_is_added_beside_the_streets() {
        let dir = scratch("turntable");
        let m = manifest(false);
        write_set(&dir, &m, "streets").unwrap();
        std::fs::create_dir_all(dir.join("3DObject/half")).unwrap();
        let view = |t: &Path| std::fs::write(t.join("view.png"), "v").map_err(|e| e.to_string());
        assert!(add_folder(&dir.join("3DObject"), view, || false).unwrap());
        assert_eq!(names(&dir.join("3DObject")), vec!["view.png".to_string()]);
        // Another run's turntable, put there while this one rendered, stays.
        let other = |t: &Path| std::fs::write(t.join("other.png"), "o").map_err(|e| e.to_string());
        assert!(!add_folder(&dir.join("3DObject"), other, || true).unwrap());
        assert_eq!(names(&dir.join("3DObject")), vec!["view.png".to_string()]);
        assert_eq!(names(&dir), vec!["3DObject", "VOCdevkit", "manifest.json"]);
        assert_eq!(std::fs::read_to_string(dir.join("VOCdevkit/tag")).unwrap(), "streets");
        check_replaceable(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A set with its turntable serves a request without one, not the
    /// other way round, and any other difference renders again.
    #[test]
    fn a_cached_set_with_a_turntable_serves_a_request_without() {
        assert!(manifest(true).covers(&manifest(true)));
        assert!(manifest(false).covers(&manifest(false)));
        assert!(manifest(true).covers(&manifest(false)));
        assert!(!manifest(false).covers(&manifest(true)));
        let other_seed = Manifest { seed: 2, ..manifest(false) };
        assert!(!manifest(true).covers(&other_seed));
        let meshes = Manifest { meshes: Some("m".into()), ..manifest(false) };
        assert!(!manifest(true).covers(&meshes));
    }
}
