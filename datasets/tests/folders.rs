//! A folder given where a dataset file is expected: every reader names it as a folder that is not
//! a Minari dataset, instead of failing to open it as a file.

use nspg_datasets::{Dataset, dataset_info, read_arrays};

#[test]
fn a_plain_folder_is_refused_by_every_reader_with_what_to_give_instead() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("notes.txt"), "not data").expect("write");
    let errors = [
        Dataset::open(dir.path()).err().map(|e| e.to_string()),
        read_arrays(dir.path()).err().map(|e| e.to_string()),
        dataset_info(dir.path(), None).err().map(|e| e.to_string()),
    ];
    for e in errors {
        let e = e.expect("a plain folder is not a dataset");
        assert!(e.contains("is a folder but not a Minari dataset") && e.contains("main_data.hdf5"), "{e}");
        assert!(!e.contains("i/o error") && !e.contains("NumPy"), "{e}");
    }
}
