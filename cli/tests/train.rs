//! The training loop end to end on small data made here: run directory contents, resume
//! reproducing the uninterrupted run, the NaN guard, and clear errors for bad input.

use std::path::Path;

use nspg_agents::algo::agent::Algo;
use nspg_agents::config::{RunConfig, resolve_config};
use nspg_agents::train::TrainOptions;

/// Training as `nspg train --quiet` runs it (the library's loop, then the learning curves).
fn train(
    cfg: &nspg_agents::config::RunConfig,
    dir: &std::path::Path,
    opts: TrainOptions,
) -> anyhow::Result<nspg_agents::train::RunSummary> {
    nspg_cli::cmd::train::train_with_bar(cfg, dir, opts, true)
}

/// libtorch's generator is process-global: tests that train take this lock so that runs in
/// parallel test threads do not draw from each other's stream.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

/// A small random-policy Hopper dataset (the quickstart's generator, D4RL HDF5 layout).
fn hopper_dataset(dir: &Path, n: usize) -> std::path::PathBuf {
    let path = dir.join("hopper.hdf5");
    nspg_cli::cmd::quickstart::random_dataset("Hopper-v5", n, 0, &path).expect("collect");
    path
}

fn small(algo: Algo, dataset: &Path, steps: i64) -> RunConfig {
    let sets = [
        "agent.hidden_dims=[32, 32]".to_string(),
        "agent.num_critics=3".into(),
        "agent.num_target_samples=2".into(),
        "agent.eval_candidates=2".into(),
        "agent.actor_ema_start=5".into(),
        format!("train.dataset=\"{}\"", dataset.display()),
        format!("train.steps={steps}"),
        "train.batch_size=32".into(),
        "train.eval_every=20".into(),
        "train.eval_episodes=2".into(),
        "train.final_window=20".into(),
        "train.log_every=1".into(),
        "train.checkpoint_every=20".into(),
        "train.cuda_if_available=false".into(),
        "train.threads=1".into(),
    ];
    resolve_config(algo, "Hopper-v5", None, &sets).expect("config")
}

#[test]
fn a_run_writes_its_directory_and_a_final_score() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 600);
    let run = dir.path().join("run");
    let s = train(&small(Algo::Nsac, &data, 40), &run, TrainOptions::default()).expect("train");
    assert_eq!(s.steps, 40);
    assert_eq!(s.evals.iter().map(|e| e.0).collect::<Vec<_>>(), vec![20, 40]);
    assert!(s.final_score.is_some_and(f64::is_finite));
    for f in ["config.toml", "metrics.jsonl", "metrics.csv", "curves.png", "summary.json", "checkpoints/latest"] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(run.join("metrics.csv")).expect("csv");
    assert!(csv.starts_with("step,") && csv.contains("losses/critic") && csv.contains("eval/score"));
    // Only the two newest checkpoints are kept.
    let n = std::fs::read_dir(run.join("checkpoints")).expect("ls").filter(|e| e.as_ref().is_ok_and(|e| e.path().is_dir())).count();
    assert_eq!(n, 2);
    // The run directory is a policy: it acts like the trained agent and drives `nspg render`.
    let agent = nspg_agents::checkpoint::load_policy(&run).expect("policy");
    assert_eq!((agent.obs_dim(), agent.act_dim(), agent.steps_done()), (11, 3, 40));
    let args = nspg_cli::cmd::render::RenderArgs {
        env: "Hopper-v5".into(),
        kwargs: serde_json::json!({"width": 32, "height": 32, "render_quality": "fast"}),
        seed: 0,
        steps: 4,
        policy: Some(run.clone()),
        candidates: Some(1),
        init_state: None,
        out: None,
        png_dir: None,
        fps: None,
    };
    let (frames, _) = nspg_cli::cmd::render::record_episode(&args).expect("render with policy");
    assert!(!frames.is_empty() && frames[0].width == 32);
    let bad = nspg_cli::cmd::render::RenderArgs { env: "Ant-v5".into(), ..args };
    let err = nspg_cli::cmd::render::record_episode(&bad).expect_err("dims").to_string();
    assert!(err.contains("obs dim 11") && err.contains("Ant-v5"), "{err}");
    // ... and a behaviour policy for `nspg dataset generate`, with and without noise.
    let gen_args = |noise: f64, out: &str| nspg_behaviour::generate::GenerateConfig {
        env: "Hopper-v5".into(),
        kwargs: serde_json::Value::Null,
        steps: Some(60),
        seed: 2,
        policy: Some(run.clone()),
        noise: Some(noise),
        out: dir.path().join(out),
        play: Default::default(),
    };
    let s = nspg_behaviour::generate::generate(&gen_args(0.0, "p.hdf5"), &mut |_| {}).expect("policy data");
    assert!(s.behaviour.starts_with("policy:"), "{}", s.behaviour);
    nspg_behaviour::generate::generate(&gen_args(0.3, "pn.hdf5"), &mut |_| {}).expect("noisy policy data");
    let actions = |f: &str| match &nspg_datasets::read_arrays(&dir.path().join(f)).expect("read")["actions"] {
        nspg_datasets::Array::F32(a) => a.iter().copied().collect::<Vec<f32>>(),
        _ => panic!("actions are float32"),
    };
    let (clean, noisy) = (actions("p.hdf5"), actions("pn.hdf5"));
    assert!(noisy.iter().chain(&clean).all(|a| (-1.0..=1.0).contains(a)), "actions stay in the box");
    // The first observation is the same (same seed): the policy's action and its noisy version differ.
    assert_ne!(clean[..3], noisy[..3]);
    let wrong = nspg_behaviour::generate::GenerateConfig { env: "Ant-v5".into(), ..gen_args(0.0, "w.hdf5") };
    let err = nspg_behaviour::generate::generate(&wrong, &mut |_| {}).expect_err("dims").to_string();
    assert!(err.contains("obs dim 11") && err.contains("Ant-v5"), "{err}");
}

