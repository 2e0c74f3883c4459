//! Checks every registered id (dm_control's suite test, EnvPool's determinism test): a new env
//! is covered the moment it is registered, with no hand-kept list of ids.

use nspg_envs::{EnvError, Observation, ResetOptions, Rng, ids, make, registration};
use serde_json::Value;

/// Steps after reset in each check (enough to leave the reset state, few enough for 90+ ids).
const STEPS: usize = 30;
/// Steps for ids with pixel observations, rendered with the fast preset (a reference-preset
/// frame of an OGBench scene takes about 0.3 s here).
const PIXEL_STEPS: usize = 5;

/// The kwargs and step count each check uses for `id`: its defaults, except that pixel envs
/// render with the fast preset (decided by the declared observation dtype, not by a list).
/// Worked out once per id for all the checks (a reference-preset pixel env is costly to make).
fn test_setup(id: &str) -> (Value, usize) {
    static SETUPS: std::sync::OnceLock<std::sync::Mutex<std::collections::HashMap<String, (Value, usize)>>> = std::sync::OnceLock::new();
    let setups = SETUPS.get_or_init(Default::default);
    if let Some(s) = setups.lock().unwrap_or_else(|e| e.into_inner()).get(id) {
        return s.clone();
    }
    // An env that takes the fast preset is made with it (cheaper than the reference scene);
    // one that does not know the keyword is made with its defaults.
    let fast = serde_json::json!({"render_quality": "fast"});
    let env = make(id, &fast).or_else(|_| make(id, &Value::Null)).unwrap_or_else(|e| panic!("{id}: {e}"));
    let setup = if env.observation_space().dtype == nspg_envs::DType::Uint8 { (fast, PIXEL_STEPS) } else { (Value::Null, STEPS) };
    setups.lock().unwrap_or_else(|e| e.into_inner()).insert(id.to_string(), setup.clone());
    setup
}

/// A trajectory of `env` from `reset(seed)` under random actions drawn from `action_seed`.
fn trajectory_of(env: &mut dyn nspg_envs::Env, id: &str, seed: u64, action_seed: u64, steps: usize) -> Vec<(Observation, f64, bool, bool)> {
    let mut rng = Rng::seed_from_u64(action_seed);
    let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap_or_else(|e| panic!("{id}: {e}"));
    let mut out = vec![(obs, 0.0, false, false)];
    for _ in 0..steps {
        let a = env.action_space().sample(&mut rng);
        let s = env.step(&a).unwrap_or_else(|e| panic!("{id}: {e}"));
        let done = s.terminated || s.truncated;
        out.push((s.obs, s.reward, s.terminated, s.truncated));
        if done {
            break;
        }
    }
    out
}

/// A fresh env's trajectory from `reset(seed)`.
fn trajectory(id: &str, seed: u64, action_seed: u64) -> Vec<(Observation, f64, bool, bool)> {
    let (kwargs, steps) = test_setup(id);
    let mut env = make(id, &kwargs).unwrap_or_else(|e| panic!("{id}: {e}"));
    trajectory_of(env.as_mut(), id, seed, action_seed, steps)
}

#[test]
fn the_registry_is_not_empty_and_ids_are_unique() {
    let all = ids();
    assert!(!all.is_empty());
    let mut sorted = all.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), all.len(), "duplicate ids");
    for id in all {
        let reg = registration(id).expect("registered");
        assert_eq!(reg.id, id);
        assert!(reg.max_episode_steps > 0, "{id}");
        assert!(!reg.description.is_empty(), "{id}");
    }
}

#[test]
fn every_id_is_deterministic_per_seed_even_after_other_episodes_and_differs_across_seeds() {
    for id in ids() {
        // Two fresh envs, then the second one re-seeded by its next resets (Gymnasium's
        // `reset(seed=...)`: nothing of the earlier episode may leak into the new one).
        let a = trajectory(id, 7, 1);
        let (kwargs, steps) = test_setup(id);
        let mut env = make(id, &kwargs).unwrap_or_else(|e| panic!("{id}: {e}"));
        let b = trajectory_of(env.as_mut(), id, 7, 1, steps);
        assert_eq!(a, b, "{id}: same seed and actions gave different trajectories");
        let c = trajectory_of(env.as_mut(), id, 8, 1, steps);
        assert_ne!(a, c, "{id}: seeds 7 and 8 gave the same trajectory");
        let again = trajectory_of(env.as_mut(), id, 7, 1, steps);
        assert_eq!(a, again, "{id}: reset(seed=7) after other episodes gave another trajectory");
    }
}

