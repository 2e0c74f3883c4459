//! D4RL-style AntMaze datasets from outside: the layout, the relabelled rewards, starts and goals
//! of umaze/play/diverse, reproducibility from the seed, bad input, and a training run on the
//! data with the paper's AntMaze preset (networks made tiny). The goal-reaching ant here is a
//! SAC snapshot trained for a few hundred steps: these tests check the generator, not the ant.

use std::path::{Path, PathBuf};
use std::process::Command;

fn nspg(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).current_dir(dir).env("RUST_BACKTRACE", "0").args(args).output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A SAC snapshot of `env` trained for 300 steps.
fn snapshot(dir: &Path, env: &str) -> PathBuf {
    let out = dir.join(format!("sac-{env}"));
    let (code, _, err) = nspg(
        dir,
        &[
            "sac",
            "--env",
            env,
            "--steps",
            "300",
            "--learning-starts",
            "200",
            "--eval-every",
            "300",
            "--eval-episodes",
            "1",
            "--hidden",
            "16,16",
            "--threads",
            "1",
            "--out",
            out.to_str().expect("utf8"),
        ],
    );
    assert_eq!(code, 0, "{err}");
    out.join("policies/step-000000300")
}

fn arrays(path: &Path) -> std::collections::BTreeMap<String, nspg_datasets::Array> {
    nspg_datasets::read_hdf5(path).expect("read").arrays
}

fn f64s(a: &nspg_datasets::Array) -> Vec<f64> {
    match a {
        nspg_datasets::Array::F64(x) => x.iter().copied().collect(),
        nspg_datasets::Array::F32(x) => x.iter().map(|&v| f64::from(v)).collect(),
        nspg_datasets::Array::Bool(x) => x.iter().map(|&v| f64::from(u8::from(v))).collect(),
        other => panic!("unexpected dtype {}", other.dtype_name()),
    }
}

