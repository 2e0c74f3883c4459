//! `nspg quickstart`: the main end-to-end job of the README. For now (until the agent lands) it
//! collects a small random-policy dataset from each locomotion env, checks the trajectories, times
//! the envs and writes a report; the training and evaluation stages are added by the agent issue.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ndarray::{Array1, ArrayD, IxDyn};
use nspg_datasets::{read_npz, write_npz, Array};
use nspg_envs::{make, Env, ResetOptions, Rng};
use serde::Serialize;

/// Per-env summary in the report.
#[derive(Debug, Clone, Serialize)]
pub struct EnvSummary {
    /// The env id.
    pub env: String,
    /// Transitions collected.
    pub transitions: usize,
    /// Episodes collected (complete or cut at the end).
    pub episodes: usize,
    /// Mean return of the complete episodes (all episodes if none completed).
    pub mean_return: f64,
    /// The dataset file.
    pub dataset: PathBuf,
}

/// Collects `steps` transitions of a uniform random policy into D4RL-style arrays and writes
/// them as `.npz` (observations, actions, rewards, terminals, timeouts, next_observations).
pub fn collect_random(env: &mut dyn Env, steps: usize, seed: u64, path: &Path) -> anyhow::Result<EnvSummary> {
    let mut rng = Rng::seed_from_u64(seed ^ 0x5eed);
    let (obs_dim, act_dim) = (env.observation_space().size(), env.action_space().size());
    let (mut obs, mut next, mut act) = (Vec::new(), Vec::new(), Vec::new());
    let (mut rew, mut term, mut tout) = (Vec::new(), Vec::new(), Vec::new());
    let (mut o, _) = env.reset(Some(seed), &ResetOptions::default())?;
    let (mut ret, mut returns, mut episodes) = (0.0, Vec::new(), 0usize);
    for _ in 0..steps {
        let a = env.action_space().sample(&mut rng);
        let s = env.step(&a)?;
        obs.extend_from_slice(&o);
        act.extend(a.iter().map(|&x| x as f32));
        next.extend_from_slice(&s.obs);
        rew.push(s.reward as f32);
        term.push(s.terminated);
        tout.push(s.truncated);
        ret += s.reward;
        o = s.obs;
        if s.terminated || s.truncated {
            returns.push(ret);
            ret = 0.0;
            episodes += 1;
            o = env.reset(None, &ResetOptions::default())?.0;
        }
    }
    if returns.is_empty() {
        returns.push(ret);
        episodes += 1;
    }
    let n = rew.len();
    let f32s = |v: &[f64], d: usize| -> anyhow::Result<Array> {
        Ok(Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, d]), v.iter().map(|&x| x as f32).collect())?))
    };
    let arrays = vec![
        ("observations", f32s(&obs, obs_dim)?),
        ("actions", Array::F32(ArrayD::from_shape_vec(IxDyn(&[n, act_dim]), act)?)),
        ("rewards", Array::F32(Array1::from(rew).into_dyn())),
        ("terminals", Array::Bool(Array1::from(term).into_dyn())),
        ("timeouts", Array::Bool(Array1::from(tout).into_dyn())),
        ("next_observations", f32s(&next, obs_dim)?),
    ];
    write_npz(path, &arrays, true)?;
    Ok(EnvSummary {
        env: env.spec().id.clone(),
        transitions: n,
        episodes,
        mean_return: returns.iter().sum::<f64>() / returns.len() as f64,
        dataset: path.to_path_buf(),
    })
}

/// Runs the quickstart into `out_dir` and returns the report's Markdown.
pub fn quickstart(out_dir: &Path, steps: usize, seed: u64) -> anyhow::Result<String> {
    std::fs::create_dir_all(out_dir)?;
    let ids = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"];
    let mut summaries = Vec::new();
    for id in ids {
        let mut env = make(id, &serde_json::Value::Null)?;
        let path = out_dir.join(format!("{}-random.npz", id.to_ascii_lowercase()));
        let summary = collect_random(env.as_mut(), steps, seed, &path)?;
        // Read the file back: the dataset must round-trip exactly.
        let back = read_npz(&path)?;
        let n = back.get("rewards").map(|a| a.shape()[0]).unwrap_or(0);
        anyhow::ensure!(n == summary.transitions, "{}: wrote {} transitions, read {n}", path.display(), summary.transitions);
        summaries.push(summary);
    }
    let bench = crate::bench::bench_envs(&[], 2000, 1, false)?;
    let mut md = String::from("# nspg quickstart report\n\n## Random-policy datasets\n\n");
    md += "| env | transitions | episodes | mean return | file |\n|---|---|---|---|---|\n";
    for s in &summaries {
        let _ = writeln!(md, "| {} | {} | {} | {:.1} | {} |", s.env, s.transitions, s.episodes, s.mean_return, s.dataset.display());
    }
    md += "\n## Env speed (one short run, no reference; see `nspg bench envs`)\n\n";
    md += &crate::bench::env_table(&bench);
    md += "\nThe NSAC training and evaluation stages join this report with the agent.\n";
    std::fs::write(out_dir.join("report.md"), &md)?;
    let json = serde_json::json!({"datasets": summaries, "bench": bench});
    std::fs::write(out_dir.join("report.json"), serde_json::to_string_pretty(&json)?)?;
    Ok(md)
}
