//! SAC for behaviour policies: it learns a small control task, its snapshots reload to the same
//! actions, and a snapshot drives `nspg dataset generate`.

use nspg_agents::algo::sac::{SacConfig, SacPolicy};
use nspg_agents::checkpoint::load_any;
use nspg_agents::eval::policy::Policy;
use nspg_agents::online::{SacRunConfig, train_sac};
use nspg_envs::{BoxSpace, DType, Env, EnvSpec, Info, ResetOptions, Rng, State, Step};

/// A point on a line driven towards a goal: obs (x, goal), x ← clip(x + 0.1·a), reward −|x − goal|,
/// 20 steps per episode. Random actions score about −8; moving straight to the goal about −2.
#[derive(Debug)]
struct Reach {
    spec: EnvSpec,
    obs_space: BoxSpace,
    act_space: BoxSpace,
    rng: Rng,
    x: f64,
    goal: f64,
    t: usize,
}

impl Reach {
    fn new() -> Self {
        Self {
            spec: EnvSpec { id: "Reach-test".into(), max_episode_steps: Some(20), reward_threshold: None, ref_scores: None },
            obs_space: BoxSpace::unbounded(2, DType::Float64),
            act_space: BoxSpace::bounded(vec![-1.0], vec![1.0], DType::Float32),
            rng: Rng::seed_from_u64(0),
            x: 0.0,
            goal: 0.0,
            t: 0,
        }
    }
}

impl Env for Reach {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn observation_space(&self) -> &BoxSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act_space
    }
    fn dt(&self) -> f64 {
        0.1
    }
    fn reset(&mut self, seed: Option<u64>, _: &ResetOptions) -> nspg_envs::Result<(nspg_envs::Observation, Info)> {
        if let Some(s) = seed {
            self.rng = Rng::seed_from_u64(s);
        }
        (self.x, self.goal, self.t) = (0.0, self.rng.uniform(-0.8, 0.8), 0);
        Ok((self.observation(), Info::default()))
    }
    fn step(&mut self, action: &[f64]) -> nspg_envs::Result<Step> {
        self.x = (self.x + 0.1 * action[0].clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        self.t += 1;
        let reward = -(self.x - self.goal).abs();
        Ok(Step { obs: self.observation(), reward, terminated: false, truncated: self.t >= 20, info: Info::default() })
    }
    fn state(&self) -> State {
        State { qpos: vec![self.x], qvel: vec![] }
    }
    fn set_state(&mut self, s: &State) -> nspg_envs::Result<()> {
        self.x = s.qpos[0];
        Ok(())
    }
    fn observation(&self) -> nspg_envs::Observation {
        nspg_envs::Observation::State(vec![self.x, self.goal])
    }
}

/// libtorch's generator is process-global: every test that seeds it (building or loading an agent
/// does) or draws from it in this process takes this lock, or it moves another test's run.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

fn small_run(steps: usize) -> SacRunConfig {
    SacRunConfig {
        steps,
        seed: 4,
        eval_every: steps / 2,
        eval_episodes: 10,
        threads: 1,
        save_replay: true,
        agent: SacConfig { hidden_dims: vec![32, 32], learning_starts: 400, batch_size: 64, ..SacConfig::default() },
    }
}

