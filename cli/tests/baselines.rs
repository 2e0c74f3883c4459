//! ReBRAC, IQL and FQL through `nspg train` as a user runs them: a state and a pixel run of each
//! to the end (checkpoint, evaluation, final score, the run loaded back as a policy), resume
//! reproducing the uninterrupted run line for line, errors for out-of-range settings before any
//! run file exists, and a warning for a `--set` field the algorithm never reads.

use std::path::{Path, PathBuf};
use std::process::Command;

use nspg_agents::algo::agent::Algo;
use nspg_agents::config::resolve_config;
use nspg_agents::train::TrainOptions;

mod common;

const ALGOS: [&str; 3] = ["rebrac", "iql", "fql"];

/// libtorch's generator is process-global: the tests that train in this process take this lock,
/// so that the resume check's two runs draw the same numbers.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

fn nspg(args: &[String]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_nspg")).args(args).output().expect("run nspg");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn hopper_dataset(dir: &Path) -> PathBuf {
    let path = dir.join("hopper.hdf5");
    nspg_cli::cmd::quickstart::random_dataset("Hopper-v5", 400, 0, &path).expect("collect");
    path
}

/// Small networks for `algo` and a short run with two evaluations.
fn small_sets(algo: &str, steps: i64) -> Vec<String> {
    let mut s = vec![
        format!("agent.{algo}.hidden_dims=[32, 32]"),
        format!("train.steps={steps}"),
        "train.batch_size=16".into(),
        "train.eval_every=10".into(),
        "train.eval_episodes=2".into(),
        "train.final_window=20".into(),
        "train.log_every=1".into(),
        "train.checkpoint_every=10".into(),
        "train.cuda_if_available=false".into(),
        "train.threads=1".into(),
    ];
    if algo == "fql" {
        s.push("agent.fql.flow_steps=3".into());
    }
    s
}

fn train_args(algo: &str, data: &Path, out: &Path, sets: &[String]) -> Vec<String> {
    let mut a: Vec<String> = ["train", "--algo", algo, "--task", "Hopper-v5", "--dataset"].iter().map(|s| s.to_string()).collect();
    a.push(data.display().to_string());
    for s in sets {
        a.push("--set".into());
        a.push(s.clone());
    }
    a.extend(["--out".into(), out.display().to_string(), "--quiet".into()]);
    a
}

#[test]
fn each_baseline_trains_to_a_final_score_and_loads_back_as_a_policy() {
    // `load_policy` builds the agent in this process, which reseeds the generator.
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path());
    for algo in ALGOS {
        let run = dir.path().join(algo);
        let (code, out, err) = nspg(&train_args(algo, &data, &run, &small_sets(algo, 20)));
        assert_eq!(code, 0, "{algo}: {err}");
        let summary: serde_json::Value = serde_json::from_str(&out).expect("summary json");
        assert_eq!(summary["steps"], 20, "{algo}");
        assert!(summary["final_score"].as_f64().is_some_and(f64::is_finite), "{algo}: {summary}");
        for f in ["config.toml", "metrics.jsonl", "metrics.csv", "summary.json", "checkpoints/latest"] {
            assert!(run.join(f).exists(), "{algo}: {f} missing");
        }
        let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics");
        assert!(metrics.contains("losses/critic") && metrics.contains("stats/q_data") && metrics.contains("eval/score"), "{algo}");
        let policy = nspg_agents::checkpoint::load_policy(&run).expect("policy");
        assert_eq!((policy.config().algo.name(), policy.obs_dim(), policy.act_dim(), policy.steps_done()), (algo, 11, 3, 20));
        // `nspg eval` acts with the run's own rule.
        let (code, _, err) = nspg(&[
            "eval".into(),
            "--policy".into(),
            run.display().to_string(),
            "--env".into(),
            "Hopper-v5".into(),
            "--episodes".into(),
            "1".into(),
        ]);
        assert_eq!(code, 0, "{algo} eval: {err}");
    }
}