#[test]
fn resume_reproduces_the_uninterrupted_run() {
    let _guard = lock();
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 600);
    for algo in [Algo::Nsac, Algo::Dac] {
        let cfg = small(algo, &data, 40);
        let full = dir.path().join(format!("full-{algo:?}"));
        train(&cfg, &full, TrainOptions::default()).expect("full");
        let cut = dir.path().join(format!("cut-{algo:?}"));
        train(&cfg, &cut, TrainOptions { stop_after: Some(27), ..Default::default() }).expect("killed");
        train(&cfg, &cut, TrainOptions { resume: true, ..Default::default() }).expect("resumed");
        let a = std::fs::read_to_string(full.join("metrics.jsonl")).expect("a");
        let b = std::fs::read_to_string(cut.join("metrics.jsonl")).expect("b");
        assert_eq!(a.lines().count(), b.lines().count(), "{algo:?}");
        for (la, lb) in a.lines().zip(b.lines()) {
            assert_eq!(la, lb, "{algo:?}: metrics differ after resume");
        }
    }
}

#[test]
fn non_finite_loss_stops_with_step_and_metrics() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("huge.npz");
    let n = 64;
    use ndarray::{Array1, Array2};
    use nspg_datasets::{Array, write_npz};
    let arrays = vec![
        ("observations", Array::F32(Array2::<f32>::zeros((n, 11)).into_dyn())),
        ("actions", Array::F32(Array2::<f32>::zeros((n, 3)).into_dyn())),
        ("rewards", Array::F32(Array1::from_elem(n, 3e38f32).into_dyn())),
        ("terminals", Array::Bool(Array1::from_elem(n, false).into_dyn())),
        ("next_observations", Array::F32(Array2::<f32>::zeros((n, 11)).into_dyn())),
    ];
    write_npz(&path, &arrays, false).expect("write");
    // A critic is needed to see the rewards: BC trains none.
    let mut cfg = small(Algo::Dac, &path, 10);
    cfg.train.reward_tune = nspg_agents::data::RewardTune::None;
    let run = dir.path().join("run");
    let err = train(&cfg, &run, TrainOptions::default()).expect_err("diverges").to_string();
    assert!(err.contains("non-finite") && err.contains("at step") && err.contains("Last metrics"), "{err}");
    assert!(!run.join("checkpoints").join("latest").exists(), "no checkpoint of a diverged state");
}

