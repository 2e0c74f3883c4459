//! HDF5 files whose links form cycles are read with each object visited once, and files that
//! reach into other files (external links, external raw storage, virtual datasets) are refused
//! by default with an error naming the dataset. Fixtures are built here with hdf5-metno.

use std::path::Path;

use hdf5_metno as h5;
use nspg_datasets::{ReadLimits, read_hdf5, read_hdf5_with};

fn with_rewards(path: &Path) -> h5::File {
    let f = h5::File::create(path).expect("create");
    let g = f.create_group("g").expect("group");
    g.new_dataset_builder().with_data(&[1.0f32, 2.0, 3.0]).create("rewards").expect("dataset");
    f
}

#[test]
fn a_group_that_contains_itself_is_read_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cycle.hdf5");
    {
        let f = with_rewards(&path);
        // Hard link: g/again is g. Soft link: g/up is the root.
        f.link_hard("g", "g/again").expect("hard link");
        f.link_soft("/", "g/up").expect("soft link");
    }
    let c = read_hdf5(&path).expect("cycle");
    assert_eq!(c.arrays.keys().collect::<Vec<_>>(), ["g/rewards"]);
    assert!(c.skipped.iter().any(|s| s.starts_with("g/again")), "{:?}", c.skipped);
}

#[test]
fn external_links_are_refused_by_default() {
    let dir = tempfile::tempdir().expect("tempdir");
    let other = dir.path().join("other.hdf5");
    drop(with_rewards(&other));
    let path = dir.path().join("ext.hdf5");
    {
        let f = h5::File::create(&path).expect("create");
        f.link_external(other.to_str().expect("utf-8"), "/g/rewards", "secret").expect("external link");
    }
    let err = read_hdf5(&path).expect_err("external link").to_string();
    assert!(err.contains("ext.hdf5") && err.contains("'secret'") && err.contains("external link"), "{err}");
    let allowed = read_hdf5_with(&path, &ReadLimits { allow_external: true, ..ReadLimits::default() }).expect("allowed");
    assert!(allowed.arrays.contains_key("secret"));
}

#[test]
fn external_raw_storage_is_refused_by_default() {
    let dir = tempfile::tempdir().expect("tempdir");
    let raw = dir.path().join("raw.bin");
    std::fs::write(&raw, [0u8; 12]).expect("raw");
    let path = dir.path().join("extraw.hdf5");
    {
        let f = h5::File::create(&path).expect("create");
        f.new_dataset::<f32>().shape(3).external(raw.to_str().expect("utf-8"), 0, 12).create("observations").expect("external dataset");
    }
    let err = read_hdf5(&path).expect_err("external storage").to_string();
    assert!(err.contains("extraw.hdf5") && err.contains("'observations'") && err.contains("raw.bin"), "{err}");
}

#[test]
fn virtual_datasets_are_refused_by_default() {
    let dir = tempfile::tempdir().expect("tempdir");
    let other = dir.path().join("source.hdf5");
    drop(with_rewards(&other));
    let path = dir.path().join("vds.hdf5");
    {
        let f = h5::File::create(&path).expect("create");
        f.new_dataset::<f32>()
            .shape(3)
            .virtual_map(other.to_str().expect("utf-8"), "/g/rewards", 3, .., 3, ..)
            .create("rewards")
            .expect("virtual dataset");
    }
    let err = read_hdf5(&path).expect_err("virtual dataset").to_string();
    assert!(err.contains("vds.hdf5") && err.contains("'rewards'") && err.contains("virtual"), "{err}");
}
