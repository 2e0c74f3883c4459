//! Typed NumPy arrays and `.npy`/`.npz` files.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use ndarray::{ArrayD, Ix2};
use ndarray_npy::NpzWriter;

use crate::atomic::TempFile;
use crate::{DatasetError, ReadLimits, Result, npy};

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
    /// NumPy's name of the dtype (`float32`, `uint8`, ...), for messages.
    pub fn dtype_name(&self) -> &'static str {
        match self {
            Array::F64(_) => "float64",
            Array::F32(_) => "float32",
            Array::Bool(_) => "bool",
            Array::I64(_) => "int64",
            Array::U8(_) => "uint8",
        }
    }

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

    /// The flat (row-major) index of the first NaN or infinity, without copying the values;
    /// `None` when every value is finite (always for the integer and bool dtypes).
    pub fn first_non_finite(&self) -> Option<usize> {
        match self {
            Array::F64(a) => a.iter().position(|x| !x.is_finite()),
            Array::F32(a) => a.iter().position(|x| !x.is_finite()),
            Array::Bool(_) | Array::I64(_) | Array::U8(_) => None,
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

/// Writes `arrays` to `path` as an `.npz` archive (keys in order; `compressed` as
/// `np.savez_compressed`), atomically (see [`crate::write_atomic`]).
pub fn write_npz(path: &Path, arrays: &[(&str, Array)], compressed: bool) -> Result<()> {
    let tmp = TempFile::for_target(path)?;
    let file = BufWriter::new(File::create(tmp.path()).map_err(io_err(tmp.path()))?);
    // Entries of 4 GiB or more need ZIP64 (NumPy writes and reads it); smaller files keep the
    // plain layout.
    let bytes = |a: &Array| -> u64 {
        let n: usize = a.shape().iter().product();
        n as u64
            * if matches!(a, Array::F64(_) | Array::I64(_)) {
                8
            } else if matches!(a, Array::F32(_)) {
                4
            } else {
                1
            }
    };
    let large = arrays.iter().any(|(_, a)| bytes(a) >= (1u64 << 32) - (1 << 20));
    let method = if compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let options = zip::write::SimpleFileOptions::default().compression_method(method).large_file(large);
    let mut npz = NpzWriter::new_with_options(file, options);
    for (key, array) in arrays {
        let r = match array {
            Array::F64(a) => npz.add_array(*key, a),
            Array::F32(a) => npz.add_array(*key, a),
            Array::Bool(a) => npz.add_array(*key, a),
            Array::I64(a) => npz.add_array(*key, a),
            Array::U8(a) => npz.add_array(*key, a),
        };
        r.map_err(|e| fmt_err(path, format!("array '{key}': {e}")))?;
    }
    let mut file = npz.finish().map_err(|e| fmt_err(path, e))?;
    file.flush().map_err(io_err(tmp.path()))?;
    drop(file);
    tmp.commit()
}

/// Deflate cannot expand data more than about 1032 times; an entry declaring more than this
/// many bytes per compressed byte (plus [`DEFLATE_SLACK`]) is corrupt.
const DEFLATE_MAX_RATIO: u64 = 1100;
/// Allowance for the deflate ratio bound on tiny entries.
const DEFLATE_SLACK: u64 = 1024;

/// Reads every array of an `.npz` archive, by key, under [`ReadLimits::from_env`].
pub fn read_npz(path: &Path) -> Result<BTreeMap<String, Array>> {
    read_npz_with(path, &ReadLimits::from_env(path)?)
}

/// [`read_npz`] under explicit limits. Each entry's `.npy` header is parsed once; its declared
/// size must match the entry, the entry must fit its compressed size and the file, and the
/// decompressed stream must be exactly as long as declared.
pub fn read_npz_with(path: &Path, limits: &ReadLimits) -> Result<BTreeMap<String, Array>> {
    read_npz_selected(path, None, limits)
}

/// Reads only the arrays named in `keys` (those the archive has; absent keys are simply not in
/// the result), under explicit limits, checked as [`read_npz_with`]. The other entries are not
/// decompressed.
pub fn read_npz_keys_with(path: &Path, keys: &[&str], limits: &ReadLimits) -> Result<BTreeMap<String, Array>> {
    read_npz_selected(path, Some(keys), limits)
}

fn open_zip(path: &Path) -> Result<(zip::ZipArchive<BufReader<File>>, u64)> {
    let file = File::open(path).map_err(io_err(path))?;
    let file_len = file.metadata().map_err(io_err(path))?.len();
    Ok((zip::ZipArchive::new(BufReader::new(file)).map_err(|e| fmt_err(path, e))?, file_len))
}

/// The entry's key and its declared (decompressed) size, after the size checks of [`read_npz_with`].
fn checked_entry<R: std::io::Read>(path: &Path, entry: &zip::read::ZipFile<'_, R>, file_len: u64) -> Result<(String, u64)> {
    let name = entry.name().to_string();
    let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
    let size_err = |declared: u64, what: &str, available: u64| DatasetError::Size {
        path: path.to_path_buf(),
        key: key.clone(),
        declared,
        what: what.to_string(),
        available,
    };
    let (declared, compressed) = (entry.size(), entry.compressed_size());
    if compressed > file_len {
        return Err(size_err(compressed, "(compressed) the file holds", file_len));
    }
    let bound = match entry.compression() {
        zip::CompressionMethod::Stored => compressed,
        zip::CompressionMethod::Deflated => compressed.saturating_mul(DEFLATE_MAX_RATIO).saturating_add(DEFLATE_SLACK),
        other => return Err(fmt_err(path, format!("array '{key}': compression {other} is not supported (stored, deflated)"))),
    };
    if declared > bound {
        return Err(size_err(declared, &format!("its {compressed} compressed bytes can hold at most"), bound));
    }
    Ok((key, declared))
}

fn read_npz_selected(path: &Path, keys: Option<&[&str]>, limits: &ReadLimits) -> Result<BTreeMap<String, Array>> {
    let (mut zip, file_len) = open_zip(path)?;
    let mut out = BTreeMap::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| fmt_err(path, format!("entry {i}: {e}")))?;
        if entry.is_dir() {
            continue;
        }
        let (key, declared) = checked_entry(path, &entry, file_len)?;
        if keys.is_some_and(|k| !k.contains(&key.as_str())) {
            continue;
        }
        let array = npy::read_npy(&mut entry, declared, path, &key, limits)?;
        out.insert(key, array);
    }
    Ok(out)
}

