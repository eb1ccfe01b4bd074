//! The model folder on disk: the files of `pipeline::Model::to_files`
//! (`model.json`, `wireframe.json`, `unary.json`, `detector.json`, and
//! `mixture.json` when the model has a mixture), read
//! and written atomically, errors naming the path.

use std::path::{Path, PathBuf};

use pipeline::{
    mixture_from_json, view_from_json, Model, ModelInfo, MIXTURE_FILE, MODEL_FILES, VIEW_FILE,
};

use crate::common::{read_text, write_atomic, Result};

/// The committed default model, `fixtures/models/default`.
pub(crate) fn default_model_dir() -> PathBuf {
    crate::common::workspace_root().join("fixtures").join("models").join("default")
}

/// The committed model learnt from real photos, `fixtures/models/real`:
/// `infer`'s default and the default of `eval`'s real-photo tables.
pub(crate) fn real_model_dir() -> PathBuf {
    crate::common::workspace_root().join("fixtures").join("models").join("real")
}

/// A loaded model folder.
pub(crate) struct ModelDir {
    /// The model.
    pub(crate) model: Model,
    /// How it was made.
    pub(crate) info: ModelInfo,
}

impl ModelDir {
    /// Writes the folder's files (each atomically).
    pub(crate) fn save(&self, dir: &Path) -> Result<()> {
        let files =
            self.model.to_files(&self.info).map_err(|e| format!("{}: {e}", dir.display()))?;
        for (name, text) in files {
            write_atomic(&dir.join(name), text.as_bytes())?;
        }
        Ok(())
    }

    /// Reads a folder; every model folder has a detector.
    pub(crate) fn load(dir: &Path) -> Result<ModelDir> {
        if !dir.is_dir() {
            return Err(format!("{}: no such model folder", dir.display()));
        }
        let [m, w, u, d] = MODEL_FILES.map(|f| dir.join(f));
        let (model, info) = Model::from_files(
            &read_text(&m)?,
            &read_text(&w)?,
            &read_text(&u)?,
            Some(&read_text(&d)?),
        )
        .map_err(|e| format!("{}/{e}", dir.display()))?;
        let mut model = model;
        let mixture = dir.join(MIXTURE_FILE);
        if mixture.is_file() {
            model.mixture = mixture_from_json(&read_text(&mixture)?)
                .map_err(|e| format!("{}/{e}", dir.display()))?;
        }
        let view = dir.join(VIEW_FILE);
        if view.is_file() {
            model.view = Some(
                view_from_json(&read_text(&view)?).map_err(|e| format!("{}/{e}", dir.display()))?,
            );
        }
        Ok(ModelDir { model, info })
    }
}
