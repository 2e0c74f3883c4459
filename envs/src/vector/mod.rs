//! The native vector env: N environments of one id stepped on worker threads, with Gymnasium's
//! NEXT_STEP autoreset, writing observations straight into a caller's buffer (`f64` rows for
//! state observations, `u8` frames for pixels). The Python package's vector env and the agents'
//! evaluation both run on it.
//!
//! The calling thread and `min(N, threads) - 1` persistent workers run every operation (step,
//! reset, state, set_state, render) together. A step of state envs is claimed one env at a time
//! from a shared counter ([`Schedule::Auto`]): a thread that the OS or a slow env holds up does
//! not hold up the batch, so the batch waits at most one env step for its last thread. Pixel
//! envs, resets, renders and state reads keep to fixed contiguous chunks, one per thread (a
//! thread that renders an env holds a render context for it). Results depend only on the envs,
//! never on which thread stepped them.
//!
//! The threads are a pool (`pool.rs`, which knows nothing of envs): its workers spin for up to
//! [`SPIN`] after a job before they park, so a vector env stepped in a loop hands work over
//! without a wake-up, and an idle one uses no CPU. A panic in a sub-env is caught on the thread
//! that stepped it and reported as [`VectorError::Panicked`]. Pure Rust, so it is tested
//! without Python.

mod asynchronous;
mod pool;

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use crate::env::{Env, Info, ResetOptions, State, Step, check_action};
use crate::error::EnvError;
use crate::image::{Image, Observation};
use crate::space::DType;
use pool::{Pool, lock};

pub use asynchronous::{AsyncStep, AsyncVectorEnv};
pub use pool::SPIN;

/// What can go wrong in a vector-env operation.
#[derive(Debug, thiserror::Error)]
pub enum VectorError {
    /// A sub-environment failed.
    #[error("sub-env {index}: {source}")]
    Env {
        /// The index of the sub-env.
        index: usize,
        /// Its error.
        source: EnvError,
    },
    /// Sub-envs failed during a step (the first is reported); the others advanced one step, so
    /// the batch is not in lockstep any more (reset it, or the failed ones).
    #[error("sub-env {index}: {source} (sub-envs {failed:?} did not step; any others advanced one step)")]
    StepFailed {
        /// The first failed sub-env.
        index: usize,
        /// Its error.
        source: EnvError,
        /// Every sub-env that failed.
        failed: Vec<usize>,
    },
    /// An input with the wrong shape.
    #[error("{0}")]
    Shape(String),
    /// A call that does not fit the env's configuration or state (an env id out of range or in
    /// flight, a `recv` with too few envs in flight, a `batch_size` out of range).
    #[error("{0}")]
    Usage(String),
    /// A worker thread is gone (it could not be started, or failed outside any sub-env).
    #[error("a worker thread of the vector env stopped unexpectedly")]
    WorkerLost,
    /// A sub-env panicked (a bug in that env); its state is unknown, so the vector env refuses
    /// every later operation.
    #[error("sub-env {index} panicked: {message} (the vector env cannot be used any more; make a new one)")]
    Panicked {
        /// The sub-env.
        index: usize,
        /// The panic's message.
        message: String,
    },
}

/// Shorthand for vector-env results.
pub type Result<T> = std::result::Result<T, VectorError>;

/// An element type of an observation buffer: `f64` rows for state observations (pixels are
/// accepted too, as exact byte values), `u8` frames for pixel observations.
pub trait ObsElem: Copy {
    /// Writes one observation into its row (same length), or says why it cannot.
    fn write_row(row: &mut [Self], obs: &Observation) -> std::result::Result<(), String>;
}

impl ObsElem for f64 {
    fn write_row(row: &mut [f64], obs: &Observation) -> std::result::Result<(), String> {
        check_row_len(row.len(), obs)?;
        match obs {
            Observation::State(v) => row.copy_from_slice(v),
            Observation::Pixels(img) => row.iter_mut().zip(&img.rgb).for_each(|(d, &b)| *d = f64::from(b)),
        }
        Ok(())
    }
}

impl ObsElem for u8 {
    fn write_row(row: &mut [u8], obs: &Observation) -> std::result::Result<(), String> {
        check_row_len(row.len(), obs)?;
        match obs {
            Observation::Pixels(img) => row.copy_from_slice(&img.rgb),
            Observation::State(_) => return Err("state observations need a float64 buffer, not uint8".into()),
        }
        Ok(())
    }
}