/// Rewrites the `.npz` archive `input` as `output` with every entry stored uncompressed
/// (`compressed = false`, so that its frames can be mapped) or deflated, entry by entry in
/// bounded memory, keeping the archive comment (nspg's attributes). Each entry's CRC is checked
/// as it is read; `output` is replaced atomically (it may be `input`). Returns the bytes written.
pub fn repack_npz(input: &Path, output: &Path, compressed: bool) -> Result<u64> {
    let (mut zip, file_len) = open_zip(input)?;
    let tmp = TempFile::for_target(output)?;
    let file = BufWriter::with_capacity(1 << 20, File::create(tmp.path()).map_err(io_err(tmp.path()))?);
    let mut out = zip::ZipWriter::new(file);
    let method = if compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let mut buf = vec![0u8; 1 << 20];
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| fmt_err(input, format!("entry {i}: {e}")))?;
        if entry.is_dir() {
            continue;
        }
        let (key, declared) = checked_entry(input, &entry, file_len)?;
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(method)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644)
            .large_file(declared >= u64::from(u32::MAX) - (1 << 20));
        out.start_file(entry.name().to_string(), options).map_err(|e| fmt_err(output, format!("array '{key}': {e}")))?;
        let mut copied = 0u64;
        loop {
            let k = std::io::Read::read(&mut entry, &mut buf).map_err(|e| fmt_err(input, format!("array '{key}': {e}")))?;
            if k == 0 {
                break;
            }
            copied += k as u64;
            out.write_all(&buf[..k]).map_err(io_err(tmp.path()))?;
        }
        if copied != declared {
            return Err(fmt_err(input, format!("array '{key}': {copied} bytes read, {declared} declared (truncated or corrupt)")));
        }
    }
    out.set_comment(String::from_utf8_lossy(zip.comment()).into_owned());
    let mut w = out.finish().map_err(|e| fmt_err(output, e))?;
    w.flush().map_err(io_err(tmp.path()))?;
    drop(w);
    let written = std::fs::metadata(tmp.path()).map_err(io_err(tmp.path()))?.len();
    tmp.commit()?;
    Ok(written)
}

