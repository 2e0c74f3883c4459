//! The asynchronous vector env, EnvPool's `send`/`recv` mode: actions are sent for some env
//! ids, worker threads step those envs while the caller does other work (a policy's forward
//! pass on the previous batch), and `recv` returns the first `batch_size` envs that finished,
//! with their ids. A slow env never holds the others, and the physics of one batch overlaps the
//! policy of another.
//!
//! Each env keeps the synchronous env's rules: Gymnasium's NEXT_STEP autoreset (the step after
//! a done resets and returns reward 0 and both flags false), the time limit inside, actions
//! checked for shape and finiteness before anything is sent. An env's results depend only on
//! its seed and the actions sent to it, never on which thread stepped it or when: only the order
//! in which envs come back depends on timing.
//!
//! `num_threads` counts the threads that step, the caller's included, as in the synchronous env:
//! `num_threads - 1` background workers step while the caller does its own work, and the caller
//! steps queued envs itself while it waits in `recv` (its core is free then, and a worker the OS
//! has descheduled does not hold up the batch). State envs are claimed from one shared queue by
//! whichever thread is free; pixel envs keep to a fixed thread each (contiguous chunks, the
//! first the caller's, as in the synchronous env), since a thread that renders an env holds a
//! render context for it. Waits spin for up to [`SPIN`](super::SPIN) and then sleep on a
//! condition variable, so an idle env uses no CPU; they yield the core only when the threads
//! outnumber the cores.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use super::pool::{SPIN, lock, relax};
use super::{ObsElem, Result, Slot, VectorError, panic_message, split};
use crate::env::{Env, Info, ResetOptions, Step, check_action};
use crate::error::EnvError;
use crate::space::DType;

/// The results of one `recv`: `batch_size` envs, in the order they finished.
#[derive(Debug, Default)]
pub struct AsyncStep {
    /// The id of each env returned (its index in the vector env).
    pub env_ids: Vec<usize>,
    /// Rewards (0 for a reset or an autoreset).
    pub reward: Vec<f64>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Info dicts (a reset's or autoreset's info after a reset).
    pub info: Vec<Info>,
}

/// What a worker is asked to do with one env.
enum Op {
    /// Step with this action (or autoreset, if the last step ended the episode).
    Step(Vec<f64>),
    /// Reset with this seed and these options.
    Reset(Option<u64>, Arc<ResetOptions>),
}

/// One env's piece of work.
struct Task {
    env: usize,
    op: Op,
}

/// Why an env's work produced no result.
enum Failure {
    /// The env returned an error; the env is usable again (send to it or reset it).
    Env(EnvError),
    /// The env panicked (a bug): its state is unknown.
    Panic(String),
}

/// One env's finished work.
struct Done {
    env: usize,
    result: std::result::Result<Step, Failure>,
}

/// A queue that waiting threads spin on briefly and then sleep on.
struct Channel<T> {
    inner: Mutex<Inner<T>>,
    /// The queue's length, read without the lock by spinning waiters.
    len: AtomicUsize,
    wake: Condvar,
}

struct Inner<T> {
    items: VecDeque<T>,
    /// Threads asleep on `wake`, and how many items they wait for (1 for the workers' queues,
    /// `batch_size` for the results, which only the caller waits on).
    sleepers: usize,
    want: usize,
}

impl<T> Channel<T> {
    fn new() -> Self {
        Self { inner: Mutex::new(Inner { items: VecDeque::new(), sleepers: 0, want: 1 }), len: AtomicUsize::new(0), wake: Condvar::new() }
    }

    /// Appends `items` (at the front when `front`, in their order) and wakes sleepers that now
    /// have what they wait for. The sleepers are counted under the lock, so none is missed.
    fn push(&self, items: impl IntoIterator<Item = T>, front: bool) {
        let mut g = lock(&self.inner);
        if front {
            let items: Vec<T> = items.into_iter().collect();
            for it in items.into_iter().rev() {
                g.items.push_front(it);
            }
        } else {
            g.items.extend(items);
        }
        self.len.store(g.items.len(), Ordering::Release);
        if g.sleepers > 0 && g.items.len() >= g.want {
            self.wake.notify_all();
        }
    }

