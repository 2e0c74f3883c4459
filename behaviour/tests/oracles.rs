//! The scripted oracles and play-data generation (issue 12): the plan oracles solve the cube
//! and puzzle envs' evaluation tasks from fixed seeds, generated files have OGBench's layout,
//! and they depend on the seed only (not on the number of threads).

use std::collections::BTreeMap;

use nspg_behaviour::oracle::OracleNoise;
use nspg_behaviour::play::{PlayConfig, PlayDataset, generate_play, solve_task};
use nspg_datasets::Array;
use nspg_datasets::ogbench::{LoadOptions, load};
use nspg_envs::manipulation::make_manip;

/// Solves each of `env_id`'s five tasks from `episodes` fixed seeds; the number solved per task.
fn solved_per_task(env_id: &str, episodes: u64) -> Vec<u64> {
    let mut env = make_manip(env_id, &serde_json::Value::Null).expect("env");
    (1..=5)
        .map(|task| {
            let solved = (0..episodes)
                .filter(|&k| solve_task(&mut env, task, 1000 * task as u64 + k, OracleNoise::default()).expect("episode"))
                .count() as u64;
            eprintln!("{env_id} task {task}: solved {solved}/{episodes}");
            solved
        })
        .collect()
}

#[test]
fn cube_plan_oracle_solves_each_cube_single_task_in_80_percent_of_episodes() {
    for (task, solved) in solved_per_task("cube-single-v0", 10).into_iter().enumerate() {
        assert!(solved >= 8, "task {}: solved {solved}/10", task + 1);
    }
}

#[test]
fn cube_plan_oracle_reaches_every_goal_of_the_larger_scenes() {
    // Stacks are built from the bottom, a cube on another's goal (cube-double's swap) is parked
    // first, and the targets are the env's after `permute_blocks`.
    for id in ["cube-double-v0", "cube-triple-v0", "cube-quadruple-v0"] {
        for (task, solved) in solved_per_task(id, 2).into_iter().enumerate() {
            assert_eq!(solved, 2, "{id} task {}", task + 1);
        }
    }
}

#[test]
fn puzzle_oracle_solves_every_board_by_the_fewest_presses() {
    for id in ["puzzle-3x3-v0", "puzzle-4x4-v0", "puzzle-4x5-v0", "puzzle-4x6-v0"] {
        for (task, solved) in solved_per_task(id, 1).into_iter().enumerate() {
            assert_eq!(solved, 1, "{id} task {}", task + 1);
        }
    }
}

#[test]
fn scene_oracles_solve_every_task_unlocking_before_moving() {
    // The drawer is opened for a cube that goes in, the cube placed where the drawer carries it
    // to its target, the locks set last.
    for (task, solved) in solved_per_task("scene-v0", 3).into_iter().enumerate() {
        assert_eq!(solved, 3, "scene task {}", task + 1);
    }
}

fn small(dataset: &str, dir: &std::path::Path, threads: usize) -> PlayConfig {
    let mut cfg = PlayConfig::new(dataset, &dir.join(format!("{dataset}.npz")));
    cfg.episodes = 3;
    cfg.val_episodes = 1;
    cfg.episode_steps = 120;
    cfg.seed = 7;
    cfg.threads = threads;
    cfg
}

