//! OGBench datasets for training on a singletask id: `make_env_and_datasets` with a
//! `dataset_path` (the train file and its `-val` file, loaded with the info arrays and relabelled
//! with the task's reward), with the observation kind checked against the id.

use std::path::Path;

use nspg_datasets::ogbench::{LoadOptions, ObsKind, OgbenchDataset, Relabelled, load_pair, relabel};

use crate::play::PlayError;

/// The relabelled train and val datasets of a singletask id.
#[derive(Debug, Clone, PartialEq)]
pub struct SingletaskData {
    /// The training file, loaded.
    pub train: OgbenchDataset,
    /// Its rewards and masks.
    pub train_labels: Relabelled,
    /// The `-val` file, loaded.
    pub val: OgbenchDataset,
    /// Its rewards and masks.
    pub val_labels: Relabelled,
}

/// Loads `path` and its `-val` file for the singletask id `task` (e.g.
/// `visual-cube-single-singletask-task1-v0`) and relabels both (`relabel_dataset`). `compact` as
/// `compact_dataset`; without `keep_info` the `qpos`/`qvel`/`button_states` arrays are dropped
/// after relabelling (as `make_env_and_datasets(add_info=False)`). A visual id needs uint8 image
/// observations, a state id float ones; a task of another env is an error naming the file.
pub fn load_singletask(task: &str, path: &Path, compact: bool, keep_info: bool) -> Result<SingletaskData, PlayError> {
    let goal = nspg_envs::singletask_goal(task)?;
    let visual = task.starts_with("visual-");
    let opts = LoadOptions { compact, add_info: true, expect: if visual { ObsKind::Pixels } else { ObsKind::State } };
    let (mut train, mut val) = load_pair(path, &opts)?;
    let train_labels = relabel(&train, &goal)?;
    let val_labels = relabel(&val, &goal)?;
    if !keep_info {
        train.info.clear();
        val.info.clear();
    }
    Ok(SingletaskData { train, train_labels, val, val_labels })
}

/// The singletask id and file name of an OGBench singletask dataset name:
/// `visual-cube-single-play-singletask-task1-v0` → (`visual-cube-single-singletask-task1-v0`,
/// `visual-cube-single-play-v0.npz`).
pub fn singletask_dataset(name: &str) -> Option<(String, String)> {
    let (env, data) = nspg_datasets::ogbench::split_dataset_name(name)?;
    env.contains("-singletask").then(|| (env, format!("{data}.npz")))
}