/// The dtype and shape of every array of an `.npz` archive, from the `.npy` headers alone
/// (only the start of each entry is decompressed), by key.
pub fn read_npz_headers(path: &Path) -> Result<BTreeMap<String, npy::NpyHeader>> {
    let (mut zip, file_len) = open_zip(path)?;
    let mut out = BTreeMap::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| fmt_err(path, format!("entry {i}: {e}")))?;
        if entry.is_dir() {
            continue;
        }
        let (key, declared) = checked_entry(path, &entry, file_len)?;
        let header = npy::read_npy_header(&mut entry, declared, path, &key)?;
        out.insert(key, header);
    }
    Ok(out)
}

/// The archive comment of an `.npz` file (where `nspg dataset generate` records its attributes;
/// NumPy ignores it), as text; empty when there is none.
pub fn read_npz_comment(path: &Path) -> Result<String> {
    let (zip, _) = open_zip(path)?;
    Ok(String::from_utf8_lossy(zip.comment()).into_owned())
}

/// Reads a 2-D float64 `.npy` file (for example an action sequence, one row per step), under
/// [`ReadLimits::from_env`].
pub fn read_npy_f64(path: &Path) -> Result<ndarray::Array2<f64>> {
    read_npy_f64_with(path, &ReadLimits::from_env(path)?)
}

/// [`read_npy_f64`] under explicit limits.
pub fn read_npy_f64_with(path: &Path, limits: &ReadLimits) -> Result<ndarray::Array2<f64>> {
    let file = File::open(path).map_err(io_err(path))?;
    let len = file.metadata().map_err(io_err(path))?.len();
    let a = match npy::read_npy(&mut BufReader::new(file), len, path, "(npy)", limits)? {
        Array::F64(a) => a,
        other => {
            let dtype = match other {
                Array::F32(_) => "float32",
                Array::Bool(_) => "bool",
                Array::I64(_) => "an integer type",
                Array::U8(_) => "uint8",
                Array::F64(_) => "float64",
            };
            return Err(fmt_err(path, format!("the array is {dtype} (expected a float64 array)")));
        }
    };
    let shape = a.shape().to_vec();
    match shape.len() {
        2 => a.into_dimensionality::<Ix2>().map_err(|e| fmt_err(path, e)),
        1 => {
            let n = shape[0];
            a.into_shape_with_order((n, 1)).map_err(|e| fmt_err(path, e))
        }
        _ => Err(DatasetError::Shape { path: path.to_path_buf(), key: "(npy)".into(), shape, expected: "(steps, action_dim)".into() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::IxDyn;

    #[test]
    fn repacking_keeps_every_array_and_the_attributes_and_refuses_a_corrupt_entry() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (src, out) = (dir.path().join("src.npz"), dir.path().join("out.npz"));
        let frames = Array::U8(ArrayD::from_shape_vec(IxDyn(&[3, 2, 2, 3]), (0..36).collect()).expect("shape"));
        let mut w = crate::npz_stream::NpzStreamWriter::create(&src, true).expect("create");
        w.add_array("observations", &frames).expect("frames");
        w.add_array("terminals", &Array::Bool(ArrayD::from_shape_vec(IxDyn(&[3]), vec![false, false, true]).expect("shape")))
            .expect("terminals");
        w.finish(r#"{"env_id": "visual-cube-single-v0"}"#).expect("finish");
        repack_npz(&src, &out, false).expect("repack");
        assert_eq!(read_npz(&out).expect("out"), read_npz(&src).expect("src"));
        assert_eq!(read_npz_comment(&out).expect("comment"), read_npz_comment(&src).expect("comment"));
        let mut zip = zip::ZipArchive::new(File::open(&out).expect("open")).expect("zip");
        assert!((0..zip.len()).all(|i| zip.by_index(i).expect("entry").compression() == zip::CompressionMethod::Stored));
        // A flipped data byte of a stored entry fails its CRC: an error, and nothing is written.
        let mut bytes = std::fs::read(&out).expect("read");
        let at = bytes.windows(3).position(|w| w == [10u8, 11, 12]).expect("frame bytes");
        bytes[at] ^= 0xff;
        let bad = dir.path().join("bad.npz");
        std::fs::write(&bad, &bytes).expect("write");
        let again = dir.path().join("again.npz");
        let e = repack_npz(&bad, &again, true).expect_err("corrupt").to_string();
        assert!(e.contains("bad.npz") && e.contains("observations"), "{e}");
        assert!(!again.exists(), "nothing written for a corrupt input");
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 3, "no temporary file left");
    }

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
