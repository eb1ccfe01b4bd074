//! `cargo xtask model`: the mixture of 3-D car models (`mixture.json`) —
//! from car meshes of one topology (a mean shape by generalised Procrustes
//! analysis and `k` exemplars by k-medoids on the aligned shapes' RMS
//! vertex distance), or from the synthetic blueprints' mean cars.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use geometry::shapes::{align, k_medoids, shape_distance, AlignParams};
use pipeline::hog3d::{EdgePrimitive, ExtractParams, Wireframe};
use pipeline::{mixture_to_json, ModelKind, NamedWireframe, MIXTURE_FILE};
use rayon::prelude::*;

use crate::common::{write_atomic, Result};
use crate::data::{load_named_meshes, MeshSplit};
use crate::modelfile::ModelDir;

/// `cargo xtask model`.
#[derive(Args, Clone, Debug)]
pub(crate) struct ModelArgs {
    /// Car meshes of one topology (OBJ/OFF/three.js; ApolloCar3D's axes:
    /// x width, y down, z length), e.g.
    /// `../shared/data/meshes/apollocar3d/car_deform_result`.
    #[arg(long, value_name = "DIR", required_unless_present = "blueprints")]
    pub(crate) meshes: Option<PathBuf>,
    /// The mean cars of the synthetic blueprints' body types instead.
    #[arg(long, conflicts_with = "meshes")]
    pub(crate) blueprints: bool,
    /// Exemplars chosen by k-medoids, besides the mean shape.
    #[arg(long, default_value_t = 4)]
    pub(crate) k: usize,
    /// Leave the mean shape out of the mixture (exemplars only).
    #[arg(long)]
    pub(crate) no_mean: bool,
    /// Which meshes (sorted by file name) build the models.
    #[arg(long, value_enum, default_value_t = MeshSplit::All)]
    pub(crate) split: MeshSplit,
    /// The kinds whose pose searches run over the mixture (`model.json`'s
    /// `mixture_kinds`, e.g. `volume`; `DIR` must then hold a model).
    /// Without it: every search, as before.
    #[arg(long, value_name = "KINDS", value_delimiter = ',', value_parser = parse_kind)]
    pub(crate) kinds: Option<Vec<ModelKind>>,
    /// The kinds whose pose searches refine by sectors (`model.json`'s
    /// `pose_refine`, e.g. `volume`; `DIR` must then hold a model).
    #[arg(long, value_name = "KINDS", value_delimiter = ',', value_parser = parse_kind)]
    pub(crate) refine: Option<Vec<ModelKind>>,
    /// Folder to write `mixture.json` into (a model folder, whose models
    /// then search the mixture).
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,
}

/// A model kind by its `model.json` name (`shape`, `volume`, …).
fn parse_kind(s: &str) -> std::result::Result<ModelKind, String> {
    ModelKind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = ModelKind::ALL.iter().map(|k| k.name()).collect();
        format!("no model kind {s:?} (one of {})", names.join(", "))
    })
}

/// Rounds a wireframe's unit vectors to 1e-7 so the file stays smaller
/// (the points keep every digit: the file's reader checks that they are
/// centred to 1e-9 m); reading the file back gives exactly these values.
fn rounded(w: Wireframe) -> Wireframe {
    let r = |v: pipeline::glam::DVec3| (v * 1e7).round() / 1e7;
    let primitives = w
        .primitives
        .iter()
        .map(|q| EdgePrimitive { p: q.p, e: r(q.e), n1: r(q.n1), n2: r(q.n2) })
        .collect();
    Wireframe { primitives, ..w }
}