#[test]
fn antmaze_datasets_have_d4rls_layout_starts_goals_and_relabelled_rewards() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let ant = snapshot(dir, "online-ant-xy-v0");
    let a = ant.to_str().expect("utf8");
    for (env, file) in [("antmaze-umaze-v2", "u.hdf5"), ("antmaze-large-diverse-v0", "ld.hdf5"), ("antmaze-medium-play-v2", "mp.hdf5")] {
        let (code, out, err) =
            nspg(dir, &["dataset", "generate", "--env", env, "--policy", a, "--steps", "2100", "--seed", "5", "--out", file]);
        assert_eq!(code, 0, "{env}: {err}");
        let summary: serde_json::Value = serde_json::from_str(&out).expect("summary json");
        assert_eq!((summary["transitions"].as_u64(), summary["episodes"].as_u64()), (Some(2100), Some(3)), "{summary}");
        let m = arrays(&dir.join(file));
        let n = 2100;
        let shape = |k: &str| m[k].shape().to_vec();
        assert_eq!(shape("observations"), [n, 29]);
        assert_eq!(shape("actions"), [n, 8]);
        assert_eq!(shape("infos/goal"), [n, 2]);
        assert_eq!((shape("infos/qpos"), shape("infos/qvel")), (vec![n, 15], vec![n, 14]));
        let tout = f64s(&m["timeouts"]);
        let ends: Vec<usize> = (0..n).filter(|&i| tout[i] == 1.0).collect();
        assert_eq!(ends, [1000, 2001, 2099], "{env}: 1001-row episodes, the data's end");
        let obs = f64s(&m["observations"]);
        let qpos = f64s(&m["infos/qpos"]);
        let goal = f64s(&m["infos/goal"]);
        let (rew, term) = (f64s(&m["rewards"]), f64s(&m["terminals"]));
        assert_eq!(rew, term, "terminals are the relabelled rewards");
        let target: Vec<f64> =
            serde_json::from_str(&nspg_datasets::read_hdf5(&dir.join(file)).expect("read").attrs["eval_target"]).expect("target");
        for i in 0..n - 1 {
            if tout[i] == 1.0 {
                continue;
            }
            // r_t = 1[‖xy_{t+1} − target‖ ≤ 0.5], from the next row's state.
            let d = ((qpos[(i + 1) * 15] - target[0]).powi(2) + (qpos[(i + 1) * 15 + 1] - target[1]).powi(2)).sqrt();
            assert_eq!(rew[i], f64::from(u8::from(d <= 0.5)), "{env} row {i}");
            assert!((obs[i * 29] - qpos[i * 15]).abs() < 1e-5, "the observation's x is the state's");
        }
        let grid = nspg_behaviour::nav::Grid::new(nspg_behaviour::antmaze::parse_id(env).expect("id").0);
        for start in [0, 1001, 2002] {
            let xy = [qpos[start * 15], qpos[start * 15 + 1]];
            let g = [goal[start * 2], goal[start * 2 + 1]];
            if env == "antmaze-umaze-v2" {
                assert!(xy[0].abs() <= 0.1 && xy[1].abs() <= 0.1, "umaze starts at the origin: {xy:?}");
                // (the attribute is text; serde_json's float parsing can be one ulp off)
                assert!(
                    (g[0] - target[0]).abs() < 1e-12 && (g[1] - target[1]).abs() < 1e-12,
                    "umaze's goal is the eval goal: {g:?} vs {target:?}"
                );
            } else {
                let cell = grid.cell_of(xy, nspg_behaviour::nav::CellRule::D4rl).expect("start cell");
                assert!(grid.is_free(cell.0, cell.1), "{env}: start {xy:?} in a wall");
            }
            let gc = grid.cell_of(g, nspg_behaviour::nav::CellRule::D4rl).expect("goal cell");
            assert!(grid.is_free(gc.0, gc.1), "{env}: goal {g:?} in a wall");
            if env == "antmaze-medium-play-v2" {
                let play = nspg_behaviour::antmaze::play_cells(&grid);
                assert!(play.contains(&gc), "play goals are hand-picked cells: {gc:?} not in {play:?}");
            }
        }
    }
    // The same seed makes the same file; another seed another.
    let large_diverse = |seed: &str, out: &str| {
        let (code, _, err) = nspg(
            dir,
            &["dataset", "generate", "--env", "antmaze-large-diverse-v0", "--policy", a, "--steps", "2100", "--seed", seed, "--out", out],
        );
        assert_eq!(code, 0, "seed {seed}: {err}");
    };
    large_diverse("5", "again.hdf5");
    assert_eq!(arrays(&dir.join("ld.hdf5")), arrays(&dir.join("again.hdf5")));
    large_diverse("6", "other.hdf5");
    assert_ne!(arrays(&dir.join("ld.hdf5"))["infos/goal"], arrays(&dir.join("other.hdf5"))["infos/goal"]);

    // Without --policy: the committed ant, compiled in, named in the file.
    let (code, _, err) = nspg(dir, &["dataset", "generate", "--env", "antmaze-medium-play-v2", "--steps", "10", "--out", "b.hdf5"]);
    assert_eq!(code, 0, "{err}");
    let attrs = nspg_datasets::read_hdf5(&dir.join("b.hdf5")).expect("read").attrs;
    assert!(attrs["behaviour"].contains("policy:builtin ant-xy"), "{attrs:?}");
    // Bad input: a policy of another size, a maze that does not exist.
    let hopper = snapshot(dir, "Hopper-v5");
    let (code, _, err) = nspg(
        dir,
        &[
            "dataset",
            "generate",
            "--env",
            "antmaze-medium-play-v2",
            "--policy",
            hopper.to_str().expect("utf8"),
            "--steps",
            "10",
            "--out",
            "x.hdf5",
        ],
    );
    assert_ne!(code, 0);
    assert!(err.contains("takes 11 observations") && err.contains("takes 29"), "{err}");
    let (code, _, err) =
        nspg(dir, &["dataset", "generate", "--env", "antmaze-giant-play-v2", "--policy", a, "--steps", "10", "--out", "x.hdf5"]);
    assert_ne!(code, 0);
    assert!(err.contains("antmaze-giant-play-v2"), "{err}");
    assert!(!dir.join("x.hdf5").exists());

    // nspg train with the paper's AntMaze preset (tiny networks) on play data.
    let (code, _, err) = nspg(
        dir,
        &["dataset", "generate", "--env", "antmaze-large-play-v0", "--policy", a, "--steps", "1500", "--seed", "1", "--out", "lp.hdf5"],
    );
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = nspg(
        dir,
        &[
            "train",
            "--algo",
            "nsac",
            "--task",
            "antmaze-large-play-v0",
            "--dataset",
            "lp.hdf5",
            "--steps",
            "20",
            "--out",
            "run",
            "--set",
            "agent.hidden_dims=[16, 16]",
            "--set",
            "agent.num_critics=2",
            "--set",
            "agent.num_target_samples=2",
            "--set",
            "agent.eval_candidates=2",
            "--set",
            "train.batch_size=16",
            "--set",
            "train.eval_every=20",
            "--set",
            "train.eval_episodes=1",
            "--set",
            "train.final_window=20",
            "--set",
            "train.cuda_if_available=false",
            "--quiet",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("summary");
    assert_eq!(summary["steps"], 20);
    let cfg = std::fs::read_to_string(dir.join("run/config.toml")).expect("config");
    let preset =
        nspg_agents::config::resolve_config(nspg_agents::algo::agent::Algo::Nsac, "antmaze-large-play-v0", None, &[]).expect("preset");
    assert!(cfg.contains(&format!("lambda = {:?}", preset.agent.lambda)), "the preset's lambda is the run's:\n{cfg}");
}

#[test]
fn navigate_datasets_have_ogbenchs_layout_and_start_anywhere_free() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let ant = snapshot(dir, "online-ant-xy-v0");
    let a = ant.to_str().expect("utf8");
    let make_data = |seed: &str, out: &str| {
        nspg(
            dir,
            &[
                "dataset",
                "generate",
                "--env",
                "antmaze-large-navigate-v0",
                "--policy",
                a,
                "--episodes",
                "3",
                "--val-episodes",
                "1",
                "--episode-steps",
                "200",
                "--seed",
                seed,
                "--out",
                out,
            ],
        )
    };
    let (code, out, err) = make_data("4", "nav.npz");
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(summary["episodes"], serde_json::json!([3, 1]));
    let m = nspg_datasets::read_npz(&dir.join("nav.npz")).expect("read");
    let keys: Vec<&str> = m.keys().map(String::as_str).collect();
    assert_eq!(keys, ["actions", "observations", "qpos", "qvel", "terminals"]);
    assert_eq!((m["observations"].shape(), m["qpos"].shape(), m["qvel"].shape()), (&[600, 29][..], &[600, 15][..], &[600, 14][..]));
    assert_eq!(m["qpos"].dtype_name(), "float32");
    let term = f64s(&m["terminals"]);
    assert_eq!((0..600).filter(|&i| term[i] == 1.0).collect::<Vec<_>>(), [199, 399, 599]);
    let val = nspg_datasets::read_npz(&dir.join("nav-val.npz")).expect("val");
    assert_eq!(val["observations"].shape(), &[200, 29]);
    let qpos = f64s(&m["qpos"]);
    let grid = nspg_behaviour::nav::Grid::new(nspg_envs::maze::antmaze::Maze::Large);
    for start in [0, 200, 400] {
        let xy = [qpos[start * 15], qpos[start * 15 + 1]];
        let c = grid.cell_of(xy, nspg_behaviour::nav::CellRule::Nearest).expect("cell");
        assert!(grid.is_free(c.0, c.1), "start {xy:?} in a wall");
    }
    let (code, _, err) = make_data("4", "again.npz");
    assert_eq!(code, 0, "{err}");
    assert_eq!(m, nspg_datasets::read_npz(&dir.join("again.npz")).expect("again"), "the same seed makes the same file");
    // OGBench's combined name trains a singletask agent on the data, relabelled at task 1's goal.
    let (code, out, err) = nspg(
        dir,
        &[
            "train",
            "--algo",
            "bc",
            "--task",
            "antmaze-large-navigate-singletask-task1-v0",
            "--dataset",
            "nav.npz",
            "--steps",
            "10",
            "--out",
            "run",
            "--set",
            "agent.hidden_dims=[16]",
            "--set",
            "train.batch_size=8",
            "--set",
            "train.eval_every=10",
            "--set",
            "train.eval_episodes=1",
            "--set",
            "train.final_window=10",
            "--set",
            "train.cuda_if_available=false",
            "--quiet",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).expect("summary");
    assert_eq!(s["steps"], 10);
    let cfg = std::fs::read_to_string(dir.join("run/config.toml")).expect("config");
    assert!(cfg.contains("task = \"antmaze-large-singletask-task1-v0\""), "{cfg}");
    let (code, _, err) = make_data("4", "nav.hdf5");
    assert_ne!(code, 0);
    assert!(err.contains(".npz"), "{err}");
}

#[test]
fn reach_reports_each_mazes_share_of_reached_goals_reproducibly() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let ant = snapshot(dir, "online-ant-xy-v0");
    let a = ant.to_str().expect("utf8");
    let run = |seed: &str| {
        let (code, out, err) = nspg(dir, &["dataset", "reach", "--policy", a, "--maze", "umaze,large", "--episodes", "3", "--seed", seed]);
        assert_eq!(code, 0, "{err}");
        out
    };
    let out = run("4");
    let rows: Vec<serde_json::Value> = out.lines().map(|l| serde_json::from_str(l).expect("json line")).collect();
    assert_eq!(rows.len(), 2, "{out}");
    for (r, (maze, env, limit)) in
        rows.iter().zip([("umaze", "antmaze-umaze-diverse-v2", 700), ("large", "antmaze-large-diverse-v2", 1000)])
    {
        assert_eq!((r["maze"].as_str(), r["env"].as_str(), r["time_limit"].as_u64()), (Some(maze), Some(env), Some(limit)), "{r}");
        let (n, k) = (r["episodes"].as_u64().expect("episodes"), r["reached"].as_u64().expect("reached"));
        assert_eq!(n, 3);
        assert!(k <= n);
        assert!((r["rate"].as_f64().expect("rate") - k as f64 / n as f64).abs() < 1e-12, "{r}");
        assert_eq!(r["mean_steps_to_goal"].is_null(), k == 0, "{r}");
        assert!(r["steps_per_s"].as_f64().expect("speed") > 0.0);
    }
    for r in &rows {
        assert_eq!(r["navigation"], "d4rl", "{r}");
    }
    let (code, out_og, err) =
        nspg(dir, &["dataset", "reach", "--policy", a, "--maze", "umaze", "--episodes", "3", "--seed", "4", "--navigator", "ogbench"]);
    assert_eq!(code, 0, "{err}");
    let og: serde_json::Value = serde_json::from_str(out_og.trim()).expect("json");
    assert_eq!((og["navigation"].as_str(), og["episodes"].as_u64()), (Some("ogbench"), Some(3)), "{og}");
    let strip = |s: &str| s.lines().map(|l| l.split("\"steps_per_s\"").next().unwrap_or("").to_string()).collect::<Vec<_>>();
    assert_eq!(strip(&run("4")), strip(&out), "the same seed runs the same episodes");
    for (args, want) in [
        (vec!["--maze", "huge"], "unknown maze 'huge'"),
        (vec!["--maze", "giant"], "maze 'giant' has no D4RL env"),
        (vec!["--episodes", "0"], "--episodes must be at least 1"),
        (vec!["--noise", "nan"], "--noise must be a finite number"),
        (vec!["--navigator", "bfs"], "invalid value 'bfs'"),
    ] {
        let mut full = vec!["dataset", "reach", "--policy", a];
        full.extend(args);
        let (code, _, err) = nspg(dir, &full);
        assert_ne!(code, 0);
        assert!(err.contains(want), "{err}");
    }
    let hopper = snapshot(dir, "Hopper-v5");
    let (code, _, err) = nspg(dir, &["dataset", "reach", "--policy", hopper.to_str().expect("utf8")]);
    assert_ne!(code, 0);
    assert!(err.contains("takes 11 observations and gives 3 actions"), "{err}");
    // The generation benchmark: both generators beside their env, one episode each.
    let (code, out, err) = nspg(dir, &["bench", "antmaze", "--policy", a, "--steps", "1001", "--repeats", "1"]);
    assert_eq!(code, 0, "{err}");
    let rows: Vec<Vec<&str>> = out.lines().skip(2).map(|l| l.split('|').map(str::trim).collect()).collect();
    assert_eq!(
        rows.iter().map(|r| r[1]).collect::<Vec<_>>(),
        ["antmaze-medium-diverse-v2", "antmaze-medium-navigate-v0", "pointmaze-medium-navigate-v0"],
        "{out}"
    );
    for r in &rows {
        let (env, generate, ratio): (f64, f64, f64) =
            (r[3].parse().expect("env"), r[4].parse().expect("gen"), r[5].parse().expect("ratio"));
        assert!(env > 0.0 && generate > 0.0 && (ratio - generate / env).abs() < 0.02, "{out}");
    }
    assert_eq!(
        std::fs::read_dir(dir)
            .expect("dir")
            .filter(|e| e.as_ref().is_ok_and(|e| e.path().extension().is_some_and(|x| x == "npz" || x == "hdf5")))
            .count(),
        0,
        "the benchmark leaves no files here"
    );
    let (code, _, err) = nspg(dir, &["bench", "antmaze", "--policy", a, "--steps", "10"]);
    assert_ne!(code, 0);
    assert!(err.contains("at least one episode"), "{err}");
    // With a humanoid and a dribbler (untrained snapshots of the right shapes: only the speed
    // is measured), the HumanoidMaze and AntSoccer generators get their rows; a policy of the
    // wrong shape is an error naming it.
    let humanoid = snapshot(dir, "online-humanoid-xy-v0");
    let dribbler = snapshot(dir, "online-antball-v0");
    let (h, d) = (humanoid.to_str().expect("utf8"), dribbler.to_str().expect("utf8"));
    let (code, out, err) =
        nspg(dir, &["bench", "antmaze", "--policy", a, "--humanoid-policy", h, "--dribbler", d, "--steps", "1001", "--repeats", "1"]);
    assert_eq!(code, 0, "{err}");
    let rows: Vec<Vec<&str>> = out.lines().skip(2).map(|l| l.split('|').map(str::trim).collect()).collect();
    assert_eq!(
        rows.iter().map(|r| r[1]).collect::<Vec<_>>()[3..],
        ["humanoidmaze-medium-navigate-v0", "antsoccer-arena-navigate-v0"],
        "{out}"
    );
    for r in &rows[3..] {
        let (env, generate): (f64, f64) = (r[3].parse().expect("env"), r[4].parse().expect("gen"));
        assert!(env > 0.0 && generate > 0.0, "{out}");
    }
    let (code, _, err) = nspg(dir, &["bench", "antmaze", "--policy", a, "--dribbler", h, "--steps", "1001", "--repeats", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("the dribbler takes 42"), "{err}");
}

/// The committed ant (compiled in, no --policy) reaches most random goals: the figures of its
/// README on fewer episodes, with a margin below the measured shares for other CPUs' rounding.
#[test]
fn the_committed_ant_reaches_most_random_goals() {
    let tmp = tempfile::tempdir().expect("tmp");
    for (navigator, maze, at_least) in [("ogbench", "umaze", 0.85), ("ogbench", "medium", 0.75), ("d4rl", "umaze", 0.7)] {
        let (code, out, err) =
            nspg(tmp.path(), &["dataset", "reach", "--maze", maze, "--episodes", "20", "--seed", "0", "--navigator", navigator]);
        assert_eq!(code, 0, "{err}");
        let r: serde_json::Value = serde_json::from_str(out.trim()).expect("json");
        assert!(r["rate"].as_f64().expect("rate") >= at_least, "{navigator} {maze}: {r}");
    }
}

#[test]
fn point_maze_data_follows_ogbenchs_recipes_and_trains_a_singletask_agent() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let generate = |env: &str, extra: &[&str], out: &str| {
        let mut args = vec!["dataset", "generate", "--env", env, "--episodes", "2", "--val-episodes", "1", "--episode-steps", "400"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out]);
        nspg(dir, &args)
    };
    let (code, out, err) = generate("pointmaze-teleport-navigate-v0", &["--seed", "3"], "tp.npz");
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!((summary["episodes"].clone(), summary["noise"].clone()), (serde_json::json!([2, 1]), serde_json::json!(0.5)));
    let m = nspg_datasets::read_npz(&dir.join("tp.npz")).expect("read");
    assert_eq!((m["observations"].shape(), m["qpos"].shape(), m["actions"].shape()), (&[800, 2][..], &[800, 2][..], &[800, 2][..]));
    // The stitch recipe: short episodes whose goal lies four cells from the start.
    let (code, out, err) = generate("pointmaze-medium-stitch-v0", &[], "st.npz");
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert!(s["goals_reached"].as_u64().expect("reached") >= 1, "the point reaches a goal four cells away in 400 steps: {s}");
    // Bad input: a policy for the point, a dataset OGBench does not publish.
    let (code, _, err) = generate("pointmaze-large-navigate-v0", &["--policy", "nowhere"], "x.npz");
    assert!(code != 0 && err.contains("takes no --policy"), "{err}");
    let (code, _, err) = generate("pointmaze-large-explore-v0", &[], "x.npz");
    assert!(code != 0 && err.contains("not an OGBench maze dataset") && err.contains("antmaze-teleport-explore-v0"), "{err}");
    assert!(!dir.join("x.npz").exists(), "a refused generation writes nothing");
    // OGBench's combined name trains on the teleport data, relabelled at task 1's goal (7, 1).
    let (code, out, err) = nspg(
        dir,
        &[
            "train",
            "--algo",
            "bc",
            "--task",
            "pointmaze-teleport-navigate-singletask-task1-v0",
            "--dataset",
            "tp.npz",
            "--steps",
            "10",
            "--out",
            "run",
            "--set",
            "agent.hidden_dims=[16]",
            "--set",
            "train.batch_size=8",
            "--set",
            "train.eval_every=10",
            "--set",
            "train.eval_episodes=1",
            "--set",
            "train.final_window=10",
            "--set",
            "train.cuda_if_available=false",
            "--quiet",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).expect("summary");
    assert_eq!(s["steps"], 10);
    let cfg = std::fs::read_to_string(dir.join("run/config.toml")).expect("config");
    assert!(cfg.contains("task = \"pointmaze-teleport-singletask-task1-v0\""), "{cfg}");
}

