//! `nspg bench vector` end to end: its table and JSON (three N, as is and beside its own busy
//! process, every variant timed, ratios to one thread), and bad input.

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
    assert_eq!(table.lines().filter(|l| l.starts_with("| Hopper-v5 |")).count(), 6, "{table}");
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("parse");
    let rows = rows.as_array().expect("rows");
    let keys: Vec<(u64, &str)> = rows.iter().map(|r| (r["num_envs"].as_u64().expect("n"), r["load"].as_str().expect("load"))).collect();
    assert_eq!(keys, [(2, "as is"), (2, "busy"), (8, "as is"), (8, "busy"), (32, "as is"), (32, "busy")]);
    // The busy process is the benchmark's own: none is left behind.
    let left = Command::new("pgrep").args(["-f", "while :; do :; done"]).output().expect("pgrep");
    assert!(left.stdout.is_empty(), "busy loop left running: {}", String::from_utf8_lossy(&left.stdout));
    for r in rows {
        assert!(r["dynamic_to_free"].as_f64().is_some_and(|x| x.is_finite() && x > 0.0), "{r}");
        let rates: Vec<f64> = r["steps_per_s"].as_array().expect("rates").iter().map(|x| x.as_f64().expect("f64")).collect();
        assert!(rates.len() == 4 && rates.iter().all(|&x| x.is_finite() && x > 0.0), "{r}");
        assert_eq!(r["ratio_to_one"][0].as_f64(), Some(1.0));
    }
    // Pixel envs through --env-kwargs, at the sizes asked for.
    let px = r#"{"obs_type": "pixels", "width": 16, "height": 16, "render_quality": "fast"}"#;
    let out = Command::new(env!("CARGO_BIN_EXE_nspg"))
        .args([
            "bench",
            "vector",
            "--env",
            "Hopper-v5",
            "--env-kwargs",
            px,
            "--num-envs",
            "2,4",
            "--steps",
            "64",
            "--rounds",
            "1",
            "--no-busy",
        ])
        .output()
        .expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    let ns: Vec<&str> =
        table.lines().filter(|l| l.starts_with("| Hopper-v5 |")).filter_map(|l| l.split('|').nth(2)).map(str::trim).collect();
    assert_eq!(ns, ["2", "4"], "{table}");
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(["bench", "vector", "--num-envs", "1,8"]).output().expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("every N must be at least 2"), "{err}");
    for bad in [["--rounds", "0"], ["--steps", "10"]] {
        let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(["bench", "vector"]).args(bad).output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains("use at least 64 steps and 1 round") && !err.contains("panicked"), "{err}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(["bench", "vector", "--env", "Nope-v0"]).output().expect("run");
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("Nope-v0"));
}
