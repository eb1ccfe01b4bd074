//! The files of a trained model, as text: `model.json` (format version,
//! frame settings, the learnt weights of every model kind for both
//! experiment kinds, how it was made) beside `wireframe.json`,
//! `unary.json` and `detector.json`. Reading and writing the folder is the
//! caller's (the crate does no file I/O).

use std::collections::{BTreeMap, BTreeSet};

use appearance::UnaryModel;
use detector::Detector;
use hog3d::Wireframe;
use serde::{Deserialize, Serialize};

use crate::energy::{ModelKind, Weights};
use crate::error::{Error, Result};
use crate::estimate::{Model, NamedWireframe};
use crate::frame::FrameParams;

/// Version of `model.json` this build reads and writes.
pub const MODEL_VERSION: u32 = 2;

/// The file names of a model folder, in the order of [`Model::to_files`].
pub const MODEL_FILES: [&str; 4] = ["model.json", "wireframe.json", "unary.json", "detector.json"];

/// The optional file of a model folder holding its mixture of 3-D models
/// ([`Model::mixture`]): `{"models": [{"name": …, "wireframe": {…}}, …]}`.
pub const MIXTURE_FILE: &str = "mixture.json";

/// The optional file of a model folder holding its viewpoint classifier
/// ([`Model::view`], [`detector::ViewClassifier`]'s serde form).
pub const VIEW_FILE: &str = "view.json";

/// A viewpoint classifier from the text of [`VIEW_FILE`].
///
/// # Errors
/// [`Error::ModelFile`] for JSON that does not parse or a classifier that
/// does not validate (another version, weights of the wrong shape or not
/// finite).
pub fn view_from_json(text: &str) -> Result<detector::ViewClassifier> {
    let v: detector::ViewClassifier = serde_json::from_str(text).map_err(|e| bad(VIEW_FILE, e))?;
    v.validate().map_err(|e| bad(VIEW_FILE, e))?;
    Ok(v)
}

#[derive(Serialize, Deserialize)]
struct MixtureJson {
    models: Vec<NamedWireframe>,
}

/// A mixture's models from the text of [`MIXTURE_FILE`].
///
/// # Errors
/// [`Error::ModelFile`] for JSON that does not parse, no models, a model
/// without primitives or with non-finite or non-unit vectors.
pub fn mixture_from_json(text: &str) -> Result<Vec<NamedWireframe>> {
    let m: MixtureJson = serde_json::from_str(text).map_err(|e| bad(MIXTURE_FILE, e))?;
    if m.models.is_empty() {
        return Err(bad(MIXTURE_FILE, "no models"));
    }
    m.models
        .into_iter()
        .map(|n| match n.wireframe.checked() {
            Ok(wireframe) => Ok(NamedWireframe { name: n.name, wireframe }),
            Err(e) => Err(bad(MIXTURE_FILE, format!("model {:?}: {e}", n.name))),
        })
        .collect()
}

/// The text of [`MIXTURE_FILE`] for a mixture's models.
///
/// # Errors
/// [`Error::ModelFile`] if serialisation fails.
pub fn mixture_to_json(models: &[NamedWireframe]) -> Result<String> {
    serde_json::to_string(&MixtureJson { models: models.to_vec() })
        .map_err(|e| bad(MIXTURE_FILE, e))
}

/// How a model was made (kept in `model.json`, not used by inference).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// The command that made the folder.
    pub command: String,
    /// What training reported.
    pub training: serde_json::Value,
}

#[derive(Serialize, Deserialize)]
struct ModelJson {
    version: u32,
    frame: FrameParams,
    weights: BTreeMap<ModelKind, Weights>,
    pose_weights: BTreeMap<ModelKind, Weights>,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    repose: bool,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pose_leaf_values: BTreeMap<ModelKind, crate::LeafValue>,
    #[serde(default, skip_serializing_if = "BTreeSet::is_empty")]
    pose_refine: BTreeSet<ModelKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mixture_kinds: Option<BTreeSet<ModelKind>>,
    command: String,
    training: serde_json::Value,
}