    /// Waits until the queue holds `n` items (spinning for up to [`SPIN`], then asleep) and takes
    /// them, or returns None once `stop` is set.
    fn take(&self, n: usize, stop: &AtomicBool, may_yield: bool) -> Option<Vec<T>> {
        let t0 = Instant::now();
        let mut spins = 0u32;
        while self.len.load(Ordering::Acquire) < n && !stop.load(Ordering::Acquire) {
            spins += 1;
            if spins.is_multiple_of(64) && t0.elapsed() > SPIN {
                break;
            }
            relax(spins, may_yield);
        }
        let mut g = lock(&self.inner);
        loop {
            if stop.load(Ordering::Acquire) {
                return None;
            }
            if g.items.len() >= n {
                let out: Vec<T> = g.items.drain(..n).collect();
                self.len.store(g.items.len(), Ordering::Release);
                return Some(out);
            }
            g.sleepers += 1;
            g.want = n;
            g = self.wake.wait(g).unwrap_or_else(std::sync::PoisonError::into_inner);
            g.sleepers -= 1;
        }
    }

    /// Takes the first item, if any, without waiting.
    fn try_take(&self) -> Option<T> {
        if self.len.load(Ordering::Acquire) == 0 {
            return None;
        }
        let mut g = lock(&self.inner);
        let item = g.items.pop_front();
        self.len.store(g.items.len(), Ordering::Release);
        item
    }

    /// The number of items queued (a snapshot).
    fn len(&self) -> usize {
        self.len.load(Ordering::Acquire)
    }

    /// Wakes every sleeper (after `stop` was set), taking the lock so that none is between its
    /// check of `stop` and its sleep.
    fn wake_all(&self) {
        let _g = lock(&self.inner);
        self.wake.notify_all();
    }
}

/// What the workers and the caller share.
struct Shared {
    slots: Box<[Mutex<Slot>]>,
    /// The queues: one shared by every thread (state envs), or one per thread (pixel envs), the
    /// first served by the caller in `recv`, the others by the workers.
    tasks: Box<[Channel<Task>]>,
    done: Channel<Done>,
    /// Set when the env is dropped: the workers return.
    stop: AtomicBool,
    /// Never set: the caller's wait for results does not end early.
    never: AtomicBool,
    /// Whether waits may yield the core (the threads outnumber the cores).
    may_yield: bool,
}

impl Shared {
    /// A worker's loop: take a task from queue `q`, run it on its env, report it.
    fn serve(&self, q: usize) {
        while let Some(tasks) = self.tasks[q].take(1, &self.stop, self.may_yield) {
            tasks.into_iter().for_each(|t| self.run(t));
        }
    }

    /// Runs one task on its env (on whichever thread calls this) and reports it.
    fn run(&self, Task { env, op }: Task) {
        let result = {
            let mut slot = lock(&self.slots[env]);
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match op {
                Op::Step(action) => slot.step(&action),
                Op::Reset(seed, options) => {
                    slot.autoreset = false;
                    slot.env.reset(seed, &options).map(|(obs, info)| Step { obs, reward: 0.0, terminated: false, truncated: false, info })
                }
            }));
            match r {
                Ok(r) => r.map_err(Failure::Env),
                Err(p) => {
                    let message = panic_message(p.as_ref());
                    slot.panicked = Some(message.clone());
                    Err(Failure::Panic(message))
                }
            }
        };
        self.done.push([Done { env, result }], false);
    }
}

/// N environments of one id stepped asynchronously: `send` actions for some envs, `recv` the
/// first `batch_size` that finished (see the module docs).
pub struct AsyncVectorEnv {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    /// The worker queue of each env.
    queue_of: Box<[usize]>,
    /// Per env: sent (or reset) and not yet received.
    in_flight: Vec<bool>,
    /// Per env: reset at least once (a step before the first reset is refused at `send`).
    started: Vec<bool>,
    pending: usize,
    /// The first env that panicked, and its message: every later operation is refused.
    panicked: Option<(usize, String)>,
    batch_size: usize,
    num_envs: usize,
    obs_dim: usize,
    act_dim: usize,
}

impl std::fmt::Debug for AsyncVectorEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AsyncVectorEnv")
            .field("num_envs", &self.num_envs)
            .field("batch_size", &self.batch_size)
            .field("num_threads", &self.num_threads())
            .field("in_flight", &self.pending)
            .finish_non_exhaustive()
    }
}

