//! Headers that declare more data than the file holds are errors naming the file, the array and
//! both sizes; before these checks each of these files aborted the process while allocating.

use std::io::Write;
use std::path::Path;

use nspg_datasets::{read_hdf5, read_npy_f64, read_npz};

/// An `.npy` (format 1.0) with the given header dict and raw data.
fn npy(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.as_bytes().to_vec();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(b' ');
    }
    h.push(b'\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h);
    out.extend(data);
    out
}

/// An `.npz` holding `entries` (name, raw npy bytes), stored or deflated.
fn npz(path: &Path, entries: &[(&str, Vec<u8>)], deflated: bool) {
    let method = if deflated { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).expect("create"));
    for (name, bytes) in entries {
        z.start_file(*name, zip::write::SimpleFileOptions::default().compression_method(method)).expect("entry");
        z.write_all(bytes).expect("write");
    }
    z.finish().expect("finish");
}

#[test]
fn npy_declaring_2_pow_40_rows_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("huge.npy");
    std::fs::write(&path, npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1099511627776, 3), }", &[0; 48])).expect("write");
    let err = read_npy_f64(&path).expect_err("huge shape").to_string();
    // 2^40 × 3 × 8 bytes declared, 48 present.
    assert!(err.contains("huge.npy") && err.contains("26388279066624") && err.contains("48"), "{err}");
}

#[test]
fn npz_entry_declaring_2_pow_37_bytes_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("huge.npz");
    let good = npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }", &[0; 8]);
    // 2^34 float64 = 2^37 bytes declared by the header, 64 bytes of data.
    let bad = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (17179869184,), }", &[0; 64]);
    for deflated in [false, true] {
        npz(&path, &[("rewards.npy", good.clone()), ("observations.npy", bad.clone())], deflated);
        let err = read_npz(&path).expect_err("huge entry").to_string();
        assert!(err.contains("huge.npz") && err.contains("observations") && err.contains("137438953472"), "{err}");
    }
}

#[test]
fn hdf5_dataset_declaring_2_pow_36_rows_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("huge.hdf5");
    {
        let f = hdf5_metno::File::create(&path).expect("create");
        // Declared, never written: the file stays a few KB.
        f.new_dataset::<f32>().shape([1usize << 36, 3]).create("observations").expect("dataset");
    }
    assert!(std::fs::metadata(&path).expect("stat").len() < 1 << 20);
    let err = read_hdf5(&path).expect_err("huge dataset").to_string();
    assert!(err.contains("huge.hdf5") && err.contains("observations") && err.contains("824633720832"), "{err}");
}
