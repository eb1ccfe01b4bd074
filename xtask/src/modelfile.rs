//! The model folder: `model.json` (format version, frame settings, the
//! learnt weights of every model for both experiment kinds, how it was
//! made) beside `wireframe.json`, `unary.json` and `detector.json`.

use std::collections::BTreeMap;
use std::path::Path;

use detector::Detector;
use pipeline::appearance::UnaryModel;
use pipeline::hog3d::Wireframe;
use pipeline::{FrameParams, ModelKind, Weights};
use serde::{Deserialize, Serialize};

use crate::common::{read_text, write_atomic, Result};

/// Version of `model.json` this build reads and writes.
pub(crate) const VERSION: u32 = 2;

#[derive(Serialize, Deserialize)]
struct ModelJson {
    version: u32,
    frame: FrameParams,
    /// Weights by model name (`unary`, `unary_pairwise`, `shape`, `volume`).
    weights: BTreeMap<String, Weights>,
    /// Weights of the pose experiment (`shape`, `volume`), learnt with the
    /// true segmentation.
    pose_weights: BTreeMap<String, Weights>,
    /// The command that made the folder.
    command: String,
    /// What training reported.
    training: serde_json::Value,
}

/// The committed default model, `fixtures/models/default`.
pub(crate) fn default_model_dir() -> std::path::PathBuf {
    crate::common::workspace_root().join("fixtures").join("models").join("default")
}

/// A loaded model folder.
pub(crate) struct ModelDir {
    pub(crate) frame: FrameParams,
    pub(crate) weights: BTreeMap<String, Weights>,
    pub(crate) wireframe: Wireframe,
    pub(crate) unary: UnaryModel,
    pub(crate) detector: Detector,
    pub(crate) pose_weights: BTreeMap<String, Weights>,
    pub(crate) command: String,
    pub(crate) training: serde_json::Value,
}

impl ModelDir {
    /// The weights of a model.
    pub(crate) fn weights_of(&self, kind: ModelKind) -> Result<Weights> {
        self.weights
            .get(kind.name())
            .copied()
            .ok_or_else(|| format!("model.json: no weights for {}", kind.name()))
    }

    /// The pose experiment's weights of a model (Shape or Volume).
    pub(crate) fn pose_weights_of(&self, kind: ModelKind) -> Result<Weights> {
        self.pose_weights
            .get(kind.name())
            .copied()
            .ok_or_else(|| format!("model.json: no pose weights for {}", kind.name()))
    }

    pub(crate) fn save(&self, dir: &Path) -> Result<()> {
        let m = ModelJson {
            version: VERSION,
            frame: self.frame.clone(),
            weights: self.weights.clone(),
            pose_weights: self.pose_weights.clone(),
            command: self.command.clone(),
            training: self.training.clone(),
        };
        write_atomic(&dir.join("wireframe.json"), self.wireframe.to_json().as_bytes())?;
        write_atomic(&dir.join("unary.json"), self.unary.to_json().as_bytes())?;
        write_detector(&dir.join("detector.json"), &self.detector)?;
        let text = serde_json::to_string_pretty(&m).map_err(|e| format!("model.json: {e}"))?;
        write_atomic(&dir.join("model.json"), text.as_bytes())
    }

    pub(crate) fn load(dir: &Path) -> Result<ModelDir> {
        if !dir.is_dir() {
            return Err(format!("{}: no such model folder", dir.display()));
        }
        let mp = dir.join("model.json");
        let text = read_text(&mp)?;
        #[derive(Deserialize)]
        struct Head {
            version: u32,
        }
        let head: Head =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
        if head.version != VERSION {
            return Err(format!(
                "{}: model version {}, this build reads version {VERSION}",
                mp.display(),
                head.version
            ));
        }
        let m: ModelJson =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
        let check =
            |map: BTreeMap<String, Weights>, what: &str| -> Result<BTreeMap<String, Weights>> {
                let mut out = BTreeMap::new();
                for (k, w) in map {
                    w.validate().map_err(|e| format!("{}: {what} of {k}: {e}", mp.display()))?;
                    out.insert(k, w);
                }
                Ok(out)
            };
        let weights = check(m.weights, "weights")?;
        let pose_weights = check(m.pose_weights, "pose weights")?;
        let wp = dir.join("wireframe.json");
        let wireframe =
            Wireframe::from_json(&read_text(&wp)?).map_err(|e| format!("{}: {e}", wp.display()))?;
        let up = dir.join("unary.json");
        let unary = UnaryModel::from_json(&read_text(&up)?)
            .map_err(|e| format!("{}: {e}", up.display()))?;
        let detector = read_detector(&dir.join("detector.json"))?;
        Ok(ModelDir {
            frame: m.frame,
            weights,
            pose_weights,
            wireframe,
            unary,
            detector,
            command: m.command,
            training: m.training,
        })
    }
}

/// Writes a detector as JSON (atomically).
pub(crate) fn write_detector(path: &Path, d: &Detector) -> Result<()> {
    let text = serde_json::to_string(d).map_err(|e| format!("{}: {e}", path.display()))?;
    write_atomic(path, text.as_bytes())
}

/// Reads and checks a detector file.
pub(crate) fn read_detector(path: &Path) -> Result<Detector> {
    let d: Detector =
        serde_json::from_str(&read_text(path)?).map_err(|e| format!("{}: {e}", path.display()))?;
    d.validate().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(d)
}
