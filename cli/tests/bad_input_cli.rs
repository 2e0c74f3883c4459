//! Bad input to every `nspg` command, as a table: each case runs in a fresh folder holding a few
//! input files, and must exit with the expected code, print a message naming the bad key, value
//! or file, never panic, and leave the folder exactly as it was (no output, no temporary file,
//! no half-made run folder).

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// Every path under `dir` (hidden ones included), relative to it.
fn tree(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            out.insert(p.strip_prefix(dir).expect("prefix").display().to_string());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out
}

/// The input files of every case.
fn inputs(dir: &Path) {
    use ndarray_npy::WriteNpyExt;
    let npy = |name: &str, a: ndarray::Array2<f64>| a.write_npy(std::fs::File::create(dir.join(name)).expect("create")).expect("write");
    npy("ok.npy", ndarray::Array2::zeros((3, 3)));
    npy("wide.npy", ndarray::Array2::zeros((3, 7)));
    ndarray::Array1::<f64>::zeros(3).write_npy(std::fs::File::create(dir.join("flat.npy")).expect("create")).expect("write");
    let mut nan = ndarray::Array2::zeros((2, 3));
    nan[[0, 1]] = f64::NAN;
    npy("nan.npy", nan);
    std::fs::write(dir.join("bad.npy"), b"garbage").expect("write");
    std::fs::write(dir.join("corrupt.npz"), b"PK\x03\x04garbage").expect("write");
    // An HDF5 file with an attribute and no datasets, and an npz of other arrays.
    nspg_datasets::write_hdf5(&dir.join("empty.hdf5"), &[], &[("env_id", "Hopper-v5")], false).expect("write");
    let x = nspg_datasets::Array::F32(ndarray::ArrayD::zeros(ndarray::IxDyn(&[3])));
    nspg_datasets::write_npz(&dir.join("other.npz"), &[("x", x)], false).expect("write");
}

