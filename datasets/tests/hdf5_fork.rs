//! Writing an HDF5 file while another thread starts processes: a child forked while the file
//! is open inherits HDF5's descriptor (opened without O_CLOEXEC); had the writer locked the file,
//! the child would keep that exclusive lock after the writer closed it, and reading the file back
//! would fail with EAGAIN ("unable to lock file"). A sweep launching jobs, or a test starting
//! `nspg`, while a dataset is written, did that.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nspg_datasets::{Array, read_hdf5, write_hdf5};

#[test]
fn files_written_while_processes_start_read_back() {
    let dir = tempfile::tempdir().expect("tmp");
    let stop = Arc::new(AtomicBool::new(false));
    let spawner = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut children = 0;
            while !stop.load(Ordering::Relaxed) {
                // Each child outlives many writes, holding whatever it inherited.
                let child = std::process::Command::new("sleep").arg("0.3").spawn();
                if let Ok(mut c) = child {
                    children += 1;
                    std::thread::spawn(move || c.wait());
                }
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            children
        })
    };
    let rewards = Array::F32(ndarray::ArrayD::from_shape_vec(vec![4096], vec![0.5f32; 4096]).expect("shape"));
    let mut failures = Vec::new();
    for k in 0..150 {
        let path = dir.path().join(format!("f{k}.hdf5"));
        write_hdf5(&path, &[("rewards", rewards.clone())], &[], true).expect("write");
        if let Err(e) = read_hdf5(&path) {
            failures.push(e.to_string());
        }
    }
    stop.store(true, Ordering::Relaxed);
    let children = spawner.join().expect("spawner");
    assert!(children > 20, "only {children} processes started beside the writes");
    assert!(failures.is_empty(), "{} of 150 files could not be read back: {}", failures.len(), failures[0]);
}