impl AsyncVectorEnv {
    /// Builds an asynchronous batch from `envs` (all of one id) that returns `batch_size` envs per
    /// `recv`, stepped by `threads` threads in all (clamped to `1..=envs.len()`): `threads - 1`
    /// background workers and the caller, while it waits in `recv`.
    pub fn new(envs: Vec<Box<dyn Env>>, batch_size: usize, threads: usize) -> Result<Self> {
        let num_envs = envs.len();
        let first = envs.first().ok_or_else(|| VectorError::Shape("num_envs must be at least 1".into()))?;
        if batch_size == 0 || batch_size > num_envs {
            return Err(VectorError::Usage(format!("batch_size must be in 1..=num_envs = {num_envs}, got {batch_size}")));
        }
        let obs_dim = first.observation_space().size();
        let act_dim = first.action_space().size();
        let pixels = first.observation_space().dtype == DType::Uint8;
        let threads = threads.clamp(1, num_envs);
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
        // Pixel envs keep to a thread each (its render context; chunk 0 is the caller's); state
        // envs go to one queue.
        let queue_of: Box<[usize]> = if pixels {
            let mut q = vec![0; num_envs];
            for (w, r) in split(num_envs, threads).into_iter().enumerate() {
                q[r].fill(w);
            }
            q.into()
        } else {
            vec![0; num_envs].into()
        };
        let queues = if pixels { threads } else { 1 };
        let shared = Arc::new(Shared {
            slots: envs.into_iter().map(|env| Mutex::new(Slot { env, autoreset: false, panicked: None })).collect(),
            tasks: (0..queues).map(|_| Channel::new()).collect(),
            done: Channel::new(),
            stop: AtomicBool::new(false),
            never: AtomicBool::new(false),
            may_yield: threads > cores,
        });
        let mut env = Self {
            shared,
            workers: Vec::with_capacity(threads - 1),
            queue_of,
            in_flight: vec![false; num_envs],
            started: vec![false; num_envs],
            pending: 0,
            panicked: None,
            batch_size,
            num_envs,
            obs_dim,
            act_dim,
        };
        for w in 1..threads {
            let shared = Arc::clone(&env.shared);
            let q = if pixels { w } else { 0 };
            // On failure, `env` drops: the workers already started are stopped and joined.
            let handle = std::thread::Builder::new()
                .name(format!("nspg-async-{w}"))
                .spawn(move || shared.serve(q))
                .map_err(|_| VectorError::WorkerLost)?;
            env.workers.push(handle);
        }
        Ok(env)
    }

    /// The number of sub-envs.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// How many envs each `recv` returns.
    pub fn batch_size(&self) -> usize {
        self.batch_size
    }

    /// The number of threads that step: the background workers and the caller.
    pub fn num_threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// The observation size of one sub-env.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The action size of one sub-env.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// How many envs were sent work whose results `recv` has not returned yet.
    pub fn in_flight(&self) -> usize {
        self.pending
    }

    /// Calls `f` on the first sub-env (for its spaces, spec and time step).
    pub fn with_first<R>(&self, f: impl FnOnce(&dyn Env) -> R) -> R {
        f(lock(&self.shared.slots[0]).env.as_ref())
    }

    fn check_usable(&self) -> Result<()> {
        match &self.panicked {
            Some((index, message)) => Err(VectorError::Panicked { index: *index, message: message.clone() }),
            None => Ok(()),
        }
    }

    /// Checks `env_ids`: in range, each once, none in flight.
    fn check_ids(&self, env_ids: &[usize]) -> Result<()> {
        if env_ids.is_empty() {
            return Err(VectorError::Usage("env_ids is empty: name at least one env".into()));
        }
        let mut seen = vec![false; self.num_envs];
        for &id in env_ids {
            if id >= self.num_envs {
                return Err(VectorError::Usage(format!("env_ids: {id} is out of range (num_envs = {})", self.num_envs)));
            }
            if std::mem::replace(&mut seen[id], true) {
                return Err(VectorError::Usage(format!("env_ids: {id} appears more than once")));
            }
            if self.in_flight[id] {
                return Err(VectorError::Usage(format!("env_ids: env {id} is already in flight (recv its result before sending it more)")));
            }
        }
        Ok(())
    }