#[test]
fn every_command_rejects_bad_input_cleanly() {
    let rollout = |extra: &[&'static str]| {
        let mut a = vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "ok.npy", "--out", "t.npz"];
        a.extend_from_slice(extra);
        a
    };
    let train = |extra: &[&'static str]| {
        let mut a = vec!["train", "--algo", "nsac", "--task", "hopper-medium-v2", "--dataset", "ok.npy"];
        a.extend_from_slice(extra);
        a
    };
    // (arguments, exit code, text the message must contain)
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (
            vec!["rollout", "--env", "Nope-v0", "--seed", "0", "--actions", "ok.npy", "--out", "t.npz"],
            1,
            "unknown environment id 'Nope-v0'",
        ),
        (vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "nan.npy", "--out", "t.npz"], 1, "action entry 1 is not finite"),
        (vec!["bench", "envs", "--steps", "100", "--no-reference"], 1, "too short to mean anything"),
        (vec!["bench", "update", "--rounds", "0"], 1, "--rounds must be at least 1"),
        (
            vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "wide.npy", "--out", "t.npz"],
            1,
            "wide.npy: actions have shape (3, 7)",
        ),
        (
            vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "flat.npy", "--out", "t.npz"],
            1,
            "flat.npy: actions have one value per row (3 rows: a 1-D array or (3, 1)), expected (steps, 3)",
        ),
        (vec!["dataset", "info", "missing.hdf5"], 1, "missing.hdf5: No such file or directory (os error 2)"),
        (vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "bad.npy", "--out", "t.npz"], 1, "bad.npy"),
        (vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "missing.npy", "--out", "t.npz"], 1, "missing.npy"),
        (vec!["rollout", "--env", "Hopper-v5", "--seed", "0", "--actions", "ok.npy", "--out", "."], 1, "is a directory"),
        (rollout(&["--reset-options", r#"{"task_id": 1}"#]), 1, "task_id"),
        (rollout(&["--reset-options", r#"{"render_goal": 3}"#]), 2, "render_goal must be true or false"),
        (rollout(&["--kwargs", r#"{"camera_name": "a\u0000b"}"#]), 1, "NUL byte"),
        (rollout(&["--kwargs", r#"{"bad_kw": 1}"#]), 1, "unknown keyword argument 'bad_kw'"),
        (rollout(&["--kwargs", "{not json"]), 2, "--kwargs"),
        (vec!["render", "--env", "Hopper-v5", "--kwargs", r#"{"camera_name": "nope"}"#, "--out", "r.gif"], 1, "no camera named 'nope'"),
        (vec!["render", "--env", "Hopper-v5", "--kwargs", r#"{"width": 9000}"#, "--out", "r.gif"], 1, "'width': 9000"),
        (train(&["--steps", "0"]), 1, "train.steps = 0"),
        (train(&["--threads", "100000"]), 2, "1..=1024"),
        (train(&["--set", "train.threads=100000"]), 1, "train.threads = 100000"),
        (train(&["--set", "train.task=walker2d-medium-v2"]), 1, "chosen by --task"),
        (train(&["--set", "agent.algo=\"bc\""]), 1, "chosen by --algo"),
        (vec!["dataset", "generate", "--env", "hopper-random-v2", "--steps", "10", "--out", "x.txt"], 1, "name a .hdf5"),
        (
            vec!["dataset", "generate", "--env", "cube-single-play-v0", "--episodes", "1", "--val-episodes", "100000000", "--out", "c.npz"],
            1,
            "--val-episodes 100000000",
        ),
        (
            vec!["dataset", "generate", "--env", "cube-single-play-v0", "--episodes", "100000000", "--out", "c.npz"],
            1,
            "--episodes 100000000",
        ),
        (vec!["dataset", "generate", "--env", "cube-single-play-v0", "--render-quality", "fast", "--out", "c.npz"], 1, "--render-quality"),
        (vec!["render", "--env", "Hopper-v5", "--fps", "0", "--out", "r.gif"], 1, "--fps 0"),
        (vec!["eval", "--policy", "missing-run"], 1, "--policy missing-run: no such file or folder"),
        (vec!["quickstart", "--out", "qs", "--transitions", "0"], 1, "--transitions 0"),
        (train(&["--set", "agent.hidden_dims=[-1]"]), 1, "agent.hidden_dims[0] = -1"),
        (train(&["--set", "agent.no_such_key=1"]), 1, "no_such_key"),
        (vec!["train", "--algo", "nsac", "--task", "hopper-medium-v2", "--dataset", "missing.hdf5"], 1, "missing.hdf5"),
        (vec!["train", "--algo", "nope", "--task", "hopper-medium-v2", "--dataset", "ok.npy"], 2, "unknown algorithm 'nope'"),
        (
            vec!["dataset", "generate", "--env", "hopper-random-v2", "--steps", "18446744073709551615", "--out", "x.hdf5"],
            1,
            "--steps 18446744073709551615 is outside",
        ),
        (vec!["dataset", "generate", "--env", "hopper-random-v2", "--steps", "10", "--out", "."], 1, "is a directory"),
        (vec!["dataset", "generate", "--env", "Hopper-v5", "--steps", "1", "--out", "x.hdf5"], 1, "--steps 1 is outside 2..="),
        (vec!["dataset", "generate", "--env", "antmaze-umaze-v2", "--steps", "1", "--out", "x.hdf5"], 1, "--steps 1 is outside 2..="),
        (vec!["quickstart", "--out", "qs", "--transitions", "1"], 1, "--transitions 1 is outside 2..="),
        (vec!["dataset", "generate", "--env", "Nope-v0", "--steps", "10", "--out", "x.hdf5"], 1, "Nope-v0"),
        (vec!["dataset", "generate", "--env", "cube-single-play-v0", "--episodes", "0", "--out", "c.npz"], 1, "--episodes"),
        (vec!["dataset", "info", "missing.npz"], 1, "missing.npz"),
        (vec!["dataset", "info", "corrupt.npz"], 1, "corrupt.npz"),
        (vec!["dataset", "info", "ok.npy", "--format", "nope"], 1, "--format nope"),
        (vec!["dataset", "info", "empty.hdf5"], 1, "empty.hdf5: not a dataset in D4RL's layout: missing observations, actions, rewards"),
        (vec!["dataset", "qlearning", "other.npz", "--out", "q.npz"], 1, "other.npz: not a dataset in OGBench's layout"),
        (vec!["dataset", "qlearning", "other.npz", "--out", "./other.npz"], 1, "--out ./other.npz is the input other.npz"),
        (vec!["dataset", "mix", "other.npz", "corrupt.npz", "--out", "corrupt.npz"], 1, "is the input corrupt.npz"),
        (vec!["dataset", "info", "."], 1, "is a folder but not a Minari dataset"),
        (vec!["train", "--algo", "bc", "--task", "hopper-medium-v2", "--dataset", "."], 1, "is a folder but not a Minari dataset"),
        (vec!["eval", "--policy", "ok.npy", "--env", "hopper-medum-v2"], 1, "did you mean 'hopper-medium-v2'?"),
        (vec!["dataset", "repack", "missing.npz", "out.npz", "--uncompressed"], 1, "missing.npz"),
        (vec!["dataset", "repack", "corrupt.npz", "out.npz", "--uncompressed"], 1, "corrupt.npz"),
        (vec!["dataset", "repack", "empty.hdf5", "out.npz"], 1, "repack rewrites .npz archives"),
        (vec!["dataset", "repack", "other.npz", "."], 1, "is a directory"),
        (
            vec!["train", "--algo", "bc", "--task", "hopper-medium-v2", "--dataset", "empty.hdf5"],
            1,
            "empty.hdf5: not a dataset in D4RL's layout: missing observations, actions, rewards, terminals (file has: no arrays)",
        ),
        (vec!["model", "--env", "Hopper-v5", "--out", "m.mjb"], 1, "not an OGBench manipulation or maze id"),
        (vec!["model", "--env", "cube-single-v0", "--out", "."], 1, "is a directory"),
        (vec!["sac", "--env", "Nope-v0", "--steps", "10", "--out", "sacrun"], 1, "Nope-v0"),
        (
            vec!["sac", "--env", "Hopper-v5", "--alpha", "0", "--steps", "10", "--out", "sacrun"],
            1,
            "--alpha`) = 0: the temperature must be",
        ),
        (vec!["sac", "--env", "Hopper-v5", "--alpha", "0.1", "--target-entropy", "-3", "--out", "sacrun"], 2, "cannot be used with"),
        (
            vec!["sac", "--env", "Hopper-v5", "--train-interval", "0", "--out", "sacrun"],
            1,
            "train_interval (`nspg sac --train-interval`) must be at least 1",
        ),
        (
            vec!["sac", "--env", "Hopper-v5", "--lr", "0", "--out", "sacrun"],
            1,
            "actor_lr (`nspg sac --lr`) = 0: must be a finite number > 0",
        ),
        (
            vec!["sac", "--env", "Hopper-v5", "--critic-hidden", "64,0", "--out", "sacrun"],
            1,
            "critic_hidden_dims[1] = 0: must be in 1..=65536",
        ),
    ];
    for (args, code, needle) in cases {
        let dir = tempfile::tempdir().expect("tempdir");
        inputs(dir.path());
        let before = tree(dir.path());
        let out = Command::new(env!("CARGO_BIN_EXE_nspg"))
            .args(&args)
            .current_dir(dir.path())
            .env("RUST_BACKTRACE", "0")
            .output()
            .expect("run nspg");
        let stderr = String::from_utf8_lossy(&out.stderr);
        let what = args.join(" ");
        assert_eq!(out.status.code(), Some(code), "nspg {what}: exit code; stderr:\n{stderr}");
        assert!(stderr.contains(needle), "nspg {what}: the message should name '{needle}':\n{stderr}");
        assert!(!stderr.contains("panicked"), "nspg {what} panicked:\n{stderr}");
        if let Some((head, causes)) = stderr.split_once("Caused by:") {
            for cause in causes.lines().map(|l| l.trim().trim_start_matches(|c: char| c.is_ascii_digit() || c == ':').trim()) {
                assert!(cause.is_empty() || !head.contains(cause), "nspg {what} says '{cause}' twice:\n{stderr}");
            }
        }
        assert_eq!(tree(dir.path()), before, "nspg {what} left files behind");
    }
}