#[test]
fn bad_inputs_are_clear_errors() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 100);
    // Data of another body (its recorded env_id says so), then dims that do not fit the task's env.
    let mut cfg = small(Algo::Nsac, &data, 5);
    cfg.train.task = "HalfCheetah-v5".into();
    let err = train(&cfg, &dir.path().join("r1"), TrainOptions::default()).expect_err("body").to_string();
    assert!(err.contains("recorded in 'Hopper-v5' (hopper)") && err.contains("HalfCheetah-v5 is a task of halfcheetah"), "{err}");
    cfg.train.task = "Hopper-v5".into();
    cfg.train.env_kwargs.insert("exclude_current_positions_from_observation".into(), toml::Value::Boolean(false));
    let err = train(&cfg, &dir.path().join("r1"), TrainOptions::default()).expect_err("dims").to_string();
    assert!(err.contains("obs dim 11") && err.contains("Hopper-v5"), "{err}");
    cfg.train.env_kwargs.clear();
    // Unknown task.
    cfg.train.task = "Hopper-v9".into();
    let err = train(&cfg, &dir.path().join("r2"), TrainOptions::default()).expect_err("task").to_string();
    assert!(err.contains("unknown environment id") && err.contains("Hopper-v5"), "{err}");
    // Unknown config keys and bad values.
    let err = resolve_config(Algo::Nsac, "Hopper-v5", None, &["agent.lamda=3".into()]).expect_err("typo");
    assert!(format!("{err:#}").contains("lamda"), "{err:#}");
    let err = resolve_config(Algo::Nsac, "Hopper-v5", None, &["agent.rho".into()]).expect_err("no value");
    assert!(format!("{err:#}").contains("KEY=VALUE"), "{err:#}");
    // A corrupt dataset file.
    let bad = dir.path().join("bad.npz");
    std::fs::write(&bad, b"oops").expect("write");
    let cfg = small(Algo::Nsac, &bad, 5);
    let err = train(&cfg, &dir.path().join("r3"), TrainOptions::default()).expect_err("corrupt").to_string();
    assert!(err.contains("bad.npz"), "{err}");
    // A visual preset asked of a state dataset (OGBench's layout, state rows): a clear error, and
    // no run file written.
    let f32s = |shape: &[usize]| {
        let n = shape.iter().product();
        nspg_datasets::Array::F32(ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(shape), vec![0.0f32; n]).expect("shape"))
    };
    let state = dir.path().join("cube-state.npz");
    nspg_datasets::write_npz(&state, &[("observations", f32s(&[4, 28])), ("actions", f32s(&[4, 5])), ("terminals", f32s(&[4]))], false)
        .expect("write");
    let sets = [format!("train.dataset={}", toml::Value::String(state.display().to_string()))];
    let cfg = resolve_config(Algo::Nsac, "visual-cube-single-play-singletask-task1-v0", None, &sets).expect("visual preset");
    let run = dir.path().join("r4");
    let err = train(&cfg, &run, TrainOptions::default()).expect_err("state data for a pixel agent").to_string();
    assert!(err.contains("cube-state.npz") && err.contains("not state vectors"), "{err}");
    assert!(!run.exists(), "a run folder was written for a run that cannot start");
}

#[test]
fn presets_follow_the_paper_and_overrides_win() {
    let cfg = resolve_config(Algo::Nsac, "hopper-medium-v2", None, &[]).expect("preset");
    assert_eq!((cfg.agent.lambda, cfg.agent.eta, cfg.agent.rho), (30.0, 1.0, 1.0));
    assert_eq!(cfg.agent.hidden_dims, vec![256, 256, 256, 256]);
    assert_eq!(cfg.agent.nsac.mc_samples, 4);
    let cfg =
        resolve_config(Algo::Nsac, "hopper-medium-v2", None, &["agent.lambda=3".into(), "agent.nsac.mc_samples=8".into()]).expect("set");
    assert_eq!(cfg.agent.lambda, 3.0);
    assert_eq!(cfg.agent.nsac.mc_samples, 8);
    let dac = resolve_config(Algo::Dac, "hopper-medium-expert-v2", None, &[]).expect("dac");
    assert_eq!(dac.agent.algo, Algo::Dac);
    assert_eq!((dac.agent.dac.eta_lr, dac.agent.dac.bc_threshold, dac.agent.rho), (0.001, 0.05, 1.5));
    for (algo, task) in nspg_agents::config::preset_names() {
        let a: Algo = algo.parse().expect("algo");
        resolve_config(a, task, None, &[]).unwrap_or_else(|e| panic!("{algo}/{task}: {e:#}"));
    }
}

