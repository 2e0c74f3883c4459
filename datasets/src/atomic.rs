//! Atomic file replacement: write a temporary sibling, fsync it, rename it over the target,
//! fsync the folder. The temporary file is deleted on every error path (by [`TempFile`]'s
//! `Drop`), and a target that is a directory is refused before anything is written.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::npz::io_err;
use crate::{DatasetError, Result};

/// A temporary sibling of a target file; removed on drop unless [`TempFile::commit`] renamed it.
pub(crate) struct TempFile {
    tmp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl TempFile {
    /// Reserves `.NAME.tmp-PID-N` beside `target` (creating the target's folder if needed),
    /// after checking that the target is not a directory. The file itself is created by the
    /// writer.
    pub(crate) fn for_target(target: &Path) -> Result<Self> {
        refuse_directory(target)?;
        if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = target.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()));
        Ok(TempFile { tmp, target: target.to_path_buf(), committed: false })
    }

    /// The temporary file's path.
    pub(crate) fn path(&self) -> &Path {
        &self.tmp
    }

    /// Flushes the temporary file to disk, renames it over the target and flushes the folder
    /// (an error from that last step comes after the target was replaced).
    pub(crate) fn commit(mut self) -> Result<()> {
        File::open(&self.tmp).and_then(|f| f.sync_all()).map_err(io_err(&self.tmp))?;
        // Checked again: the directory may have appeared while the file was written.
        refuse_directory(&self.target)?;
        std::fs::rename(&self.tmp, &self.target).map_err(io_err(&self.target))?;
        self.committed = true;
        sync_parent(&self.target)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn refuse_directory(target: &Path) -> Result<()> {
    if std::fs::metadata(target).is_ok_and(|m| m.is_dir()) {
        return Err(DatasetError::Io {
            path: target.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory (not replaced)"),
        });
    }
    Ok(())
}

/// Flushes the directory entry of `path` (its rename) to disk.
fn sync_parent(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    File::open(dir).and_then(|d| d.sync_all()).map_err(io_err(dir))
}

/// Replaces `path` with `bytes` atomically: a temporary sibling is written and fsynced, renamed
/// over `path`, and the folder fsynced; on any error the temporary file is removed and `path`
/// keeps its old contents. A `path` that is a directory is an error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = TempFile::for_target(path)?;
    let mut f = File::create(tmp.path()).map_err(io_err(tmp.path()))?;
    f.write_all(bytes).map_err(io_err(tmp.path()))?;
    drop(f);
    tmp.commit()
}