#[test]
fn humanoid_maze_data_is_driven_by_a_directional_humanoid_and_wrong_policies_are_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let humanoid = snapshot(dir, "online-humanoid-xy-v0");
    let h = humanoid.to_str().expect("utf8");
    let generate = |env: &str, extra: &[&str], out: &str| {
        let mut args = vec!["dataset", "generate", "--env", env, "--episodes", "2", "--val-episodes", "1", "--episode-steps", "40"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out]);
        nspg(dir, &args)
    };
    let (code, out, err) = generate("humanoidmaze-medium-navigate-v0", &["--policy", h], "hm.npz");
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(summary["noise"], serde_json::json!(0.2), "{summary}");
    let m = nspg_datasets::read_npz(&dir.join("hm.npz")).expect("read");
    assert_eq!(
        (m["observations"].shape(), m["actions"].shape(), m["qpos"].shape(), m["qvel"].shape()),
        (&[80, 69][..], &[80, 21][..], &[80, 28][..], &[80, 27][..])
    );
    // Each row's observation is the env's at the row's state (x, y first, qvel last).
    let (obs, qpos, qvel) = (f64s(&m["observations"]), f64s(&m["qpos"]), f64s(&m["qvel"]));
    for r in [0, 39, 40, 79] {
        assert_eq!(obs[r * 69..r * 69 + 2], qpos[r * 28..r * 28 + 2], "row {r}");
        assert_eq!(obs[r * 69 + 42..r * 69 + 69], qvel[r * 27..r * 27 + 27], "row {r}");
    }
    // The visual humanoid records frames; its expert reads the state observation.
    let (code, _, err) =
        generate("visual-humanoidmaze-medium-stitch-v0", &["--policy", h, "--kwargs", r#"{"render_quality": "fast"}"#], "v.npz");
    assert_eq!(code, 0, "{err}");
    let v = nspg_datasets::read_npz(&dir.join("v.npz")).expect("read");
    assert_eq!((v["observations"].shape(), v["actions"].shape()), (&[80, 64, 64, 3][..], &[80, 21][..]));
    // Bad input: no policy, the ant's policy for the humanoid, the humanoid's for the ant.
    let (code, _, err) = generate("humanoidmaze-large-navigate-v0", &[], "x.npz");
    assert!(code != 0 && err.contains("needs --policy") && err.contains("online-humanoid-xy-v0"), "{err}");
    let ant = snapshot(dir, "online-ant-xy-v0");
    let (code, _, err) = generate("humanoidmaze-giant-stitch-v0", &["--policy", ant.to_str().expect("utf8")], "x.npz");
    assert!(code != 0 && err.contains("takes 29 observations") && err.contains("takes 69"), "{err}");
    let (code, _, err) = generate("antmaze-medium-navigate-v0", &["--policy", h], "x.npz");
    assert!(code != 0 && err.contains("takes 69 observations") && err.contains("ant takes 29"), "{err}");
    let (code, _, err) = generate("humanoidmaze-teleport-navigate-v0", &["--policy", h], "x.npz");
    assert!(code != 0 && err.contains("not an OGBench maze dataset"), "{err}");
    assert!(!dir.join("x.npz").exists(), "a refused generation writes nothing");
}

#[test]
fn antsoccer_data_walks_to_the_ball_and_dribbles_it_and_wrong_policies_are_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let dribbler = snapshot(dir, "online-antball-v0");
    let d = dribbler.to_str().expect("utf8");
    let generate = |env: &str, extra: &[&str], out: &str| {
        let mut args = vec!["dataset", "generate", "--env", env, "--episodes", "2", "--val-episodes", "1", "--episode-steps", "200"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out]);
        nspg(dir, &args)
    };
    for (name, kind) in [("antsoccer-arena-navigate-v0", "navigate"), ("antsoccer-medium-stitch-v0", "stitch")] {
        let (code, out, err) = generate(name, &["--policy", d, "--seed", "2"], "s.npz");
        assert_eq!(code, 0, "{name}: {err}");
        let summary: serde_json::Value = serde_json::from_str(&out).expect("json");
        assert!(summary["behaviour"].as_str().is_some_and(|b| b.contains("walk:builtin") && b.contains("dribble:")), "{summary}");
        let m = nspg_datasets::read_npz(&dir.join("s.npz")).expect("read");
        assert_eq!(
            (m["observations"].shape(), m["actions"].shape(), m["qpos"].shape(), m["qvel"].shape()),
            (&[400, 42][..], &[400, 8][..], &[400, 22][..], &[400, 20][..]),
            "{name}"
        );
        let (obs, qpos) = (f64s(&m["observations"]), f64s(&m["qpos"]));
        for r in [0, 199, 200, 399] {
            assert_eq!(obs[r * 42..r * 42 + 22], qpos[r * 22..r * 22 + 22], "{name} row {r}: the observation starts with qpos");
        }
        let comment = nspg_datasets::read_npz_comment(&dir.join("s.npz")).expect("comment");
        assert!(comment.contains(&format!("\"dataset_type\":\"{kind}\"")), "{comment}");
        std::fs::remove_file(dir.join("s.npz")).expect("rm");
        std::fs::remove_file(dir.join("s-val.npz")).expect("rm");
    }
    let (code, _, err) = generate("antsoccer-medium-navigate-v0", &[], "x.npz");
    assert!(code != 0 && err.contains("needs --policy") && err.contains("online-antball-v0"), "{err}");
    let ant = snapshot(dir, "online-ant-xy-v0");
    let (code, _, err) = generate("antsoccer-arena-stitch-v0", &["--policy", ant.to_str().expect("utf8")], "x.npz");
    assert!(code != 0 && err.contains("takes 29 observations") && err.contains("dribbler takes 42"), "{err}");
    let (code, _, err) = generate("antsoccer-giant-navigate-v0", &["--policy", d], "x.npz");
    assert!(code != 0 && err.contains("not an OGBench AntSoccer dataset") && err.contains("antsoccer-medium-stitch-v0"), "{err}");
    assert!(!dir.join("x.npz").exists(), "a refused generation writes nothing");
}