#[test]
fn every_observation_lies_in_its_space_and_actions_have_the_declared_shape() {
    for id in ids() {
        let (kwargs, steps) = test_setup(id);
        let mut env = make(id, &kwargs).expect("make");
        let space = env.observation_space().clone();
        let act = env.action_space().clone();
        assert_eq!(act.shape, vec![act.size()], "{id}: actions are 1-D");
        assert!(act.low.iter().zip(&act.high).all(|(l, h)| l.is_finite() && h.is_finite() && l < h), "{id}: bounded actions");
        let (obs, _) = env.reset(Some(0), &ResetOptions::default()).expect("reset");
        assert!(obs.within(&space), "{id}: reset observation outside its space");
        assert_eq!(obs, env.observation(), "{id}: observation() after reset");
        let mut rng = Rng::seed_from_u64(3);
        for t in 0..steps {
            let s = env.step(&act.sample(&mut rng)).expect("step");
            assert!(s.obs.within(&space), "{id}: step {t} observation outside its space");
            assert!(s.reward.is_finite(), "{id}: step {t} reward {}", s.reward);
            if s.terminated || s.truncated {
                break;
            }
        }
    }
}

#[test]
fn every_id_rejects_bad_actions_and_bad_options_and_stays_usable() {
    for id in ids() {
        let (kwargs, _) = test_setup(id);
        let mut env = make(id, &kwargs).expect("make");
        let n = env.action_space().size();
        assert!(matches!(env.step(&vec![0.0; n]), Err(EnvError::StepBeforeReset)), "{id}: step before reset");
        env.reset(Some(0), &ResetOptions::default()).expect("reset");
        let before = env.state();
        match env.step(&vec![0.0; n + 1]) {
            Err(EnvError::ActionShape { expected, got }) => assert_eq!((expected, got), (n, n + 1), "{id}"),
            other => panic!("{id}: a long action gave {other:?}"),
        }
        let mut nan = vec![0.0; n];
        nan[n - 1] = f64::NAN;
        match env.step(&nan) {
            Err(EnvError::NonFiniteAction { index, .. }) => assert_eq!(index, n - 1, "{id}"),
            other => panic!("{id}: a NaN action gave {other:?}"),
        }
        assert_eq!(env.state(), before, "{id}: a rejected action moved the env");
        let bad = ResetOptions { task_id: Some(usize::MAX), ..Default::default() };
        assert!(env.reset(Some(0), &bad).is_err(), "{id}: task_id {} accepted", usize::MAX);
        assert_eq!(env.state(), before, "{id}: a rejected reset option moved the env");
        env.step(&vec![0.0; n]).unwrap_or_else(|e| panic!("{id}: unusable after bad input: {e}"));
    }
}

#[test]
fn unknown_ids_and_keywords_name_the_valid_ones() {
    let msg = make("Hoper-v5", &Value::Null).expect_err("unknown id").to_string();
    assert!(msg.contains("Hopper-v5"), "{msg}");
    for id in ids() {
        let msg = make(id, &serde_json::json!({"no_such_kwarg": 1})).expect_err("unknown kwarg").to_string();
        assert!(msg.contains("no_such_kwarg") && msg.contains(id), "{id}: {msg}");
    }
}

#[test]
fn d4rl_ids_give_d4rls_normalised_score_as_a_fraction() {
    let env = nspg_envs::make("hopper-medium-v2", &Value::Null).expect("make");
    let (lo, hi) = nspg_envs::registration("hopper-medium-v2").expect("reg").ref_scores.expect("scores");
    assert_eq!(env.get_normalized_score(hi), Some(1.0));
    assert_eq!(env.get_normalized_score(lo), Some(0.0));
    let x = 1234.5;
    assert_eq!(env.get_normalized_score(x), Some((x - lo) / (hi - lo)));
    // The CLI's score is the same ×100.
    let cli = nspg_envs::normalized_score("hopper-medium-v2", x).expect("score").expect("some");
    assert!((cli - 100.0 * (x - lo) / (hi - lo)).abs() < 1e-9);
    let maze = nspg_envs::make("antmaze-umaze-v2", &Value::Null).expect("antmaze");
    assert_eq!(maze.get_normalized_score(1.0), Some(1.0));
    assert_eq!(nspg_envs::make("Hopper-v5", &Value::Null).expect("v5").get_normalized_score(1.0), None);
}