#[test]
fn play_files_have_ogbench_layout_and_do_not_depend_on_threads() {
    let d1 = tempfile::tempdir().expect("tempdir");
    let d2 = tempfile::tempdir().expect("tempdir");
    let mut calls = 0;
    let s1 = generate_play(&small("cube-single-play-v0", d1.path(), 1), &mut |_| calls += 1).expect("generate");
    assert_eq!(calls, 4);
    let s2 = generate_play(&small("cube-single-play-v0", d2.path(), 2), &mut |_| {}).expect("generate");
    for name in ["cube-single-play-v0.npz", "cube-single-play-v0-val.npz"] {
        let a = std::fs::read(d1.path().join(name)).expect("read");
        let b = std::fs::read(d2.path().join(name)).expect("read");
        assert!(a == b, "{name} differs between 1 and 2 threads");
    }
    assert_eq!((s1.train_rows, s1.val_rows), (360, 120));
    assert_eq!(s1.subgoals, s2.subgoals);
    assert!(s1.subgoals >= 4, "120 steps hold at least one ~90-step sub-goal per episode: {}", s1.subgoals);
    assert!(s1.oracle_success_rate > 0.5, "{s1:?}");
    let raw: BTreeMap<String, Array> = nspg_datasets::read_npz(&s1.train_path).expect("read");
    assert_eq!(raw["observations"].shape(), &[360, 28]);
    assert!(matches!(raw["observations"], Array::F32(_)));
    assert_eq!(raw["actions"].shape(), &[360, 5]);
    assert_eq!(raw["qpos"].shape(), &[360, 21]);
    assert_eq!(raw["qvel"].shape(), &[360, 20]);
    let Array::Bool(t) = &raw["terminals"] else { panic!("terminals dtype") };
    let ends: Vec<usize> = t.iter().enumerate().filter(|(_, x)| **x).map(|(i, _)| i).collect();
    assert_eq!(ends, vec![119, 239, 359]);
    let Array::F32(a) = &raw["actions"] else { panic!("actions dtype") };
    assert!(a.iter().all(|x| x.abs() <= 1.0));
    let ds = load(&s1.train_path, &LoadOptions { add_info: true, ..Default::default() }).expect("load");
    assert_eq!(ds.len(), 357);
    let comment = nspg_datasets::read_npz_comment(&s1.train_path).expect("comment");
    assert!(comment.contains("\"seed\":7") && comment.contains("cube-single-v0"), "{comment}");
    // A different seed gives different data.
    let d3 = tempfile::tempdir().expect("tempdir");
    let mut c = small("cube-single-play-v0", d3.path(), 2);
    c.seed = 8;
    generate_play(&c, &mut |_| {}).expect("generate");
    assert!(std::fs::read(d3.path().join("cube-single-play-v0.npz")).expect("read") != std::fs::read(&s1.train_path).expect("read"));
}

#[test]
fn puzzle_files_record_int64_button_states_that_the_oracle_changes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = generate_play(&small("puzzle-3x3-play-v0", dir.path(), 2), &mut |_| {}).expect("generate");
    let raw = nspg_datasets::read_npz(&s.train_path).expect("read");
    assert_eq!(raw["button_states"].shape(), &[360, 9]);
    assert!(matches!(raw["button_states"], Array::I64(_)));
    let Array::I64(b) = &raw["button_states"] else { panic!("dtype") };
    // The oracle presses buttons: the states change within episodes.
    let rows: Vec<Vec<i64>> = b.outer_iter().map(|r| r.iter().copied().collect()).collect();
    assert!(rows.windows(2).take(119).any(|w| w[0] != w[1]), "no button changed in the first episode");
    assert!(s.subgoals_succeeded > 0, "{s:?}");
}

