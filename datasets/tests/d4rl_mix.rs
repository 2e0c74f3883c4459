//! `d4rl::mix` and the in-place layout check it runs on every part: the same refusals as
//! training's `qlearning` (missing arrays, row counts, shapes, NaN), named by array, and the
//! concatenation itself.

use std::collections::BTreeMap;
use std::path::Path;

use ndarray::ArrayD;
use nspg_datasets::Array;
use nspg_datasets::d4rl::{MixPart, check_layout, mix, qlearning};

/// A D4RL-layout set of `rows` rows whose observations count up from `start`, ending on a timeout.
fn part(rows: usize, start: f32) -> BTreeMap<String, Array> {
    let obs: Vec<f32> = (0..rows * 3).map(|i| start + i as f32).collect();
    let mut timeouts = vec![false; rows];
    timeouts[rows - 1] = true;
    BTreeMap::from([
        ("observations".to_string(), Array::F32(ArrayD::from_shape_vec(vec![rows, 3], obs).expect("shape"))),
        ("actions".to_string(), Array::F32(ArrayD::from_elem(vec![rows, 2], 0.5))),
        ("rewards".to_string(), Array::F32(ArrayD::from_elem(vec![rows], 1.0))),
        ("terminals".to_string(), Array::Bool(ArrayD::from_elem(vec![rows], false))),
        ("timeouts".to_string(), Array::Bool(ArrayD::from_shape_vec(vec![rows], timeouts).expect("shape"))),
    ])
}

#[test]
fn the_layout_check_accepts_what_qlearning_accepts_and_names_what_it_refuses() {
    let p = Path::new("part.hdf5");
    let good = part(4, 0.0);
    assert_eq!(check_layout(p, &good).expect("valid"), 4);
    qlearning(p, &good).expect("training reads it too");
    let mut cases: Vec<(BTreeMap<String, Array>, &str)> = Vec::new();
    let mut missing = good.clone();
    missing.remove("actions");
    cases.push((missing, "missing array 'actions'"));
    let mut short = good.clone();
    short.insert("rewards".into(), Array::F32(ArrayD::zeros(vec![3])));
    cases.push((short, "lengths differ: observations 4, actions 4, rewards 3, terminals 4"));
    let mut wide = good.clone();
    wide.insert("terminals".into(), Array::Bool(ArrayD::from_elem(vec![4, 2], false)));
    cases.push((wide, "'terminals' has shape [4, 2], expected (N,)"));
    let mut timeouts = good.clone();
    timeouts.insert("timeouts".into(), Array::Bool(ArrayD::from_elem(vec![5], false)));
    cases.push((timeouts, "timeouts has 5 rows, expected 4"));
    let mut next = good.clone();
    next.insert("next_observations".into(), Array::F32(ArrayD::zeros(vec![4, 2])));
    cases.push((next, "next_observations is [4, 2], expected [4, 3]"));
    let mut nan = good.clone();
    let Some(Array::F32(a)) = nan.get_mut("actions") else { panic!("actions are f32") };
    a[[2, 1]] = f32::NAN;
    cases.push((nan, "non-finite value in 'actions' at flat index 5"));
    let mut inf = good.clone();
    inf.insert("rewards".into(), Array::F64(ArrayD::from_shape_vec(vec![4], vec![0.0, f64::INFINITY, 0.0, 0.0]).expect("shape")));
    cases.push((inf, "non-finite value in 'rewards' at flat index 1"));
    for (arrays, needle) in cases {
        let e = check_layout(p, &arrays).expect_err(needle).to_string();
        assert!(e.contains(needle) && e.contains("part.hdf5"), "want {needle:?}, got {e}");
        // mix refuses the part for the same reason, naming it.
        let parts = [MixPart { path: Path::new("a.hdf5"), arrays: &good, repeat: 1 }, MixPart { path: p, arrays: &arrays, repeat: 1 }];
        let e = mix(&parts).expect_err(needle).to_string();
        assert!(e.contains("part.hdf5"), "{e}");
    }
}

#[test]
fn mix_concatenates_whole_parts_in_order_with_their_repeats() {
    let a = part(2, 0.0);
    let b = part(3, 100.0);
    let out =
        mix(&[MixPart { path: Path::new("a.hdf5"), arrays: &a, repeat: 2 }, MixPart { path: Path::new("b.hdf5"), arrays: &b, repeat: 1 }])
            .expect("mix");
    let Some(Array::F32(obs)) = out.get("observations") else { panic!("observations are f32") };
    assert_eq!(obs.shape(), &[7, 3]);
    let first: Vec<f32> = obs.iter().step_by(3).copied().collect();
    assert_eq!(first, vec![0.0, 3.0, 0.0, 3.0, 100.0, 103.0, 106.0]);
    let Some(Array::Bool(t)) = out.get("timeouts") else { panic!("timeouts are bool") };
    assert_eq!(t.iter().filter(|&&x| x).count(), 3, "each copy ends on its own timeout");
    assert_eq!(check_layout(Path::new("mix"), &out).expect("the mix is valid"), 7);
}
