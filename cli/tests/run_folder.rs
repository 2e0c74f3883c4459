//! A run folder is never destroyed by accident: a fresh `train` into an existing run is refused,
//! `--force` replaces it only after the new run's first checkpoint, `checkpoints/latest` must
//! name a checkpoint inside the folder, and bad config values are errors naming the field before
//! any folder is touched.

use std::path::Path;

use nspg_agents::algo::agent::Algo;
use nspg_agents::checkpoint::load_policy;
use nspg_agents::config::{RunConfig, resolve_config};
use nspg_agents::train::TrainOptions;

mod common;
use common::train;

static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

fn config(dataset: &Path, steps: i64, extra: &[&str]) -> anyhow::Result<RunConfig> {
    let mut sets = vec![
        "agent.hidden_dims=[16, 16]".to_string(),
        "agent.num_critics=2".into(),
        "agent.num_target_samples=2".into(),
        "agent.eval_candidates=2".into(),
        format!("train.dataset=\"{}\"", dataset.display()),
        format!("train.steps={steps}"),
        "train.batch_size=16".into(),
        "train.eval_episodes=0".into(),
        "train.log_every=1".into(),
        "train.checkpoint_every=5".into(),
        "train.cuda_if_available=false".into(),
        "train.threads=1".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    Ok(resolve_config(Algo::Bc, "Hopper-v5", None, &sets)?)
}

fn quiet() -> TrainOptions {
    TrainOptions::default()
}

#[test]
fn an_existing_run_is_refused_kept_and_replaced_only_with_force() {
    let _g = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("hopper.hdf5");
    nspg_cli::cmd::quickstart::random_dataset("Hopper-v5", 300, 0, &data).expect("collect");
    let run = dir.path().join("run");
    train(&config(&data, 12, &[]).expect("cfg"), &run, quiet()).expect("first run");
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics");
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).expect("latest");
    assert_eq!(latest.trim(), "step-000000012");

    // A fresh run into the same folder (even a shorter one) is an error and changes nothing.
    let err = train(&config(&data, 7, &[]).expect("cfg"), &run, quiet()).expect_err("refused").to_string();
    assert!(err.contains("--resume") && err.contains("--force") && err.contains("config.toml"), "{err}");
    assert_eq!(std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics"), metrics);
    assert!(run.join("checkpoints/step-000000012/tensors.ot").is_file());

    // --force replaces it: the new run's checkpoints only, `latest` pointing at one of them.
    let s = train(&config(&data, 7, &[]).expect("cfg"), &run, TrainOptions { force: true, ..quiet() }).expect("forced");
    assert_eq!(s.run_dir, run);
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).expect("latest");
    assert_eq!(latest.trim(), "step-000000007");
    assert!(run.join("checkpoints/step-000000007/tensors.ot").is_file());
    assert!(!run.join("checkpoints/step-000000012").exists(), "the old run's checkpoint survived");
    let rows = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics").lines().count();
    assert_eq!(rows, 7, "metrics of the new run only");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).expect("ls").flatten().map(|e| e.file_name()).collect();
    assert_eq!(leftovers.len(), 2, "staging or old folders left behind: {leftovers:?}");
    load_policy(&run).expect("the replaced run loads");

    // `latest` must name a step-N folder inside the run.
    std::fs::write(run.join("checkpoints/latest"), "../../../etc").expect("write");
    let err = load_policy(&run).expect_err("outside").to_string();
    assert!(err.contains("not a checkpoint name"), "{err}");
    std::fs::write(run.join("checkpoints/latest"), "step-000000099").expect("write");
    let err = load_policy(&run).expect_err("missing").to_string();
    assert!(err.contains("step-000000099"), "{err}");
}

#[test]
fn bad_config_values_name_the_field_before_any_folder_is_made() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = dir.path().join("none.hdf5");
    for (extra, field) in [
        (vec![], "train.steps"),
        (vec!["agent.hidden_dims=[-1]"], "agent.hidden_dims[0]"),
        (vec!["agent.hidden_dims=[]"], "agent.hidden_dims"),
        (vec!["agent.time_dim=15"], "agent.time_dim"),
        (vec!["agent.num_critics=0"], "agent.num_critics"),
        (vec!["agent.gamma=1.5"], "agent.gamma"),
        (vec!["agent.actor_lr=-1e-3"], "agent.actor_lr"),
        (vec!["train.batch_size=0"], "train.batch_size"),
    ] {
        let steps = if field == "train.steps" { 0 } else { 10 };
        let err = config(&data, steps, &extra).expect_err(field).to_string();
        assert!(err.contains(field), "{field}: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 0);
}
