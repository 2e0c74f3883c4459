//! `nspg bench antmaze`: maze dataset generation rows/s (D4RL diverse, OGBench's ant and point
//! navigate, and with their policies given, OGBench's humanoid navigate and AntSoccer navigate)
//! beside the same env's raw steps/s, and the time for 1M rows.

use nspg_behaviour::antmaze::{EPISODE_ROWS, generate_antmaze, load_ant};
use nspg_behaviour::generate::{GenerateConfig, PlayOptions};
use nspg_behaviour::locomaze::generate_locomaze;
use nspg_behaviour::soccer::generate_soccer;
use nspg_envs::{ResetOptions, Rng, make};

use crate::table::Table;

/// One row of `nspg bench antmaze`: an AntMaze generator's rows/s beside its env's raw steps/s.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AntmazeBenchRow {
    /// The dataset id generated.
    pub dataset: String,
    /// The env it steps.
    pub env: String,
    /// `env.step` alone with uniform random actions (best of the repeats).
    pub env_steps_per_s: f64,
    /// The whole generator: navigator, the policy's forward pass, noise, physics, the file write.
    pub generate_steps_per_s: f64,
}

impl AntmazeBenchRow {
    /// generation / env: the share of the env's speed the generator keeps.
    pub fn ratio(&self) -> f64 {
        self.generate_steps_per_s / self.env_steps_per_s
    }

    /// Minutes for a 1M-row dataset at the measured generation speed.
    pub fn minutes_per_million(&self) -> f64 {
        1e6 / self.generate_steps_per_s / 60.0
    }
}

/// The policies `nspg bench antmaze` drives its generators with.
#[derive(Debug, Clone, Copy, Default)]
pub struct MazePolicies<'a> {
    /// The goal-reaching ant (`None`: the committed `ant-xy`); it also walks AntSoccer's ant.
    pub ant: Option<&'a std::path::Path>,
    /// A goal-reaching humanoid (`online-humanoid-xy-v0` snapshot): adds the HumanoidMaze row.
    pub humanoid: Option<&'a std::path::Path>,
    /// A dribbler (`online-antball-v0` snapshot): adds the AntSoccer row.
    pub dribbler: Option<&'a std::path::Path>,
}

/// Times the D4RL (`antmaze-medium-diverse-v2`) and OGBench (`antmaze-medium-navigate-v0`,
/// `pointmaze-medium-navigate-v0`, and with their policies `humanoidmaze-medium-navigate-v0`
/// and `antsoccer-arena-navigate-v0`) generators over about `steps` rows each (whole episodes),
/// in a temporary folder, beside random actions through the same env.
pub fn bench_antmaze(policies: MazePolicies, steps: usize, repeats: usize) -> anyhow::Result<Vec<AntmazeBenchRow>> {
    anyhow::ensure!(steps >= EPISODE_ROWS, "--steps {steps}: at least one episode ({EPISODE_ROWS} rows)");
    load_ant(policies.ant)?;
    let tmp = tempfile::tempdir()?;
    let mut rows = Vec::new();
    let plain = serde_json::json!({"terminate_at_goal": false});
    // (dataset, env, kwargs, rows per episode, policy)
    let mut cases = vec![
        ("antmaze-medium-diverse-v2", "antmaze-medium-diverse-v2", serde_json::Value::Null, EPISODE_ROWS, policies.ant),
        ("antmaze-medium-navigate-v0", "antmaze-medium-v0", plain.clone(), EPISODE_ROWS, policies.ant),
        // The point's expert is the subgoal direction: no policy.
        ("pointmaze-medium-navigate-v0", "pointmaze-medium-v0", plain.clone(), EPISODE_ROWS, None),
    ];
    if let Some(h) = policies.humanoid {
        cases.push(("humanoidmaze-medium-navigate-v0", "humanoidmaze-medium-v0", plain.clone(), 2001, Some(h)));
    }
    if let Some(d) = policies.dribbler {
        cases.push(("antsoccer-arena-navigate-v0", "antsoccer-arena-v0", plain, EPISODE_ROWS, Some(d)));
    }
    for (dataset, env_id, kwargs, episode_rows, policy) in cases {
        let episodes = steps.div_ceil(episode_rows);
        let steps = episodes * episode_rows;
        let (mut best_env, mut best_gen) = (0.0f64, 0.0f64);
        for rep in 0..repeats.max(1) {
            let mut env = make(env_id, &kwargs)?;
            let space = env.action_space().clone();
            let mut rng = Rng::seed_from_u64(rep as u64);
            env.reset(Some(0), &ResetOptions::default())?;
            let actions: Vec<Vec<f64>> = (0..steps).map(|_| space.sample(&mut rng)).collect();
            let t0 = std::time::Instant::now();
            for (t, a) in actions.iter().enumerate() {
                env.step(a)?;
                if (t + 1) % episode_rows == 0 {
                    env.reset(None, &ResetOptions::default())?;
                }
            }
            best_env = best_env.max(steps as f64 / t0.elapsed().as_secs_f64().max(1e-9));
            let ext = if dataset.contains("navigate") { "npz" } else { "hdf5" };
            let out = tmp.path().join(format!("{dataset}-{rep}.{ext}"));
            let args = GenerateConfig {
                env: dataset.into(),
                kwargs: serde_json::Value::Null,
                steps: Some(steps),
                seed: rep as u64,
                policy: policy.map(std::path::Path::to_path_buf),
                noise: None,
                out: out.clone(),
                play: PlayOptions { episodes: Some(episodes), val_episodes: Some(0), ..Default::default() },
            };
            let t0 = std::time::Instant::now();
            if dataset.starts_with("antsoccer") {
                generate_soccer(&args)?;
            } else if dataset.contains("navigate") {
                generate_locomaze(&args)?;
            } else {
                generate_antmaze(&args, steps)?;
            }
            best_gen = best_gen.max(steps as f64 / t0.elapsed().as_secs_f64().max(1e-9));
        }
        rows.push(AntmazeBenchRow {
            dataset: dataset.into(),
            env: env_id.into(),
            env_steps_per_s: best_env,
            generate_steps_per_s: best_gen,
        });
    }
    Ok(rows)
}

/// The markdown table of `nspg bench antmaze`.
pub fn antmaze_bench_table(rows: &[AntmazeBenchRow]) -> String {
    let mut t = Table::new(["dataset", "env", "env steps/s", "generation rows/s", "generation / env", "1M rows"]);
    for r in rows {
        t.row([
            r.dataset.clone(),
            r.env.clone(),
            format!("{:.0}", r.env_steps_per_s),
            format!("{:.0}", r.generate_steps_per_s),
            format!("{:.2}", r.ratio()),
            format!("{:.1} min", r.minutes_per_million()),
        ]);
    }
    t.markdown()
}
