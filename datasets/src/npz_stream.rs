//! An `.npz` writer that streams each array to disk as it is produced (a 12.3 GB pixel array
//! never sits in memory), with ZIP64 entries where an array passes 4 GiB, fixed timestamps (the
//! same arrays give the same bytes) and an archive comment, which NumPy's `np.load` ignores.
//!
//! Arrays are written one after another: [`NpzStreamWriter::start_array`] declares a key, dtype
//! and shape, the `write_*` calls append its elements in row-major order, and the next
//! `start_array` (or [`NpzStreamWriter::finish`]) checks that exactly the declared number of
//! elements arrived. The file appears under its name only once finished (temporary file +
//! rename, as [`crate::write_atomic`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;

use crate::atomic::TempFile;
use crate::npz::{fmt_err, io_err};
use crate::{Array, DatasetError, Result};

/// The element types the writer stores, with NumPy's little-endian descrs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NpyDtype {
    /// `<f4`.
    F32,
    /// `<f8`.
    F64,
    /// `|u1`.
    U8,
    /// `|b1`.
    Bool,
    /// `<i8`.
    I64,
}

impl NpyDtype {
    fn descr(self) -> &'static str {
        match self {
            NpyDtype::F32 => "<f4",
            NpyDtype::F64 => "<f8",
            NpyDtype::U8 => "|u1",
            NpyDtype::Bool => "|b1",
            NpyDtype::I64 => "<i8",
        }
    }

    fn size(self) -> u64 {
        match self {
            NpyDtype::F32 => 4,
            NpyDtype::F64 | NpyDtype::I64 => 8,
            NpyDtype::U8 | NpyDtype::Bool => 1,
        }
    }
}

/// NumPy's `.npy` format 1.0 header for `shape` (padded so the data starts on a 64-byte boundary,
/// as `np.save` does).
pub fn npy_header(dtype: NpyDtype, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [] => "()".to_string(),
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    };
    let mut dict = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {dims}, }}", dtype.descr());
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out
}

struct Open {
    key: String,
    dtype: NpyDtype,
    expected: u64,
    written: u64,
}

/// A streaming `.npz` writer (see the module docs).
pub struct NpzStreamWriter {
    path: PathBuf,
    tmp: TempFile,
    zip: Option<zip::ZipWriter<BufWriter<File>>>,
    compressed: bool,
    zip64_always: bool,
    open: Option<Open>,
}

impl std::fmt::Debug for NpzStreamWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpzStreamWriter").field("path", &self.path).finish()
    }
}

impl NpzStreamWriter {
    /// Starts writing `path` (deflated entries when `compressed`, as `np.savez_compressed`).
    pub fn create(path: &Path, compressed: bool) -> Result<Self> {
        let tmp = TempFile::for_target(path)?;
        let file = File::create(tmp.path()).map_err(io_err(tmp.path()))?;
        let zip = zip::ZipWriter::new(BufWriter::with_capacity(1 << 20, file));
        Ok(Self { path: path.to_path_buf(), tmp, zip: Some(zip), compressed, zip64_always: false, open: None })
    }

    /// Writes every entry in ZIP64 form, not only those past 4 GiB (so readers' ZIP64 handling
    /// can be checked on small files).
    pub fn force_zip64(mut self) -> Self {
        self.zip64_always = true;
        self
    }

    fn zip(&mut self) -> Result<&mut zip::ZipWriter<BufWriter<File>>> {
        let path = self.path.clone();
        self.zip.as_mut().ok_or_else(|| fmt_err(&path, "the writer already failed"))
    }

    fn close_open(&mut self) -> Result<()> {
        if let Some(o) = self.open.take()
            && o.written != o.expected
        {
            return Err(DatasetError::Invalid {
                path: self.path.clone(),
                message: format!("array '{}': {} elements written, {} declared", o.key, o.written, o.expected),
            });
        }
        Ok(())
    }

