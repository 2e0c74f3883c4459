//! The Adroit pen through the binary: data generation, NSAC training with the paper's preset and
//! evaluation on D4RL's pen, the compiled model, and bad ids.

use std::process::Command;

fn nspg(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(args).env("RUST_BACKTRACE", "0").output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn pen_data_trains_nsac_with_the_papers_preset_and_evaluates_on_d4rls_pen() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = dir.path().join("pen.hdf5");
    let d = data.to_str().expect("utf8");
    let (code, _, err) = nspg(&["dataset", "generate", "--env", "pen-cloned-v1", "--steps", "400", "--seed", "1", "--out", d]);
    assert_eq!(code, 0, "{err}");
    let run = dir.path().join("run");
    let r = run.to_str().expect("utf8");
    let mut args = vec!["train", "--algo", "nsac", "--task", "pen-cloned-v1", "--dataset", d, "--steps", "4", "--out", r, "--quiet"];
    for s in ["agent.hidden_dims=[16,16]", "agent.num_critics=2", "train.batch_size=8", "train.eval_episodes=1", "train.eval_every=4"] {
        args.extend(["--set", s]);
    }
    let (code, out, err) = nspg(&args);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("summary JSON");
    assert!(summary["final_score"].as_f64().is_some_and(f64::is_finite), "{summary}");
    // The preset is the paper's Adroit row for pen-cloned-v1: lambda 1, eta 10, rho 0.
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml")).expect("config").parse().expect("toml");
    let agent = config["agent"].as_table().expect("[agent]");
    assert_eq!((agent["lambda"].as_float(), agent["eta"].as_float(), agent["rho"].as_float()), (Some(1.0), Some(10.0), Some(0.0)));
}

#[test]
fn the_pen_model_is_written_and_bad_pen_ids_are_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("pen.mjb");
    let (code, _, err) = nspg(&["model", "--env", "pen-human-v1", "--out", out.to_str().expect("utf8")]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("nq 30") && std::fs::metadata(&out).expect("written").len() > 1000, "{err}");
    let (code, _, err) = nspg(&["model", "--env", "pen-medium-v1", "--out", out.to_str().expect("utf8")]);
    assert_ne!(code, 0);
    assert!(err.contains("pen-{human,cloned,expert}-v1"), "{err}");
    let (code, _, err) = nspg(&["bench", "envs", "--env", "AdroitHandPen-v2"]);
    assert_ne!(code, 0);
    assert!(err.contains("AdroitHandPen[Sparse]-v1"), "{err}");
    let (code, _, err) = nspg(&[
        "rollout",
        "--env",
        "AdroitHandPen-v1",
        "--kwargs",
        "{\"reward_type\": \"shaped\"}",
        "--actions",
        "x.npy",
        "--out",
        "y.npz",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("reward_type") && err.contains("'dense' or 'sparse'"), "{err}");
}

