//! OGBench end to end: play data made by the scripted oracles (`nspg dataset generate --env
//! cube-single-play-v0`), then `nspg train --task …-play-singletask-task1-v0` on it, which
//! resolves the env, relabels the data with the task's reward and reports OGBench's success rate.

use std::path::{Path, PathBuf};

use nspg_agents::algo::agent::Algo;
use nspg_agents::config::resolve_config;
use nspg_agents::train::TrainOptions;

mod common;
use common::train;
use nspg_behaviour::generate::{GenerateConfig, PlayOptions, generate_play, is_play_dataset};

fn play(dir: &Path, name: &str, episodes: usize, steps: usize) -> PathBuf {
    let out = dir.join(format!("{name}.npz"));
    assert!(is_play_dataset(name));
    let args = GenerateConfig {
        env: name.into(),
        kwargs: serde_json::Value::Null,
        steps: None,
        seed: 5,
        policy: None,
        noise: None,
        out: out.clone(),
        play: PlayOptions {
            episodes: Some(episodes),
            val_episodes: Some(1),
            episode_steps: Some(steps),
            threads: Some(2),
            ..Default::default()
        },
    };
    let s = generate_play(&args, &mut |_| {}).expect("play data");
    assert_eq!((s.train_rows, s.val_rows), (episodes * steps, steps));
    assert!(out.exists() && dir.join(format!("{name}-val.npz")).exists());
    out
}

fn tiny(task: &str, data: &Path, pixels: bool) -> nspg_agents::config::RunConfig {
    let mut sets: Vec<String> = [
        "agent.hidden_dims=[32, 32]",
        "agent.num_critics=2",
        "agent.num_target_samples=2",
        "agent.eval_candidates=2",
        "train.steps=3",
        "train.batch_size=8",
        "train.eval_episodes=1",
        "train.cuda_if_available=false",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.push(format!("train.dataset=\"{}\"", data.display()));
    if !pixels {
        sets.extend(["agent.encoder=\"none\"".to_string(), "train.frame_stack=1".into(), "train.p_aug=0.0".into()]);
    }
    resolve_config(Algo::Nsac, task, None, &sets).expect("config")
}

#[test]
fn state_play_data_trains_a_singletask_agent_with_ogbench_success() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = play(dir.path(), "cube-single-play-v0", 2, 51);
    let run = dir.path().join("run");
    let cfg = tiny("cube-single-play-singletask-task2-v0", &data, false);
    assert_eq!(cfg.train.task, "cube-single-singletask-task2-v0");
    let s = train(&cfg, &run, TrainOptions::default()).expect("train");
    assert_eq!(s.evals.len(), 1);
    // Success rate ×100: an untrained agent scores 0 or 100 on one episode, never a return.
    assert!(s.evals[0].1 == 0.0 || s.evals[0].1 == 100.0, "{:?}", s.evals);
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics");
    assert!(metrics.contains("eval/success"), "{metrics}");
    // Relabelled rewards are in {-1, 0} for one cube, so the critic's targets are small.
    assert!(s.last_metrics["stats/target_mean"].abs() < 5.0, "{:?}", s.last_metrics);

    // `nspg eval` on the run: its task by default (one fixed task), success ×100 per episode;
    // on the goal-conditioned id, OGBench's five evaluation tasks (or those asked for).
    let eval = |env: Option<&str>, tasks: Option<Vec<usize>>| {
        nspg_cli::cmd::eval::evaluate_policy(&nspg_cli::cmd::eval::EvalArgs {
            policy: run.clone(),
            env: env.map(str::to_string),
            env_kwargs: None,
            episodes: 2,
            seed: 3,
            tasks,
            candidates: None,
            video: None,
            json: false,
            threads: None,
        })
    };
    let r = eval(None, None).expect("eval the run");
    assert_eq!(
        (r.env.as_str(), r.protocol, r.episodes),
        ("cube-single-singletask-task2-v0", nspg_cli::cmd::eval::Protocol::SuccessRate, 2)
    );
    assert_eq!(r.tasks.len(), 1);
    assert!(r.scores.iter().all(|s| *s == 0.0 || *s == 100.0), "{:?}", r.scores);
    let r = eval(Some("cube-single-v0"), None).expect("eval over the five tasks");
    assert_eq!(r.tasks.iter().map(|t| t.task).collect::<Vec<_>>(), (1..=5).map(Some).collect::<Vec<_>>());
    assert_eq!(r.episodes, 10);
    let r = eval(Some("cube-single-v0"), Some(vec![4, 2])).expect("eval two tasks");
    assert_eq!(r.tasks.iter().map(|t| t.task).collect::<Vec<_>>(), vec![Some(4), Some(2)]);
    let e = format!("{:#}", eval(Some("cube-single-v0"), Some(vec![9])).expect_err("task 9"));
    assert!(e.contains("task_id") && e.contains('9'), "{e}");
    let e = format!("{:#}", eval(None, Some(vec![1])).expect_err("a singletask id fixes its task"));
    assert!(e.contains("singletask"), "{e}");

    // Play data has no rewards: a task that is not singletask is an error naming the fix.
    let cfg = tiny("cube-single-v0", &data, false);
    let e = format!("{:#}", train(&cfg, &dir.path().join("r2"), TrainOptions::default()).expect_err("no task"));
    assert!(e.contains("such as cube-single-play-singletask-task1-v0"), "{e}");
    // OGBench data for a D4RL task: the recorded env's family is named, never a D4RL id with a
    // singletask suffix.
    let mut cfg = tiny("cube-single-v0", &data, false);
    cfg.train.task = "hopper-medium-v2".into();
    let e = format!("{:#}", train(&cfg, &dir.path().join("r2"), TrainOptions::default()).expect_err("a D4RL task"));
    assert!(e.contains("recorded in 'cube-single-v0' (cube-single)") && !e.contains("hopper-medium-v2-singletask"), "{e}");
    // A pixel agent on state data is refused by the loader.
    let cfg = tiny("cube-single-play-singletask-task1-v0", &data, true);
    let mut cfg = cfg;
    cfg.agent.encoder = nspg_agents::nn::encoder::EncoderKind::ImpalaSmall;
    assert!(train(&cfg, &dir.path().join("r3"), TrainOptions::default()).is_err());
}

