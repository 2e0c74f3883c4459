//! The vector envs' workers spin only while they are being stepped: an idle vector env (the
//! synchronous one and the asynchronous one) parks them (no CPU use), and a sub-env that panics
//! or fails on a worker is an error, not a hang. A separate test binary, so other tests' threads
//! do not share the CPU accounting.

use nspg_envs::{
    AsyncVectorEnv, BoxSpace, DType, Env, EnvError, EnvSpec, Info, Observation, ResetOptions, Schedule, State, Step, VectorEnv,
    VectorError, make_with_limit,
};

/// CPU ticks (utime + stime, 1/100 s) of each of this process's threads named `prefix*`, by
/// thread id (threads that exit between two reads drop out of the comparison).
fn worker_ticks_of(prefix: &str) -> std::collections::HashMap<String, u64> {
    let mut ticks = std::collections::HashMap::new();
    for task in std::fs::read_dir("/proc/self/task").expect("procfs").flatten() {
        let comm = std::fs::read_to_string(task.path().join("comm")).unwrap_or_default();
        if !comm.starts_with(prefix) {
            continue;
        }
        let stat = std::fs::read_to_string(task.path().join("stat")).unwrap_or_default();
        // Fields after the ')' that closes the thread name: state is field 3, utime 14, stime 15.
        let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
        let f: Vec<&str> = rest.split_whitespace().collect();
        let t = f.get(11).and_then(|x| x.parse::<u64>().ok()).unwrap_or(0) + f.get(12).and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
        ticks.insert(task.file_name().to_string_lossy().into_owned(), t);
    }
    ticks
}

/// [`worker_ticks_of`] the synchronous vector env's workers.
fn worker_ticks() -> std::collections::HashMap<String, u64> {
    worker_ticks_of("nspg-vec")
}

/// Ticks used between two reads, summed over the threads present in both.
fn ticks_between(before: &std::collections::HashMap<String, u64>, after: &std::collections::HashMap<String, u64>) -> u64 {
    after.iter().filter_map(|(tid, a)| before.get(tid).map(|b| a.saturating_sub(*b))).sum()
}