#[test]
fn dataset_names_are_checked() {
    for bad in ["cube-single-v0", "cube-quintuple-play-v0", "cube-single-singletask-play-v0", "puzzle-3x3-expert-v0", "puzzle-5x5-play-v0"]
    {
        assert!(PlayDataset::parse(bad).is_err(), "{bad}");
    }
    // cube-octuple is an env, not a dataset OGBench publishes at this scale; it has no visual ids.
    let msg = PlayDataset::parse("cube-octuple-play-v0").expect_err("octuple").to_string();
    assert!(msg.contains("100M") && msg.contains("cube-octuple-v0"), "{msg}");
    assert!(PlayDataset::parse("visual-cube-octuple-noisy-v0").is_err());
    // Default sizes are OGBench's (data_gen_scripts/commands.sh).
    for (name, episodes) in [
        ("cube-single-play-v0", 1000),
        ("cube-triple-play-v0", 3000),
        ("visual-cube-quadruple-noisy-v0", 5000),
        ("puzzle-4x4-play-v0", 1000),
        ("puzzle-4x5-noisy-v0", 3000),
        ("puzzle-4x6-play-v0", 5000),
        ("scene-play-v0", 1000),
        ("visual-scene-noisy-v0", 1000),
    ] {
        let c = PlayConfig::new(name, std::path::Path::new("x.npz"));
        assert_eq!((c.episodes, c.val_episodes), (episodes, episodes / 10), "{name}");
        assert_eq!(PlayDataset::parse(name).expect("name").env_id, name.replace("-play-v0", "-v0").replace("-noisy-v0", "-v0"));
    }
    let d = PlayDataset::parse("visual-puzzle-4x4-noisy-v0").expect("name");
    assert!(d.visual && d.env_id == "visual-puzzle-4x4-v0");
}

#[test]
fn visual_play_data_is_uint8_frames_and_thread_independent() {
    // The cube and the scene (its frames show the drawer, window and locks; it records the
    // lock states as button_states).
    for dataset in ["visual-cube-single-play-v0", "visual-scene-play-v0"] {
        let d1 = tempfile::tempdir().expect("tempdir");
        let d2 = tempfile::tempdir().expect("tempdir");
        let mk = |dir: &std::path::Path, threads| {
            let mut c = small(dataset, dir, threads);
            c.episodes = 2;
            c.val_episodes = 1;
            c.episode_steps = 25;
            c
        };
        let s = generate_play(&mk(d1.path(), 1), &mut |_| {}).expect("generate");
        generate_play(&mk(d2.path(), 2), &mut |_| {}).expect("generate");
        for name in [format!("{dataset}.npz"), format!("{dataset}-val.npz")] {
            assert!(std::fs::read(d1.path().join(&name)).expect("read") == std::fs::read(d2.path().join(&name)).expect("read"), "{name}");
        }
        let raw = nspg_datasets::read_npz(&s.train_path).expect("read");
        let Array::U8(o) = &raw["observations"] else { panic!("{dataset}: observations dtype") };
        assert_eq!(o.shape(), &[50, 64, 64, 3], "{dataset}");
        // Frames change as the arm moves, and are not blank.
        assert!(o.iter().any(|&p| p > 0));
        let first: Vec<u8> = o.outer_iter().next().expect("row").iter().copied().collect();
        let last: Vec<u8> = o.outer_iter().nth(24).expect("row").iter().copied().collect();
        assert!(first != last, "{dataset}");
        let comment = nspg_datasets::read_npz_comment(&s.train_path).expect("comment");
        assert!(comment.contains("\"render_preset\":\"fast\""), "{comment}");
        if dataset.contains("scene") {
            let Array::I64(b) = &raw["button_states"] else { panic!("scene: button_states dtype") };
            assert_eq!(b.shape(), &[50, 2]);
            assert_eq!(raw["qpos"].shape(), &[50, 25], "the scene's qpos: arm, cube, buttons, drawer, window");
        }
    }
}

#[test]
fn singletask_loading_relabels_and_checks_the_env() {
    use nspg_behaviour::offline::load_singletask;
    let dir = tempfile::tempdir().expect("tempdir");
    let s = generate_play(&small("cube-single-play-v0", dir.path(), 2), &mut |_| {}).expect("generate");
    let d = load_singletask("cube-single-singletask-task2-v0", &s.train_path, false, false).expect("load");
    assert_eq!(d.train.len(), 357);
    assert_eq!(d.val.len(), 119);
    assert_eq!(d.train_labels.rewards.len(), 357);
    assert!(d.train_labels.rewards.iter().all(|&r| r == -1.0 || r == 0.0));
    assert!(d.train.info.is_empty());
    for (task, what) in [
        ("cube-double-singletask-task1-v0", "2-cube scene"),
        ("puzzle-3x3-singletask-task1-v0", "button_states"),
        ("visual-cube-single-singletask-task1-v0", "uint8"),
        ("cube-single-v0", "singletask"),
    ] {
        let e = load_singletask(task, &s.train_path, false, false).expect_err(task).to_string();
        assert!(e.contains(what), "{task}: {e}");
    }
}

