//! HDF5 files in D4RL's flat layout: every dataset of the file, keyed by its path
//! (`observations`, `infos/qpos`, `metadata/algorithm`, ...), as D4RL's `get_dataset` returns
//! them; string attributes of the root group as metadata.
//!
//! Numeric datasets are read in their own element type (`<f8`, `<f4`, h5py's bool enum, `u1`;
//! other integer widths as int64). String datasets (D4RL's `metadata/*` text) are listed in
//! [`Hdf5Contents::skipped`] rather than failing the whole file. Writing is atomic (temporary
//! file + rename), with deflate compression on request, and reads back in h5py.
//!
//! Reading visits each object once (hard and soft links may alias objects or form cycles; the
//! aliases are listed in `skipped`), and refuses, unless [`ReadLimits::allow_external`], external
//! links, external raw storage and virtual datasets, which would read other files of the machine.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use h5::types::{FloatSize, IntSize, TypeDescriptor, VarLenAscii, VarLenUnicode};
use hdf5_metno as h5;
use ndarray::ArrayD;

use crate::atomic::TempFile;
use crate::npz::{fmt_err, io_err};
use crate::{Array, DatasetError, ReadLimits, Result};

/// The first 8 bytes of every HDF5 file (without a user block).
pub const HDF5_SIGNATURE: [u8; 8] = [0x89, b'H', b'D', b'F', b'\r', b'\n', 0x1a, b'\n'];

/// What an HDF5 file holds: its numeric datasets by path, its root string attributes, and the
/// paths of datasets that were left out (strings, compound types).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Hdf5Contents {
    /// Numeric datasets, keyed by their path without the leading `/` (`infos/qpos`).
    pub arrays: BTreeMap<String, Array>,
    /// String (and numeric scalar, formatted) attributes of the root group.
    pub attrs: BTreeMap<String, String>,
    /// Datasets that are not numeric arrays, with their HDF5 type: `metadata/policy (string)`.
    pub skipped: Vec<String>,
}

fn h5_err(path: &Path, what: &str, e: h5::Error) -> DatasetError {
    fmt_err_hdf5(path, format!("{what}: {e}"))
}

fn fmt_err_hdf5(path: &Path, message: String) -> DatasetError {
    DatasetError::Hdf5 { path: path.to_path_buf(), message }
}

/// Whether `path` starts with the HDF5 signature (false for unreadable files).
pub fn is_hdf5(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 8];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok() && head == HDF5_SIGNATURE
}

/// Whether `path` is read as HDF5: it has the signature, or its name says HDF5 (`.hdf5`, `.h5`),
/// so that a damaged `.hdf5` file is reported by the HDF5 reader ("no HDF5 signature") rather
/// than as an unreadable NumPy archive.
pub fn read_as_hdf5(path: &Path) -> bool {
    let named = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("hdf5") || e.eq_ignore_ascii_case("h5"));
    named || is_hdf5(path)
}

/// Reads every numeric dataset and the root attributes of an HDF5 file, under
/// [`ReadLimits::from_env`].
pub fn read_hdf5(path: &Path) -> Result<Hdf5Contents> {
    read_hdf5_with(path, &ReadLimits::from_env(path)?)
}

