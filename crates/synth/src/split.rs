//! The default synthetic split: scenes into
//! train and val by seed (train seeds `0..n`, val seeds from 1 000 000), so
//! the two never share a scene.

use crate::error::Result;
use crate::scene::{render_scenes, Scene, SceneParams};

/// First seed of the validation scenes.
pub const VAL_SEED_BASE: u64 = 1_000_000;

/// `n_train` training and `n_val` validation scenes (rendered in parallel;
/// the same bytes on any thread count).
///
/// # Errors
/// The renderer's errors.
pub fn split(
    n_train: usize,
    n_val: usize,
    params: &SceneParams,
) -> Result<(Vec<Scene>, Vec<Scene>)> {
    let train: Vec<u64> = (0..n_train as u64).collect();
    let val: Vec<u64> = (0..n_val as u64).map(|k| VAL_SEED_BASE + k).collect();
    Ok((render_scenes(params, &train)?, render_scenes(params, &val)?))
}
