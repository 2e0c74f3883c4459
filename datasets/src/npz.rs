//! Typed NumPy arrays and `.npy`/`.npz` files.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, Ix2};
use ndarray_npy::{NpzReader, NpzWriter, ReadNpyExt};

use crate::{DatasetError, Result};

/// A NumPy array of one of the dtypes offline-RL files use.
#[derive(Debug, Clone, PartialEq)]
pub enum Array {
    /// float64 (`<f8`).
    F64(ArrayD<f64>),
    /// float32 (`<f4`): observations and actions in D4RL/OGBench files.
    F32(ArrayD<f32>),
    /// bool: terminals, timeouts.
    Bool(ArrayD<bool>),
    /// int64: counters, button states.
    I64(ArrayD<i64>),
    /// uint8: pixels.
    U8(ArrayD<u8>),
}

impl Array {
    /// The shape.
    pub fn shape(&self) -> &[usize] {
        match self {
            Array::F64(a) => a.shape(),
            Array::F32(a) => a.shape(),
            Array::Bool(a) => a.shape(),
            Array::I64(a) => a.shape(),
            Array::U8(a) => a.shape(),
        }
    }

    /// The values converted to float64 (bool → 0/1).
    pub fn to_f64(&self) -> ArrayD<f64> {
        match self {
            Array::F64(a) => a.clone(),
            Array::F32(a) => a.mapv(f64::from),
            Array::Bool(a) => a.mapv(|b| if b { 1.0 } else { 0.0 }),
            Array::I64(a) => a.mapv(|x| x as f64),
            Array::U8(a) => a.mapv(f64::from),
        }
    }
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io { path: path.to_path_buf(), source }
}

pub(crate) fn fmt_err(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Format { path: path.to_path_buf(), message: e.to_string() }
}

/// A temporary sibling of `path`, renamed over it once complete.
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes `arrays` to `path` as an `.npz` archive (keys in order; `compressed` as
/// `np.savez_compressed`), atomically.
pub fn write_npz(path: &Path, arrays: &[(&str, Array)], compressed: bool) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    let tmp = temp_path(path);
    let result = (|| -> Result<()> {
        let file = BufWriter::new(File::create(&tmp).map_err(io_err(&tmp))?);
        let mut npz = if compressed { NpzWriter::new_compressed(file) } else { NpzWriter::new(file) };
        for (key, array) in arrays {
            let r = match array {
                Array::F64(a) => npz.add_array(*key, a),
                Array::F32(a) => npz.add_array(*key, a),
                Array::Bool(a) => npz.add_array(*key, a),
                Array::I64(a) => npz.add_array(*key, a),
                Array::U8(a) => npz.add_array(*key, a),
            };
            r.map_err(|e| fmt_err(&tmp, e))?;
        }
        let mut file = npz.finish().map_err(|e| fmt_err(&tmp, e))?;
        file.flush().map_err(io_err(&tmp))?;
        file.get_ref().sync_all().map_err(io_err(&tmp))?;
        Ok(())
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(io_err(path)),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Reads every array of an `.npz` archive, by key.
pub fn read_npz(path: &Path) -> Result<BTreeMap<String, Array>> {
    let file = File::open(path).map_err(io_err(path))?;
    let mut npz = NpzReader::new(file).map_err(|e| fmt_err(path, e))?;
    let names = npz.names().map_err(|e| fmt_err(path, e))?;
    let mut out = BTreeMap::new();
    for name in names {
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
        let array = if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<f64>, ndarray::IxDyn>(&name) {
            Array::F64(a)
        } else if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<f32>, ndarray::IxDyn>(&name) {
            Array::F32(a)
        } else if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<bool>, ndarray::IxDyn>(&name) {
            Array::Bool(a)
        } else if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<i64>, ndarray::IxDyn>(&name) {
            Array::I64(a)
        } else {
            match npz.by_name::<ndarray::OwnedRepr<u8>, ndarray::IxDyn>(&name) {
                Ok(a) => Array::U8(a),
                Err(e) => return Err(fmt_err(path, format!("array '{key}': {e} (supported: f8, f4, bool, i8, u1)"))),
            }
        };
        out.insert(key, array);
    }
    Ok(out)
}

/// Reads a 2-D float64 `.npy` file (for example an action sequence, one row per step).
pub fn read_npy_f64(path: &Path) -> Result<ndarray::Array2<f64>> {
    let file = File::open(path).map_err(io_err(path))?;
    let a = ArrayD::<f64>::read_npy(file).map_err(|e| fmt_err(path, format!("{e} (expected a float64 array)")))?;
    let shape = a.shape().to_vec();
    match shape.len() {
        2 => a.into_dimensionality::<Ix2>().map_err(|e| fmt_err(path, e)),
        1 => {
            let n = shape[0];
            a.into_shape_with_order((n, 1)).map_err(|e| fmt_err(path, e))
        }
        _ => Err(DatasetError::Shape {
            path: path.to_path_buf(),
            key: "(npy)".into(),
            shape,
            expected: "(steps, action_dim)".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::IxDyn;

    #[test]
    fn npz_roundtrip_all_dtypes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("t.npz");
        let arrays = vec![
            ("obs", Array::F64(ArrayD::from_shape_vec(IxDyn(&[2, 3]), vec![1., 2., 3., 4., 5., 6.]).expect("shape"))),
            ("act", Array::F32(ArrayD::from_elem(IxDyn(&[2, 1]), 0.5f32))),
            ("done", Array::Bool(ArrayD::from_shape_vec(IxDyn(&[2]), vec![false, true]).expect("shape"))),
            ("n", Array::I64(ArrayD::from_elem(IxDyn(&[1]), -3i64))),
            ("px", Array::U8(ArrayD::from_elem(IxDyn(&[1, 2, 2, 3]), 7u8))),
        ];
        for compressed in [false, true] {
            write_npz(&path, &arrays, compressed).expect("write");
            let back = read_npz(&path).expect("read");
            assert_eq!(back.len(), arrays.len());
            for (k, a) in &arrays {
                assert_eq!(&back[*k], a, "{k}");
            }
        }
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 1);
    }

    #[test]
    fn corrupt_file_is_a_clear_error() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("bad.npz");
        std::fs::write(&path, b"not a zip").expect("write");
        let err = read_npz(&path).expect_err("corrupt").to_string();
        assert!(err.contains("bad.npz") && err.contains("not a readable NumPy file"), "{err}");
        let err = read_npy_f64(&path).expect_err("corrupt").to_string();
        assert!(err.contains("bad.npz"), "{err}");
        let missing = read_npz(&dir.path().join("nope.npz")).expect_err("missing").to_string();
        assert!(missing.contains("nope.npz"), "{missing}");
    }
}
