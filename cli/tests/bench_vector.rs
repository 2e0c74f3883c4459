//! `nspg bench vector` end to end: its table and JSON (three N, every variant timed, ratios to one
//! thread), and bad input.

use std::process::Command;

#[test]
fn bench_vector_times_every_variant_and_refuses_bad_sizes() {
    let dir = tempfile::tempdir().expect("tmp");
    let json = dir.path().join("v.json");
    let out = Command::new(env!("CARGO_BIN_EXE_nspg"))
        .args(["bench", "vector", "--env", "Hopper-v5", "--steps", "64", "--rounds", "1", "--json"])
        .arg(&json)
        .output()
        .expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(table.lines().filter(|l| l.starts_with("| Hopper-v5 |")).count(), 3, "{table}");
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("parse");
    let rows = rows.as_array().expect("rows");
    assert_eq!(rows.iter().map(|r| r["num_envs"].as_u64().expect("n")).collect::<Vec<_>>(), vec![2, 8, 32]);
    for r in rows {
        let rates: Vec<f64> = r["steps_per_s"].as_array().expect("rates").iter().map(|x| x.as_f64().expect("f64")).collect();
        assert!(rates.len() == 4 && rates.iter().all(|&x| x.is_finite() && x > 0.0), "{r}");
        assert_eq!(r["ratio_to_one"][0].as_f64(), Some(1.0));
    }
    for bad in [["--rounds", "0"], ["--steps", "10"]] {
        let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(["bench", "vector"]).args(bad).output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("use at least 64 steps and 1 round") && !err.contains("panicked"), "{err}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(["bench", "vector", "--env", "Nope-v0"]).output().expect("run");
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("Nope-v0"));
}
