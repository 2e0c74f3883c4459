//! Frame arrays kept on disk: a uint8 `.npz` entry stored uncompressed is mapped into memory
//! instead of read, so a visual dataset larger than the machine's memory trains without being
//! held in it (the kernel pages frames in as batches touch them and may drop them again).
//!
//! A deflated entry cannot be mapped; [`FrameBytes::Owned`] holds such an array once read, and
//! the loader refuses one larger than the memory available with the command that rewrites the
//! file uncompressed (`nspg dataset repack --uncompressed`). A mapped entry is not CRC-checked
//! (that would read the whole array); its header and size are checked as a read entry's are.

use std::fs::File;
use std::io::BufReader;
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::npz::{fmt_err, io_err};
use crate::{DatasetError, Result};

/// A uint8 array mapped from an uncompressed `.npz` entry: its shape and its bytes in the file.
#[derive(Clone)]
pub struct MappedArray {
    map: Arc<memmap2::Mmap>,
    start: usize,
    len: usize,
    /// The array's shape (C order).
    pub shape: Vec<usize>,
    /// The file it maps.
    pub path: PathBuf,
}

impl MappedArray {
    /// The array's bytes, row-major.
    pub fn bytes(&self) -> &[u8] {
        &self.map[self.start..self.start + self.len]
    }
}

impl std::fmt::Debug for MappedArray {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MappedArray").field("path", &self.path).field("shape", &self.shape).finish()
    }
}

/// The bytes of a uint8 frame array: read into memory, or mapped from the file.
#[derive(Clone)]
pub enum FrameBytes {
    /// Read (a deflated entry, or frames made in memory).
    Owned(Vec<u8>),
    /// Mapped from an uncompressed `.npz` entry.
    Mapped(MappedArray),
}

impl FrameBytes {
    /// Whether the bytes are mapped from a file rather than held in memory.
    pub fn is_mapped(&self) -> bool {
        matches!(self, FrameBytes::Mapped(_))
    }
}

impl Deref for FrameBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FrameBytes::Owned(v) => v,
            FrameBytes::Mapped(m) => m.bytes(),
        }
    }
}

impl From<Vec<u8>> for FrameBytes {
    fn from(v: Vec<u8>) -> Self {
        FrameBytes::Owned(v)
    }
}

impl PartialEq for FrameBytes {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl std::fmt::Debug for FrameBytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameBytes::Owned(v) => write!(f, "FrameBytes::Owned({} bytes)", v.len()),
            FrameBytes::Mapped(m) => write!(f, "FrameBytes::Mapped({m:?})"),
        }
    }
}

/// What an `.npz` entry offers for mapping.
#[derive(Debug)]
pub enum Mappable {
    /// Stored uncompressed: mapped.
    Mapped(MappedArray),
    /// Deflated: it must be read; `bytes` is its declared (decompressed) size.
    Compressed {
        /// The entry's declared size.
        bytes: u64,
    },
    /// The archive has no such entry.
    Missing,
}