#[test]
fn the_cloned_recipe_mixes_demos_and_a_cloned_policys_rollouts_and_trains() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |name: &str| dir.path().join(name).to_str().expect("utf8").to_string();
    let (demos, rollouts, mixed, bc) = (p("demos.hdf5"), p("rollouts.hdf5"), p("cloned.hdf5"), p("bc"));
    // Two 200-step "demonstrations", a BC policy on them, and three of its episodes.
    let (code, _, err) = nspg(&["dataset", "generate", "--env", "AdroitHandPen-v1", "--steps", "400", "--seed", "1", "--out", &demos]);
    assert_eq!(code, 0, "{err}");
    let mut train = vec!["train", "--algo", "bc", "--task", "pen-human-v1", "--dataset", &demos, "--steps", "4", "--out", &bc, "--quiet"];
    for s in ["agent.hidden_dims=[16,16]", "train.batch_size=8", "train.eval_episodes=1", "train.eval_every=4"] {
        train.extend(["--set", s]);
    }
    let (code, _, err) = nspg(&train);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) =
        nspg(&["dataset", "generate", "--env", "AdroitHandPen-v1", "--steps", "600", "--seed", "2", "--policy", &bc, "--out", &rollouts]);
    assert_eq!(code, 0, "{err}");
    // 50/50: the demos three times (1200 rows) and the rollouts twice (1200 rows).
    let recipe = "D4RL's cloned recipe at toy size";
    let (code, out, err) = nspg(&["dataset", "mix", &demos, &rollouts, "--repeat", "3,2", "--out", &mixed, "--recipe", recipe]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("summary JSON");
    assert_eq!(summary["rows"], 2400, "{summary}");
    let (a, b, m) = (
        nspg_datasets::read_arrays(std::path::Path::new(&demos)).expect("demos"),
        nspg_datasets::read_arrays(std::path::Path::new(&rollouts)).expect("rollouts"),
        nspg_datasets::read_arrays(std::path::Path::new(&mixed)).expect("mix"),
    );
    assert_eq!(m.keys().collect::<Vec<_>>(), a.keys().collect::<Vec<_>>(), "the mix keeps every array, infos/desired_orien included");
    let rows = |arrays: &std::collections::BTreeMap<String, nspg_datasets::Array>, key: &str, from: usize, to: usize| -> Vec<f64> {
        let v = arrays[key].to_f64();
        let width = v.len() / v.shape()[0];
        v.iter().copied().skip(from * width).take((to - from) * width).collect()
    };
    for key in ["observations", "actions", "rewards", "timeouts", "infos/qpos", "infos/desired_orien"] {
        assert_eq!(rows(&m, key, 800, 1200), rows(&a, key, 0, 400), "{key}: the third copy of the demos");
        assert_eq!(rows(&m, key, 1800, 2400), rows(&b, key, 0, 600), "{key}: the second copy of the rollouts");
    }
    let info = nspg_datasets::Dataset::open(std::path::Path::new(&mixed)).expect("open");
    assert_eq!(info.attrs.get("env_id").map(String::as_str), Some("AdroitHandPen-v1"));
    assert_eq!(info.attrs.get("recipe").map(String::as_str), Some(recipe));
    let behaviour = &info.attrs["behaviour"];
    assert!(behaviour.contains("3 x") && behaviour.contains("demos.hdf5") && behaviour.contains("policy:"), "{behaviour}");
    // Twelve whole episodes: no part's last episode runs into the next part.
    let t = info.qlearning().expect("transitions");
    assert_eq!(t.episode_ends.iter().filter(|&&e| e).count(), 12);
    train[6] = &mixed;
    let run2 = p("bc2");
    train[10] = &run2;
    let (code, _, err) = nspg(&train);
    assert_eq!(code, 0, "training on the mix: {err}");
    // Files of two envs, a --repeat of the wrong length, and a repeat of 0 are refused, writing nothing.
    let hopper = p("hopper.hdf5");
    let (code, _, err) = nspg(&["dataset", "generate", "--env", "Hopper-v5", "--steps", "50", "--out", &hopper]);
    assert_eq!(code, 0, "{err}");
    let bad = p("bad.hdf5");
    for (args, needle) in [
        (vec![demos.as_str(), hopper.as_str()], "recorded in Hopper-v5 but"),
        (vec![demos.as_str(), rollouts.as_str(), "--repeat", "2"], "--repeat has 1 values for 2 files"),
        (vec![demos.as_str(), rollouts.as_str(), "--repeat", "1,0"], "repeat 0"),
    ] {
        let mut full = vec!["dataset", "mix", "--out", bad.as_str()];
        full.extend(args);
        let (code, _, err) = nspg(&full);
        assert_eq!(code, 1, "{full:?}: {err}");
        assert!(err.contains(needle) && !err.contains("panicked"), "{full:?}: {err}");
        assert!(!std::path::Path::new(&bad).exists(), "{full:?} wrote {bad}");
    }
}

#[test]
fn the_committed_pen_policies_hold_and_turn_the_pen_better_than_a_still_hand() {
    // The hand held still scores about 1.3 and random actions about -1.3 (50 episodes each, as
    // behaviour/policies/README.md says); over 50 other episodes the snapshots averaged 26 and 67.
    for (name, floor) in [("pen-sac-partial", 8.0), ("pen-sac-300k", 25.0)] {
        let policy = format!("{}/../behaviour/policies/{name}", env!("CARGO_MANIFEST_DIR"));
        let (code, out, err) =
            nspg(&["eval", "--policy", &policy, "--env", "pen-expert-v1", "--episodes", "20", "--seed", "100", "--json"]);
        assert_eq!(code, 0, "{err}");
        let r: serde_json::Value = serde_json::from_str(&out).expect("eval JSON");
        let mean = r["mean"].as_f64().expect("mean");
        assert!(mean > floor, "{name}'s D4RL score over 20 episodes: {mean} ({r})");
        let best = r["scores"].as_array().expect("scores").iter().filter_map(serde_json::Value::as_f64).fold(f64::MIN, f64::max);
        assert!(best > 50.0, "{name}: at least one episode should turn the pen to its target and hold it: best {best}");
    }
}
