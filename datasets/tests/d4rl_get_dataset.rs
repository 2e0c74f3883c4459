//! D4RL's `env.get_dataset()` file lookup: an explicit path, or `<id>.hdf5` / `<id>.npz` in the
//! data folder; a missing file names the paths tried and how to make one (no download).

use nspg_datasets::d4rl::{dataset_path, dataset_path_in, get_dataset};

fn write_minimal_npz(path: &std::path::Path, rows: usize) {
    use nspg_datasets::Array;
    let arrays = [
        ("observations", Array::F32(ndarray::ArrayD::zeros(vec![rows, 3]))),
        ("actions", Array::F32(ndarray::ArrayD::zeros(vec![rows, 2]))),
        ("rewards", Array::F32(ndarray::ArrayD::zeros(vec![rows]))),
        ("terminals", Array::Bool(ndarray::ArrayD::from_elem(vec![rows], false))),
    ];
    nspg_datasets::write_npz(path, &arrays, false).expect("write");
}

#[test]
fn the_data_folder_is_searched_for_the_ids_file() {
    let dir = tempfile::tempdir().expect("tmp");
    let e = dataset_path_in("hopper-medium-v2", dir.path()).expect_err("empty folder").to_string();
    assert!(e.contains("hopper-medium-v2.hdf5") && e.contains("hopper-medium-v2.npz") && e.contains("NSPG_DATA_DIR"), "{e}");
    assert!(e.contains("nspg dataset generate --env hopper-medium-v2") && e.contains("nothing is downloaded"), "{e}");
    let npz = dir.path().join("hopper-medium-v2.npz");
    write_minimal_npz(&npz, 5);
    assert_eq!(dataset_path_in("hopper-medium-v2", dir.path()).expect("found"), npz);
    // An explicit path wins, and must exist.
    assert_eq!(dataset_path("anything", Some(&npz)).expect("explicit"), npz);
    let missing = dir.path().join("missing.hdf5");
    assert!(dataset_path("hopper-medium-v2", Some(&missing)).expect_err("missing").to_string().contains("missing.hdf5"));
    let arrays = get_dataset("hopper-medium-v2", Some(&npz)).expect("read and checked");
    assert_eq!(arrays["observations"].shape(), &[5, 3]);
    // D4RL's checks apply: a file without rewards is refused, naming the key.
    let bad = dir.path().join("bad.npz");
    nspg_datasets::write_npz(&bad, &[("observations", nspg_datasets::Array::F32(ndarray::ArrayD::zeros(vec![4, 3])))], false)
        .expect("write");
    assert!(get_dataset("x", Some(&bad)).expect_err("no actions").to_string().contains("missing array"));
}