/// [`read_hdf5`] under explicit limits: a dataset whose declared size exceeds
/// [`ReadLimits::max_array_bytes`], or what its storage in the file can hold, is an error naming
/// it, raised before anything is allocated for it.
pub fn read_hdf5_with(path: &Path, limits: &ReadLimits) -> Result<Hdf5Contents> {
    // Open errors of a missing file are I/O errors with the OS message, not HDF5 stacks.
    let file_len = std::fs::metadata(path).map_err(io_err(path))?.len();
    if !is_hdf5(path) {
        return Err(fmt_err_hdf5(path, "not an HDF5 file (no HDF5 signature at the start)".into()));
    }
    let file = h5::File::open(path).map_err(|e| h5_err(path, "cannot open", e))?;
    let mut out = Hdf5Contents::default();
    let root = file.loc_info().map_err(|e| h5_err(path, "root group", e))?;
    let mut ctx = Ctx { path, file_len, limits, fileno: root.fileno, visited: HashSet::new() };
    ctx.visited.insert(object_id(&root));
    let g = file.as_group().map_err(|e| h5_err(path, "root group", e))?;
    visit(&mut ctx, &g, "", 0, &mut out)?;
    for name in file.attr_names().map_err(|e| h5_err(path, "attributes", e))? {
        if let Ok(attr) = file.attr(&name)
            && let Some(v) = attr_text(&attr)
        {
            out.attrs.insert(name, v);
        }
    }
    Ok(out)
}

/// What every step of a read needs to know.
struct Ctx<'a> {
    path: &'a Path,
    file_len: u64,
    limits: &'a ReadLimits,
    /// The file number of the file itself (objects reached through external links differ).
    fileno: u64,
    /// Objects already visited, by [`object_id`].
    visited: HashSet<String>,
}

/// Groups nested deeper than this are refused (a recursion bound against crafted files).
const MAX_DEPTH: usize = 64;

/// A key unique to an object of an open file: its file number and address.
fn object_id(info: &h5::LocationInfo) -> String {
    format!("{}:{:?}", info.fileno, info.token)
}

fn refused(ctx: &Ctx, key: &str, what: String) -> DatasetError {
    DatasetError::External { path: ctx.path.to_path_buf(), key: key.to_string(), what }
}