    /// Begins the array `key` of `dtype` and `shape`; its elements follow through the `write_*` calls.
    pub fn start_array(&mut self, key: &str, dtype: NpyDtype, shape: &[usize]) -> Result<()> {
        self.close_open()?;
        let n: u64 = shape.iter().map(|&d| d as u64).product();
        let header = npy_header(dtype, shape);
        let bytes = header.len() as u64 + n * dtype.size();
        let method = if self.compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
        let options = SimpleFileOptions::default()
            .compression_method(method)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644)
            .large_file(self.zip64_always || bytes >= u64::from(u32::MAX) - (1 << 20));
        let path = self.path.clone();
        let zip = self.zip()?;
        zip.start_file(format!("{key}.npy"), options).map_err(|e| fmt_err(&path, format!("array '{key}': {e}")))?;
        zip.write_all(&header).map_err(io_err(&path))?;
        self.open = Some(Open { key: key.to_string(), dtype, expected: n, written: 0 });
        Ok(())
    }

    fn write_raw(&mut self, dtype: NpyDtype, count: usize, bytes: &[u8]) -> Result<()> {
        let path = self.path.clone();
        let Some(o) = self.open.as_mut() else { return Err(fmt_err(&path, "elements written before start_array")) };
        if o.dtype != dtype {
            return Err(fmt_err(&path, format!("array '{}' is {:?}, not {dtype:?}", o.key, o.dtype)));
        }
        if o.written + count as u64 > o.expected {
            return Err(DatasetError::Invalid {
                path,
                message: format!("array '{}': more than the {} declared elements written", o.key, o.expected),
            });
        }
        o.written += count as u64;
        self.zip()?.write_all(bytes).map_err(io_err(&path))
    }

    /// Appends float32 elements.
    pub fn write_f32(&mut self, v: &[f32]) -> Result<()> {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.write_raw(NpyDtype::F32, v.len(), &b)
    }

    /// Appends float64 elements.
    pub fn write_f64(&mut self, v: &[f64]) -> Result<()> {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.write_raw(NpyDtype::F64, v.len(), &b)
    }

    /// Appends uint8 elements.
    pub fn write_u8(&mut self, v: &[u8]) -> Result<()> {
        self.write_raw(NpyDtype::U8, v.len(), v)
    }

    /// Appends bool elements.
    pub fn write_bool(&mut self, v: &[bool]) -> Result<()> {
        let b: Vec<u8> = v.iter().map(|&x| u8::from(x)).collect();
        self.write_raw(NpyDtype::Bool, v.len(), &b)
    }

    /// Appends int64 elements.
    pub fn write_i64(&mut self, v: &[i64]) -> Result<()> {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.write_raw(NpyDtype::I64, v.len(), &b)
    }

    /// Writes a whole in-memory array as the entry `key`.
    pub fn add_array(&mut self, key: &str, a: &Array) -> Result<()> {
        match a {
            Array::F32(x) => {
                self.start_array(key, NpyDtype::F32, x.shape())?;
                self.write_f32(&x.as_standard_layout().iter().copied().collect::<Vec<_>>())
            }
            Array::F64(x) => {
                self.start_array(key, NpyDtype::F64, x.shape())?;
                self.write_f64(&x.as_standard_layout().iter().copied().collect::<Vec<_>>())
            }
            Array::U8(x) => {
                self.start_array(key, NpyDtype::U8, x.shape())?;
                self.write_u8(&x.as_standard_layout().iter().copied().collect::<Vec<_>>())
            }
            Array::Bool(x) => {
                self.start_array(key, NpyDtype::Bool, x.shape())?;
                self.write_bool(&x.as_standard_layout().iter().copied().collect::<Vec<_>>())
            }
            Array::I64(x) => {
                self.start_array(key, NpyDtype::I64, x.shape())?;
                self.write_i64(&x.as_standard_layout().iter().copied().collect::<Vec<_>>())
            }
        }
    }

    /// Checks the last array, records `comment` as the archive comment, and moves the finished
    /// file into place (fsynced).
    pub fn finish(mut self, comment: &str) -> Result<()> {
        self.close_open()?;
        let path = self.path.clone();
        let mut zip = self.zip.take().ok_or_else(|| fmt_err(&path, "the writer already failed"))?;
        zip.set_comment(comment);
        let mut w = zip.finish().map_err(|e| fmt_err(&path, e))?;
        w.flush().map_err(io_err(&path))?;
        drop(w);
        self.tmp.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{ArrayD, IxDyn};

    #[test]
    fn streamed_arrays_read_back_with_the_comment() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("s.npz");
        for (compressed, zip64) in [(false, false), (true, false), (true, true)] {
            let mut w = NpzStreamWriter::create(&path, compressed).expect("create");
            if zip64 {
                w = w.force_zip64();
            }
            w.start_array("observations", NpyDtype::U8, &[2, 2, 2, 3]).expect("start");
            w.write_u8(&[1; 12]).expect("row 0");
            w.write_u8(&[2; 12]).expect("row 1");
            w.add_array("terminals", &Array::Bool(ArrayD::from_shape_vec(IxDyn(&[2]), vec![false, true]).expect("s"))).expect("add");
            w.start_array("empty", NpyDtype::F32, &[0]).expect("empty");
            w.finish("{\"env_id\": \"x\"}").expect("finish");
            let back = crate::read_npz(&path).expect("read");
            let Array::U8(o) = &back["observations"] else { panic!("dtype") };
            assert_eq!(o.shape(), &[2, 2, 2, 3]);
            assert_eq!(o[[1, 0, 0, 0]], 2);
            assert_eq!(back["terminals"], Array::Bool(ArrayD::from_shape_vec(IxDyn(&[2]), vec![false, true]).expect("s")));
            assert_eq!(back["empty"].shape(), &[0]);
            assert_eq!(crate::read_npz_comment(&path).expect("comment"), "{\"env_id\": \"x\"}");
        }
        assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 1);
    }

    #[test]
    fn element_counts_are_enforced_and_headers_aligned() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("bad.npz");
        let mut w = NpzStreamWriter::create(&path, true).expect("create");
        w.start_array("a", NpyDtype::F32, &[3]).expect("start");
        w.write_f32(&[1.0, 2.0]).expect("two");
        assert!(w.write_f32(&[1.0, 2.0]).is_err());
        let e = w.start_array("b", NpyDtype::F32, &[1]).expect_err("short").to_string();
        assert!(e.contains("'a'") && e.contains("2 elements written, 3 declared"), "{e}");
        assert!(!path.exists());
        for shape in [&[][..], &[5], &[1001, 64, 64, 3]] {
            assert_eq!(npy_header(NpyDtype::U8, shape).len() % 64, 0);
        }
    }
}
