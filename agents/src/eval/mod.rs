//! The evaluation protocol of the paper: E episodes of the task env, actions from the policy's own
//! rule (`DiffusionAgent::act`: N_a candidates, argmax of the ensemble-mean target Q, clipped to
//! [-1, 1]; FQL: its one-step policy with fresh noise; ReBRAC: tanh(μ); IQL: clip(μ)), D4RL-normalised score where the task has reference scores, else the mean return.
//! OGBench's protocol for envs with a `success` flag (agents.md §2.8): the success rate is the
//! mean of `info["success"]` at each episode's final step, reported ×100 as the score.
//! Pixel policies see the env's frames stacked on the channel axis, the deque filled with the
//! first frame at reset (FQL's `FrameStackWrapper`).

pub mod policy;

use nspg_envs::{DType, Env, InfoValue, ResetOptions, VectorEnv, make, normalized_score};
use tch::{Device, Kind, Tensor};

use crate::data::obs_tensor;
use policy::Policy;

/// The outcome of one evaluation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EvalResult {
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// D4RL normalised score (×100) if the task has reference scores.
    pub normalized_score: Option<f64>,
    /// Mean episode length.
    pub mean_length: f64,
    /// Fraction of episodes whose final step reported `success` (envs with that info key).
    pub success_rate: Option<f64>,
}

impl EvalResult {
    /// The number reported as "score": the success rate ×100 for goal-reaching envs, else the
    /// normalised score if any, else the mean return.
    pub fn score(&self) -> f64 {
        self.success_rate.map(|s| 100.0 * s).or(self.normalized_score).unwrap_or(self.mean_return)
    }
}

/// The most episodes an evaluation steps at once. Each env holds its own MuJoCo data (about 90 MB
/// for a cube env), so a larger evaluation runs in waves of this many, one after another, with the
/// same reset seeds; OGBench's 50 episodes per task run in one wave, as before there were waves.
pub const MAX_CONCURRENT_EPISODES: usize = 50;

/// Runs `episodes` episodes of `task` made with `kwargs` in lockstep (one batched action
/// selection per step, at most [`MAX_CONCURRENT_EPISODES`] at a time), with reset seeds
/// `seed, seed + 1, …`.
pub fn evaluate(
    agent: &dyn Policy,
    task: &str,
    kwargs: &serde_json::Value,
    episodes: usize,
    seed: u64,
    device: Device,
) -> crate::Result<EvalResult> {
    let make_env = || Ok(make(task, kwargs)?);
    let mut r = run_episodes_in_waves(agent, &make_env, episodes, seed, &ResetOptions::default(), device, &mut || ())?.summary();
    r.normalized_score = normalized_score(task, r.mean_return)?;
    Ok(r)
}

/// `episodes` episodes of envs made by `make_env`, [`MAX_CONCURRENT_EPISODES`] at a time (each
/// wave in lockstep, as [`run_episodes`], its envs made when it starts and dropped when it ends),
/// with reset seeds `seed, seed + 1, …` across the waves; the outcomes in episode order.
pub fn run_episodes_in_waves(
    agent: &dyn Policy,
    make_env: &dyn Fn() -> crate::Result<Box<dyn Env>>,
    episodes: usize,
    seed: u64,
    options: &ResetOptions,
    device: Device,
    on_done: &mut dyn FnMut(),
) -> crate::Result<Episodes> {
    crate::ensure!(episodes > 0, "no evaluation episodes");
    let mut all = Episodes::default();
    let mut start = 0;
    while start < episodes {
        let n = (episodes - start).min(MAX_CONCURRENT_EPISODES);
        let envs = (0..n).map(|_| make_env()).collect::<crate::Result<Vec<_>>>()?;
        let wave = run_episodes(agent, envs, seed + start as u64, options, device, on_done)?;
        all.returns.extend(wave.returns);
        all.lengths.extend(wave.lengths);
        all.success.extend(wave.success);
        start += n;
    }
    Ok(all)
}

/// Per-env frame deques of a pixel policy: S frames of H·W·C bytes each, oldest first.
struct FrameStacks {
    stack: usize,
    frame: usize,
    frames: Vec<Vec<u8>>,
}