#[test]
fn sac_learns_to_reach_and_its_snapshots_reload() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    let s = train_sac(&make, &small_run(3000), dir.path(), false, &mut |_| {}).expect("train");
    assert_eq!(s.evals.len(), 2);
    let last = s.evals[1].1;
    assert!(last > -4.0, "SAC should beat random actions (about -8) clearly: eval returns {:?}", s.evals);
    for f in ["config.json", "metrics.jsonl", "summary.json", "replay.hdf5"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    // The replay buffer is a D4RL-style dataset of every transition, in order: 3000 rows,
    // 150 episodes of 20 steps each cut by the time limit, and training reads it.
    let replay = nspg_datasets::read_arrays(&dir.path().join("replay.hdf5")).expect("replay");
    assert_eq!(replay["observations"].shape(), &[3000, 2]);
    let timeouts = match &replay["timeouts"] {
        nspg_datasets::Array::Bool(t) => t.iter().filter(|&&t| t).count(),
        _ => panic!("timeouts are bool"),
    };
    assert_eq!(timeouts, 150);
    let t = nspg_datasets::d4rl::qlearning(&dir.path().join("replay.hdf5"), &replay).expect("transitions");
    assert_eq!((t.len(), t.episode_ends.iter().filter(|&&e| e).count()), (3000, 150));
    // The final snapshot acts like the trained agent: deterministic actions point at the goal.
    let snap = &s.policies[1];
    assert!(SacPolicy::is_sac_policy(snap));
    let mut p = SacPolicy::load(snap).expect("load");
    p.stochastic = false;
    let obs = tch::Tensor::from_slice(&[0.0f32, 0.6, 0.0, -0.6]).view([2, 2]);
    let a: Vec<f32> = Vec::try_from(p.act(&obs).view([-1])).expect("vec");
    assert!(a[0] > 0.3 && a[1] < -0.3, "actions towards the goal, got {a:?}");
    assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
    let mut again = SacPolicy::load(snap).expect("load");
    again.stochastic = false;
    let b: Vec<f32> = Vec::try_from(again.act(&obs).view([-1])).expect("vec");
    assert_eq!(a, b, "a reloaded snapshot gives the same actions");
    // load_any recognises SAC snapshots; a folder that is neither kind is a clear error.
    let any = load_any(snap).expect("any");
    assert_eq!((any.obs_dim(), any.act_dim()), (2, 1));
    let err = load_any(dir.path()).expect_err("not a policy").to_string();
    assert!(err.contains("not a policy") && err.contains("sac.json"), "{err}");
}

#[test]
fn sac_with_layer_norm_critics_learns_to_reach_and_records_it() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    let mut cfg = SacRunConfig { save_replay: false, ..small_run(3000) };
    cfg.agent.critic_layer_norm = true;
    let s = train_sac(&make, &cfg, dir.path(), false, &mut |_| {}).expect("train");
    assert!(s.evals[1].1 > -4.0, "SAC with LayerNorm critics should beat random actions (about -8): {:?}", s.evals);
    let config: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("config.json")).expect("config")).expect("json");
    assert_eq!(config["agent"]["critic_layer_norm"], true);
}

/// One column of a run's `metrics.jsonl`, a value per row.
fn metric(dir: &std::path::Path, key: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("metrics.jsonl")).expect("metrics");
    text.lines().map(|l| serde_json::from_str::<serde_json::Value>(l).expect("json")[key].as_f64().expect(key)).collect()
}

/// The temperature α of every logged update of a finished run.
fn logged_alphas(dir: &std::path::Path) -> Vec<f64> {
    metric(dir, "stats/alpha")
}

#[test]
fn a_fixed_temperature_stays_fixed_and_the_target_entropy_steers_a_tuned_one() {
    let _guard = lock();
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    let run = |agent: SacConfig| {
        let dir = tempfile::tempdir().expect("tmp");
        let cfg = SacRunConfig { eval_every: 500, eval_episodes: 2, save_replay: false, agent, ..small_run(1500) };
        train_sac(&make, &cfg, dir.path(), false, &mut |_| {}).expect("train");
        let config: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("config.json")).expect("config")).expect("json");
        (logged_alphas(dir.path()), config)
    };
    let base = small_run(1).agent;
    let (fixed, config) = run(SacConfig { init_alpha: 0.05, autotune: false, ..base.clone() });
    assert_eq!(fixed.len(), 3);
    assert!(fixed.iter().all(|&a| (a - 0.05).abs() < 1e-7), "a fixed alpha moved: {fixed:?}");
    assert_eq!(config["agent"]["autotune"], false);
    // One action dimension: a tanh-Gaussian's entropy is at most ln 2, so a target of +1 is out of
    // reach and alpha must grow; a target of -8 is far below any useful policy's, so alpha must fall.
    let (high, config) = run(SacConfig { target_entropy: Some(1.0), ..base.clone() });
    assert_eq!(config["agent"]["target_entropy"], 1.0);
    let (low, _) = run(SacConfig { target_entropy: Some(-8.0), ..base });
    let (h, l) = (high[high.len() - 1], low[low.len() - 1]);
    assert!(h > 0.2 && l < 0.2 && h > 2.0 * l, "alpha after 1000 updates: target +1 -> {h}, target -8 -> {l}");
    // Bad values are errors naming the field, found before anything is written.
    let dir = tempfile::tempdir().expect("tmp");
    for (agent, needle) in [
        (SacConfig { init_alpha: f64::NAN, ..small_run(1).agent }, "init_alpha"),
        (SacConfig { target_entropy: Some(f64::INFINITY), ..small_run(1).agent }, "target_entropy = inf"),
    ] {
        let out = dir.path().join("run");
        let err = train_sac(&make, &SacRunConfig { agent, ..small_run(10) }, &out, false, &mut |_| {}).expect_err("bad").to_string();
        assert!(err.contains(needle), "{err}");
        assert!(!out.exists(), "a rejected config wrote {}", out.display());
    }
}

