//! One way into a dataset: [`Dataset::open`] tells the container (HDF5, npz, a Minari folder) and
//! the layout (D4RL's flat keys, OGBench's trajectories) apart once, reads the arrays that
//! layout's loader needs with the file's attributes, and checks that they are there. Training,
//! evaluation, `nspg dataset` and the Python package all start from it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::info::{DatasetFormat, npz_attributes};
use crate::mapped::{Mappable, available_memory, map_npz_u8};
use crate::{Array, DatasetError, MappedArray, ReadLimits, Result, d4rl, minari, ogbench, read_as_hdf5};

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
    /// Arrays mapped from the file instead of read ([`Dataset::open_for_training`]): the uint8
    /// `observations` of an npz stored uncompressed. They are not in `arrays`.
    pub mapped: BTreeMap<String, MappedArray>,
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
        Self::read(path, format, limits, false, false, None)
    }

    /// As [`Dataset::open`], for training: the uint8 `observations` (frames) of an npz stored
    /// uncompressed are mapped, not read (see [`crate::mapped`]), so a visual dataset larger
    /// than memory trains; compressed frames larger than the memory available (or the read
    /// limit) are an error naming `nspg dataset repack --uncompressed`.
    pub fn open_for_training(path: &Path) -> Result<Self> {
        Self::open_for_training_with(path, &ReadLimits::from_env(path)?, available_memory())
    }

    /// [`Dataset::open_for_training`] under explicit limits, with `available` the memory the
    /// frames may take when they must be read (`None`: only the read limit applies).
    pub fn open_for_training_with(path: &Path, limits: &ReadLimits, available: Option<u64>) -> Result<Self> {
        if Self::container_of(path) != Container::Npz {
            return Self::read(path, None, limits, false, false, None);
        }
        let headers = crate::read_npz_headers(path)?;
        let frames = headers.get("observations").is_some_and(|h| h.dtype == "uint8");
        if !frames {
            return Self::read(path, None, limits, false, false, Some(headers));
        }
        match map_npz_u8(path, "observations")? {
            Mappable::Mapped(m) => {
                let mut d = Self::read(path, None, limits, false, true, Some(headers))?;
                d.mapped.insert("observations".into(), m);
                d.check_keys()?;
                Ok(d)
            }
            Mappable::Compressed { bytes } => {
                let room = available.map_or(limits.max_array_bytes, |a| a.min(limits.max_array_bytes));
                if bytes > room {
                    let gb = |b: u64| format!("{:.2} GB", b as f64 / 1e9);
                    return Err(DatasetError::Invalid {
                        path: path.to_path_buf(),
                        message: format!(
                            "its 'observations' are a compressed frame array of {}, more than the {} this process may hold (the \
                             memory available, capped by {}), and a compressed array cannot be mapped: rewrite the file \
                             uncompressed with `nspg dataset repack {} OUT.npz --uncompressed` (its -val file too) and train on \
                             OUT.npz, whose frames are then mapped from disk",
                            gb(bytes),
                            gb(room),
                            crate::limits::MAX_ARRAY_BYTES_ENV,
                            path.display()
                        ),
                    });
                }
                Self::read(path, None, limits, false, false, Some(headers))
            }
            Mappable::Missing => Self::read(path, None, limits, false, false, Some(headers)),
        }
    }

    /// As [`Dataset::open`], with every array of the file kept (an OGBench npz's other arrays
    /// too): what `nspg.datasets.load` returns.
    pub fn open_all(path: &Path) -> Result<Self> {
        Self::read(path, None, &ReadLimits::from_env(path)?, true, false, None)
    }

    /// Reads `path`: the loader's arrays, or with `all` every array; with `skip_observations`
    /// (an npz whose observations the caller maps) all but `observations`, and the key check is
    /// the caller's. `npz_headers`: an npz's headers when the caller has parsed them already.
    fn read(
        path: &Path,
        format: Option<DatasetFormat>,
        limits: &ReadLimits,
        all: bool,
        skip_observations: bool,
        npz_headers: Option<BTreeMap<String, crate::npy::NpyHeader>>,
    ) -> Result<Self> {
        minari::check_not_plain_folder(path)?;
        let container = Self::container_of(path);
        let headers = match (container, npz_headers) {
            (Container::Npz, Some(h)) => Some(h),
            (Container::Npz, None) => Some(crate::read_npz_headers(path)?),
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
                    _ if skip_observations => {
                        let all_keys: Vec<String> = headers.iter().flat_map(|h| h.keys()).cloned().collect();
                        let wanted: Vec<&str> = match format {
                            DatasetFormat::D4rl => all_keys.iter().map(String::as_str).collect(),
                            DatasetFormat::Ogbench => OGBENCH_KEYS.iter().chain(ogbench::INFO_KEYS.iter()).copied().collect(),
                        };
                        let keys: Vec<&str> = wanted.into_iter().filter(|k| *k != "observations").collect();
                        crate::npz::read_npz_keys_with(path, &keys, limits)?
                    }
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
        let d = Self { path: path.to_path_buf(), container, format, arrays, attrs, skipped, mapped: BTreeMap::new() };
        if !skip_observations {
            d.check_keys()?;
        }
        Ok(d)
    }

    /// An error naming the missing keys unless the layout's loader finds all it needs (read or
    /// mapped).
    fn check_keys(&self) -> Result<()> {
        let needed: &[&str] = match self.format {
            DatasetFormat::D4rl => &D4RL_KEYS,
            DatasetFormat::Ogbench => &OGBENCH_KEYS,
        };
        let has = |k: &str| self.arrays.contains_key(k) || self.mapped.contains_key(k);
        let missing: Vec<&str> = needed.iter().copied().filter(|k| !has(k)).collect();
        if missing.is_empty() {
            return Ok(());
        }
        let keys: Vec<String> = self.arrays.keys().chain(self.mapped.keys()).cloned().collect();
        let available = if keys.is_empty() { "no arrays".to_string() } else { keys.join(", ") };
        Err(DatasetError::NotADataset {
            path: self.path.clone(),
            layout: match self.format {
                DatasetFormat::D4rl => "D4RL",
                DatasetFormat::Ogbench => "OGBench",
            },
            missing: missing.join(", "),
            available,
        })
    }

    /// The container of `path`, from the file's signature (not its name).
    pub fn container_of(path: &Path) -> Container {
        if minari::data_dir(path).is_some() {
            Container::Minari
        } else if read_as_hdf5(path) {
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
        let mut mapped = self.mapped;
        ogbench::from_parts(&self.path, arrays, mapped.remove("observations"), opts)
    }

    /// An error naming the file unless its layout is `want`.
    fn expect(&self, want: DatasetFormat) -> Result<()> {
        if self.format == want {
            return Ok(());
        }
        let hint = match self.format {
            // OGBench files have no rewards: a task's relabelling gives them.
            DatasetFormat::Ogbench => {
                " (no rewards: OGBench's loader reads it, `nspg.ogbench.make_env_and_datasets` or `nspg train` with a singletask id)"
            }
            DatasetFormat::D4rl => " (it has rewards: D4RL's qlearning_dataset reads it)",
        };
        Err(DatasetError::Invalid {
            path: self.path.clone(),
            message: format!("is {} data, not {} data{hint}", self.format.name(), want.name()),
        })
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

    /// A small OGBench visual file: two trajectories of three 4×4×3 frames.
    fn visual_arrays() -> Vec<(&'static str, Array)> {
        let frames: Vec<u8> = (0..6 * 48).map(|i| (i * 13 % 251) as u8).collect();
        vec![
            ("observations", Array::U8(ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&[6, 4, 4, 3]), frames).expect("shape"))),
            ("actions", f32a(&[6, 2], (0..12).map(|i| i as f32 / 20.0).collect())),
            ("terminals", f32a(&[6], vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0])),
            ("qpos", f32a(&[6, 1], vec![0.0; 6])),
        ]
    }

    #[test]
    fn training_maps_uncompressed_frames_and_loads_them_as_it_reads_compressed_ones() {
        let dir = tempfile::tempdir().expect("tmp");
        let (plain, packed) = (dir.path().join("plain.npz"), dir.path().join("packed.npz"));
        crate::write_npz(&plain, &visual_arrays(), false).expect("write");
        crate::write_npz(&packed, &visual_arrays(), true).expect("write");
        let limits = ReadLimits::default();
        let mapped = Dataset::open_for_training_with(&plain, &limits, None).expect("plain");
        assert!(mapped.mapped.contains_key("observations") && !mapped.arrays.contains_key("observations"));
        assert_eq!(mapped.format, DatasetFormat::Ogbench);
        let read = Dataset::open_for_training_with(&packed, &limits, None).expect("packed");
        assert!(read.mapped.is_empty() && read.arrays.contains_key("observations"));
        let opts = ogbench::LoadOptions { add_info: true, ..Default::default() };
        let (m, r) = (mapped.into_ogbench(&opts).expect("mapped"), read.into_ogbench(&opts).expect("read"));
        assert!(matches!(&m.observations, ogbench::Observations::U8(b) if b.is_mapped()));
        assert_eq!(m.to_arrays().expect("arrays"), r.to_arrays().expect("arrays"), "the same dict either way");
        // State files and plain opens read as before.
        assert!(Dataset::open(&plain).expect("open").mapped.is_empty());
    }

    #[test]
    fn compressed_frames_larger_than_memory_name_the_repack_command_and_repacking_maps_them() {
        let dir = tempfile::tempdir().expect("tmp");
        let packed = dir.path().join("packed.npz");
        crate::write_npz(&packed, &visual_arrays(), true).expect("write");
        let frame_bytes = 6 * 48;
        let e =
            Dataset::open_for_training_with(&packed, &ReadLimits::default(), Some(frame_bytes / 2)).expect_err("does not fit").to_string();
        assert!(e.contains("packed.npz") && e.contains("cannot be mapped") && e.contains("nspg dataset repack"), "{e}");
        // The read limit caps it too (no memory figure known).
        let tight = ReadLimits { max_array_bytes: 100, ..ReadLimits::default() };
        assert!(Dataset::open_for_training_with(&packed, &tight, None).is_err());
        let plain = dir.path().join("plain.npz");
        let written = crate::repack_npz(&packed, &plain, false).expect("repack");
        assert!(written > frame_bytes, "{written}");
        // Mapped frames take no read allowance: the same tight limits now load.
        let d = Dataset::open_for_training_with(&plain, &tight, Some(frame_bytes / 2)).expect("mapped");
        assert!(d.mapped.contains_key("observations"));
        assert_eq!(crate::read_npz(&plain).expect("plain"), crate::read_npz(&packed).expect("packed"));
    }
}