#[test]
fn the_oracles_complete_most_subgoals_in_every_scene_size() {
    for (name, min_rate) in [
        ("cube-single-noisy-v0", 0.6),
        ("puzzle-3x3-noisy-v0", 0.8),
        ("cube-quadruple-noisy-v0", 0.5),
        ("puzzle-4x6-noisy-v0", 0.7),
        ("cube-triple-play-v0", 0.6),
        ("puzzle-4x5-play-v0", 0.7),
        ("scene-play-v0", 0.7),
        ("scene-noisy-v0", 0.7),
    ] {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut c = small(name, dir.path(), 2);
        c.episodes = 2;
        c.val_episodes = 0;
        c.episode_steps = 400;
        let s = generate_play(&c, &mut |_| {}).expect("generate");
        assert!(s.subgoals >= 3, "{name}: {s:?}");
        assert!(s.oracle_success_rate >= min_rate, "{name}: {s:?}");
        // Zero val episodes still give a readable val file of zero rows.
        let val = nspg_datasets::read_npz(&s.val_path).expect("val");
        assert_eq!(val["observations"].shape()[0], 0);
    }
}

#[test]
fn bad_requests_fail_before_collecting() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut c = small("cube-single-play-v0", dir.path(), 1);
    c.out = dir.path().to_path_buf();
    let e = generate_play(&c, &mut |_| {}).expect_err("directory").to_string();
    assert!(e.contains("is a directory"), "{e}");
    std::fs::create_dir(dir.path().join("x-val.npz")).expect("mkdir");
    c.out = dir.path().join("x.npz");
    let e = generate_play(&c, &mut |_| {}).expect_err("val directory").to_string();
    assert!(e.contains("x-val.npz") && !c.out.exists(), "{e}");
    let mut c = small("cube-single-play-v0", dir.path(), 1);
    c.noise.noise = f64::NAN;
    assert!(generate_play(&c, &mut |_| {}).expect_err("nan").to_string().contains("--noise"));
    c = small("cube-single-expert-v0", dir.path(), 1);
    assert!(generate_play(&c, &mut |_| {}).is_err());
}

#[test]
fn a_generated_file_replays_to_its_own_states() {
    // The benchmark's denominator: the env alone on the file's states. Replaying each episode
    // from its seed with the file's actions must reproduce the stored qpos row by row.
    let dir = tempfile::tempdir().expect("tempdir");
    for dataset in ["cube-single-play-v0", "puzzle-3x3-noisy-v0", "scene-play-v0"] {
        let mut cfg = small(dataset, dir.path(), 2);
        cfg.val_episodes = 0;
        let summary = generate_play(&cfg, &mut |_| {}).expect("generate");
        // The benchmark's in-run measure: the share of the workers' time inside the env's step.
        let share = summary.env_share();
        assert!(share > 0.0 && share <= 1.0 + 1e-9, "{dataset}: env share {share}");
        let rate = nspg_behaviour::play::replay_rate(&cfg, &cfg.out).expect("replay");
        assert!(rate.is_finite() && rate > 0.0, "{dataset}: {rate}");
        // Another seed's episodes start elsewhere: the check catches it.
        let other = PlayConfig { seed: cfg.seed + 1, ..cfg.clone() };
        let err = nspg_behaviour::play::replay_rate(&other, &cfg.out).expect_err("wrong seed");
        assert!(err.to_string().contains("row 0"), "{dataset}: {err}");
    }
}