#[test]
fn a_sac_snapshot_generates_a_dataset_and_bad_snapshots_are_errors() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    // A short Hopper run: the snapshot only has to load and act in the right shapes.
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(nspg_envs::make("Hopper-v5", &serde_json::Value::Null)?) };
    let mut cfg = small_run(600);
    cfg.eval_episodes = 1;
    let s = train_sac(&make, &cfg, dir.path(), false, &mut |_| {}).expect("train");
    let out = dir.path().join("hopper-sac.hdf5");
    let args = nspg_behaviour::generate::GenerateConfig {
        env: "hopper-medium-v2".into(),
        kwargs: serde_json::Value::Null,
        steps: Some(300),
        seed: 1,
        policy: Some(s.policies[1].clone()),
        noise: None,
        play: Default::default(),
        out: out.clone(),
    };
    let g = nspg_behaviour::generate::generate(&args, &mut |_| {}).expect("generate");
    assert!(g.behaviour.contains("step-000000600"), "{}", g.behaviour);
    let f = nspg_datasets::read_arrays(&out).expect("read");
    assert_eq!(f["actions"].shape(), &[300, 3]);
    // Same seed, same file: the Gaussian's samples are seeded.
    let again = dir.path().join("again.hdf5");
    nspg_behaviour::generate::generate(&nspg_behaviour::generate::GenerateConfig { out: again.clone(), ..args.clone() }, &mut |_| {})
        .expect("again");
    assert_eq!(nspg_datasets::read_arrays(&again).expect("read")["actions"], f["actions"]);
    // A snapshot with a broken sac.json names the file.
    let broken = dir.path().join("broken");
    std::fs::create_dir_all(&broken).expect("mkdir");
    std::fs::copy(s.policies[1].join("actor.ot"), broken.join("actor.ot")).expect("copy");
    std::fs::write(broken.join("sac.json"), "{not json").expect("write");
    let err = load_any(&broken).expect_err("broken").to_string();
    assert!(err.contains("sac.json"), "{err}");
    // Negative or huge sizes in a snapshot's sac.json are errors naming the field, not a
    // panic inside libtorch.
    let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(s.policies[1].join("sac.json")).expect("read")).expect("json");
    for (key, value) in [("obs_dim", serde_json::json!(-3)), ("act_dim", serde_json::json!(1i64 << 40))] {
        let mut bad = meta.clone();
        bad[key] = value;
        std::fs::write(broken.join("sac.json"), serde_json::to_vec(&bad).expect("json")).expect("write");
        let err = format!("{:#}", load_any(&broken).expect_err("bad size"));
        assert!(err.contains(key) && err.contains("sac.json"), "{err}");
    }
    let mut bad = meta.clone();
    bad["config"]["hidden_dims"] = serde_json::json!([64, -1]);
    std::fs::write(broken.join("sac.json"), serde_json::to_vec(&bad).expect("json")).expect("write");
    let err = format!("{:#}", load_any(&broken).expect_err("bad hidden"));
    assert!(err.contains("hidden_dims[1] = -1"), "{err}");
    let wrong = nspg_behaviour::generate::GenerateConfig { env: "Ant-v5".into(), ..args };
    let err = nspg_behaviour::generate::generate(&wrong, &mut |_| {}).expect_err("dims").to_string();
    assert!(err.contains("Ant-v5") && err.contains("obs dim 11"), "{err}");
}