/// Reads every dataset under `group`, visiting each object once (hard and soft links may form
/// cycles or alias an object); links and datasets that reach into other files are refused
/// unless [`ReadLimits::allow_external`].
fn visit(ctx: &mut Ctx, group: &h5::Group, prefix: &str, depth: usize, out: &mut Hdf5Contents) -> Result<()> {
    let path = ctx.path;
    if depth > MAX_DEPTH {
        return Err(fmt_err_hdf5(path, format!("group '{prefix}': groups nest deeper than {MAX_DEPTH}")));
    }
    let mut links = Vec::new();
    group
        .iter_visit_default(|name, info| {
            links.push((name.to_string(), info.link_type));
            Ok(())
        })
        .map_err(|e| h5_err(path, &format!("listing group '{prefix}'"), e))?;
    for (name, link_type) in links {
        let key = if prefix.is_empty() { name.clone() } else { format!("{prefix}/{name}") };
        if link_type == h5::LinkType::External && !ctx.limits.allow_external {
            return Err(refused(ctx, &key, "an external link (or a user-defined one)".into()));
        }
        let info = group.loc_info_by_name(&name).map_err(|e| h5_err(path, &format!("link '{key}'"), e))?;
        if !ctx.visited.insert(object_id(&info)) {
            out.skipped.push(format!("{key} (a link to an object already read)"));
            continue;
        }
        match info.loc_type {
            h5::LocationType::Group => {
                let g = group.group(&name).map_err(|e| h5_err(path, &key, e))?;
                visit(ctx, &g, &key, depth + 1, out)?;
            }
            h5::LocationType::Dataset => {
                let ds = group.dataset(&name).map_err(|e| h5_err(path, &key, e))?;
                let foreign = check_sources(ctx, &key, &ds)? || info.fileno != ctx.fileno;
                match read_dataset(ctx, &key, &ds, foreign)? {
                    Ok(a) => {
                        out.arrays.insert(key, a);
                    }
                    Err(kind) => out.skipped.push(format!("{key} ({kind})")),
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Refuses (unless allowed) a dataset whose raw data lives in other files: external storage or
/// a virtual layout. Returns whether it does (then its size cannot be checked against this file).
fn check_sources(ctx: &Ctx, key: &str, ds: &h5::Dataset) -> Result<bool> {
    let dcpl = ds.dcpl().map_err(|e| h5_err(ctx.path, &format!("dataset '{key}'"), e))?;
    let external = dcpl.external();
    let is_virtual = dcpl.layout() == h5::dataset::Layout::Virtual;
    if ctx.limits.allow_external {
        return Ok(is_virtual || !external.is_empty());
    }
    if let Some(e) = external.first() {
        return Err(refused(ctx, key, format!("a dataset stored in an external file ({})", e.name)));
    }
    if is_virtual {
        let sources: Vec<String> = dcpl.virtual_map().into_iter().map(|m| format!("{}:{}", m.src_filename, m.src_dataset)).collect();
        return Err(refused(ctx, key, format!("a virtual dataset (mapping {})", sources.join(", "))));
    }
    Ok(false)
}

/// Filters other than deflate's may compress further; this bounds what any filtered chunk is
/// taken to expand to (deflate's own limit is about 1032).
const FILTER_MAX_RATIO: u64 = 1100;
/// Datasets up to this size are read whatever their storage (unwritten datasets read as their
/// fill value, and h5py writes small ones without allocating).
const UNSTORED_SLACK: u64 = 16 << 20;

/// h5py's bool (an int8 FALSE/TRUE enum) read as its raw byte: a file may hold any byte there,
/// which must not become a Rust `bool` other than 0 or 1.
#[derive(Clone, Copy, Debug, Default)]
#[repr(transparent)]
struct RawBool(u8);

// SAFETY: `RawBool` is a single `u8` (repr(transparent)), the layout of the int8 enum this
// descriptor makes, and every byte value is a valid `RawBool`.
unsafe impl h5::H5Type for RawBool {
    fn type_descriptor() -> TypeDescriptor {
        TypeDescriptor::Boolean
    }
}

/// A numeric dataset as an [`Array`], or `Err(type name)` for one this reader leaves out. Its
/// declared size is checked first (see [`read_hdf5_with`]).
fn read_dataset(ctx: &Ctx, key: &str, ds: &h5::Dataset, foreign: bool) -> Result<std::result::Result<Array, String>> {
    let err = |e: h5::Error| h5_err(ctx.path, &format!("dataset '{key}'"), e);
    let dtype = ds.dtype().map_err(err)?;
    let td = dtype.to_descriptor().map_err(err)?;
    // Bytes per element in memory, once read.
    let memory_item: u64 = match td {
        TypeDescriptor::Float(FloatSize::U8) | TypeDescriptor::Integer(_) => 8,
        TypeDescriptor::Float(FloatSize::U4) => 4,
        TypeDescriptor::Boolean | TypeDescriptor::Unsigned(IntSize::U1) => 1,
        // Read as u32, then widened to i64.
        TypeDescriptor::Unsigned(IntSize::U2 | IntSize::U4) => 12,
        other => return Ok(Err(type_name(&other))),
    };
    check_size(ctx, key, ds, dtype.size() as u64, memory_item, foreign)?;
    Ok(Ok(match td {
        TypeDescriptor::Float(FloatSize::U8) => Array::F64(ds.read_dyn::<f64>().map_err(err)?),
        TypeDescriptor::Float(FloatSize::U4) => Array::F32(ds.read_dyn::<f32>().map_err(err)?),
        TypeDescriptor::Boolean => {
            let raw = ds.read_dyn::<RawBool>().map_err(err)?;
            if let Some(b) = raw.iter().find(|b| b.0 > 1) {
                return Err(fmt_err_hdf5(ctx.path, format!("dataset '{key}': a bool holds the byte value {}, not 0 or 1", b.0)));
            }
            Array::Bool(raw.mapv(|b| b.0 == 1))
        }
        TypeDescriptor::Unsigned(IntSize::U1) => Array::U8(ds.read_dyn::<u8>().map_err(err)?),
        TypeDescriptor::Integer(_) => Array::I64(ds.read_dyn::<i64>().map_err(err)?),
        TypeDescriptor::Unsigned(_) => Array::I64(ds.read_dyn::<u32>().map_err(err)?.mapv(i64::from)),
        other => return Ok(Err(type_name(&other))),
    }))
}

/// Refuses a dataset whose declared size is over the read limit or more than its storage in
/// the file can hold, before anything is allocated for it (only the limit for a `foreign`
/// dataset, whose data is in another file).
fn check_size(ctx: &Ctx, key: &str, ds: &h5::Dataset, file_item: u64, memory_item: u64, foreign: bool) -> Result<()> {
    let size_err = |declared: u64, what: String, available: u64| DatasetError::Size {
        path: ctx.path.to_path_buf(),
        key: key.to_string(),
        declared,
        what,
        available,
    };
    let shape = ds.shape();
    let n = shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d as u64));
    let Some((declared, memory)) = n.and_then(|n| Some((n.checked_mul(file_item)?, n.checked_mul(memory_item)?))) else {
        return Err(fmt_err_hdf5(ctx.path, format!("dataset '{key}': shape {shape:?} overflows the address space")));
    };
    if memory > ctx.limits.max_array_bytes {
        let what = format!("the read limit ({}) is", crate::limits::MAX_ARRAY_BYTES_ENV);
        return Err(size_err(memory, what, ctx.limits.max_array_bytes));
    }
    if foreign {
        return Ok(());
    }
    let storage = ds.storage_size();
    if storage > ctx.file_len {
        return Err(size_err(storage, "(as stored) the file holds".into(), ctx.file_len));
    }
    let filtered = ds.layout() == h5::dataset::Layout::Chunked && !ds.filters().is_empty();
    let can_hold = if filtered { storage.saturating_mul(FILTER_MAX_RATIO) } else { storage };
    if declared > can_hold && declared > UNSTORED_SLACK {
        let how = if filtered { "compressed, can hold at most" } else { "holds" };
        return Err(size_err(declared, format!("its storage in the file ({storage} bytes, {how})"), can_hold));
    }
    Ok(())
}

fn type_name(td: &TypeDescriptor) -> String {
    match td {
        TypeDescriptor::FixedAscii(_) | TypeDescriptor::FixedUnicode(_) | TypeDescriptor::VarLenAscii | TypeDescriptor::VarLenUnicode => {
            "string".into()
        }
        other => other.to_string(),
    }
}

/// A string or numeric scalar attribute as text.
fn attr_text(attr: &h5::Attribute) -> Option<String> {
    let td = attr.dtype().ok()?.to_descriptor().ok()?;
    match td {
        TypeDescriptor::VarLenUnicode => attr.read_scalar::<VarLenUnicode>().ok().map(|s| s.as_str().to_string()),
        TypeDescriptor::VarLenAscii => attr.read_scalar::<VarLenAscii>().ok().map(|s| s.as_str().to_string()),
        TypeDescriptor::Float(_) if attr.shape().is_empty() => attr.read_scalar::<f64>().ok().map(|x| x.to_string()),
        TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) if attr.shape().is_empty() => {
            attr.read_scalar::<i64>().ok().map(|x| x.to_string())
        }
        _ => None,
    }
}

/// Writes `arrays` (keys may contain `/`: groups are made as needed) and root string
/// attributes to an HDF5 file, atomically; `compress` stores the datasets deflated (level 4).
pub fn write_hdf5(path: &Path, arrays: &[(&str, Array)], attrs: &[(&str, &str)], compress: bool) -> Result<()> {
    let tmp = TempFile::for_target(path)?;
    write_into(tmp.path(), path, arrays, attrs, &[], &[], compress)?;
    tmp.commit()
}

/// A numeric attribute of a group (Minari's per-episode `id`, `seed`, `rewards_sum`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NumAttr {
    /// int64.
    I64(i64),
    /// float64.
    F64(f64),
}

/// As [`write_hdf5`] without root attributes, plus (possibly empty) `groups` made as they are
/// and numeric attributes on groups (`("episode_0", "id", NumAttr::I64(0))`).
pub fn write_hdf5_groups(path: &Path, arrays: &[(&str, Array)], groups: &[&str], group_attrs: &[(&str, &str, NumAttr)]) -> Result<()> {
    let tmp = TempFile::for_target(path)?;
    write_into(tmp.path(), path, arrays, &[], groups, group_attrs, false)?;
    tmp.commit()
}

fn write_into(
    tmp: &Path,
    target: &Path,
    arrays: &[(&str, Array)],
    attrs: &[(&str, &str)],
    groups: &[&str],
    group_attrs: &[(&str, &str, NumAttr)],
    compress: bool,
) -> Result<()> {
    // No HDF5 file lock on the file being written: its descriptor is opened without O_CLOEXEC,
    // so a process forked meanwhile (a sweep's job, a test's `nspg`) would inherit the exclusive
    // lock and keep it after this file is closed, and the next open of the file, ours included,
    // would fail with EAGAIN ("unable to lock file"). Nothing can read the file while it is
    // written: it is a temporary name until the atomic rename.
    let file = h5::File::with_options().with_fapl(|p| p.file_locking(false)).create(tmp).map_err(|e| h5_err(target, "cannot create", e))?;
    for g in groups {
        ensure_group(&file, g).map_err(|e| h5_err(target, &format!("group '{g}'"), e))?;
    }
    for (key, array) in arrays {
        let key = key.trim_start_matches('/');
        let (group_path, name) = match key.rsplit_once('/') {
            Some((g, n)) => (Some(g), n),
            None => (None, key),
        };
        let group = match group_path {
            Some(g) => ensure_group(&file, g).map_err(|e| h5_err(target, &format!("group '{g}'"), e))?,
            None => file.as_group().map_err(|e| h5_err(target, "root group", e))?,
        };
        write_array(&group, name, array, compress).map_err(|e| h5_err(target, &format!("dataset '{key}'"), e))?;
    }
    for (name, value) in attrs {
        let v: VarLenUnicode = value.parse().map_err(|e| fmt_err(target, format!("attribute '{name}' is not a valid string: {e:?}")))?;
        let attr = file.new_attr::<VarLenUnicode>().shape(()).create(*name).map_err(|e| h5_err(target, name, e))?;
        attr.write_scalar(&v).map_err(|e| h5_err(target, name, e))?;
    }
    for (g, name, value) in group_attrs {
        let group = ensure_group(&file, g).map_err(|e| h5_err(target, &format!("group '{g}'"), e))?;
        let r = match value {
            NumAttr::I64(x) => group.new_attr::<i64>().shape(()).create(*name).and_then(|a| a.write_scalar(x)),
            NumAttr::F64(x) => group.new_attr::<f64>().shape(()).create(*name).and_then(|a| a.write_scalar(x)),
        };
        r.map_err(|e| h5_err(target, &format!("attribute '{g}/{name}'"), e))?;
    }
    file.close().map_err(|e| h5_err(target, "closing", e))?;
    Ok(())
}

/// Opens or creates each group along `path` (`infos/sub`).
fn ensure_group(file: &h5::File, path: &str) -> h5::Result<h5::Group> {
    let mut g = file.as_group()?;
    for part in path.split('/').filter(|p| !p.is_empty()) {
        g = if g.link_exists(part) { g.group(part)? } else { g.create_group(part)? };
    }
    Ok(g)
}

fn write_array(group: &h5::Group, name: &str, array: &Array, compress: bool) -> h5::Result<()> {
    fn put<T: h5::H5Type>(group: &h5::Group, name: &str, a: &ArrayD<T>, compress: bool) -> h5::Result<()> {
        let b = group.new_dataset_builder();
        // Filters need chunked storage; a zero-sized or scalar array is stored as is.
        if compress && !a.is_empty() && a.ndim() > 0 {
            b.deflate(4).with_data(a).create(name)?;
        } else {
            b.with_data(a).create(name)?;
        }
        Ok(())
    }
    match array {
        Array::F64(a) => put(group, name, a, compress),
        Array::F32(a) => put(group, name, a, compress),
        Array::Bool(a) => put(group, name, a, compress),
        Array::I64(a) => put(group, name, a, compress),
        Array::U8(a) => put(group, name, a, compress),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::IxDyn;

    fn sample() -> Vec<(&'static str, Array)> {
        vec![
            ("observations", Array::F32(ArrayD::from_shape_vec(IxDyn(&[3, 2]), vec![1., 2., 3., 4., 5., 6.]).expect("shape"))),
            ("rewards", Array::F32(ArrayD::from_shape_vec(IxDyn(&[3]), vec![0.5, -1.0, 2.0]).expect("shape"))),
            ("terminals", Array::Bool(ArrayD::from_shape_vec(IxDyn(&[3]), vec![false, false, true]).expect("shape"))),
            ("infos/qpos", Array::F64(ArrayD::from_elem(IxDyn(&[3, 4]), 0.25))),
            ("infos/deep/count", Array::I64(ArrayD::from_elem(IxDyn(&[2]), -7))),
            ("pixels", Array::U8(ArrayD::from_elem(IxDyn(&[1, 2, 2, 3]), 9))),
            ("empty", Array::F32(ArrayD::from_shape_vec(IxDyn(&[0, 3]), vec![]).expect("shape"))),
        ]
    }

    #[test]
    fn roundtrip_keeps_keys_dtypes_values_and_attributes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("d.hdf5");
        for compress in [false, true] {
            write_hdf5(&path, &sample(), &[("env_id", "hopper-random-v2"), ("note", "ünïcode")], compress).expect("write");
            assert!(is_hdf5(&path));
            let back = read_hdf5(&path).expect("read");
            assert_eq!(back.arrays.len(), sample().len());
            for (k, a) in sample() {
                assert_eq!(back.arrays.get(k), Some(&a), "{k} (compress {compress})");
            }
            assert_eq!(back.attrs.get("env_id").map(String::as_str), Some("hopper-random-v2"));
            assert_eq!(back.attrs.get("note").map(String::as_str), Some("ünïcode"));
            assert!(back.skipped.is_empty());
        }
        assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 1, "temporary file left behind");
    }

    #[test]
    fn bad_files_are_clear_errors_and_a_failed_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("bad.hdf5");
        std::fs::write(&path, b"not hdf5 at all").expect("write");
        let err = read_hdf5(&path).expect_err("not hdf5").to_string();
        assert!(err.contains("bad.hdf5") && err.contains("not an HDF5 file"), "{err}");
        // A truncated real file: signature present, structure broken.
        let good = dir.path().join("good.hdf5");
        write_hdf5(&good, &sample(), &[], false).expect("write");
        let bytes = std::fs::read(&good).expect("read");
        let cut = dir.path().join("cut.hdf5");
        std::fs::write(&cut, &bytes[..bytes.len() / 3]).expect("write");
        let err = read_hdf5(&cut).expect_err("truncated").to_string();
        assert!(err.contains("cut.hdf5") && err.contains("HDF5"), "{err}");
        let err = read_hdf5(&dir.path().join("missing.hdf5")).expect_err("missing");
        assert!(matches!(err, DatasetError::Io { .. }), "{err}");
        // Writing into a folder that is a file fails, and the existing good file is untouched.
        let blocked = good.join("x.hdf5");
        assert!(write_hdf5(&blocked, &sample(), &[], false).is_err());
        assert_eq!(std::fs::read(&good).expect("read"), bytes);
    }
}