    /// Queues `tasks` on their workers' queues and marks their envs in flight.
    fn dispatch(&mut self, tasks: Vec<Task>) {
        let mut per_queue: Vec<Vec<Task>> = (0..self.shared.tasks.len()).map(|_| Vec::new()).collect();
        for t in tasks {
            self.in_flight[t.env] = true;
            self.pending += 1;
            per_queue[self.queue_of[t.env]].push(t);
        }
        for (q, tasks) in per_queue.into_iter().enumerate() {
            if !tasks.is_empty() {
                self.shared.tasks[q].push(tasks, false);
            }
        }
    }

    /// Resets every sub-env (`seeds[i]` as in `Env::reset`, the same `options` for all); none may
    /// be in flight. The observations come back through `recv`, `batch_size` at a time.
    pub fn async_reset(&mut self, seeds: &[Option<u64>], options: &ResetOptions) -> Result<()> {
        let ids: Vec<usize> = (0..self.num_envs).collect();
        self.reset_envs(&ids, seeds, options)
    }

    /// Resets the sub-envs `env_ids` (`seeds[k]` for `env_ids[k]`), none of them in flight; their
    /// observations come back through `recv`.
    pub fn reset_envs(&mut self, env_ids: &[usize], seeds: &[Option<u64>], options: &ResetOptions) -> Result<()> {
        self.check_usable()?;
        if seeds.len() != env_ids.len() {
            return Err(VectorError::Shape(format!("expected {} seeds (one per env id), got {}", env_ids.len(), seeds.len())));
        }
        self.check_ids(env_ids)?;
        let options = Arc::new(options.clone());
        let tasks = env_ids.iter().zip(seeds).map(|(&env, &seed)| Task { env, op: Op::Reset(seed, Arc::clone(&options)) }).collect();
        for &id in env_ids {
            self.started[id] = true;
        }
        self.dispatch(tasks);
        Ok(())
    }

    /// Sends `actions` (row `k`, `act_dim` entries, for `env_ids[k]`) to be stepped; every id in
    /// range, named once, reset before and not in flight, and every action finite, or nothing is
    /// sent. An env whose last step ended its episode resets instead (NEXT_STEP).
    pub fn send(&mut self, actions: &[f64], env_ids: &[usize]) -> Result<()> {
        self.check_usable()?;
        if actions.len() != env_ids.len() * self.act_dim {
            return Err(VectorError::Shape(format!(
                "actions have {} entries, expected shape ({}, {}) for {} env ids",
                actions.len(),
                env_ids.len(),
                self.act_dim,
                env_ids.len()
            )));
        }
        self.check_ids(env_ids)?;
        for (&id, a) in env_ids.iter().zip(actions.chunks_exact(self.act_dim.max(1))) {
            if !self.started[id] {
                return Err(VectorError::Usage(format!("env_ids: env {id} was never reset (call async_reset first)")));
            }
            check_action(a, self.act_dim).map_err(|source| VectorError::Env { index: id, source })?;
        }
        let act_dim = self.act_dim;
        let tasks = env_ids
            .iter()
            .enumerate()
            .map(|(k, &env)| Task { env, op: Op::Step(actions[k * act_dim..(k + 1) * act_dim].to_vec()) })
            .collect();
        self.dispatch(tasks);
        Ok(())
    }