#[test]
fn visual_presets_are_found_by_env_id_and_by_ogbenchs_combined_name() {
    use nspg_agents::config::split_ogbench_task;
    use nspg_agents::nn::encoder::EncoderKind;
    assert_eq!(
        split_ogbench_task("visual-cube-single-play-singletask-task1-v0"),
        Some(("visual-cube-single-singletask-task1-v0".into(), "visual-cube-single-play-v0".into()))
    );
    assert_eq!(split_ogbench_task("puzzle-4x4-noisy-v0"), Some(("puzzle-4x4-v0".into(), "puzzle-4x4-noisy-v0".into())));
    assert_eq!(split_ogbench_task("cube-single-singletask-task1-v0"), None);
    assert_eq!(split_ogbench_task("hopper-medium-v2"), None);
    // D4RL's AntMaze -play ids are envs of their own, not OGBench data of antmaze-medium-v0.
    assert_eq!(split_ogbench_task("antmaze-medium-play-v0"), None);
    assert_eq!(split_ogbench_task("antmaze-large-play-v2"), None);
    let d4rl = resolve_config(Algo::Nsac, "antmaze-medium-play-v0", None, &[]).expect("d4rl antmaze");
    assert_eq!((d4rl.train.task.as_str(), d4rl.agent.lambda, d4rl.agent.rho), ("antmaze-medium-play-v0", 1.0, 1.3));
    for (task, lambda) in [
        ("visual-cube-single-singletask-task1-v0", 0.3),
        ("visual-cube-double-play-singletask-task1-v0", 0.3),
        ("visual-puzzle-3x3-play-singletask-task1-v0", 5.0),
        ("visual-puzzle-4x4-singletask-task1-v0", 3.0),
    ] {
        let cfg = resolve_config(Algo::Nsac, task, None, &[]).expect("visual preset");
        assert!(cfg.train.task.starts_with("visual-") && !cfg.train.task.contains("-play"), "{}", cfg.train.task);
        assert_eq!((cfg.agent.lambda, cfg.agent.eta, cfg.agent.rho), (lambda, 0.3, 0.0), "{task}");
        assert_eq!((cfg.agent.encoder, cfg.train.frame_stack, cfg.train.p_aug), (EncoderKind::ImpalaSmall, 3, 0.5), "{task}");
    }
}

#[test]
fn a_run_says_which_device_it_trains_on_and_falls_back_to_the_cpu_with_a_line() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 100);
    let mut cfg = small(Algo::Bc, &data, 2);
    cfg.train.eval_episodes = 0;
    for (cuda, want) in [
        (true, if tch::Cuda::is_available() { "training on CUDA device 0" } else { "training on the CPU: libtorch sees no CUDA device" }),
        (false, "training on the CPU (train.cuda_if_available = false)"),
    ] {
        cfg.train.cuda_if_available = cuda;
        let mut lines = Vec::new();
        let run = dir.path().join(format!("cuda-{cuda}"));
        nspg_agents::train::train(&cfg, &run, TrainOptions::default(), &mut |p| {
            if let nspg_agents::train::Progress::Info(l) = p {
                lines.push(l);
            }
        })
        .expect("train");
        assert!(lines.iter().any(|l| l.starts_with(want)), "cuda_if_available = {cuda}: {lines:?}");
        let start = std::fs::read_to_string(run.join("run.jsonl")).expect("run.jsonl");
        let on_gpu = cuda && tch::Cuda::is_available();
        assert!(start.contains(if on_gpu { "\"device\":\"Cuda(0)\"" } else { "\"device\":\"Cpu\"" }), "{start}");
    }
}

