//! Behaviour of the locomotion envs that needs no Python reference: shapes, seeding, errors,
//! time limits and the D4RL v2 differences.

use nspg_envs::{Env, EnvError, ResetOptions, Rng, make};
use serde_json::{Value, json};

const V5: [&str; 4] = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"];

fn rollout(env: &mut dyn Env, seed: u64, steps: usize, action_seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::seed_from_u64(action_seed);
    let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).expect("reset");
    let mut out = vec![obs.to_f64()];
    for _ in 0..steps {
        let a = env.action_space().sample(&mut rng);
        let s = env.step(&a).expect("step");
        out.push(s.obs.to_f64());
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

#[test]
fn observation_and_action_dims_match_gymnasium() {
    let cases: [(&str, Value, usize, usize); 11] = [
        ("HalfCheetah-v5", Value::Null, 17, 6),
        ("HalfCheetah-v5", json!({"exclude_current_positions_from_observation": false}), 18, 6),
        ("Hopper-v5", Value::Null, 11, 3),
        ("Walker2d-v5", Value::Null, 17, 6),
        ("Ant-v5", Value::Null, 105, 8),
        ("Ant-v5", json!({"exclude_current_positions_from_observation": false}), 107, 8),
        ("Ant-v5", json!({"include_cfrc_ext_in_observation": false}), 27, 8),
        ("halfcheetah-medium-v2", Value::Null, 17, 6),
        ("hopper-medium-v2", Value::Null, 11, 3),
        ("walker2d-medium-v2", Value::Null, 17, 6),
        ("ant-medium-v2", Value::Null, 111, 8),
    ];
    for (id, kw, obs_dim, act_dim) in cases {
        let mut env = make(id, &kw).expect(id);
        assert_eq!(env.observation_space().size(), obs_dim, "{id} {kw}");
        assert_eq!(env.action_space().size(), act_dim, "{id}");
        let (obs, _) = env.reset(Some(1), &ResetOptions::default()).expect("reset");
        assert_eq!(obs.len(), obs_dim, "{id}");
        assert_eq!(env.action_space().low, vec![-1.0; act_dim]);
        assert_eq!(env.action_space().high, vec![1.0; act_dim]);
    }
}

#[test]
fn same_seed_same_trajectory_other_seed_differs() {
    for id in V5 {
        let mut a = make(id, &Value::Null).expect(id);
        let mut b = make(id, &Value::Null).expect(id);
        let ta = rollout(a.as_mut(), 11, 200, 5);
        let tb = rollout(b.as_mut(), 11, 200, 5);
        assert_eq!(ta, tb, "{id}: same seed must give identical trajectories");
        let tc = rollout(b.as_mut(), 12, 200, 5);
        assert_ne!(ta[0], tc[0], "{id}: another seed must change the reset state");
    }
}

#[test]
fn unseeded_reset_continues_the_stream() {
    let mut env = make("Hopper-v5", &Value::Null).expect("make");
    let (first, _) = env.reset(Some(3), &ResetOptions::default()).expect("reset");
    let (second, _) = env.reset(None, &ResetOptions::default()).expect("reset");
    assert_ne!(first, second);
    let (again, _) = env.reset(Some(3), &ResetOptions::default()).expect("reset");
    assert_eq!(first, again);
}

#[test]
fn observations_stay_in_declared_bounds_and_finite() {
    for id in V5.iter().copied().chain(["ant-expert-v2", "hopper-random-v2"]) {
        let mut env = make(id, &Value::Null).expect(id);
        let space = env.observation_space().clone();
        for obs in rollout(env.as_mut(), 0, 300, 9) {
            assert!(space.contains(&obs), "{id}: obs outside the declared space");
            assert!(obs.iter().all(|x| x.is_finite()), "{id}");
        }
    }
}

#[test]
fn time_limit_truncates_at_max_episode_steps() {
    let mut env = make("HalfCheetah-v5", &json!({"max_episode_steps": 7})).expect("make");
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    for i in 1..=7 {
        let s = env.step(&[0.0; 6]).expect("step");
        assert_eq!(s.truncated, i == 7, "step {i}");
        assert!(!s.terminated);
    }
    // Gymnasium lets an env step on after the episode ended; so does nspg.
    assert!(env.step(&[0.0; 6]).expect("step on").truncated);
}

#[test]
fn bad_actions_and_order_are_errors() {
    let mut env = make("Ant-v5", &Value::Null).expect("make");
    assert!(matches!(env.step(&[0.0; 8]), Err(EnvError::StepBeforeReset)));
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    let e = env.step(&[0.0; 3]).expect_err("short action");
    assert!(e.to_string().contains("expected shape (8,)"), "{e}");
    let mut a = [0.0; 8];
    a[5] = f64::NAN;
    let e = env.step(&a).expect_err("nan");
    assert!(e.to_string().contains("entry 5"), "{e}");
    a[5] = f64::INFINITY;
    assert!(matches!(env.step(&a), Err(EnvError::NonFiniteAction { index: 5, .. })));
    // A rejected action leaves the env usable.
    assert!(env.step(&[0.1; 8]).is_ok());
}

#[test]
fn unknown_ids_and_kwargs_list_the_valid_ones() {
    let e = make("Hoper-v5", &Value::Null).expect_err("typo").to_string();
    // The closest id, its family (not every registered id), and where the full list is.
    assert!(e.contains("did you mean 'Hopper-v5'?") && e.contains("registered ids like it: Hopper-v5, hopper-random-v2"), "{e}");
    assert!(!e.contains("Ant-v5") && e.contains("`nspg list`"), "{e}");
    let e = make("Hopper-v5", &json!({"ctrl_cost": 1.0})).expect_err("bad key").to_string();
    assert!(e.contains("'ctrl_cost'") && e.contains("ctrl_cost_weight"), "{e}");
    let e = make("Hopper-v5", &json!({"healthy_z_range": [2.0, 1.0]})).expect_err("range").to_string();
    assert!(e.contains("healthy_z_range"), "{e}");
    let e = make("Hopper-v5", &json!({"xml_file": "/nonexistent/model.xml"})).expect_err("file").to_string();
    assert!(e.contains("/nonexistent/model.xml"), "{e}");
    // Gymnasium's rendering kwargs are accepted.
    assert!(make("Hopper-v5", &json!({"render_mode": "rgb_array", "width": 64, "height": 64})).is_ok());
}

#[test]
fn d4rl_v2_clips_actions_and_always_pays_the_alive_bonus() {
    let mut v2 = make("hopper-medium-v2", &Value::Null).expect("v2");
    let mut clipped = make("hopper-medium-v2", &Value::Null).expect("v2");
    v2.reset(Some(4), &ResetOptions::default()).expect("reset");
    clipped.reset(Some(4), &ResetOptions::default()).expect("reset");
    let big = v2.step(&[5.0, -7.0, 3.0]).expect("step");
    let unit = clipped.step(&[1.0, -1.0, 1.0]).expect("step");
    assert_eq!(big.obs, unit.obs);
    assert_eq!(big.reward, unit.reward, "the ctrl cost uses the clipped action");
    // Drive the hopper until it falls: the terminal step still pays the bonus in v2, not in v5.
    for (id, bonus_on_terminal) in [("hopper-medium-v2", true), ("Hopper-v5", false)] {
        let mut env = make(id, &Value::Null).expect(id);
        env.reset(Some(0), &ResetOptions::default()).expect("reset");
        let mut terminal = None;
        for _ in 0..1000 {
            let x_before = env.state().qpos[0];
            let s = env.step(&[1.0, 1.0, 1.0]).expect("step");
            if s.terminated {
                terminal = Some((x_before, s));
                break;
            }
        }
        let (x_before, s) = terminal.expect("full torque topples the hopper");
        let forward = (env.state().qpos[0] - x_before) / env.dt();
        let bonus = if bonus_on_terminal { 1.0 } else { 0.0 };
        assert!((s.reward - (forward + bonus - 3e-3)).abs() < 1e-9, "{id}: {}", s.reward);
        if !bonus_on_terminal {
            assert_eq!(s.info.get_f64("reward_survive"), Some(0.0));
        }
    }
}

#[test]
fn ant_v2_contact_rows_are_zero_without_rne_post_constraint() {
    let mut env = make("ant-medium-v2", &Value::Null).expect("make");
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    let mut rng = Rng::seed_from_u64(1);
    for _ in 0..50 {
        let a = env.action_space().sample(&mut rng);
        let s = env.step(&a).expect("step");
        assert!(s.obs.to_f64()[27..].iter().all(|&x| x == 0.0));
        assert_eq!(s.info.get_f64("reward_contact"), Some(-0.0));
    }
    let mut v5 = make("Ant-v5", &Value::Null).expect("make");
    v5.reset(Some(0), &ResetOptions::default()).expect("reset");
    let mut any = false;
    for _ in 0..50 {
        let s = v5.step(&[0.5; 8]).expect("step");
        any |= s.obs.to_f64()[27..].iter().any(|&x| x != 0.0);
    }
    assert!(any, "v5 computes cfrc_ext after each step");
}

#[test]
fn walker_v2_right_foot_friction_is_gyms() {
    let mut v5 = make("Walker2d-v5", &Value::Null).expect("v5");
    let mut v2 = make("walker2d-medium-v2", &Value::Null).expect("v2");
    v5.reset(Some(2), &ResetOptions::default()).expect("reset");
    v2.reset(Some(2), &ResetOptions::default()).expect("reset");
    v2.set_state(&v5.state()).expect("inject");
    let mut differs = false;
    for _ in 0..200 {
        let a = [0.8, -0.5, 0.9, -0.8, 0.5, -0.9];
        let s5 = v5.step(&a).expect("step");
        let s2 = v2.step(&a).expect("step");
        differs |= s5.obs != s2.obs;
        if s5.terminated || s2.terminated {
            break;
        }
    }
    assert!(differs, "a different foot friction must change the dynamics");
}

#[test]
fn set_state_rejects_bad_sizes_and_values() {
    let mut env = make("Hopper-v5", &Value::Null).expect("make");
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    let mut st = env.state();
    st.qpos.pop();
    assert!(env.set_state(&st).expect_err("short").to_string().contains("qpos has 5 entries, expected 6"));
    let mut st = env.state();
    st.qvel[2] = f64::NAN;
    assert!(env.set_state(&st).expect_err("nan").to_string().contains("qvel[2]"));
}

#[test]
fn normalized_scores_follow_d4rl() {
    let s = nspg_envs::normalized_score("hopper-medium-v2", 3234.3).expect("id").expect("has refs");
    assert!((s - 100.0).abs() < 1e-9);
    assert_eq!(nspg_envs::normalized_score("Hopper-v5", 1.0).expect("id"), None);
}