#[test]
fn an_idle_vector_env_uses_no_cpu() {
    let envs: Vec<Box<dyn Env>> = (0..4).map(|_| make_with_limit("Hopper-v5", &serde_json::Value::Null, true).expect("make")).collect();
    let mut v = VectorEnv::new(envs, 4).expect("vector env");
    let mut obs = vec![0.0; 4 * v.obs_dim()];
    v.reset(&[Some(0), Some(1), Some(2), Some(3)], &mut obs).expect("reset");
    let actions = vec![0.1; 4 * v.act_dim()];
    for _ in 0..200 {
        v.step(&actions, &mut obs).expect("step");
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    let before = worker_ticks();
    std::thread::sleep(std::time::Duration::from_millis(600));
    let after = worker_ticks();
    assert!(!after.is_empty(), "no nspg-vec worker threads found");
    let used = ticks_between(&before, &after);
    // 3 spinning workers would use ~180 ticks in 0.6 s; parked ones use none.
    assert!(used <= 5, "idle workers used {used} ticks in 0.6 s");
    // And they wake up for the next step.
    v.step(&actions, &mut obs).expect("step after idling");
}

#[test]
fn an_idle_async_vector_env_uses_no_cpu() {
    let envs: Vec<Box<dyn Env>> = (0..4).map(|_| make_with_limit("Hopper-v5", &serde_json::Value::Null, true).expect("make")).collect();
    let mut v = AsyncVectorEnv::new(envs, 2, 3).expect("async vector env");
    let mut obs = vec![0.0; 2 * v.obs_dim()];
    v.async_reset(&[Some(0), Some(1), Some(2), Some(3)], &ResetOptions::default()).expect("reset");
    let actions = vec![0.1; 2 * v.act_dim()];
    for _ in 0..200 {
        let s = v.recv(&mut obs).expect("recv");
        v.send(&actions, &s.env_ids).expect("send");
    }
    // Drain what is in flight, then idle with nothing to do.
    while v.in_flight() >= 2 {
        v.recv(&mut obs).expect("recv");
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    let before = worker_ticks_of("nspg-async");
    std::thread::sleep(std::time::Duration::from_millis(600));
    let after = worker_ticks_of("nspg-async");
    assert_eq!(after.len(), 2, "two async workers beside the caller");
    let used = ticks_between(&before, &after);
    assert!(used <= 5, "idle async workers used {used} ticks in 0.6 s");
}

/// An env whose `step` panics when the action's first entry is below -0.5, fails (a MuJoCo
/// error) above 0.5, and steps otherwise: a bug in a user's env must not hang the vector env.
#[derive(Debug)]
struct Panicky {
    spec: EnvSpec,
    space: BoxSpace,
}

impl Env for Panicky {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn observation_space(&self) -> &BoxSpace {
        &self.space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.space
    }
    fn dt(&self) -> f64 {
        0.1
    }
    fn reset(&mut self, _: Option<u64>, _: &ResetOptions) -> nspg_envs::Result<(Observation, Info)> {
        Ok((Observation::State(vec![0.0]), Info::default()))
    }
    fn step(&mut self, a: &[f64]) -> nspg_envs::Result<Step> {
        match a[0] {
            x if x < -0.5 => panic!("a bug in a user env"),
            x if x > 0.5 => Err(EnvError::Mujoco("unstable".into())),
            x => Ok(Step { obs: Observation::State(vec![x]), reward: 1.0, terminated: false, truncated: false, info: Info::default() }),
        }
    }
    fn state(&self) -> State {
        State { qpos: vec![], qvel: vec![] }
    }
    fn set_state(&mut self, _: &State) -> nspg_envs::Result<()> {
        Ok(())
    }
    fn observation(&self) -> Observation {
        Observation::State(vec![0.0])
    }
}

fn panicky(n: usize) -> Vec<Box<dyn Env>> {
    let spec = EnvSpec { id: "panicky".into(), max_episode_steps: None, reward_threshold: None, ref_scores: None };
    let space = BoxSpace::bounded(vec![-1.0], vec![1.0], DType::Float32);
    (0..n).map(|_| Box::new(Panicky { spec: spec.clone(), space: space.clone() }) as Box<dyn Env>).collect()
}

#[test]
fn a_panicking_sub_env_is_an_error_not_a_hang() {
    let make = || panicky(3);
    for schedule in [Schedule::Auto, Schedule::Static, Schedule::Dynamic] {
        // Only sub-env 1 steps (on whichever thread claims it), then all of them (the caller's
        // chunk panics too): both are errors naming a sub-env, and the vector env refuses more.
        let mut v = VectorEnv::with_schedule(make(), 2, schedule).expect("vector env");
        let mut obs = vec![0.0; 3];
        v.reset(&[Some(0), Some(1), Some(2)], &mut obs).expect("reset");
        let r = v.step_active(&[-1.0; 3], &[false, true, false], &mut obs);
        assert!(matches!(&r, Err(VectorError::Panicked { index: 1, message }) if message.contains("a bug in a user env")), "{r:?}");
        let again = v.reset(&[None, None, None], &mut obs);
        assert!(matches!(again, Err(VectorError::Panicked { index: 1, .. })), "{again:?}");
        let mut v = VectorEnv::with_schedule(make(), 2, schedule).expect("vector env");
        v.reset(&[Some(0), Some(1), Some(2)], &mut obs).expect("reset");
        let r = v.step(&[-1.0; 3], &mut obs);
        assert!(matches!(r, Err(VectorError::Panicked { index: 0, .. })), "{r:?}");
    }
}

#[test]
fn an_async_sub_env_that_fails_is_an_error_naming_it_and_the_others_still_come_back() {
    let mut v = AsyncVectorEnv::new(panicky(3), 3, 2).expect("async vector env");
    let mut obs = vec![0.0; 3];
    v.async_reset(&[Some(0), Some(1), Some(2)], &ResetOptions::default()).expect("reset");
    let ids = v.recv(&mut obs).expect("recv").env_ids;
    // Env 1's step fails (a MuJoCo error): the batch is an error naming it, and it is no longer
    // in flight; the two good results stay to be received.
    let a: Vec<f64> = ids.iter().map(|&i| if i == 1 { 0.9 } else { 0.25 }).collect();
    v.send(&a, &ids).expect("send");
    let r = v.recv(&mut obs);
    assert!(matches!(&r, Err(VectorError::Env { index: 1, source }) if source.to_string().contains("unstable")), "{r:?}");
    assert_eq!(v.in_flight(), 2);
    assert!(v.recv(&mut obs).expect_err("2 in flight, batch 3").to_string().contains("batch_size = 3"));
    // Env 1 is usable again; the next batch holds all three, the kept results included.
    v.send(&[0.5], &[1]).expect("send to the failed env again");
    let s = v.recv(&mut obs).expect("recv");
    let mut rows: Vec<(usize, f64, f64)> = s.env_ids.iter().enumerate().map(|(k, &i)| (i, obs[k], s.reward[k])).collect();
    rows.sort_by_key(|r| r.0);
    assert_eq!(rows, vec![(0, 0.25, 1.0), (1, 0.5, 1.0), (2, 0.25, 1.0)]);

    // And a panic is an error naming the env, after which every call is refused.
    let mut v = AsyncVectorEnv::new(panicky(3), 3, 2).expect("async vector env");
    let mut obs = vec![0.0; 3];
    v.async_reset(&[None; 3], &ResetOptions::default()).expect("reset");
    let s = v.recv(&mut obs).expect("recv");
    let a: Vec<f64> = s.env_ids.iter().map(|&i| if i == 2 { -0.9 } else { 0.0 }).collect();
    v.send(&a, &s.env_ids).expect("send");
    let r = v.recv(&mut obs);
    assert!(matches!(&r, Err(VectorError::Panicked { index: 2, message }) if message.contains("a bug in a user env")), "{r:?}");
    let again = v.send(&[0.0], &[0]);
    assert!(matches!(again, Err(VectorError::Panicked { index: 2, .. })), "{again:?}");
}