fn bad(file: &'static str, message: impl std::fmt::Display) -> Error {
    Error::ModelFile { file, message: message.to_string() }
}

impl Model {
    /// A model from the texts of its files (`detector` is optional).
    ///
    /// # Errors
    /// [`Error::ModelFile`] naming the file: JSON that does not parse, a
    /// `model.json` of another version (both versions named), negative or
    /// non-finite weights, a wireframe, unary model or detector that does
    /// not validate.
    pub fn from_files(
        model_json: &str,
        wireframe: &str,
        unary: &str,
        detector: Option<&str>,
    ) -> Result<(Model, ModelInfo)> {
        #[derive(Deserialize)]
        struct Head {
            version: u32,
        }
        let head: Head = serde_json::from_str(model_json).map_err(|e| bad("model.json", e))?;
        if head.version != MODEL_VERSION {
            return Err(bad(
                "model.json",
                format!("model version {}, this build reads version {MODEL_VERSION}", head.version),
            ));
        }
        let m: ModelJson = serde_json::from_str(model_json).map_err(|e| bad("model.json", e))?;
        for (what, map) in [("weights", &m.weights), ("pose weights", &m.pose_weights)] {
            for (k, w) in map {
                w.validate()
                    .map_err(|e| bad("model.json", format!("{what} of {}: {e}", k.name())))?;
            }
        }
        let wireframe = Wireframe::from_json(wireframe).map_err(|e| bad("wireframe.json", e))?;
        let unary = UnaryModel::from_json(unary).map_err(|e| bad("unary.json", e))?;
        let detector = match detector {
            Some(t) => {
                let d: Detector = serde_json::from_str(t).map_err(|e| bad("detector.json", e))?;
                d.validate().map_err(|e| bad("detector.json", e))?;
                Some(d)
            }
            None => None,
        };
        let model = Model {
            frame: m.frame,
            unary,
            wireframe,
            detector,
            weights: m.weights,
            pose_weights: m.pose_weights,
            repose: m.repose,
            pose_leaf: m.pose_leaf_values,
            pose_refine: m.pose_refine,
            mixture_kinds: m.mixture_kinds,
            mixture: Vec::new(),
            view: None,
        };
        Ok((model, ModelInfo { command: m.command, training: m.training }))
    }

    /// The texts of the model's files, named as in [`MODEL_FILES`] (no
    /// `detector.json` without a detector), [`MIXTURE_FILE`] when the
    /// model has a mixture and [`VIEW_FILE`] when it has a viewpoint
    /// classifier.
    ///
    /// # Errors
    /// [`Error::ModelFile`] if serialisation fails.
    pub fn to_files(&self, info: &ModelInfo) -> Result<Vec<(&'static str, String)>> {
        let m = ModelJson {
            version: MODEL_VERSION,
            frame: self.frame.clone(),
            weights: self.weights.clone(),
            pose_weights: self.pose_weights.clone(),
            repose: self.repose,
            pose_leaf_values: self.pose_leaf.clone(),
            pose_refine: self.pose_refine.clone(),
            mixture_kinds: self.mixture_kinds.clone(),
            command: info.command.clone(),
            training: info.training.clone(),
        };
        let mut out = vec![
            (MODEL_FILES[0], serde_json::to_string_pretty(&m).map_err(|e| bad("model.json", e))?),
            (MODEL_FILES[1], self.wireframe.to_json()),
            (MODEL_FILES[2], self.unary.to_json()),
        ];
        if let Some(d) = &self.detector {
            out.push((
                MODEL_FILES[3],
                serde_json::to_string(d).map_err(|e| bad("detector.json", e))?,
            ));
        }
        if !self.mixture.is_empty() {
            out.push((MIXTURE_FILE, mixture_to_json(&self.mixture)?));
        }
        if let Some(v) = &self.view {
            out.push((VIEW_FILE, serde_json::to_string(v).map_err(|e| bad(VIEW_FILE, e))?));
        }
        Ok(out)
    }
}