fn check_row_len(row: usize, obs: &Observation) -> std::result::Result<(), String> {
    if row == obs.len() { Ok(()) } else { Err(format!("an observation has {} entries, the buffer row {row}", obs.len())) }
}

/// One sub-env and its autoreset flag.
#[derive(Debug)]
struct Slot {
    env: Box<dyn Env>,
    /// The last step ended the episode: the next `step` resets instead (NEXT_STEP).
    autoreset: bool,
    /// A call into this env panicked (its message): the env's state is unknown, so every later
    /// operation on the vector env is refused.
    panicked: Option<String>,
}

impl Slot {
    fn step(&mut self, action: &[f64]) -> std::result::Result<Step, EnvError> {
        if self.autoreset {
            let (obs, info) = self.env.reset(None, &ResetOptions::default())?;
            self.autoreset = false;
            return Ok(Step { obs, reward: 0.0, terminated: false, truncated: false, info });
        }
        let step = self.env.step(action)?;
        self.autoreset = step.terminated || step.truncated;
        Ok(step)
    }
}

/// How the envs of one operation are shared out between the threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Schedule {
    /// Steps are claimed one env at a time from a shared counter by whichever thread is free
    /// (so a thread that the OS or a slow env holds up does not hold up the batch), except for
    /// pixel envs, which keep to their threads: each thread that renders an env holds a render
    /// context for it. Resets, renders and state reads keep to fixed threads as well.
    #[default]
    Auto,
    /// Every operation works on fixed contiguous chunks, one per thread.
    Static,
    /// Steps are claimed from a shared counter for every kind of env (pixel envs then build a
    /// render context on each thread that steps them).
    Dynamic,
}

/// A borrowed sub-env (see [`VectorEnv::first`]).
pub struct EnvRef<'a>(std::sync::MutexGuard<'a, Slot>);

impl std::ops::Deref for EnvRef<'_> {
    type Target = dyn Env;
    fn deref(&self) -> &(dyn Env + 'static) {
        self.0.env.as_ref()
    }
}

impl std::fmt::Debug for EnvRef<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.env.fmt(f)
    }
}

/// The results of one batched step, one entry per sub-env.
#[derive(Debug, Default)]
pub struct VectorStep {
    /// Rewards.
    pub reward: Vec<f64>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Info dicts.
    pub info: Vec<Info>,
}

/// N environments of one id, stepped in parallel.
#[derive(Debug)]
pub struct VectorEnv {
    /// The threads (the caller's and the workers), first so that they are joined before the
    /// sub-envs drop, as a worker's render context goes with its thread.
    pool: Pool,
    /// Every sub-env; each operation locks a slot on the one thread that claimed it.
    slots: Arc<[Mutex<Slot>]>,
    /// The fixed chunk of each thread (0 is the caller's), for static operations.
    ranges: Arc<[Range<usize>]>,
    schedule: Schedule,
    /// Whether steps are claimed from a shared counter (from `schedule` and the obs type).
    dynamic_steps: bool,
    /// The first sub-env that panicked, and its message: every later operation is refused.
    panicked: Option<(usize, String)>,
    num_envs: usize,
    obs_dim: usize,
    act_dim: usize,
}