    /// Waits for the first `batch_size` envs to finish and writes their observations into `obs`
    /// (row-major `batch_size × obs_dim`, row `k` for `env_ids[k]`). Fewer than `batch_size` envs
    /// in flight is an error (it would wait for ever). If an env's step failed, the error names
    /// it; that env is no longer in flight, and the others' results stay to be received.
    pub fn recv<T: ObsElem>(&mut self, obs: &mut [T]) -> Result<AsyncStep> {
        self.check_usable()?;
        let m = self.batch_size;
        if obs.len() != m * self.obs_dim {
            return Err(VectorError::Shape(format!("observation buffer has {} entries, expected {m} × {}", obs.len(), self.obs_dim)));
        }
        if self.pending < m {
            return Err(VectorError::Usage(format!(
                "recv returns batch_size = {m} envs, but {} are in flight (send actions or async_reset first)",
                self.pending
            )));
        }
        // The caller steps queued envs itself while too few have finished (any state env; its
        // own chunk of pixel envs), instead of waiting for a worker that the OS may not be
        // running: its core is free meanwhile. Only the caller sends, so once its queue is empty
        // every env in flight is finished or on a worker.
        while self.shared.done.len() < m {
            match self.shared.tasks[0].try_take() {
                Some(task) => self.shared.run(task),
                None => break,
            }
        }
        let dones = self.shared.done.take(m, &self.shared.never, self.shared.may_yield).ok_or(VectorError::WorkerLost)?;
        let mut out = AsyncStep {
            env_ids: Vec::with_capacity(m),
            reward: Vec::with_capacity(m),
            terminated: Vec::with_capacity(m),
            truncated: Vec::with_capacity(m),
            info: Vec::with_capacity(m),
        };
        let mut kept = Vec::with_capacity(m);
        let mut failure = None;
        for d in dones {
            if d.result.is_err() && failure.is_none() {
                self.in_flight[d.env] = false;
                self.pending -= 1;
                failure = Some(d);
            } else {
                kept.push(d);
            }
        }
        if let Some(Done { env: index, result: Err(f) }) = failure {
            // The others' results go back to be received next time, in their order.
            self.shared.done.push(kept, true);
            return Err(match f {
                Failure::Env(source) => VectorError::Env { index, source },
                Failure::Panic(message) => {
                    self.panicked = Some((index, message.clone()));
                    VectorError::Panicked { index, message }
                }
            });
        }
        for (d, row) in kept.into_iter().zip(obs.chunks_exact_mut(self.obs_dim.max(1))) {
            self.in_flight[d.env] = false;
            self.pending -= 1;
            let Ok(s) = d.result else { return Err(VectorError::WorkerLost) };
            T::write_row(row, &s.obs).map_err(VectorError::Shape)?;
            out.env_ids.push(d.env);
            out.reward.push(s.reward);
            out.terminated.push(s.terminated);
            out.truncated.push(s.truncated);
            out.info.push(s.info);
        }
        Ok(out)
    }
}

impl Drop for AsyncVectorEnv {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for q in &self.shared.tasks {
            q.wake_all();
        }
        // Joined before the envs drop (with the last `Arc`), as a worker's render context goes
        // with its thread.
        for h in self.workers.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Observation;

    fn hoppers(n: usize, limit: usize) -> Vec<Box<dyn Env>> {
        (0..n)
            .map(|_| {
                crate::registry::make_with_limit("Hopper-v5", &serde_json::json!({ "max_episode_steps": limit }), true).expect("hopper")
            })
            .collect()
    }

    /// A deterministic policy of the env's own observation.
    fn policy(obs: &[f64], act_dim: usize) -> Vec<f64> {
        (0..act_dim).map(|j| (obs[j % obs.len()] * 3.0 + j as f64).sin()).collect()
    }

    /// Each env's trajectory (obs, reward, flags) over `steps` recvs.
    type Traj = Vec<Vec<(Vec<f64>, f64, bool, bool)>>;

    fn run_async(n: usize, batch: usize, threads: usize, rounds: usize) -> Traj {
        let mut env = AsyncVectorEnv::new(hoppers(n, 7), batch, threads).expect("async");
        let (d, a) = (env.obs_dim(), env.act_dim());
        let seeds: Vec<Option<u64>> = (0..n as u64).map(|s| Some(100 + s)).collect();
        env.async_reset(&seeds, &ResetOptions::default()).expect("reset");
        let mut traj: Traj = vec![Vec::new(); n];
        let mut obs = vec![0.0; batch * d];
        for _ in 0..rounds {
            let s = env.recv(&mut obs).expect("recv");
            let mut acts = Vec::with_capacity(batch * a);
            for (k, &id) in s.env_ids.iter().enumerate() {
                let o = &obs[k * d..(k + 1) * d];
                traj[id].push((o.to_vec(), s.reward[k], s.terminated[k], s.truncated[k]));
                acts.extend(policy(o, a));
            }
            env.send(&acts, &s.env_ids).expect("send");
        }
        traj
    }