#[test]
fn visual_play_data_trains_the_pixel_agent_with_the_files_render_preset() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = play(dir.path(), "visual-cube-single-play-v0", 2, 31);
    let run = dir.path().join("run");
    let cfg = tiny("visual-cube-single-play-singletask-task1-v0", &data, true);
    assert_eq!(cfg.agent.encoder, nspg_agents::nn::encoder::EncoderKind::ImpalaSmall);
    let s = train(&cfg, &run, TrainOptions::default()).expect("visual train");
    assert_eq!(s.evals.len(), 1);
    let written = std::fs::read_to_string(run.join("config.toml")).expect("config");
    assert!(written.contains("render_quality = \"fast\""), "{written}");
    let policy = nspg_agents::checkpoint::load_policy(&run).expect("policy");
    assert_eq!(policy.obs_shape(), vec![64, 64, 9]);
    // The same file stored uncompressed (`nspg dataset repack --uncompressed`) trains from frames
    // mapped from disk (the batches are the read ones': agents' pixel unit tests; the losses are
    // not compared here, as torch's global generator is shared with the tests beside this one).
    let plain = dir.path().join("plain").join("visual-cube-single-play-v0.npz");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_nspg"))
        .args(["dataset", "repack"])
        .args([&data, &plain])
        .arg("--uncompressed")
        .output()
        .expect("nspg");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ds = nspg_datasets::Dataset::open_for_training(&plain).expect("open");
    assert!(ds.mapped.contains_key("observations"), "uncompressed frames are mapped");
    let mut cfg2 = cfg.clone();
    cfg2.train.dataset = plain.clone();
    let s2 = train(&cfg2, &dir.path().join("run2"), TrainOptions::default()).expect("mapped train");
    assert_eq!(s2.evals.len(), s.evals.len());
    assert_eq!(s2.steps, s.steps);
    assert!(s2.last_metrics.values().all(|v| v.is_finite()), "{:?}", s2.last_metrics);
}

#[test]
fn visual_antmaze_data_trains_the_pixel_agent_with_the_files_render_preset() {
    // OGBench's visual-antmaze navigate recipe with the committed ant, rendered with the fast preset.
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("visual-antmaze-medium-navigate-v0.npz");
    let args = GenerateConfig {
        env: "visual-antmaze-medium-navigate-v0".into(),
        kwargs: serde_json::json!({"render_quality": "fast"}),
        steps: None,
        seed: 1,
        policy: None,
        noise: None,
        out: data.clone(),
        play: PlayOptions { episodes: Some(2), val_episodes: Some(1), episode_steps: Some(30), ..Default::default() },
    };
    let s = nspg_behaviour::locomaze::generate_locomaze(&args).expect("visual maze data");
    assert_eq!(s.episodes, (2, 1));
    let mut sets: Vec<String> = [
        "agent.hidden_dims=[16]",
        "agent.encoder=\"impala_small\"",
        "train.frame_stack=1",
        "train.steps=2",
        "train.batch_size=4",
        "train.eval_episodes=1",
        "train.cuda_if_available=false",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.push(format!("train.dataset=\"{}\"", data.display()));
    let cfg = resolve_config(Algo::Bc, "visual-antmaze-medium-navigate-singletask-task1-v0", None, &sets).expect("config");
    assert_eq!(cfg.train.task, "visual-antmaze-medium-singletask-task1-v0");
    let run = dir.path().join("run");
    let s = train(&cfg, &run, TrainOptions::default()).expect("visual maze train");
    assert_eq!(s.evals.len(), 1);
    let written = std::fs::read_to_string(run.join("config.toml")).expect("config");
    assert!(written.contains("render_quality = \"fast\""), "the file's preset is the evaluation's:\n{written}");
}
