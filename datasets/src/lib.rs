//! nspg-datasets: reading and writing the array files of offline RL.
//!
//! NumPy `.npy`/`.npz` I/O with typed arrays (the container of OGBench's datasets and of
//! `nspg rollout` trajectories) and HDF5 in D4RL's flat layout. [`Dataset::open`] is the one way
//! into a dataset (container and layout detected once, the loader's arrays checked);
//! [`read_arrays`] reads any array file by its signature. Files are written atomically (temporary file + rename), so an
//! interrupted write never leaves a truncated file under the final name.
//!
//! Every size a file declares is checked against the file (and against [`ReadLimits`]) before
//! anything is allocated for it, so a corrupt or hostile file is an error naming the file, the
//! array and both sizes, never an aborted process.

mod atomic;
pub mod d4rl;
pub mod dataset;
pub mod hdf5;
pub mod info;
pub mod limits;
pub mod mapped;
pub mod minari;
mod npy;
pub mod npz;
pub mod npz_stream;
pub mod ogbench;
#[cfg(test)]
mod test_arrays;

pub use atomic::write_atomic;
pub use dataset::{Container, Dataset};
pub use hdf5::{Hdf5Contents, is_hdf5, read_as_hdf5, read_hdf5, read_hdf5_with, write_hdf5};
pub use info::{DatasetFormat, DatasetInfo, dataset_info};
pub use limits::ReadLimits;
pub use mapped::{FrameBytes, MappedArray};
pub use npy::NpyHeader;
pub use npz::{
    Array, read_npy_f64, read_npy_f64_with, read_npz, read_npz_comment, read_npz_headers, read_npz_keys_with, read_npz_with, repack_npz,
    write_npz,
};

use std::collections::BTreeMap;

use std::path::{Path, PathBuf};

/// Everything that can go wrong reading or writing a dataset file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a valid npy/npz file, or an array has an unsupported dtype.
    #[error("{path}: not a readable NumPy file: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        message: String,
    },
    /// The file is not a valid HDF5 file, or holds what the reader cannot take.
    #[error("{path}: not a readable HDF5 file: {message}")]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        message: String,
    },
    /// The arrays are inconsistent (lengths, shapes, non-finite values, no transitions).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A required key is missing.
    #[error("{path}: missing array '{key}' (file has: {available})")]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key asked for.
        key: String,
        /// The keys present, comma separated.
        available: String,
    },
    /// An array with an unexpected shape.
    #[error("{path}: array '{key}' has shape {shape:?}, expected {expected}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// The array.
        key: String,
        /// Its shape.
        shape: Vec<usize>,
        /// What was expected.
        expected: String,
    },
    /// An array declares more bytes than the file holds or than the read limit allows.
    #[error("{path}: array '{key}' declares {declared} bytes, but {what} {available} bytes")]
    Size {
        /// The file.
        path: PathBuf,
        /// The array (npz key or HDF5 dataset path).
        key: String,
        /// The bytes its header declares.
        declared: u64,
        /// What bounds it: "the file holds", "the read limit (NSPG_MAX_ARRAY_BYTES) is", ...
        what: String,
        /// The bytes available (or allowed).
        available: u64,
    },
    /// An HDF5 link or dataset that reads other files of the machine, refused by default.
    #[error("{path}: '{key}' is {what}, which reads another file; refused (ReadLimits::allow_external permits it)")]
    External {
        /// The file.
        path: PathBuf,
        /// The link or dataset path.
        key: String,
        /// What it is: "an external link", "a virtual dataset (mapping ...)", ...
        what: String,
    },
    /// A file or folder that lacks arrays its layout's loader needs (an HDF5 file without
    /// datasets, an npz of other arrays).
    #[error("{path}: not a dataset in {layout}'s layout: missing {missing} (file has: {available})")]
    NotADataset {
        /// The file.
        path: PathBuf,
        /// The layout asked for or guessed (`D4RL`, `OGBench`).
        layout: &'static str,
        /// The arrays it lacks, comma separated.
        missing: String,
        /// The arrays it has, comma separated ("no arrays" when none).
        available: String,
    },
    /// A setting that governs reading (an environment variable) is malformed.
    #[error("{path}: {name}={value:?} is not valid: {message}")]
    Config {
        /// The file being read.
        path: PathBuf,
        /// The setting.
        name: String,
        /// Its value.
        value: String,
        /// What is expected.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, DatasetError>;

/// Reads every array of a dataset file, `.npz` or HDF5 (told apart by the file's signature, not
/// its name), or of a Minari dataset folder (as D4RL's flat arrays, see [`minari`]). HDF5 keys
/// are dataset paths (`infos/qpos`), as D4RL's `get_dataset` gives them.
/// The limits are [`ReadLimits::from_env`]'s.
pub fn read_arrays(path: &Path) -> Result<BTreeMap<String, Array>> {
    read_arrays_with(path, &ReadLimits::from_env(path)?)
}

/// [`read_arrays`] under explicit limits.
pub fn read_arrays_with(path: &Path, limits: &ReadLimits) -> Result<BTreeMap<String, Array>> {
    // A Minari dataset (its folder, `data` folder or `main_data.hdf5`) reads as D4RL's arrays.
    if minari::data_dir(path).is_some() {
        return minari::read_minari(path);
    }
    minari::check_not_plain_folder(path)?;
    if read_as_hdf5(path) { Ok(read_hdf5_with(path, limits)?.arrays) } else { read_npz_with(path, limits) }
}