    #[test]
    fn each_envs_results_are_those_of_the_env_alone_whatever_the_threads() {
        let (n, rounds) = (6, 40);
        // The reference: each env stepped on its own, with the same policy and autoreset rule.
        let mut reference: Traj = Vec::new();
        for (i, env) in hoppers(n, 7).into_iter().enumerate() {
            let mut slot = Slot { env, autoreset: false, panicked: None };
            let (o, _) = slot.env.reset(Some(100 + i as u64), &ResetOptions::default()).expect("reset");
            let Observation::State(mut o) = o else { panic!("state obs") };
            let mut t = vec![(o.clone(), 0.0, false, false)];
            for _ in 0..rounds {
                let s = slot.step(&policy(&o, 3)).expect("step");
                let Observation::State(next) = s.obs else { panic!("state obs") };
                o = next;
                t.push((o.clone(), s.reward, s.terminated, s.truncated));
            }
            reference.push(t);
        }
        for (batch, threads) in [(3, 1), (3, 3), (2, 2), (6, 2), (1, 4)] {
            let traj = run_async(n, batch, threads, rounds);
            let mut got = 0;
            for (i, t) in traj.iter().enumerate() {
                assert!(!t.is_empty(), "env {i} never came back (batch {batch}, threads {threads})");
                assert_eq!(t[..], reference[i][..t.len()], "env {i}, batch {batch}, threads {threads}");
                got += t.len();
            }
            assert_eq!(got, rounds * batch);
            // Every env crossed an episode end (7-step limit) in the longer runs: autoreset rows.
            if batch * rounds >= n * 10 {
                assert!(traj.iter().all(|t| t.iter().any(|r| r.3)), "batch {batch}");
            }
        }
    }

    #[test]
    fn bad_calls_are_errors_that_name_the_argument_and_leave_the_env_usable() {
        assert!(matches!(AsyncVectorEnv::new(hoppers(3, 7), 0, 1), Err(VectorError::Usage(m)) if m.contains("batch_size")));
        assert!(matches!(AsyncVectorEnv::new(hoppers(3, 7), 4, 1), Err(VectorError::Usage(m)) if m.contains("batch_size")));
        let mut env = AsyncVectorEnv::new(hoppers(3, 7), 2, 2).expect("async");
        let d = env.obs_dim();
        let mut obs = vec![0.0; 2 * d];
        let err = |r: Result<()>| r.expect_err("refused").to_string();
        // Nothing in flight: recv would wait for ever.
        assert!(env.recv(&mut obs).expect_err("nothing in flight").to_string().contains("batch_size = 2"));
        assert!(err(env.send(&[0.0; 3], &[0])).contains("never reset"));
        env.async_reset(&[Some(1), Some(2), Some(3)], &ResetOptions::default()).expect("reset");
        assert!(err(env.async_reset(&[None; 3], &ResetOptions::default())).contains("in flight"));
        let s = env.recv(&mut obs).expect("recv");
        let back = s.env_ids.clone();
        let other = (0..3).find(|i| !back.contains(i)).expect("one left");
        assert!(err(env.send(&[0.0; 3], &[7])).contains("env_ids: 7 is out of range"));
        assert!(err(env.send(&[0.0; 6], &[back[0], back[0]])).contains("appears more than once"));
        assert!(err(env.send(&[0.0; 3], &[other])).contains("already in flight"));
        assert!(err(env.send(&[0.0; 4], &[back[0]])).contains("expected shape (1, 3)"));
        assert!(err(env.send(&[0.0, f64::NAN, 0.0], &[back[0]])).contains(&format!("sub-env {}", back[0])));
        assert!(err(env.send(&[], &[])).contains("env_ids is empty"));
        assert!(env.recv(&mut vec![0.0; d]).expect_err("short buffer").to_string().contains("observation buffer"));
        // None of that moved anything: one env in flight, and the two back can be sent.
        assert_eq!(env.in_flight(), 1);
        env.send(&[0.1; 6], &back).expect("send");
        let s = env.recv(&mut obs).expect("recv");
        assert_eq!(s.env_ids.len(), 2);
    }

    #[test]
    fn dropping_with_work_in_flight_returns() {
        let mut env = AsyncVectorEnv::new(hoppers(4, 7), 2, 2).expect("async");
        env.async_reset(&[None; 4], &ResetOptions::default()).expect("reset");
        drop(env);
    }
}