pub(crate) fn run(args: &ModelArgs) -> Result<()> {
    let start = Instant::now();
    let extract = ExtractParams::default();
    let mut models: Vec<NamedWireframe> = Vec::new();
    if args.blueprints {
        for b in synth::BodyType::ALL {
            let car = synth::CarParams::mean(b).build().map_err(|e| e.to_string())?;
            let wf = Wireframe::from_mesh(&car.mesh, &extract).map_err(|e| e.to_string())?;
            models.push(NamedWireframe {
                name: format!("mean-{}", b.name()),
                wireframe: rounded(wf),
            });
        }
    } else {
        let dir = args.meshes.as_ref().ok_or("--meshes DIR or --blueprints")?;
        let named = load_named_meshes(dir, args.split)?;
        if args.k > named.len() {
            return Err(format!(
                "--k {}: only {} meshes in {}",
                args.k,
                named.len(),
                dir.display()
            ));
        }
        let meshes: Vec<geometry::TriMesh> = named.iter().map(|(_, m)| m.mesh.clone()).collect();
        let aligned = align(&meshes, &AlignParams::default()).map_err(|e| e.to_string())?;
        let n = aligned.meshes.len();
        let dist: Vec<Vec<f64>> = (0..n)
            .into_par_iter()
            .map(|i| {
                (0..n)
                    .map(|j| {
                        shape_distance(aligned.meshes[i].vertices(), aligned.meshes[j].vertices())
                    })
                    .collect::<std::result::Result<Vec<f64>, _>>()
            })
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| e.to_string())?;
        let (medoids, total) = if args.k > 0 {
            k_medoids(&dist, args.k).map_err(|e| e.to_string())?
        } else {
            (Vec::new(), 0.0)
        };
        eprintln!(
            "model: {n} meshes aligned; medoids {:?} (mean distance to the nearest {:.3} m)",
            medoids.iter().map(|&m| named[m].0.as_str()).collect::<Vec<_>>(),
            total / n as f64
        );
        if !args.no_mean {
            let wf = Wireframe::from_mesh(&aligned.mean, &extract).map_err(|e| e.to_string())?;
            models.push(NamedWireframe { name: "mean".into(), wireframe: rounded(wf) });
        }
        for &m in &medoids {
            let wf =
                Wireframe::from_mesh(&aligned.meshes[m], &extract).map_err(|e| e.to_string())?;
            models.push(NamedWireframe { name: named[m].0.clone(), wireframe: rounded(wf) });
        }
    }
    if models.is_empty() {
        return Err("model: no models (--k 0 with --no-mean)".into());
    }
    let text = mixture_to_json(&models).map_err(|e| e.to_string())?;
    // The model whose model.json says which searches use the mixture is
    // read before anything is written, so a bad folder writes nothing.
    let settings = if args.kinds.is_some() || args.refine.is_some() {
        let mut dir = ModelDir::load(&args.out)
            .map_err(|e| format!("{e} (--kinds and --refine edit a model's model.json)"))?;
        if let Some(k) = &args.kinds {
            dir.model.mixture_kinds = Some(k.iter().copied().collect());
        }
        if let Some(k) = &args.refine {
            dir.model.pose_refine = k.iter().copied().collect();
        }
        Some(dir)
    } else {
        None
    };
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let path = args.out.join(MIXTURE_FILE);
    write_atomic(&path, text.as_bytes())?;
    if let Some(dir) = settings {
        // Only model.json is rewritten: the model's other files stay as
        // they are, digit for digit.
        crate::train::save_pose_only(&dir, &args.out, &args.out)?;
    }
    let sizes: Vec<String> =
        models.iter().map(|m| format!("{} {}", m.name, m.wireframe.primitives.len())).collect();
    println!(
        "models={} primitives=[{}] bytes={} out={} seconds={:.1}",
        models.len(),
        sizes.join(", "),
        text.len(),
        path.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("xtask-model-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn args(out: &std::path::Path) -> ModelArgs {
        ModelArgs {
            meshes: None,
            blueprints: true,
            k: 4,
            no_mean: false,
            split: MeshSplit::All,
            kinds: None,
            refine: None,
            out: out.to_path_buf(),
        }
    }

    /// `--kinds` and `--refine` rewrite the folder's model.json only (the
    /// other files stay byte for byte), and the model read back has the
    /// mixture, its kinds and its refined kinds.
    #[test]
    fn kinds_and_refine_edit_model_json_alone() {
        let out = scratch("kinds");
        let src = crate::modelfile::default_model_dir();
        for f in pipeline::MODEL_FILES {
            std::fs::copy(src.join(f), out.join(f)).unwrap();
        }
        let a = ModelArgs {
            kinds: Some(vec![ModelKind::Volume]),
            refine: Some(vec![ModelKind::Volume, ModelKind::Shape]),
            ..args(&out)
        };
        run(&a).unwrap();
        for f in &pipeline::MODEL_FILES[1..] {
            assert_eq!(std::fs::read(src.join(f)).unwrap(), std::fs::read(out.join(f)).unwrap());
        }
        let back = ModelDir::load(&out).unwrap().model;
        assert_eq!(back.mixture.len(), synth::BodyType::ALL.len());
        assert_eq!(back.mixture_kinds, Some([ModelKind::Volume].into()));
        assert_eq!(back.pose_refine, [ModelKind::Shape, ModelKind::Volume].into());
        let orig = ModelDir::load(&src).unwrap().model;
        assert_eq!((back.weights, back.pose_weights), (orig.weights, orig.pose_weights));
        let _ = std::fs::remove_dir_all(&out);
    }

    /// Without a model in the folder, `--kinds` is an error naming the
    /// folder, and nothing is written.
    #[test]
    fn kinds_without_a_model_write_nothing() {
        let out = scratch("nomodel");
        let e = run(&ModelArgs { kinds: Some(vec![ModelKind::Volume]), ..args(&out) }).unwrap_err();
        assert!(e.contains(&out.display().to_string()) && e.contains("--kinds"), "{e}");
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
        // A kind is named by its model.json name.
        assert_eq!(parse_kind("volume"), Ok(ModelKind::Volume));
        let bad = parse_kind("wheels").unwrap_err();
        assert!(bad.contains("wheels") && bad.contains("unary_pairwise"), "{bad}");
        let _ = std::fs::remove_dir_all(&out);
    }
}
