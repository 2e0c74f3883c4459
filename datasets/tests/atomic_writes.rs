//! A failed write leaves no temporary file, and a target that is a directory is an error naming
//! it, with the directory untouched.

use std::path::Path;

use ndarray::{ArrayD, IxDyn};
use nspg_datasets::{Array, write_hdf5, write_npz};

fn arrays() -> Vec<(&'static str, Array)> {
    vec![("rewards", Array::F32(ArrayD::from_elem(IxDyn(&[3]), 1.0)))]
}

/// Every name in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).expect("ls").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn writing_over_a_directory_is_an_error_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().expect("tempdir");
    let target = dir.path().join("out.npz");
    std::fs::create_dir(&target).expect("mkdir");
    std::fs::write(target.join("keep.txt"), b"mine").expect("write");
    type Writer = fn(&Path) -> nspg_datasets::Result<()>;
    let writers: [(&str, Writer); 4] = [
        ("npz", |p| write_npz(p, &arrays(), false)),
        ("npz compressed", |p| write_npz(p, &arrays(), true)),
        ("hdf5", |p| write_hdf5(p, &arrays(), &[], false)),
        ("bytes", |p| nspg_datasets::write_atomic(p, b"text")),
    ];
    for (what, write) in writers {
        let err = write(&target).expect_err(what).to_string();
        assert!(err.contains("out.npz") && err.contains("directory"), "{what}: {err}");
        assert_eq!(names(dir.path()), ["out.npz"], "{what}: temporary file left behind");
        assert_eq!(names(&target), ["keep.txt"], "{what}");
        assert_eq!(std::fs::read(target.join("keep.txt")).expect("read"), b"mine");
    }
}

#[test]
fn a_write_that_fails_midway_removes_its_temporary_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let target = dir.path().join("d.hdf5");
    std::fs::write(&target, b"old").expect("write");
    // An attribute value with a NUL byte is refused after the temporary file was created.
    let err = write_hdf5(&target, &arrays(), &[("bad", "a\0b")], false).expect_err("NUL attribute");
    assert!(err.to_string().contains("bad"), "{err}");
    assert_eq!(names(dir.path()), ["d.hdf5"]);
    assert_eq!(std::fs::read(&target).expect("read"), b"old");
    // Success replaces the file and leaves only it.
    nspg_datasets::write_atomic(&target, b"new").expect("write");
    write_npz(&dir.path().join("e.npz"), &arrays(), true).expect("npz");
    assert_eq!(names(dir.path()), ["d.hdf5", "e.npz"]);
    assert_eq!(std::fs::read(&target).expect("read"), b"new");
}