#[test]
fn a_snapshot_replaces_the_old_one_whole_and_a_failed_save_keeps_it() {
    // `SacAgent::new` reseeds the generator: unlocked, it lands inside another test's run.
    let _guard = lock();
    use nspg_agents::algo::sac::SacAgent;
    let dir = tempfile::tempdir().expect("tmp");
    let snap = dir.path().join("step-1");
    let agent = SacAgent::new(SacConfig { hidden_dims: vec![8], ..SacConfig::default() }, 3, 2, tch::Device::Cpu, 0).expect("agent");
    agent.save_policy(&snap, &serde_json::json!({"n": 1})).expect("first save");
    agent.save_policy(&snap, &serde_json::json!({"n": 2})).expect("second save");
    let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(snap.join("sac.json")).expect("meta")).expect("json");
    assert_eq!(meta["note"]["n"], 2);
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).expect("ls").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, vec!["step-1".to_string()], "no .tmp or .old folder is left behind");
    // A save whose temporary folder cannot be made (a file is in its way) fails and leaves the
    // snapshot in place.
    std::fs::write(snap.with_extension("tmp"), b"a file where the folder would go").expect("blocker");
    let e = agent.save_policy(&snap, &serde_json::json!({"n": 3})).expect_err("blocked save").to_string();
    assert!(e.contains("step-1.tmp"), "{e}");
    let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(snap.join("sac.json")).expect("meta")).expect("json");
    assert_eq!(meta["note"]["n"], 2, "the old snapshot must survive a failed save");
    assert!(SacPolicy::load(&snap).is_ok() && !snap.with_extension("old").exists());
}

#[test]
fn a_bad_env_writes_nothing_and_an_existing_run_is_never_overwritten() {
    let _guard = lock();
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("run");
    let bad = || -> nspg_agents::Result<Box<dyn Env>> { Ok(nspg_envs::make("Nope-v0", &serde_json::Value::Null)?) };
    let err = train_sac(&bad, &small_run(100), &out, false, &mut |_| {}).expect_err("unknown id");
    assert!(err.to_string().contains("Nope-v0"), "{err}");
    assert!(!out.exists(), "a failed start leaves no run folder");
    std::fs::create_dir_all(&out).expect("mkdir");
    std::fs::write(out.join("metrics.jsonl"), "{\"step\": 1}\n").expect("write");
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    let err = train_sac(&make, &small_run(100), &out, false, &mut |_| {}).expect_err("existing run");
    assert!(err.to_string().contains("already holds a SAC run"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("metrics.jsonl")).expect("read"), "{\"step\": 1}\n");
}

fn resumable_run(steps: usize) -> SacRunConfig {
    SacRunConfig { eval_every: 330, ..small_run(steps) }
}

fn replay_rows(dir: &std::path::Path) -> (Vec<f32>, Vec<f32>, Vec<bool>) {
    let r = nspg_datasets::read_arrays(&dir.join("replay.hdf5")).expect("replay");
    let f = |k: &str| match &r[k] {
        nspg_datasets::Array::F32(a) => a.iter().copied().collect::<Vec<f32>>(),
        _ => panic!("{k} is float32"),
    };
    let t = match &r["timeouts"] {
        nspg_datasets::Array::Bool(t) => t.iter().copied().collect(),
        _ => panic!("timeouts are bool"),
    };
    (f("observations"), f("actions"), t)
}

/// The env step of each row of a run's `metrics.jsonl`.
fn metric_steps(dir: &std::path::Path) -> Vec<u64> {
    metric(dir, "step").into_iter().map(|s| s as u64).collect()
}

