//! Helpers shared by the cross-crate tests.

use nspg_envs::{Env, ResetOptions, Rng, make};

/// A seeded random action sequence for `env`, as rows.
pub fn random_actions(env: &dyn Env, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::seed_from_u64(seed);
    (0..n).map(|_| env.action_space().sample(&mut rng)).collect()
}

/// Steps a fresh `id` from `reset(seed)` with `actions`, returning the observations.
pub fn direct_observations(id: &str, seed: u64, actions: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut env = make(id, &serde_json::Value::Null).expect("make");
    let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).expect("reset");
    let mut out = vec![obs.to_f64()];
    for a in actions {
        let s = env.step(a).expect("step");
        out.push(s.obs.to_f64());
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}
