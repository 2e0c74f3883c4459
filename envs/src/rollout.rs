//! The rollout loop the parity tests drive (`nspg rollout`): one episode of an env from a seeded
//! reset, or from an injected state, with given actions, recording observations, rewards, flags,
//! qpos/qvel and the numeric info values per step.

use crate::env::{Env, InfoValue, ResetOptions, State};
use crate::error::{EnvError, Result};
use crate::image::Observation;

/// A recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Observations: the post-reset one first, then one per step.
    pub obs: Vec<Observation>,
    /// Rewards per step.
    pub reward: Vec<f64>,
    /// Terminated flags per step.
    pub terminated: Vec<bool>,
    /// Truncated flags per step.
    pub truncated: Vec<bool>,
    /// qpos, post-reset first.
    pub qpos: Vec<Vec<f64>>,
    /// qvel, post-reset first.
    pub qvel: Vec<Vec<f64>>,
    /// Numeric info values per step, by key (in the env's key order).
    pub info: Vec<(&'static str, Vec<f64>)>,
    /// Numeric reset-info values (empty when the episode started from an injected state).
    pub reset_info: Vec<(&'static str, f64)>,
    /// The full state after reset (or after the injection): `Env::full_state`.
    pub init: Vec<(String, Vec<f64>)>,
    /// The full state after every step (empty unless asked for, [`run_episode_with`]), so a
    /// reference can be re-synced to it before each step.
    pub states: Vec<Vec<(String, Vec<f64>)>>,
}

/// A state to start from: qpos/qvel, or a full state.
#[derive(Debug, Clone, PartialEq)]
pub enum InitState {
    /// `Env::set_state`.
    QposQvel(State),
    /// `Env::set_full_state`.
    Full(Vec<(String, Vec<f64>)>),
}

fn info_number(v: &InfoValue) -> Option<f64> {
    match v {
        InfoValue::Float(x) => Some(*x),
        InfoValue::Int(i) => Some(*i as f64),
        InfoValue::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    }
}

/// Runs one episode of `env` from `reset(seed)` (then `set_state(init)` if given) with the rows of
/// `actions` (one action per row), stopping at termination, truncation or the end of the actions.
pub fn run_episode(
    env: &mut dyn Env,
    seed: u64,
    options: &ResetOptions,
    init: Option<&InitState>,
    actions: &[Vec<f64>],
) -> Result<Trajectory> {
    run_episode_with(env, seed, options, init, actions, false)
}

/// As [`run_episode`], and with `full_states` also the full state after every step
/// ([`Trajectory::states`]).
pub fn run_episode_with(
    env: &mut dyn Env,
    seed: u64,
    options: &ResetOptions,
    init: Option<&InitState>,
    actions: &[Vec<f64>],
    full_states: bool,
) -> Result<Trajectory> {
    let (mut obs0, mut reset_info) = env.reset(Some(seed), options)?;
    if let Some(state) = init {
        match state {
            InitState::QposQvel(s) => env.set_state(s)?,
            InitState::Full(entries) => env.set_full_state(entries)?,
        }
        obs0 = env.observation();
        // The reset info described the seeded state that was just replaced.
        reset_info = Default::default();
    }
    let s0 = env.state();
    let mut t = Trajectory {
        obs: vec![obs0],
        reward: vec![],
        terminated: vec![],
        truncated: vec![],
        qpos: vec![s0.qpos],
        qvel: vec![s0.qvel],
        info: vec![],
        reset_info: reset_info.iter().filter_map(|(k, v)| info_number(v).map(|x| (k, x))).collect(),
        init: env.full_state(),
        states: vec![],
    };
    for (i, action) in actions.iter().enumerate() {
        let step = env.step(action).map_err(|e| EnvError::AtStep { step: i, source: Box::new(e) })?;
        for (k, v) in step.info.iter() {
            let Some(x) = info_number(v) else { continue };
            match t.info.iter_mut().find(|(key, _)| *key == k) {
                Some((_, col)) => col.push(x),
                None if i == 0 => t.info.push((k, vec![x])),
                None => return Err(EnvError::LateInfoKey { step: i, key: k.to_string() }),
            }
        }
        let s = env.state();
        t.obs.push(step.obs);
        t.reward.push(step.reward);
        t.terminated.push(step.terminated);
        t.truncated.push(step.truncated);
        t.qpos.push(s.qpos);
        t.qvel.push(s.qvel);
        if full_states {
            t.states.push(env.full_state());
        }
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(t)
}