impl FrameStacks {
    fn new(envs: usize, stack: usize, frame: usize, first: &[u8]) -> Self {
        let frames = (0..envs).map(|i| first[i * frame..(i + 1) * frame].repeat(stack)).collect();
        Self { stack, frame, frames }
    }

    fn push(&mut self, i: usize, frame: &[u8]) {
        let f = &mut self.frames[i];
        f.copy_within(self.frame.., 0);
        let at = (self.stack - 1) * self.frame;
        f[at..].copy_from_slice(frame);
    }

    /// The stacked observations (B, H, W, S·C) of envs `idx`.
    fn tensor(&self, idx: &[usize], shape: [i64; 3]) -> Tensor {
        let [h, w, c] = shape;
        let (b, s) = (idx.len() as i64, self.stack as i64);
        let flat: Vec<u8> = idx.iter().flat_map(|&i| self.frames[i].iter().copied()).collect();
        Tensor::from_slice(&flat).view([b, s, h, w, c]).permute([0, 2, 3, 1, 4]).reshape([b, h, w, s * c])
    }
}

/// The flag an info value holds, if it is one.
fn flag(v: &InfoValue) -> Option<bool> {
    match v {
        InfoValue::Bool(b) => Some(*b),
        InfoValue::Float(x) => Some(*x != 0.0),
        InfoValue::Int(i) => Some(*i != 0),
        _ => None,
    }
}

/// The per-episode outcomes of an evaluation, in episode order.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Episodes {
    /// Undiscounted returns.
    pub returns: Vec<f64>,
    /// Lengths in steps.
    pub lengths: Vec<usize>,
    /// `info["success"]` at each episode's final step, where the env reports it.
    pub success: Vec<Option<bool>>,
}

impl Episodes {
    /// The mean return, length and success rate (success only if every episode reported it).
    pub fn summary(&self) -> EvalResult {
        let n = self.returns.len().max(1) as f64;
        let success_rate = (!self.success.is_empty() && self.success.iter().all(Option::is_some))
            .then(|| self.success.iter().filter(|s| **s == Some(true)).count() as f64 / n);
        EvalResult {
            mean_return: self.returns.iter().sum::<f64>() / n,
            normalized_score: None,
            mean_length: self.lengths.iter().sum::<usize>() as f64 / n,
            success_rate,
        }
    }
}