/// Splits `n` items into `k` contiguous ranges of near-equal size.
fn split(n: usize, k: usize) -> Vec<Range<usize>> {
    let (base, extra) = (n / k, n % k);
    let mut start = 0;
    (0..k)
        .map(|i| {
            let len = base + usize::from(i < extra);
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}

/// The message of a caught panic.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| (*s).to_owned()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "a panic".into())
}

impl VectorEnv {
    /// Builds a batch from `envs` (all of one id) with `threads` workers in all (the calling
    /// thread included), clamped to `1..=envs.len()`, and the default [`Schedule::Auto`].
    pub fn new(envs: Vec<Box<dyn Env>>, threads: usize) -> Result<Self> {
        Self::with_schedule(envs, threads, Schedule::Auto)
    }

    /// As [`new`](Self::new), with a chosen [`Schedule`].
    pub fn with_schedule(envs: Vec<Box<dyn Env>>, threads: usize, schedule: Schedule) -> Result<Self> {
        let num_envs = envs.len();
        let first = envs.first().ok_or_else(|| VectorError::Shape("num_envs must be at least 1".into()))?;
        let obs_dim = first.observation_space().size();
        let act_dim = first.action_space().size();
        let pixels = first.observation_space().dtype == DType::Uint8;
        let dynamic_steps = match schedule {
            Schedule::Auto => !pixels,
            Schedule::Static => false,
            Schedule::Dynamic => true,
        };
        let ranges: Arc<[Range<usize>]> = split(num_envs, threads.clamp(1, num_envs)).into();
        let slots: Arc<[Mutex<Slot>]> = envs.into_iter().map(|env| Mutex::new(Slot { env, autoreset: false, panicked: None })).collect();
        let pool = Pool::new(ranges.len(), |tid| format!("nspg-vec-{}", ranges.get(tid).map_or(tid, |r| r.start)))
            .map_err(|_| VectorError::WorkerLost)?;
        Ok(Self { pool, slots, ranges, schedule, dynamic_steps, panicked: None, num_envs, obs_dim, act_dim })
    }

    /// The number of sub-envs.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// The number of threads stepping (the caller's included).
    pub fn num_threads(&self) -> usize {
        self.pool.threads()
    }

    /// The schedule this vector env was made with.
    pub fn schedule(&self) -> Schedule {
        self.schedule
    }

    /// The observation size of one sub-env.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The action size of one sub-env.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// The first sub-env (for its spaces and spec).
    pub fn first(&self) -> Option<EnvRef<'_>> {
        self.slots.first().map(|m| EnvRef(lock(m)))
    }

    /// Runs `f(index, slot)` on every sub-env in parallel and returns the results in order:
    /// claimed one at a time from a shared counter when `dynamic`, else in each thread's chunk.
    /// A panic in `f` is caught per env and makes this and every later call an error.
    fn map<R, F>(&mut self, dynamic: bool, f: F) -> Result<Vec<R>>
    where
        R: Send + 'static,
        F: Fn(usize, &mut Slot) -> R + Send + Sync + 'static,
    {
        if let Some((index, message)) = &self.panicked {
            return Err(VectorError::Panicked { index: *index, message: message.clone() });
        }
        let n = self.num_envs;
        let results: Arc<[Mutex<Option<std::thread::Result<R>>>]> = (0..n).map(|_| Mutex::new(None)).collect();
        let job = {
            let (slots, ranges, results) = (Arc::clone(&self.slots), Arc::clone(&self.ranges), Arc::clone(&results));
            let next = AtomicUsize::new(0);
            move |tid: usize| {
                let run = |i: usize| {
                    let mut slot = lock(&slots[i]);
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i, &mut slot)));
                    if let Err(p) = &r {
                        slot.panicked = Some(panic_message(p.as_ref()));
                    }
                    *lock(&results[i]) = Some(r);
                };
                if dynamic {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break;
                        }
                        run(i);
                    }
                } else if let Some(range) = ranges.get(tid) {
                    range.clone().for_each(run);
                }
            }
        };
        // Claimed steps may run on any thread: a worker that has not started when the caller's
        // share ends is not waited for. Static chunks stay on their threads (pixel envs hold
        // their render context there).
        let ran = if dynamic { self.pool.run_any_thread(job) } else { self.pool.run(job) };
        ran.map_err(|pool::WorkerLost| VectorError::WorkerLost)?;
        let mut out = Vec::with_capacity(n);
        for (index, r) in results.iter().enumerate() {
            match lock(r).take() {
                Some(Ok(r)) => out.push(r),
                Some(Err(p)) => {
                    let message = panic_message(p.as_ref());
                    self.panicked = Some((index, message.clone()));
                    return Err(VectorError::Panicked { index, message });
                }
                None => return Err(VectorError::WorkerLost),
            }
        }
        Ok(out)
    }

    /// Resets every sub-env (`seeds[i]` as in `Env::reset`) and writes the observations into
    /// `obs` (row-major `num_envs × obs_dim`).
    pub fn reset<T: ObsElem>(&mut self, seeds: &[Option<u64>], obs: &mut [T]) -> Result<Vec<Info>> {
        self.reset_with(seeds, &ResetOptions::default(), obs)
    }

    /// As [`reset`](Self::reset), with the same reset options for every sub-env (an OGBench
    /// `task_id`); the autoresets after an episode's end use no options.
    pub fn reset_with<T: ObsElem>(&mut self, seeds: &[Option<u64>], options: &ResetOptions, obs: &mut [T]) -> Result<Vec<Info>> {
        if seeds.len() != self.num_envs {
            return Err(VectorError::Shape(format!("expected {} seeds, got {}", self.num_envs, seeds.len())));
        }
        self.check_obs_buffer(obs)?;
        let seeds: Arc<[Option<u64>]> = seeds.into();
        let options = Arc::new(options.clone());
        let results = self.map(false, move |i, slot| {
            slot.autoreset = false;
            slot.env.reset(seeds[i], &options)
        })?;
        let mut infos = Vec::with_capacity(self.num_envs);
        for (i, (r, row)) in results.into_iter().zip(obs.chunks_exact_mut(self.obs_dim)).enumerate() {
            let (o, info) = r.map_err(|source| VectorError::Env { index: i, source })?;
            T::write_row(row, &o).map_err(VectorError::Shape)?;
            infos.push(info);
        }
        Ok(infos)
    }

    /// Steps every sub-env with its row of `actions` (`num_envs × act_dim`, checked for shape and
    /// finiteness before anything moves), autoresetting those whose previous step ended an episode.
    pub fn step<T: ObsElem>(&mut self, actions: &[f64], obs: &mut [T]) -> Result<VectorStep> {
        self.step_inner(actions, None, obs)
    }

    /// As [`step`](Self::step), but only the sub-envs with `active[i]` move (an evaluation's
    /// finished episodes stay finished): the other rows of `obs` keep their values, their reward
    /// is 0, their flags false and their info empty, and their actions are not read.
    pub fn step_active<T: ObsElem>(&mut self, actions: &[f64], active: &[bool], obs: &mut [T]) -> Result<VectorStep> {
        if active.len() != self.num_envs {
            return Err(VectorError::Shape(format!("expected {} active flags, got {}", self.num_envs, active.len())));
        }
        self.step_inner(actions, Some(active.into()), obs)
    }

    fn step_inner<T: ObsElem>(&mut self, actions: &[f64], active: Option<Arc<[bool]>>, obs: &mut [T]) -> Result<VectorStep> {
        if actions.len() != self.num_envs * self.act_dim {
            return Err(VectorError::Shape(format!(
                "actions have {} entries, expected shape ({}, {})",
                actions.len(),
                self.num_envs,
                self.act_dim
            )));
        }
        self.check_obs_buffer(obs)?;
        let is_active = |i: usize| active.as_ref().is_none_or(|a| a[i]);
        for (index, a) in actions.chunks_exact(self.act_dim).enumerate() {
            if is_active(index) {
                check_action(a, self.act_dim).map_err(|source| VectorError::Env { index, source })?;
            }
        }
        let act_dim = self.act_dim;
        let actions: Arc<[f64]> = actions.into();
        let mask = active.clone();
        let results = self.map(self.dynamic_steps, move |i, slot| {
            if mask.as_ref().is_some_and(|a| !a[i]) {
                return None;
            }
            Some(slot.step(&actions[i * act_dim..(i + 1) * act_dim]))
        })?;
        let mut out = VectorStep {
            reward: Vec::with_capacity(self.num_envs),
            terminated: Vec::with_capacity(self.num_envs),
            truncated: Vec::with_capacity(self.num_envs),
            info: Vec::with_capacity(self.num_envs),
        };
        let mut first_err = None;
        let mut failed = Vec::new();
        for (i, (r, row)) in results.into_iter().zip(obs.chunks_exact_mut(self.obs_dim)).enumerate() {
            match r {
                None => {
                    out.reward.push(0.0);
                    out.terminated.push(false);
                    out.truncated.push(false);
                    out.info.push(Info::default());
                }
                Some(Ok(s)) => {
                    if let Err(m) = T::write_row(row, &s.obs) {
                        failed.push(i);
                        first_err.get_or_insert((i, EnvError::BadState(m)));
                    }
                    out.reward.push(s.reward);
                    out.terminated.push(s.terminated);
                    out.truncated.push(s.truncated);
                    out.info.push(s.info);
                }
                Some(Err(source)) => {
                    failed.push(i);
                    first_err.get_or_insert((i, source));
                }
            }
        }
        match first_err {
            None => Ok(out),
            Some((index, source)) => Err(VectorError::StepFailed { index, source, failed }),
        }
    }

    /// An RGB frame of every sub-env (each rendered on the thread that steps it).
    pub fn render(&mut self) -> Result<Vec<Image>> {
        let frames = self.map(false, |_, slot| slot.env.render())?;
        frames.into_iter().enumerate().map(|(index, r)| r.map_err(|source| VectorError::Env { index, source })).collect()
    }

    /// The qpos/qvel of every sub-env.
    pub fn states(&mut self) -> Result<Vec<State>> {
        self.map(false, |_, slot| slot.env.state())
    }

    /// Sets the state of sub-env `index` (and clears its autoreset flag); returns its observation.
    pub fn set_state(&mut self, index: usize, state: State) -> Result<Observation> {
        if index >= self.num_envs {
            return Err(VectorError::Shape(format!("sub-env index {index} out of range (num_envs = {})", self.num_envs)));
        }
        let state = Arc::new(state);
        let results = self.map(false, move |i, slot| {
            (i == index).then(|| {
                slot.autoreset = false;
                slot.env.set_state(&state).map(|()| slot.env.observation())
            })
        })?;
        match results.into_iter().nth(index).flatten() {
            Some(r) => r.map_err(|source| VectorError::Env { index, source }),
            None => Err(VectorError::WorkerLost),
        }
    }

    fn check_obs_buffer<T>(&self, obs: &[T]) -> Result<()> {
        if obs.len() == self.num_envs * self.obs_dim {
            Ok(())
        } else {
            Err(VectorError::Shape(format!("observation buffer has {} entries, expected {} × {}", obs.len(), self.num_envs, self.obs_dim)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn envs(n: usize) -> Vec<Box<dyn Env>> {
        (0..n)
            .map(|_| crate::registry::make_with_limit("Hopper-v5", &serde_json::json!({"max_episode_steps": 5}), true).expect("hopper"))
            .collect()
    }

    #[test]
    fn split_is_contiguous_and_balanced() {
        assert_eq!(split(5, 2), vec![0..3, 3..5]);
        assert_eq!(split(8, 3), vec![0..3, 3..6, 6..8]);
    }

    #[test]
    fn parallel_equals_serial_with_next_step_autoreset() {
        for schedule in [Schedule::Auto, Schedule::Static, Schedule::Dynamic] {
            parallel_equals_serial(schedule);
        }
    }

    fn parallel_equals_serial(schedule: Schedule) {
        let n = 5;
        let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
        let mut par = VectorEnv::with_schedule(envs(n), 3, schedule).expect("batch");
        let mut ser = VectorEnv::new(envs(n), 1).expect("batch");
        assert_eq!(par.num_threads(), 3);
        assert_eq!(par.dynamic_steps, schedule != Schedule::Static);
        let d = par.obs_dim();
        let (mut o1, mut o2) = (vec![0.0; n * d], vec![0.0; n * d]);
        par.reset(&seeds, &mut o1).expect("reset");
        ser.reset(&seeds, &mut o2).expect("reset");
        assert_eq!(o1, o2);
        let actions = vec![0.1; n * par.act_dim()];
        for t in 0..12 {
            let a = par.step(&actions, &mut o1).expect("step");
            let b = ser.step(&actions, &mut o2).expect("step");
            assert_eq!(o1, o2);
            assert_eq!(a.reward, b.reward);
            // 5-step limit: steps 5 and 11 (1-based) truncate, steps 6 and 12 are autoresets.
            assert_eq!(a.truncated[0], t == 4 || t == 10, "t={t}");
            if t == 5 || t == 11 {
                assert_eq!(a.reward[0], 0.0);
                assert!(!a.terminated[0] && !a.truncated[0]);
            }
        }
    }

    #[test]
    fn bad_actions_name_the_sub_env() {
        let mut b = VectorEnv::new(envs(2), 2).expect("batch");
        let mut o = vec![0.0; 2 * b.obs_dim()];
        b.reset(&[Some(0), Some(1)], &mut o).expect("reset");
        let err = b.step(&[0.0; 3], &mut o).expect_err("short").to_string();
        assert!(err.contains("(2, 3)"), "{err}");
        let err = b.step(&[0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0], &mut o).expect_err("nan").to_string();
        assert!(err.contains("sub-env 1") && err.contains("entry 1"), "{err}");
    }
}