#[test]
fn eval_candidates_override_the_runs_count_and_are_refused_where_a_policy_chooses_none() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 600);
    let nsac = dir.path().join("nsac");
    train(&small(Algo::Nsac, &data, 20), &nsac, TrainOptions::default()).expect("train nsac");
    let bc = dir.path().join("bc");
    train(&small(Algo::Bc, &data, 20), &bc, TrainOptions::default()).expect("train bc");

    // The count reaches the loaded agent; without it the run's own (2) stays.
    use nspg_agents::checkpoint::{load_policy, load_policy_with};
    assert_eq!(load_policy(&nsac).expect("load").config().eval_candidates, 2);
    for n in [1, 7] {
        let agent = load_policy_with(&nsac, Some(n)).expect("load with candidates");
        assert_eq!((agent.config().eval_candidates, agent.eval_candidates()), (n, Some(n)));
    }

    let eval = |policy: &Path, candidates: Option<i64>| {
        nspg_cli::cmd::eval::evaluate_policy(&nspg_cli::cmd::eval::EvalArgs {
            policy: policy.to_path_buf(),
            env: None,
            env_kwargs: None,
            episodes: 2,
            seed: 3,
            tasks: None,
            candidates,
            video: None,
            json: true,
            threads: None,
        })
    };
    let default = eval(&nsac, None).expect("eval");
    assert_eq!(default.candidates, Some(2));
    // Asking for the run's own count replays the same episodes; one candidate acts otherwise.
    let two = eval(&nsac, Some(2)).expect("eval 2");
    assert_eq!((two.candidates, &two.returns), (Some(2), &default.returns));
    let one = eval(&nsac, Some(1)).expect("eval 1");
    assert_eq!(one.candidates, Some(1));
    assert_ne!(one.returns, default.returns, "one candidate must change the actions");

    // bc acts with one sample and has no critic to choose with: an error that says so.
    assert_eq!(eval(&bc, None).expect("eval bc").candidates, None);
    let err = format!("{:#}", eval(&bc, Some(3)).expect_err("bc has no candidates"));
    assert!(err.contains("a bc policy acts with one sample of its actor") && err.contains("nsac and dac only"), "{err}");
    let err = format!("{:#}", eval(&nsac, Some(5000)).expect_err("too many"));
    assert!(err.contains("5000 candidates per state: must be in 1..=1024"), "{err}");

    // From the command line: the range is checked before anything loads.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_nspg"))
        .args(["eval", "--policy", nsac.to_str().expect("utf8"), "--candidates", "0"])
        .output()
        .expect("run nspg");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--candidates") && err.contains("1..=1024"), "{err}");

    // --threads: the policy's libtorch threads; one thread replays this process's episodes (it
    // runs one), and 0 is refused before anything loads.
    let cli = |threads: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_nspg"))
            .args(["eval", "--policy", nsac.to_str().expect("utf8"), "--episodes", "2", "--seed", "3", "--json", "--threads", threads])
            .output()
            .expect("run nspg")
    };
    let run = |threads: &str| {
        let out = cli(threads);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let returns: Vec<f64> = report["returns"].as_array().expect("returns").iter().filter_map(serde_json::Value::as_f64).collect();
        (returns, report["threads"].as_i64())
    };
    let (returns, threads) = run("1");
    assert_eq!((&returns, threads), (&default.returns, Some(1)), "--threads 1 gives the in-process (one-thread) episodes");
    let (returns, threads) = run("2");
    assert_eq!((&returns, threads), (&default.returns, Some(2)), "two threads, the same episodes");
    // A state policy runs on one thread unless told otherwise.
    assert_eq!(default.threads, 1);
    let out = cli("0");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--threads"), "{err}");
}

