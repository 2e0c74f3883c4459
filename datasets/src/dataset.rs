//! One way into a dataset: [`Dataset::open`] tells the container (HDF5, npz, a Minari folder) and
//! the layout (D4RL's flat keys, OGBench's trajectories) apart once, reads the arrays that
//! layout's loader needs with the file's attributes, and checks that they are there. Training,
//! evaluation, `nspg dataset` and the Python package all start from it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::info::{DatasetFormat, npz_attributes};
use crate::{Array, DatasetError, ReadLimits, Result, d4rl, is_hdf5, minari, ogbench};

/// What holds a dataset's arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Container {
    /// An HDF5 file (D4RL's).
    Hdf5,
    /// A NumPy `.npz` archive (OGBench's, or D4RL's keys in an npz).
    Npz,
    /// A Minari dataset folder (`data/main_data.hdf5` + `metadata.json`), read as D4RL's arrays.
    Minari,
}

/// The arrays every D4RL-layout file needs (`timeouts` is optional, as for `qlearning_dataset`).
pub const D4RL_KEYS: [&str; 4] = ["observations", "actions", "rewards", "terminals"];
/// The arrays `ogbench.utils.load_dataset` needs.
pub const OGBENCH_KEYS: [&str; 3] = ["observations", "actions", "terminals"];

/// A dataset opened once: where it came from, its container and layout, its arrays and its
/// attributes.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The file or folder.
    pub path: PathBuf,
    /// What holds the arrays.
    pub container: Container,
    /// The layout, and so the loader semantics.
    pub format: DatasetFormat,
    /// The arrays: every array of a D4RL-layout file (HDF5 keys are dataset paths such as
    /// `infos/qpos`); of an OGBench file, those `load_dataset` reads with `add_info`.
    pub arrays: BTreeMap<String, Array>,
    /// The recorded attributes: HDF5 root attributes, the JSON comment of an nspg-written npz,
    /// or a Minari dataset's metadata.
    pub attrs: BTreeMap<String, String>,
    /// HDF5 objects not read (other dtypes, references), by path.
    pub skipped: Vec<String>,
}