/// One episode in each of `envs` (reset seeds `seed, seed + 1, …`, reset with `options`, e.g. an
/// OGBench `task_id`) in lockstep with any [`Policy`], stepped by the native vector env (finished
/// episodes stay finished), observations on `device`, calling `on_done` once per finished
/// episode; every episode's outcome.
pub fn run_episodes(
    agent: &dyn Policy,
    envs: Vec<Box<dyn Env>>,
    seed: u64,
    options: &ResetOptions,
    device: Device,
    on_done: &mut dyn FnMut(),
) -> crate::Result<Episodes> {
    let episodes = envs.len();
    crate::ensure!(episodes > 0, "no evaluation episodes");
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let space = envs[0].observation_space().clone();
    let pixels = space.dtype == DType::Uint8;
    let mut venv = VectorEnv::new(envs, threads)?;
    let (d, a_dim) = (venv.obs_dim(), venv.act_dim());
    let seeds: Vec<Option<u64>> = (0..episodes as u64).map(|i| Some(seed + i)).collect();
    let stack = agent.frame_stack().max(1);
    let frame_shape: [i64; 3] = match space.shape.as_slice() {
        &[h, w, c] if pixels => [h as i64, w as i64, c as i64],
        _ => [0; 3],
    };
    if pixels {
        let want = vec![frame_shape[0], frame_shape[1], frame_shape[2] * stack as i64];
        crate::ensure!(
            agent.obs_shape() == want,
            "the policy takes observations of shape {:?} ({stack} stacked frames), but the env gives frames of shape {:?}",
            agent.obs_shape(),
            space.shape
        );
    } else {
        crate::ensure!(
            agent.obs_shape() == vec![d as i64],
            "the policy takes observations of shape {:?}, but the env gives state vectors of size {d}",
            agent.obs_shape()
        );
    }
    let mut obs_f = vec![0.0f64; if pixels { 0 } else { episodes * d }];
    let mut obs_u = vec![0u8; if pixels { episodes * d } else { 0 }];
    if pixels {
        venv.reset_with(&seeds, options, &mut obs_u)?;
    } else {
        venv.reset_with(&seeds, options, &mut obs_f)?;
    }
    let mut stacks = pixels.then(|| FrameStacks::new(episodes, stack, d, &obs_u));
    let mut alive: Vec<bool> = vec![true; episodes];
    let mut returns = vec![0.0; episodes];
    let mut lengths = vec![0usize; episodes];
    let mut success: Vec<Option<bool>> = vec![None; episodes];
    let mut actions = vec![0.0f64; episodes * a_dim];
    while alive.iter().any(|&a| a) {
        let idx: Vec<usize> = (0..episodes).filter(|&i| alive[i]).collect();
        let input = match &stacks {
            Some(st) => st.tensor(&idx, frame_shape).to_device(device),
            None => {
                let rows: Vec<Vec<f64>> = idx.iter().map(|&i| obs_f[i * d..(i + 1) * d].to_vec()).collect();
                obs_tensor(&rows, device)
            }
        };
        let chosen = agent.act(&input).to_device(Device::Cpu).to_kind(Kind::Float);
        let chosen: Vec<f32> = Vec::try_from(chosen.view([-1]))?;
        for (j, &i) in idx.iter().enumerate() {
            for (dst, &x) in actions[i * a_dim..(i + 1) * a_dim].iter_mut().zip(&chosen[j * a_dim..(j + 1) * a_dim]) {
                *dst = f64::from(x);
            }
        }
        let s = if pixels { venv.step_active(&actions, &alive, &mut obs_u)? } else { venv.step_active(&actions, &alive, &mut obs_f)? };
        for &i in &idx {
            returns[i] += s.reward[i];
            lengths[i] += 1;
            if let Some(st) = stacks.as_mut() {
                st.push(i, &obs_u[i * d..(i + 1) * d]);
            }
            if s.terminated[i] || s.truncated[i] {
                alive[i] = false;
                success[i] = s.info[i].get("success").and_then(flag);
                on_done();
            }
        }
    }
    Ok(Episodes { returns, lengths, success })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A policy that always pushes with `push` on every action dimension.
    #[derive(Debug)]
    struct Constant {
        obs: i64,
        act: i64,
        push: f64,
    }

    impl Policy for Constant {
        fn obs_dim(&self) -> i64 {
            self.obs
        }
        fn act_dim(&self) -> i64 {
            self.act
        }
        fn act(&self, obs: &Tensor) -> Tensor {
            Tensor::full([obs.size()[0], self.act], self.push, (Kind::Float, obs.device()))
        }
    }

    /// More episodes than one wave holds: each episode is the one its reset seed gives alone.
    #[test]
    fn waves_keep_each_episodes_reset_seed() {
        let task = "Hopper-v5";
        let kw = serde_json::Value::Null;
        let policy = Constant { obs: 11, act: 3, push: 0.3 };
        let n = MAX_CONCURRENT_EPISODES + 7;
        let mut done = 0;
        let all = run_episodes_in_waves(&policy, &|| Ok(make(task, &kw)?), n, 40, &ResetOptions::default(), Device::Cpu, &mut || done += 1)
            .expect("waves");
        assert_eq!((all.returns.len(), all.lengths.len(), all.success.len(), done), (n, n, n, n));
        for i in [0, 1, MAX_CONCURRENT_EPISODES - 1, MAX_CONCURRENT_EPISODES, n - 1] {
            let alone = run_episodes(
                &policy,
                vec![make(task, &kw).expect("env")],
                40 + i as u64,
                &ResetOptions::default(),
                Device::Cpu,
                &mut || (),
            )
            .expect("alone");
            assert_eq!((all.returns[i], all.lengths[i]), (alone.returns[0], alone.lengths[0]), "episode {i}");
        }
        assert!(all.lengths.iter().any(|&l| l != all.lengths[0]), "the seeds should give different episodes: {:?}", all.lengths);
        let r = evaluate(&policy, task, &kw, n, 40, Device::Cpu).expect("evaluate");
        assert!((r.mean_length - all.lengths.iter().sum::<usize>() as f64 / n as f64).abs() < 1e-12);
        assert!(run_episodes_in_waves(&policy, &|| Ok(make(task, &kw)?), 0, 0, &ResetOptions::default(), Device::Cpu, &mut || ()).is_err());
    }
}
