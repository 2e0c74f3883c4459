//! What the cube and puzzle tasks share of an episode (ogbench's `ManipSpaceEnv`): the evaluation
//! task, the success flag, 'pre' timing's outcome of the state before the action, the goal, and
//! their part of the full state.

use crate::env::{Info, InfoValue, ResetOptions};
use crate::error::{EnvError, Result};
use crate::mujoco_env::{GoalScene, Outcome};
use crate::physics::Physics;
use crate::rng::Rng;

/// The episode state common to the manipulation tasks.
#[derive(Debug, Default)]
pub struct Episode {
    /// The current evaluation task (0-based), if any.
    pub cur_task: Option<usize>,
    /// Success of the current state (ogbench's `_success`).
    pub success: bool,
    /// `success_timing = pre`: success, reward and termination of the state before the action.
    pub pre: Option<(bool, f64, bool)>,
    /// `_cur_goal_ob`: the goal observation, or with `use_oracle_rep` the oracle representation.
    pub goal_ob: Option<Vec<f64>>,
    /// The goal scene for the env to render (pixel goals, the `render_goal` option).
    pub goal_scene: Option<GoalScene>,
}

impl Episode {
    /// Task mode: `reward_task_id`, else the `task_id` option, else a random one of `n` tasks
    /// (0-based, kept as the current task).
    pub fn choose_task(&mut self, reward_task_id: Option<usize>, options: &ResetOptions, rng: &mut Rng, n: usize) -> usize {
        let t = match (reward_task_id, options.task_id) {
            (Some(t), _) | (None, Some(t)) => t - 1,
            (None, None) => (rng.next_f64() * n as f64) as usize % n,
        };
        self.cur_task = Some(t);
        t
    }

    /// Data-collection mode: no evaluation task and no goal.
    pub fn no_task(&mut self) {
        self.cur_task = None;
        self.goal_ob = None;
        self.goal_scene = None;
    }

    /// Keeps the goal of a task-mode reset: its observation `ob` and, when the goal is a frame
    /// (`frame_goal`) or `render_goal` asks for one, a copy of the scene to render.
    pub fn keep_goal(&mut self, p: &Physics, ob: Vec<f64>, frame_goal: bool, render_goal: bool) {
        self.goal_ob = Some(ob);
        self.goal_scene = GoalScene::capture(p, frame_goal, render_goal);
    }

    /// The reset info's `goal` vector, unless the goal is a frame (the env adds that one).
    pub fn insert_goal(&self, info: &mut Info, vector_goal: bool) {
        if let Some(g) = self.goal_ob.as_ref().filter(|_| vector_goal) {
            info.insert("goal", InfoValue::Vector(g.clone()));
        }
    }

    /// A task's reset info: its step info `info` with the goal vector when `vector_goal`.
    pub fn reset_info(&self, mut info: Info, vector_goal: bool) -> Info {
        self.insert_goal(&mut info, vector_goal);
        info
    }

    /// A step's outcome: 'pre' timing's (success, reward, terminated) of the state before the
    /// action when `pre` holds one (taken from [`Episode::pre`]), else `success` with `now()`'s
    /// (reward, terminated) of the state after it; `info` gains `success`.
    pub fn outcome(pre: Option<(bool, f64, bool)>, success: bool, now: impl FnOnce() -> (f64, bool), mut info: Info) -> Outcome {
        let (success, reward, terminated) = pre.unwrap_or_else(|| {
            let (reward, terminated) = now();
            (success, reward, terminated)
        });
        info.insert("success", InfoValue::Bool(success));
        Outcome { reward, terminated, info }
    }

    /// `task_id` (1-based, −1 without one) and `success`, the shared keys of the full state.
    pub fn state(&self) -> Vec<(String, Vec<f64>)> {
        vec![
            ("task_id".into(), vec![self.cur_task.map_or(-1.0, |t| (t + 1) as f64)]),
            ("success".into(), vec![f64::from(u8::from(self.success))]),
        ]
    }

    /// Restores `task_id` (checked against `num_tasks`) or `success`; `Ok(false)` for other keys.
    pub fn set_state(&mut self, key: &str, value: &[f64], num_tasks: usize) -> Result<bool> {
        match key {
            "task_id" => {
                let t = one(key, value)?;
                self.cur_task = match t as i64 {
                    -1 => None,
                    i if (1..=num_tasks as i64).contains(&i) && t.fract() == 0.0 => Some(i as usize - 1),
                    _ => return Err(EnvError::BadState(format!("task_id {t} is not -1 or 1..={num_tasks}"))),
                };
            }
            "success" => self.success = one(key, value)? != 0.0,
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// The value of a one-number state key.
pub fn one(key: &str, value: &[f64]) -> Result<f64> {
    match value {
        [x] => Ok(*x),
        _ => Err(EnvError::BadState(format!("'{key}' has {} entries, expected 1", value.len()))),
    }
}

/// A state index in `0..n` (`target_block`, `target_button`).
pub fn index(key: &str, value: &[f64], n: usize, what: &str) -> Result<usize> {
    let x = one(key, value)?;
    if x < 0.0 || x.fract() != 0.0 || x as usize >= n {
        return Err(EnvError::BadState(format!("{key} {x} is not {what}")));
    }
    Ok(x as usize)
}