#[test]
fn resume_reproduces_each_baselines_uninterrupted_run() {
    let _guard = lock();
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path());
    for (algo, name) in [(Algo::Rebrac, "rebrac"), (Algo::Iql, "iql"), (Algo::Fql, "fql")] {
        let mut sets = small_sets(name, 30);
        sets.push(format!("train.dataset=\"{}\"", data.display()));
        if algo == Algo::Rebrac {
            sets.push("agent.rebrac.alpha_actor=0.1".into());
            sets.push("agent.rebrac.alpha_critic=0.1".into());
        }
        let cfg = resolve_config(algo, "Hopper-v5", None, &sets).expect("config");
        let full = dir.path().join(format!("full-{name}"));
        common::train(&cfg, &full, TrainOptions::default()).expect("full");
        let cut = dir.path().join(format!("cut-{name}"));
        // Stopped after an odd step: ReBRAC resumes in the middle of its actor's two-step cycle.
        common::train(&cfg, &cut, TrainOptions { stop_after: Some(21), ..Default::default() }).expect("killed");
        common::train(&cfg, &cut, TrainOptions { resume: true, ..Default::default() }).expect("resumed");
        let a = std::fs::read_to_string(full.join("metrics.jsonl")).expect("a");
        let b = std::fs::read_to_string(cut.join("metrics.jsonl")).expect("b");
        assert_eq!(a.lines().count(), b.lines().count(), "{name}");
        for (la, lb) in a.lines().zip(b.lines()) {
            assert_eq!(la, lb, "{name}: metrics differ after resume");
        }
    }
}

#[test]
fn out_of_range_settings_are_errors_before_any_run_file_and_unread_fields_are_warnings() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path());
    for (algo, set, field) in [
        ("fql", "agent.fql.alpha=-1", "agent.fql.alpha"),
        ("fql", "agent.fql.flow_steps=0", "agent.fql.flow_steps"),
        ("iql", "agent.iql.expectile=1.0", "agent.iql.expectile"),
        ("iql", "agent.iql.expectile=0", "agent.iql.expectile"),
        ("iql", "agent.iql.alpha=-0.5", "agent.iql.alpha"),
        ("rebrac", "agent.rebrac.actor_freq=0", "agent.rebrac.actor_freq"),
        ("rebrac", "agent.rebrac.alpha_actor=-1", "agent.rebrac.alpha_actor"),
        ("rebrac", "agent.rebrac.hidden_dims=[]", "agent.rebrac.hidden_dims"),
    ] {
        let run = dir.path().join(format!("bad-{algo}"));
        let mut sets = small_sets(algo, 5);
        sets.push(set.into());
        let (code, _, err) = nspg(&train_args(algo, &data, &run, &sets));
        assert_ne!(code, 0, "{set} must fail");
        assert!(err.contains(field) && !err.contains("panicked"), "{set}: {err}");
        assert!(!run.exists(), "{set}: no run folder may be written");
    }
    // α = 0 is valid (IQL: BC; FQL: no distillation), and a field IQL never reads is a warning.
    let run = dir.path().join("iql-bc");
    let mut sets = small_sets("iql", 2);
    sets.extend(["agent.iql.alpha=0".into(), "agent.lambda=3".into(), "train.eval_episodes=0".into()]);
    let (code, _, err) = nspg(&train_args("iql", &data, &run, &sets));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: --set agent.lambda: --algo iql never reads"), "{err}");
    assert!(!err.contains("agent.iql.alpha"), "a field IQL reads is no warning: {err}");
}

#[test]
fn each_baseline_trains_on_frames() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("pixels.hdf5");
    let kwargs = serde_json::json!({"obs_type": "pixels", "width": 64, "height": 64, "render_quality": "fast"});
    let args = nspg_behaviour::generate::GenerateConfig {
        env: "Hopper-v5".into(),
        kwargs,
        steps: Some(40),
        seed: 3,
        policy: None,
        noise: None,
        out: data.clone(),
        play: Default::default(),
    };
    nspg_behaviour::generate::generate(&args, &mut |_| {}).expect("pixel data");
    for algo in ALGOS {
        let run = dir.path().join(algo);
        let mut sets = small_sets(algo, 3);
        sets.extend([
            "agent.encoder=\"impala_small\"".into(),
            "train.frame_stack=3".into(),
            "train.p_aug=0.5".into(),
            "train.batch_size=4".into(),
            "train.eval_every=0".into(),
            "train.eval_episodes=1".into(),
            "train.reward_tune=\"none\"".into(),
        ]);
        let (code, out, err) = nspg(&train_args(algo, &data, &run, &sets));
        assert_eq!(code, 0, "{algo}: {err}");
        let summary: serde_json::Value = serde_json::from_str(&out).expect("summary json");
        assert_eq!(summary["evals"].as_array().map(Vec::len), Some(1), "{algo}: {summary}");
        let policy = nspg_agents::checkpoint::load_policy(&run).expect("policy");
        assert_eq!((policy.obs_shape(), policy.frame_stack()), (vec![64, 64, 9], 3), "{algo}");
    }
}