#[test]
fn a_resumed_run_may_go_on_to_more_steps_and_names_any_other_change() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 300);
    let run = dir.path().join("run");
    let cfg = small(Algo::Bc, &data, 20);
    train(&cfg, &run, TrainOptions::default()).expect("first 20 steps");
    assert!(run.join("summary.json").exists());
    // More steps: the run goes on from its checkpoint at 20 to 40, and says so in its files.
    let longer = small(Algo::Bc, &data, 40);
    let s = train(&longer, &run, TrainOptions { resume: true, ..Default::default() }).expect("resumed to 40");
    assert_eq!(s.steps, 40);
    let saved: RunConfig = toml::from_str(&std::fs::read_to_string(run.join("config.toml")).expect("config")).expect("toml");
    assert_eq!(saved.train.steps, 40, "config.toml records the new last step");
    let last = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics");
    assert!(last.lines().any(|l| l.contains("\"step\":40")), "the metrics go on to step 40");
    // Fewer steps, or any other field, is an error that names the field and both values.
    let err = train(&small(Algo::Bc, &data, 30), &run, TrainOptions { resume: true, ..Default::default() }).expect_err("fewer").to_string();
    assert!(err.contains("train.steps: 40 -> 30") && err.contains("only up"), "{err}");
    let mut other = small(Algo::Bc, &data, 40);
    other.train.batch_size = 16;
    let err = train(&other, &run, TrainOptions { resume: true, ..Default::default() }).expect_err("batch").to_string();
    assert!(err.contains("train.batch_size: 32 -> 16"), "{err}");
}

/// `nspg train` with `args`, in `dir`, its address space capped at `limit_kib` (`ulimit -v`):
/// the exit code and stderr.
fn nspg_capped(dir: &Path, limit_kib: u64, args: &[&str]) -> (Option<i32>, String) {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!("ulimit -v {limit_kib}; exec '{}' {}", env!("CARGO_BIN_EXE_nspg"), quoted.join(" "));
    let out =
        std::process::Command::new("sh").args(["-c", &script]).current_dir(dir).env("RUST_BACKTRACE", "0").output().expect("run nspg");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn running_out_of_memory_is_an_error_naming_the_sizes_and_leaves_no_run_folder() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 300);
    let data = data.to_str().expect("utf8");
    let common = ["train", "--algo", "bc", "--task", "Hopper-v5", "--dataset", data, "--quiet", "--threads", "1", "--set", "train.steps=3"];
    // A 65536-wide layer asks for a 16 GiB weight; the address space is capped at 6 GiB.
    let mut wide = common.to_vec();
    wide.extend(["--set", "agent.hidden_dims=[65536, 65536]", "--out", "wide"]);
    let (code, err) = nspg_capped(dir.path(), 6_000_000, &wide);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("out of memory") && err.contains("agent.hidden_dims = [65536, 65536]"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.path().join("wide").exists(), "a run folder was left by a run that could not start");
    // A batch of 100M rows asks for 4 GiB per gathered array.
    let mut big = common.to_vec();
    big.extend(["--set", "agent.hidden_dims=[16]", "--set", "train.batch_size=100000000", "--out", "big"]);
    let (code, err) = nspg_capped(dir.path(), 6_000_000, &big);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("out of memory") && err.contains("train.batch_size (now 100000000)"), "{err}");
    assert!(!dir.path().join("big").exists(), "a run folder was left by a run that could not start");
    // The same command with sizes that fit trains, into a folder the failed runs did not claim.
    let mut ok = common.to_vec();
    ok.extend(["--set", "agent.hidden_dims=[16]", "--set", "train.eval_episodes=0", "--out", "big"]);
    let (code, err) = nspg_capped(dir.path(), 6_000_000, &ok);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn training_without_a_preset_is_a_warning_except_for_bc() {
    let dir = tempfile::tempdir().expect("tmp");
    let data = hopper_dataset(dir.path(), 300);
    let data = data.to_str().expect("utf8");
    for (algo, warns) in [("rebrac", true), ("bc", false)] {
        let args = ["train", "--algo", algo, "--task", "Hopper-v5", "--dataset", data, "--quiet", "--threads", "1"];
        let sets = ["--set", "train.steps=2", "--set", "train.eval_episodes=0", "--out", algo];
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_nspg"))
            .args(args)
            .args(sets)
            .current_dir(dir.path())
            .output()
            .expect("run nspg");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert_eq!(err.contains(&format!("{algo} has no preset for Hopper-v5")), warns, "{algo}: {err}");
    }
}
