//! Minari export and import without Python: a D4RL-style file with and without
//! `next_observations` written as a Minari dataset reads back as the same transitions.

use std::collections::BTreeMap;

use ndarray::ArrayD;
use nspg_datasets::Array;
use nspg_datasets::minari::{read_minari, write_minari};

fn source(with_next: bool) -> BTreeMap<String, Array> {
    // Two episodes: rows 0..3 end in a terminal, rows 3..6 in a timeout.
    let n = 6;
    let obs: Vec<f32> = (0..n * 2).map(|i| i as f32).collect();
    let mut m = BTreeMap::new();
    m.insert("observations".to_string(), Array::F32(ArrayD::from_shape_vec(vec![n, 2], obs.clone()).expect("obs")));
    m.insert("actions".to_string(), Array::F32(ArrayD::from_shape_vec(vec![n, 1], (0..n).map(|i| i as f32 / 10.0).collect()).expect("a")));
    m.insert("rewards".to_string(), Array::F32(ArrayD::from_shape_vec(vec![n], (0..n).map(|i| i as f32).collect()).expect("r")));
    m.insert(
        "terminals".to_string(),
        Array::Bool(ArrayD::from_shape_vec(vec![n], vec![false, false, true, false, false, false]).expect("t")),
    );
    m.insert(
        "timeouts".to_string(),
        Array::Bool(ArrayD::from_shape_vec(vec![n], vec![false, false, false, false, false, true]).expect("to")),
    );
    if with_next {
        let next: Vec<f32> = obs.iter().map(|x| x + 100.0).collect();
        m.insert("next_observations".to_string(), Array::F32(ArrayD::from_shape_vec(vec![n, 2], next).expect("next")));
    }
    m
}

fn f32s(a: &Array) -> Vec<f32> {
    match a {
        Array::F32(x) => x.iter().copied().collect(),
        Array::F64(x) => x.iter().map(|v| *v as f32).collect(),
        other => panic!("unexpected {}", other.dtype_name()),
    }
}

#[test]
fn next_observations_keep_every_transition() {
    let dir = tempfile::tempdir().expect("tmp");
    let src = source(true);
    let s = write_minari(&src, dir.path(), "nspg/toy-v0", None).expect("export");
    assert_eq!((s.episodes, s.steps, s.dropped_transitions), (2, 6, 0));
    let back = read_minari(&dir.path().join("nspg/toy-v0")).expect("read");
    assert_eq!(f32s(&back["observations"]), f32s(&src["observations"]));
    assert_eq!(f32s(&back["rewards"]), f32s(&src["rewards"]));
    assert_eq!(f32s(&back["actions"]), f32s(&src["actions"]));
    // The final observation of each episode is next_observations of its last step.
    let next = f32s(&back["next_observations"]);
    assert_eq!(&next[4..6], &[104.0, 105.0]);
    assert_eq!(&next[10..12], &[110.0, 111.0]);
    // Within an episode, Minari's next observation is the row below.
    assert_eq!(&next[0..2], &[2.0, 3.0]);
    assert!(matches!(&back["terminals"], Array::Bool(t) if t.iter().copied().eq([false, false, true, false, false, false])));
    assert!(matches!(&back["timeouts"], Array::Bool(t) if t.iter().copied().eq([false, false, false, false, false, true])));
    // An existing dataset is not overwritten.
    let e = write_minari(&src, dir.path(), "nspg/toy-v0", None).expect_err("exists").to_string();
    assert!(e.contains("never overwritten"), "{e}");
}

#[test]
fn without_next_observations_a_terminal_keeps_its_step_and_a_timeout_loses_it() {
    let dir = tempfile::tempdir().expect("tmp");
    let s = write_minari(&source(false), dir.path(), "nspg/toy-v0", None).expect("export");
    assert_eq!((s.episodes, s.steps, s.dropped_transitions), (2, 5, 1));
    let back = read_minari(&dir.path().join("nspg/toy-v0/data/main_data.hdf5")).expect("read");
    assert_eq!(f32s(&back["rewards"]), vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    // The terminal step's final observation is the file's next row (D4RL's pairing); the
    // timeout's last step is gone, and its episode ends as a truncation one step earlier.
    assert_eq!(f32s(&back["next_observations"]), vec![2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0]);
    assert!(matches!(&back["terminals"], Array::Bool(t) if t.iter().copied().eq([false, false, true, false, false])));
    assert!(matches!(&back["timeouts"], Array::Bool(t) if t.iter().copied().eq([false, false, false, false, true])));
    std::fs::remove_file(dir.path().join("nspg/toy-v0/data/metadata.json")).expect("rm");
    let e = read_minari(&dir.path().join("nspg/toy-v0")).expect_err("no metadata").to_string();
    assert!(e.contains("metadata.json"), "{e}");
}