/// Maps the uint8 array `key` of the `.npz` archive `path` when its entry is stored uncompressed
/// (`np.savez`, `nspg dataset generate --uncompressed`). The entry's `.npy` header must declare
/// a C-order uint8 array exactly as long as the entry; any other dtype is an error naming it.
pub fn map_npz_u8(path: &Path, key: &str) -> Result<Mappable> {
    let file = File::open(path).map_err(io_err(path))?;
    let file_len = file.metadata().map_err(io_err(path))?.len();
    let mut zip = zip::ZipArchive::new(BufReader::new(file)).map_err(|e| fmt_err(path, e))?;
    let name = format!("{key}.npy");
    let Some(index) = zip.index_for_name(&name) else { return Ok(Mappable::Missing) };
    let entry = zip.by_index_raw(index).map_err(|e| fmt_err(path, format!("array '{key}': {e}")))?;
    let declared = entry.size();
    match entry.compression() {
        zip::CompressionMethod::Stored => {}
        zip::CompressionMethod::Deflated => return Ok(Mappable::Compressed { bytes: declared }),
        other => return Err(fmt_err(path, format!("array '{key}': compression {other} is not supported (stored, deflated)"))),
    }
    let start = entry.data_start();
    if entry.compressed_size() != declared || start.checked_add(declared).is_none_or(|end| end > file_len) {
        return Err(DatasetError::Size {
            path: path.to_path_buf(),
            key: key.into(),
            declared,
            what: format!("the file after the entry's start ({start}) holds"),
            available: file_len.saturating_sub(start),
        });
    }
    drop(entry);
    let file = File::open(path).map_err(io_err(path))?;
    // SAFETY: the map is read-only and private; nspg's writers replace a file by renaming a new
    // one over it (crate::atomic), so the mapped inode is not changed under the map by them.
    // Another program truncating the file while it is mapped would fault on access, as with
    // NumPy's mmap_mode.
    let map = unsafe { memmap2::MmapOptions::new().map_copy_read_only(&file) }.map_err(io_err(path))?;
    let (start, declared) = (start as usize, declared as usize);
    let mut header_bytes = &map[start..start + declared];
    let (header, header_len) = crate::npy::read_header_of(&mut header_bytes, declared as u64, path, key)?;
    if header.dtype != "uint8" || header.fortran_order {
        let order = if header.fortran_order { ", Fortran order" } else { "" };
        return Err(fmt_err(path, format!("array '{key}': {}{order} cannot be mapped as frames (uint8, C order)", header.dtype)));
    }
    let n = header.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let data = declared - header_len as usize;
    if n != Some(data) {
        return Err(DatasetError::Size {
            path: path.to_path_buf(),
            key: key.into(),
            declared: n.map_or(u64::MAX, |n| n as u64),
            what: "the data after its header is".into(),
            available: data as u64,
        });
    }
    Ok(Mappable::Mapped(MappedArray {
        map: Arc::new(map),
        start: start + header_len as usize,
        len: data,
        shape: header.shape,
        path: path.to_path_buf(),
    }))
}

/// The memory the kernel reports available (`MemAvailable` of /proc/meminfo), when it says.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

#[cfg(test)]
mod tests {
    use ndarray::{ArrayD, IxDyn};

    use super::*;
    use crate::{Array, write_npz};

    fn frames(n: usize) -> Array {
        Array::U8(ArrayD::from_shape_vec(IxDyn(&[n, 4, 4, 3]), (0..n * 48).map(|i| (i * 7 % 251) as u8).collect()).expect("shape"))
    }

    #[test]
    fn an_uncompressed_entry_maps_to_the_same_bytes_and_a_deflated_one_does_not() {
        let dir = tempfile::tempdir().expect("dir");
        let (plain, packed) = (dir.path().join("plain.npz"), dir.path().join("packed.npz"));
        let other = Array::F32(ArrayD::zeros(IxDyn(&[5, 2])));
        for (path, compressed) in [(&plain, false), (&packed, true)] {
            write_npz(path, &[("actions", other.clone()), ("observations", frames(5))], compressed).expect("write");
        }
        let Mappable::Mapped(m) = map_npz_u8(&plain, "observations").expect("map") else { panic!("not mapped") };
        let Array::U8(want) = frames(5) else { unreachable!() };
        assert_eq!(m.shape, vec![5, 4, 4, 3]);
        assert_eq!(m.bytes(), want.as_slice().expect("contiguous"));
        assert!(matches!(map_npz_u8(&packed, "observations").expect("map"), Mappable::Compressed { bytes } if bytes > 240));
        assert!(matches!(map_npz_u8(&plain, "pixels").expect("map"), Mappable::Missing));
        // A float array is not frames: the error names it.
        let e = map_npz_u8(&plain, "actions").expect_err("float32").to_string();
        assert!(e.contains("'actions'") && e.contains("float32"), "{e}");
        // The bytes compare as bytes whichever way they are held.
        assert_eq!(FrameBytes::Mapped(m.clone()), FrameBytes::Owned(want.as_slice().expect("contiguous").to_vec()));
    }

    #[test]
    fn a_truncated_uncompressed_file_is_an_error_not_a_fault() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("cut.npz");
        write_npz(&path, &[("observations", frames(50))], false).expect("write");
        // Cut in the middle of the frames: the archive's directory is gone with its tail.
        let bytes = std::fs::read(&path).expect("read");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("write");
        assert!(map_npz_u8(&path, "observations").is_err());
    }
}