impl Dataset {
    /// Opens `path` with its layout guessed from the file (HDF5 and Minari folders are D4RL's;
    /// an npz with `rewards` is D4RL-laid-out, any other npz OGBench's), under
    /// [`ReadLimits::from_env`].
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_with(path, None, &ReadLimits::from_env(path)?)
    }

    /// [`Dataset::open`] with the layout given (`None`: guessed) and explicit read limits.
    pub fn open_with(path: &Path, format: Option<DatasetFormat>, limits: &ReadLimits) -> Result<Self> {
        Self::read(path, format, limits, false)
    }

    /// As [`Dataset::open`], with every array of the file kept (an OGBench npz's other arrays
    /// too): what `nspg.datasets.load` returns.
    pub fn open_all(path: &Path) -> Result<Self> {
        Self::read(path, None, &ReadLimits::from_env(path)?, true)
    }

    /// Reads `path`: the loader's arrays, or with `all` every array.
    fn read(path: &Path, format: Option<DatasetFormat>, limits: &ReadLimits, all: bool) -> Result<Self> {
        let container = Self::container_of(path);
        let headers = match container {
            Container::Npz => Some(crate::read_npz_headers(path)?),
            _ => None,
        };
        let format = format.unwrap_or(match &headers {
            Some(h) if !h.contains_key("rewards") => DatasetFormat::Ogbench,
            _ => DatasetFormat::D4rl,
        });
        let (arrays, attrs, skipped) = match container {
            Container::Minari => (minari::read_minari(path)?, minari::attributes(path)?, Vec::new()),
            Container::Hdf5 => {
                let c = crate::read_hdf5_with(path, limits)?;
                (c.arrays, c.attrs, c.skipped)
            }
            Container::Npz => {
                let arrays = match format {
                    _ if all => crate::read_npz_with(path, limits)?,
                    DatasetFormat::D4rl => crate::read_npz_with(path, limits)?,
                    DatasetFormat::Ogbench => {
                        let keys: Vec<&str> = OGBENCH_KEYS.iter().chain(ogbench::INFO_KEYS.iter()).copied().collect();
                        crate::npz::read_npz_keys_with(path, &keys, limits)?
                    }
                };
                (arrays, npz_attributes(path)?, Vec::new())
            }
        };
        let needed: &[&str] = match format {
            DatasetFormat::D4rl => &D4RL_KEYS,
            DatasetFormat::Ogbench => &OGBENCH_KEYS,
        };
        let missing: Vec<&str> = needed.iter().copied().filter(|k| !arrays.contains_key(*k)).collect();
        if !missing.is_empty() {
            let available = if arrays.is_empty() { "no arrays".to_string() } else { arrays.keys().cloned().collect::<Vec<_>>().join(", ") };
            return Err(DatasetError::NotADataset {
                path: path.to_path_buf(),
                layout: match format {
                    DatasetFormat::D4rl => "D4RL",
                    DatasetFormat::Ogbench => "OGBench",
                },
                missing: missing.join(", "),
                available,
            });
        }
        Ok(Self { path: path.to_path_buf(), container, format, arrays, attrs, skipped })
    }

    /// The container of `path`, from the file's signature (not its name).
    pub fn container_of(path: &Path) -> Container {
        if minari::data_dir(path).is_some() {
            Container::Minari
        } else if is_hdf5(path) {
            Container::Hdf5
        } else {
            Container::Npz
        }
    }

    /// `d4rl.qlearning_dataset`'s transitions of a D4RL-layout dataset.
    pub fn qlearning(&self) -> Result<d4rl::Transitions> {
        self.expect(DatasetFormat::D4rl)?;
        d4rl::qlearning(&self.path, &self.arrays)
    }

    /// `ogbench.utils.load_dataset` of an OGBench-layout dataset.
    pub fn into_ogbench(self, opts: &ogbench::LoadOptions) -> Result<ogbench::OgbenchDataset> {
        self.expect(DatasetFormat::Ogbench)?;
        let mut arrays = self.arrays;
        if !opts.add_info {
            for k in ogbench::INFO_KEYS {
                arrays.remove(k);
            }
        }
        ogbench::from_arrays(&self.path, arrays, opts)
    }

    /// An error naming the file unless its layout is `want`.
    fn expect(&self, want: DatasetFormat) -> Result<()> {
        if self.format == want {
            return Ok(());
        }
        Err(DatasetError::Invalid { path: self.path.clone(), message: format!("is {} data, not {} data", self.format.name(), want.name()) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_arrays::{boola, f32a};

    #[test]
    fn layouts_and_containers_are_told_apart_once() {
        let dir = tempfile::tempdir().expect("tmp");
        let obs = || f32a(&[4, 2], vec![0.0; 8]);
        let act = || f32a(&[4, 1], vec![0.5; 4]);
        let d4rl_arrays =
            [("observations", obs()), ("actions", act()), ("rewards", f32a(&[4], vec![1.0; 4])), ("terminals", boola(vec![false; 4]))];
        let h5 = dir.path().join("d.hdf5");
        crate::write_hdf5(&h5, &d4rl_arrays, &[("env_id", "Hopper-v5")], false).expect("write");
        let ds = Dataset::open(&h5).expect("open");
        assert_eq!((ds.container, ds.format), (Container::Hdf5, DatasetFormat::D4rl));
        assert_eq!(ds.attrs.get("env_id").map(String::as_str), Some("Hopper-v5"));
        assert_eq!(ds.qlearning().expect("qlearning").len(), 3, "the last row has no next observation");
        let npz = dir.path().join("d.npz");
        crate::write_npz(&npz, &d4rl_arrays, false).expect("write");
        let ds = Dataset::open(&npz).expect("open");
        assert_eq!((ds.container, ds.format), (Container::Npz, DatasetFormat::D4rl));

        let og = dir.path().join("og.npz");
        crate::write_npz(&og, &[("observations", obs()), ("actions", act()), ("terminals", f32a(&[4], vec![0.0, 1.0, 0.0, 1.0]))], false)
            .expect("write");
        let ds = Dataset::open(&og).expect("open");
        assert_eq!((ds.container, ds.format), (Container::Npz, DatasetFormat::Ogbench));
        let e = ds.qlearning().expect_err("not d4rl").to_string();
        assert!(e.contains("og.npz") && e.contains("ogbench data, not d4rl"), "{e}");
        assert_eq!(ds.arrays.len(), 3);
        assert_eq!(ds.into_ogbench(&ogbench::LoadOptions::default()).expect("load").len(), 2);
        // Every array with open_all; the loader's arrays with open.
        let extra = dir.path().join("extra.npz");
        crate::write_npz(
            &extra,
            &[("observations", obs()), ("actions", act()), ("terminals", boola(vec![false; 4])), ("pixels", obs())],
            false,
        )
        .expect("write");
        assert_eq!(Dataset::open_all(&extra).expect("all").arrays.len(), 4);
        assert_eq!(Dataset::open(&extra).expect("open").arrays.len(), 3);
    }

    #[test]
    fn a_file_without_the_loaders_arrays_is_an_error_naming_them() {
        let dir = tempfile::tempdir().expect("tmp");
        let empty = dir.path().join("empty.hdf5");
        crate::write_hdf5(&empty, &[], &[("env_id", "Hopper-v5")], false).expect("write");
        let e = Dataset::open(&empty).expect_err("empty").to_string();
        assert!(e.contains("empty.hdf5") && e.contains("observations, actions, rewards, terminals") && e.contains("no arrays"), "{e}");
        let partial = dir.path().join("partial.npz");
        crate::write_npz(&partial, &[("observations", f32a(&[2, 1], vec![0.0; 2])), ("rewards", f32a(&[2], vec![0.0; 2]))], false)
            .expect("write");
        let e = Dataset::open(&partial).expect_err("partial").to_string();
        assert!(e.contains("missing actions, terminals") && e.contains("file has: observations, rewards"), "{e}");
    }
}
