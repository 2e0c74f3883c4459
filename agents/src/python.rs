//! Finding the project's Python interpreter (the `.venv` that `ci/setup.sh` makes), for the
//! commands that measure or compare against the Python references.

use std::path::PathBuf;

/// The interpreter to use: `$NSPG_PYTHON`, else `.venv/bin/python` in the current directory or
/// one of its parents, else `python3` from `PATH`.
pub fn interpreter() -> PathBuf {
    if let Some(p) = std::env::var_os("NSPG_PYTHON") {
        return PathBuf::from(p);
    }
    if let Ok(mut dir) = std::env::current_dir() {
        loop {
            let candidate = dir.join(".venv/bin/python");
            if candidate.is_file() {
                return candidate;
            }
            if !dir.pop() {
                break;
            }
        }
    }
    PathBuf::from("python3")
}
