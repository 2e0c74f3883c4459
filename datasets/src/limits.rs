//! Bounds on what the readers allocate for the sizes a file declares.
//!
//! A file's header says how large its arrays are; the readers check that against the file itself
//! (an array can never be larger than the bytes that hold it) and against
//! [`ReadLimits::max_array_bytes`] before allocating, so a corrupt or hostile header is an error,
//! not an aborted process.

use std::path::Path;

use crate::{DatasetError, Result};

/// The environment variable that overrides [`DEFAULT_MAX_ARRAY_BYTES`] (a byte count, with an
/// optional `K`, `M`, `G` or `T` suffix, powers of 1024).
pub const MAX_ARRAY_BYTES_ENV: &str = "NSPG_MAX_ARRAY_BYTES";

/// The default bound on one array in memory: 64 GiB, five times the 12.3 GB of a 1M-frame
/// 64×64×3 uint8 pixel dataset.
pub const DEFAULT_MAX_ARRAY_BYTES: u64 = 64 << 30;

/// How much a reader may allocate and which HDF5 features it may follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// The most bytes one array may take in memory (after widening to its in-memory dtype).
    pub max_array_bytes: u64,
    /// Whether HDF5 external links, external raw storage and virtual datasets, which read other
    /// files of the machine, are followed (refused with an error when false).
    pub allow_external: bool,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits { max_array_bytes: DEFAULT_MAX_ARRAY_BYTES, allow_external: false }
    }
}

impl ReadLimits {
    /// The defaults, with `max_array_bytes` from `NSPG_MAX_ARRAY_BYTES` when it is set; `path` is
    /// the file being read, named in the error for a malformed value.
    pub fn from_env(path: &Path) -> Result<Self> {
        let mut limits = ReadLimits::default();
        if let Some(value) = std::env::var_os(MAX_ARRAY_BYTES_ENV) {
            let text = value.to_string_lossy().into_owned();
            limits.max_array_bytes = parse_bytes(&text).ok_or_else(|| DatasetError::Config {
                path: path.to_path_buf(),
                name: MAX_ARRAY_BYTES_ENV.into(),
                value: text.clone(),
                message: "expected a byte count such as 1000000, 512M or 64G".into(),
            })?;
        }
        Ok(limits)
    }
}

/// `123`, `512K`, `64G`, ... as bytes (None when malformed or out of range).
fn parse_bytes(s: &str) -> Option<u64> {
    let s = s.trim();
    let (digits, shift) = match s.char_indices().last()? {
        (i, 'k' | 'K') => (&s[..i], 10),
        (i, 'm' | 'M') => (&s[..i], 20),
        (i, 'g' | 'G') => (&s[..i], 30),
        (i, 't' | 'T') => (&s[..i], 40),
        _ => (s, 0),
    };
    let n: u64 = digits.trim().parse().ok()?;
    n.checked_mul(1u64 << shift)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_parse_with_suffixes_and_reject_junk() {
        assert_eq!(parse_bytes("1000"), Some(1000));
        assert_eq!(parse_bytes("512K"), Some(512 << 10));
        assert_eq!(parse_bytes(" 64G "), Some(64 << 30));
        assert_eq!(parse_bytes("2t"), Some(2 << 40));
        assert_eq!(parse_bytes("abc"), None);
        assert_eq!(parse_bytes(""), None);
        assert_eq!(parse_bytes("-1"), None);
        assert_eq!(parse_bytes("99999999999999999999"), None);
        assert_eq!(parse_bytes("99999999999T"), None);
    }
}
