//! `nspg eval` from outside: the committed SAC snapshot on hopper-medium-v2 with D4RL's
//! normalised score, `--json`, the GIF, and bad input.

use std::path::PathBuf;
use std::process::Command;

fn nspg(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(args).env("RUST_BACKTRACE", "0").output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn snapshot() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../behaviour/policies/hopper-sac-medium").display().to_string()
}

#[test]
fn eval_scores_a_sac_snapshot_with_d4rls_normalised_score() {
    let dir = tempfile::tempdir().expect("tmp");
    let gif = dir.path().join("ep.gif");
    let policy = snapshot();
    let (code, out, err) = nspg(&[
        "eval",
        "--policy",
        &policy,
        "--env",
        "hopper-medium-v2",
        "--episodes",
        "3",
        "--seed",
        "7",
        "--json",
        "--video",
        gif.to_str().expect("utf8"),
        "--env-kwargs",
        r#"{"width": 64, "height": 64}"#,
    ]);
    assert_eq!(code, 0, "{err}");
    let r: serde_json::Value = serde_json::from_str(out.trim()).expect("one JSON object");
    assert_eq!(r["protocol"], "d4rl_normalized");
    assert_eq!(r["episodes"], 3);
    let returns: Vec<f64> = r["returns"].as_array().expect("returns").iter().map(|x| x.as_f64().expect("f64")).collect();
    let scores: Vec<f64> = r["scores"].as_array().expect("scores").iter().map(|x| x.as_f64().expect("f64")).collect();
    assert_eq!(returns.len(), 3);
    // D4RL's hopper references: random −20.272305, expert 3234.3.
    for (ret, s) in returns.iter().zip(&scores) {
        assert!((s - 100.0 * (ret + 20.272305) / (3234.3 + 20.272305)).abs() < 1e-9, "{ret} {s}");
    }
    let mean = scores.iter().sum::<f64>() / 3.0;
    let std = (scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
    assert!((r["mean"].as_f64().expect("mean") - mean).abs() < 1e-9 && (r["std"].as_f64().expect("std") - std).abs() < 1e-9);
    // The committed medium policy scores well above random (its note: return about 1300).
    assert!(mean > 15.0, "{mean}");
    let bytes = std::fs::read(&gif).expect("gif written");
    assert!(bytes.starts_with(b"GIF89a") && bytes.len() > 1000);

    // The same seed gives the same episodes; the summary lines name the protocol and the returns.
    let (code, out, err) = nspg(&["eval", "--policy", &policy, "--env", "hopper-medium-v2", "--episodes", "3", "--seed", "7"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("D4RL normalised score") && out.contains(&format!("{mean:.2} ± {std:.2} over 3 episodes")), "{out}");
    assert!(out.contains(&format!("{:.1}", returns[0])), "{out}");
}

#[test]
fn eval_refuses_bad_input_with_a_clear_message() {
    let policy = snapshot();
    let dir = tempfile::tempdir().expect("tmp");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--policy", &policy, "--env", "hopper-medium-v2", "--episodes", "0"], "--episodes must be at least 1"),
        (vec!["--policy", &policy], "give the env with --env"),
        (vec!["--policy", &policy, "--env", "HalfCheetah-v5"], "obs dim 11 / action dim 3, but HalfCheetah-v5 has 17 / 6"),
        (vec!["--policy", &policy, "--env", "hopper-medium-v2", "--tasks", "1,2"], "has no OGBench evaluation tasks"),
        (vec!["--policy", &policy, "--env", "cube-single-v0", "--tasks", "2,1,2"], "--tasks: task 2 is given twice"),
        (vec!["--policy", "no-such-run", "--env", "Hopper-v5"], "--policy no-such-run: no such file or folder"),
        (vec!["--policy", &policy, "--env", "NoSuchEnv-v9"], "NoSuchEnv-v9"),
        (vec!["--policy", dir.path().to_str().expect("utf8"), "--env", "Hopper-v5"], "not a policy"),
    ];
    for (args, want) in cases {
        let mut all = vec!["eval"];
        all.extend(args.iter().copied());
        let (code, _, err) = nspg(&all);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: want {want:?} in {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