#[test]
fn a_sac_run_resumes_from_its_last_evaluation_with_its_replay_and_learner() {
    let _guard = lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    let mut finals = vec![];
    for name in ["a", "b"] {
        let dir = tmp.path().join(name);
        // 1010 steps end mid-episode (episodes are 20 steps): the checkpoint cuts one.
        let first = train_sac(&make, &resumable_run(1010), &dir, false, &mut |_| {}).expect("first leg");
        assert_eq!(first.evals.iter().map(|e| e.0).collect::<Vec<_>>(), [330, 660, 990, 1010]);
        assert!(dir.join("resume/state.json").is_file() && dir.join("resume/replay.ot").is_file());
        let (obs1, act1, _) = replay_rows(&dir);
        let mut heard = vec![];
        let s = train_sac(&make, &resumable_run(2000), &dir, true, &mut |e| heard.push(e.step)).expect("resume");
        assert_eq!(heard, [1320, 1650, 1980, 2000], "only the new evaluations run");
        assert_eq!(s.evals.iter().map(|e| e.0).collect::<Vec<_>>(), [330, 660, 990, 1010, 1320, 1650, 1980, 2000]);
        assert_eq!(&s.evals[..4], &first.evals[..], "the first leg's evaluations are kept");
        assert_eq!(metric_steps(&dir), [330, 660, 990, 1010, 1320, 1650, 1980, 2000]);
        // The replay came back whole: the first 1010 rows are the first leg's, the cut episode
        // ends at row 1010 as a timeout, and 990 new rows follow (49 episodes and a part).
        let (obs, act, timeouts) = replay_rows(&dir);
        assert_eq!((obs.len(), act.len()), (4000, 2000));
        assert_eq!((&obs[..2020], &act[..1010]), (&obs1[..], &act1[..]));
        assert!(timeouts[1009] && !timeouts[1008]);
        assert_eq!(timeouts.iter().filter(|&&t| t).count(), 50 + 1 + 49 + 1);
        // The learner came back too: 1600 updates in all (2000 steps less 400 random ones),
        // where a learner restarted from scratch would count 990.
        let meta: serde_json::Value =
            serde_json::from_slice(&std::fs::read(s.policies[7].join("sac.json")).expect("sac.json")).expect("json");
        assert_eq!(meta["step"], 1600);
        assert!(s.evals[7].1 > -4.0, "the resumed run still reaches: {:?}", s.evals);
        finals.push(s.evals);
    }
    assert_eq!(finals[0], finals[1], "a resumed run is reproducible");
    let dir = tmp.path().join("a");
    // Resuming a finished run at its length adds nothing; a shorter length, another setting,
    // no --resume or a damaged checkpoint is an error that names it and leaves the run as it was.
    let again = train_sac(&make, &resumable_run(2000), &dir, true, &mut |_| panic!("no new evaluation")).expect("no-op");
    assert_eq!(again.evals, finals[0]);
    let metrics = std::fs::read_to_string(dir.join("metrics.jsonl")).expect("metrics");
    let err = train_sac(&make, &resumable_run(1500), &dir, true, &mut |_| {}).expect_err("shorter").to_string();
    assert!(err.contains("2000 env steps") && err.contains("--steps 1500"), "{err}");
    let mut other = resumable_run(3000);
    other.agent.reward_scale = 2.0;
    let err = train_sac(&make, &other, &dir, true, &mut |_| {}).expect_err("other settings").to_string();
    assert!(err.contains("agent.reward_scale (the run has 1.0, this call asks 2.0)"), "{err}");
    let err = train_sac(&make, &resumable_run(3000), &dir, false, &mut |_| {}).expect_err("no --resume").to_string();
    assert!(err.contains("already holds a SAC run") && err.contains("--resume"), "{err}");
    let replay = dir.join("resume/replay.ot");
    let bytes = std::fs::read(&replay).expect("read");
    std::fs::write(&replay, &bytes[..bytes.len() / 2]).expect("truncate");
    let err = format!("{:#}", train_sac(&make, &resumable_run(3000), &dir, true, &mut |_| {}).expect_err("damaged"));
    assert!(err.contains("resume checkpoint") && err.contains("replay.ot"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("metrics.jsonl")).expect("metrics"), metrics);
    assert!(dir.join("policies/step-000002000/sac.json").is_file());
}

#[test]
fn resume_on_a_folder_without_a_checkpoint_starts_the_run_but_never_replaces_one() {
    let _guard = lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let make = || -> nspg_agents::Result<Box<dyn Env>> { Ok(Box::new(Reach::new())) };
    // A run killed before its first evaluation (an empty metrics file) starts again.
    let dir = tmp.path().join("killed");
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::fs::write(dir.join("metrics.jsonl"), "").expect("write");
    let s = train_sac(&make, &small_run(600), &dir, true, &mut |_| {}).expect("start");
    assert_eq!(metric_steps(&dir), [300, 600]);
    assert_eq!(s.evals.len(), 2);
    // A run with evaluations but no checkpoint (made before runs were resumable) is kept.
    let old = tmp.path().join("old");
    std::fs::create_dir_all(&old).expect("mkdir");
    std::fs::write(old.join("metrics.jsonl"), "{\"step\": 100}\n").expect("write");
    let err = train_sac(&make, &small_run(600), &old, true, &mut |_| {}).expect_err("kept").to_string();
    assert!(err.contains("without a resume checkpoint"), "{err}");
    assert_eq!(std::fs::read_to_string(old.join("metrics.jsonl")).expect("read"), "{\"step\": 100}\n");
}

#[test]
fn nspg_sac_killed_mid_run_resumes_with_the_same_command() {
    // Its child process loads the cores; the in-process resume test beside it was seen to lose
    // its reproducibility under that load (a timing-dependent race, not yet found), so the two
    // do not overlap.
    let _guard = lock();
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("run");
    let args = |steps: &str| -> Vec<String> {
        let mut a: Vec<String> = ["sac", "--env", "Hopper-v5", "--eval-every", "150", "--eval-episodes", "1", "--learning-starts", "100"]
            .map(String::from)
            .to_vec();
        a.extend(["--hidden", "64,64", "--steps", steps, "--out"].map(String::from));
        a.push(out.display().to_string());
        a
    };
    let nspg = env!("CARGO_BIN_EXE_nspg");
    let mut child = std::process::Command::new(nspg).args(args("3000")).stderr(std::process::Stdio::null()).spawn().expect("spawn");
    let state = out.join("resume/state.json");
    let t0 = std::time::Instant::now();
    while !state.is_file() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().expect("kill");
    let _ = child.wait();
    assert!(state.is_file(), "no checkpoint within 120 s");
    let mut resumed = args("3000");
    resumed.push("--resume".into());
    let run = std::process::Command::new(nspg).args(&resumed).env("RUST_BACKTRACE", "0").output().expect("resume");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).expect("summary json");
    let steps: Vec<u64> = summary["evals"].as_array().expect("evals").iter().map(|e| e[0].as_u64().expect("step")).collect();
    assert_eq!(steps, (1..=20).map(|k| 150 * k).collect::<Vec<u64>>());
    assert_eq!(metric_steps(&out), steps, "every evaluation once, in order");
    // Another setting on --resume is refused, naming it.
    let mut other = resumed.clone();
    other.extend(["--reward-scale".into(), "3".into()]);
    let run = std::process::Command::new(nspg).args(&other).env("RUST_BACKTRACE", "0").output().expect("resume");
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("agent.reward_scale (the run has 1.0, this call asks 3.0)"), "{err}");
}

#[test]
fn ogbench_s_recipe_flags_reach_the_run_one_update_every_train_interval_steps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("run");
    let args = [
        "sac",
        "--env",
        "Hopper-v5",
        "--steps",
        "500",
        "--eval-every",
        "500",
        "--eval-episodes",
        "1",
        "--learning-starts",
        "100",
        "--hidden",
        "16,16",
        "--critic-hidden",
        "32,32,32",
        "--train-interval",
        "4",
        "--terminate-at-end",
        "--mean-q",
        "--lr",
        "1e-4",
        "--target-entropy",
        "-1.5",
        "--out",
    ];
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_nspg")).args(args).arg(&out).env("RUST_BACKTRACE", "0").output().expect("run");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let cfg: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("config.json")).expect("config")).expect("json");
    let a = &cfg["agent"];
    assert_eq!((a["critic_hidden_dims"].clone(), a["train_interval"].clone()), (serde_json::json!([32, 32, 32]), serde_json::json!(4)));
    assert_eq!((a["terminate_at_end"].clone(), a["min_q"].clone()), (serde_json::json!(true), serde_json::json!(false)));
    for k in ["actor_lr", "critic_lr", "alpha_lr"] {
        assert_eq!(a[k], 1e-4, "{k}");
    }
    // Updates at steps 104, 108, …, 500: 100 of them, where an update per step would make 400.
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("policies/step-000000500/sac.json")).expect("sac.json")).expect("json");
    assert_eq!(meta["step"], 100);
}
