//! OGBench cube and puzzle envs: task selection, singletask rewards ('pre' timing), the
//! Lights-Out press rule, the full-state round trip and bad input. Step-by-step parity with
//! ogbench is `tests/parity/test_manip_parity.py`.

use nspg_envs::{EnvError, InfoValue, ResetOptions, make};
use serde_json::json;

fn vector(info: &nspg_envs::Info, key: &str) -> Vec<f64> {
    match info.get(key) {
        Some(InfoValue::Vector(v)) => v.clone(),
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn singletask_first_step_rewards_are_ogbenchs() {
    // envs.md §5.7: the first step gives −1 (cube-single task1), −2 (cube-double default task),
    // −5 (puzzle-3x3 default task 4: 010/101/010 → all ones, five buttons differ).
    for (id, first) in [("cube-single-singletask-task1-v0", -1.0), ("cube-double-singletask-v0", -2.0), ("puzzle-3x3-singletask-v0", -5.0)]
    {
        let mut e = make(id, &json!(null)).expect("make");
        let (obs, info) = e.reset(Some(1), &ResetOptions::default()).expect("reset");
        assert_eq!(obs.len(), e.observation_space().size(), "{id}");
        assert!(info.get("goal").is_some(), "{id}: reset info has the goal observation");
        let s = e.step(&[0.0; 5]).expect("step");
        assert_eq!(s.reward, first, "{id}");
        assert_eq!(s.info.get("success"), Some(&InfoValue::Bool(false)), "{id}");
    }
}

#[test]
fn task_ids_select_the_scene_and_are_checked() {
    let mut e = make("cube-single-v0", &json!(null)).expect("make");
    for t in 1..=5 {
        e.reset(Some(0), &ResetOptions { task_id: Some(t), ..Default::default() }).expect("reset");
        let state = e.full_state();
        let task = state.iter().find(|(k, _)| k == "task_id").expect("task_id").1[0];
        assert_eq!(task, t as f64);
        // Task 1 starts the cube near (0.425, 0.1) and puts its target at (0.425, -0.1).
        if t == 1 {
            let mocap = &state.iter().find(|(k, _)| k == "mocap_pos").expect("mocap").1;
            assert_eq!(&mocap[..3], &[0.425, -0.1, 0.02]);
            let qpos = &state.iter().find(|(k, _)| k == "qpos").expect("qpos").1;
            assert!((qpos[14] - 0.425).abs() <= 0.01 && (qpos[15] - 0.1).abs() <= 0.01, "{:?}", &qpos[14..17]);
        }
    }
    let err = e.reset(Some(0), &ResetOptions { task_id: Some(6), ..Default::default() }).expect_err("task 6");
    assert!(matches!(err, EnvError::BadResetOption { .. }) && err.to_string().contains("1..=5"), "{err}");
    let mut dc = make("cube-double-v0", &json!({"mode": "data_collection"})).expect("make");
    assert!(dc.reset(Some(0), &ResetOptions { task_id: Some(1), ..Default::default() }).is_err());
    dc.reset(Some(0), &ResetOptions::default()).expect("data-collection reset");
    for (kw, key) in
        [(json!({"mode": "play"}), "mode"), (json!({"ob_type": "rgb"}), "ob_type"), (json!({"reward_task_id": 9}), "reward_task_id")]
    {
        let msg = make("puzzle-4x4-v0", &kw).expect_err("bad kwarg").to_string();
        assert!(msg.contains(key), "{msg}");
    }
}

#[test]
fn a_button_pressed_through_minus_two_cm_toggles_itself_and_its_neighbours() {
    let mut e = make("puzzle-3x3-v0", &json!(null)).expect("make");
    e.reset(Some(0), &ResetOptions { task_id: Some(1), ..Default::default() }).expect("reset");
    // Task 1 starts with every button off. Put the centre button's slide just above the
    // threshold, moving down fast, and step once.
    let mut state = e.full_state();
    let qvel_of = |state: &Vec<(String, Vec<f64>)>, k: &str| state.iter().position(|(n, _)| n == k).expect("key");
    let (iq, iv) = (qvel_of(&state, "qpos"), qvel_of(&state, "qvel"));
    state[iq].1[14 + 4] = -0.0199;
    state[iv].1[14 + 4] = -3.0;
    e.set_full_state(&state).expect("inject");
    let s = e.step(&[0.0; 5]).expect("step");
    eprintln!("button 4 after the step: {:?}", vector(&s.info, "privileged/button_4_pos"));
    assert_eq!(vector(&s.info, "button_states"), vec![0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0]);
    assert_eq!(vector(&s.info, "prev_button_states"), vec![0.0; 9]);
    // The observation's one-hot of button 4 says "on".
    let obs = s.obs.to_f64();
    assert_eq!(&obs[19 + 16..19 + 18], &[0.0, 1.0]);
    // A bad injected state is refused whole and names the key.
    let mut bad = e.full_state();
    let ib = bad.iter().position(|(k, _)| k == "button_states").expect("button_states");
    bad[ib].1 = vec![0.0; 4];
    let msg = e.set_full_state(&bad).expect_err("short").to_string();
    assert!(msg.contains("button_states") && msg.contains("expected 9"), "{msg}");
    let msg = e.set_full_state(&[("qpos".into(), vec![0.0; 3])]).expect_err("qpos").to_string();
    assert!(msg.contains("qpos") && msg.contains("expected 23"), "{msg}");
}

#[test]
fn a_full_state_taken_mid_episode_replays_the_same_steps() {
    // After a step MuJoCo's derived poses are the last substep's, which the next step reads (the
    // OGBench effector): the state carries that substep's qpos/qvel.
    let scene_play = json!({"mode": "data_collection"});
    for (id, kw) in [
        ("cube-triple-v0", json!(null)),
        ("puzzle-4x5-v0", json!(null)),
        ("cube-single-singletask-v0", json!(null)),
        ("scene-v0", json!(null)),
        ("scene-v0", scene_play),
        ("Hopper-v5", json!(null)),
        ("Ant-v5", json!(null)),
    ] {
        let mut a = make(id, &kw).expect("make");
        let mut b = make(id, &kw).expect("make");
        a.reset(Some(3), &ResetOptions::default()).expect("reset");
        b.reset(Some(99), &ResetOptions::default()).expect("reset");
        let mut rng = nspg_envs::Rng::seed_from_u64(4);
        for _ in 0..15 {
            let act = a.action_space().sample(&mut rng);
            a.step(&act).expect("a");
        }
        let state = a.full_state();
        let get = |k: &str| state.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()).expect(k);
        // The puzzles and the scene run mj_forward after each step (ogbench's
        // `_apply_button_states`): fresh poses.
        let fresh = id.starts_with("puzzle") || id.starts_with("scene");
        assert_eq!(get("substep_qpos") == get("qpos"), fresh, "{id}: where the substep state stands apart");
        b.set_full_state(&state).expect("inject");
        assert_eq!(b.full_state(), state, "{id}: the state reads back as it was written");
        assert_eq!(a.observation(), b.observation(), "{id}");
        for t in 0..20 {
            let act = a.action_space().sample(&mut rng);
            let (sa, sb) = (a.step(&act).expect("a"), b.step(&act).expect("b"));
            if sa.obs != sb.obs || sa.reward != sb.reward {
                let (oa, ob) = (sa.obs.to_f64(), sb.obs.to_f64());
                let d: Vec<(usize, f64)> =
                    oa.iter().zip(&ob).enumerate().filter(|(_, (x, y))| x != y).map(|(i, (x, y))| (i, x - y)).collect();
                panic!("{id}: step {t} after the injection: rewards {} vs {}, obs differ at {d:?}", sa.reward, sb.reward);
            }
        }
    }
    let mut e = make("cube-single-v0", &json!(null)).expect("make");
    e.reset(Some(0), &ResetOptions::default()).expect("reset");
    let before = e.full_state();
    let half: Vec<(String, Vec<f64>)> = before.iter().filter(|(k, _)| k != "substep_qvel").cloned().collect();
    let msg = e.set_full_state(&half).expect_err("half a substep").to_string();
    assert!(msg.contains("go together") && msg.contains("substep_qvel"), "{msg}");
    assert_eq!(e.full_state(), before, "a refused state moves nothing");
}

#[test]
fn the_full_state_round_trips_and_replays_the_same_steps() {
    for id in ["cube-double-v0", "puzzle-4x4-v0"] {
        let mut a = make(id, &json!(null)).expect("make");
        let mut b = make(id, &json!(null)).expect("make");
        a.reset(Some(3), &ResetOptions { task_id: Some(2), ..Default::default() }).expect("reset");
        b.reset(Some(99), &ResetOptions::default()).expect("reset");
        b.set_full_state(&a.full_state()).expect("inject");
        assert_eq!(a.observation(), b.observation(), "{id}");
        let mut rng = nspg_envs::Rng::seed_from_u64(4);
        for _ in 0..20 {
            let act = a.action_space().sample(&mut rng);
            let (sa, sb) = (a.step(&act).expect("a"), b.step(&act).expect("b"));
            assert_eq!((sa.obs, sa.reward), (sb.obs, sb.reward), "{id}");
        }
    }
}

fn frame(info: &nspg_envs::Info, key: &str) -> nspg_envs::Image {
    match info.get(key) {
        Some(InfoValue::Image(f)) => f.clone(),
        other => panic!("{key}: {other:?}"),
    }
}

fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    a.iter().zip(b).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.len() as f64
}

#[test]
fn a_visual_task_reset_returns_the_rendered_goal_frame() {
    // OGBench's visual envs return the goal state's frame as info["goal"]; for a puzzle the goal
    // button colours are in it (task 1 of 3x3: all off → 110/101/011).
    for (id, task) in [("visual-cube-double-v0", 5), ("visual-puzzle-3x3-v0", 1)] {
        let mut a = make(id, &json!(null)).expect("make");
        let opts = ResetOptions { task_id: Some(task), render_goal: true };
        let (obs, info) = a.reset(Some(4), &opts).expect("reset");
        let goal = frame(&info, "goal");
        assert_eq!((goal.height, goal.width, goal.rgb.len()), (64, 64, 64 * 64 * 3), "{id}");
        // render_goal's frame is render()'s, which for a visual env is the observation camera.
        assert_eq!(frame(&info, "goal_rendered"), goal, "{id}");
        let nspg_envs::Observation::Pixels(obs) = obs else { panic!("{id}: pixel observation") };
        let d = mean_abs_diff(&obs.rgb, &goal.rgb);
        assert!(d > 0.5, "{id}: the goal frame shows the goal scene, not the initial one (mean |Δ| {d})");
        // The same seed gives the same goal frame; the env's colours are back to the episode's.
        let mut b = make(id, &json!(null)).expect("make");
        let (obs_b, info_b) = b.reset(Some(4), &ResetOptions { task_id: Some(task), ..Default::default() }).expect("reset");
        assert_eq!(frame(&info_b, "goal"), goal, "{id}");
        assert!(info_b.get("goal_rendered").is_none(), "{id}");
        assert_eq!(obs_b, nspg_envs::Observation::Pixels(obs.clone()), "{id}");
        let s = a.step(&[0.0; 5]).expect("step");
        let t = b.step(&[0.0; 5]).expect("step");
        assert_eq!(s.obs, t.obs, "{id}: rendering the goal left the scene as it was");
    }
}

#[test]
fn oracle_goal_representations_and_state_goal_frames() {
    // use_oracle_rep: cube positions ((xyz - centre) × 10), or button states.
    let mut c = make("cube-double-v0", &json!({"use_oracle_rep": true})).expect("make");
    let (_, info) = c.reset(Some(0), &ResetOptions { task_id: Some(5), ..Default::default() }).expect("reset");
    let g = vector(&info, "goal");
    assert_eq!(g.len(), 6);
    let mut z = [g[2], g[5]];
    z.sort_by(f64::total_cmp);
    assert!((z[0] - 0.2).abs() < 0.05 && (z[1] - 0.6).abs() < 0.05, "{g:?}");
    let mut p = make("visual-puzzle-3x3-v0", &json!({"use_oracle_rep": true})).expect("make");
    let (_, info) = p.reset(Some(0), &ResetOptions { task_id: Some(4), ..Default::default() }).expect("reset");
    assert_eq!(vector(&info, "goal"), vec![1.0; 9], "task 4's goal: every button on");
    // A state env renders its goal only when asked, at render()'s size (200×200, camera front).
    let mut s = make("cube-single-v0", &json!(null)).expect("make");
    let (_, info) = s.reset(Some(0), &ResetOptions { task_id: Some(2), render_goal: true }).expect("reset");
    assert_eq!(vector(&info, "goal").len(), 28);
    let f = frame(&info, "goal_rendered");
    assert_eq!((f.height, f.width), (200, 200));
    // Data collection has no goal.
    let mut d = make("cube-single-v0", &json!({"mode": "data_collection"})).expect("make");
    let (_, info) = d.reset(Some(0), &ResetOptions { render_goal: true, ..Default::default() }).expect("reset");
    assert!(info.get("goal").is_none() && info.get("goal_rendered").is_none());
}

#[test]
fn the_scene_locks_its_drawer_and_window_until_their_button_is_pressed() {
    use nspg_envs::manipulation::{ManipEnv, make_manip, scene_env};
    let ManipEnv::Scene(mut e) = make_manip("scene-v0", &json!(null)).expect("make") else { panic!("a scene env") };
    let env: &mut dyn nspg_envs::Env = &mut e;
    // Task 2 starts locked (both buttons 0) with the drawer and the window open.
    let (obs, info) = env.reset(Some(0), &ResetOptions { task_id: Some(2), ..Default::default() }).expect("reset");
    assert_eq!(obs.len(), 40, "19 arm + 9 cube + 2 × 4 buttons + 4 fixtures");
    assert_eq!(vector(&info, "button_states"), vec![0.0, 0.0]);
    assert!((vector(&info, "privileged/drawer_pos")[0] + 0.16).abs() <= 0.01 + 1e-12);
    assert!((vector(&info, "privileged/window_pos")[0] - 0.2).abs() <= 0.01 + 1e-12);
    let (drawer_dof, window_dof) = (23 - 1, 24 - 1); // qpos 23/24; the free joint has 7 qpos, 6 dofs
    let damping = |e: &mut nspg_envs::mujoco_env::MujocoEnv<scene_env::SceneTask>| {
        let (_, p) = e.task_and_physics_mut();
        (p.dof_damping(drawer_dof), p.dof_damping(window_dof))
    };
    assert_eq!(damping(&mut e), (Some(scene_env::LOCKED_DAMPING), Some(scene_env::LOCKED_DAMPING)));
    // Press button 0 (qpos 21) through −2 cm: it unlocks the drawer only.
    let env: &mut dyn nspg_envs::Env = &mut e;
    let mut state = env.full_state();
    let at = |state: &Vec<(String, Vec<f64>)>, k: &str| state.iter().position(|(n, _)| n == k).expect("key");
    let (iq, iv) = (at(&state, "qpos"), at(&state, "qvel"));
    state[iq].1[21] = -0.0199;
    state[iv].1[20] = -3.0;
    env.set_full_state(&state).expect("inject");
    let s = env.step(&[0.0; 5]).expect("step");
    assert_eq!(vector(&s.info, "button_states"), vec![1.0, 0.0]);
    assert_eq!(vector(&s.info, "prev_button_states"), vec![0.0, 0.0]);
    assert_eq!(&s.obs.to_f64()[28..30], &[0.0, 1.0], "button 0's one-hot says unlocked");
    assert_eq!(damping(&mut e), (Some(scene_env::UNLOCKED_DAMPING), Some(scene_env::LOCKED_DAMPING)));
    // A refused state moves nothing and names the key and the expected shape.
    let env: &mut dyn nspg_envs::Env = &mut e;
    let before = env.full_state();
    for (key, value, says) in [
        ("button_states", vec![1.0, 0.0, 1.0], "expected 2"),
        ("button_states", vec![0.5, 0.0], "0 or 1"),
        ("target_drawer_pos", vec![0.3], "outside the joint's range"),
        ("target_task", vec![4.0], "sub-task index"),
    ] {
        let mut bad = before.clone();
        let i = at(&bad, key);
        bad[i].1 = value;
        let msg = env.set_full_state(&bad).expect_err(key).to_string();
        assert!(msg.contains(key) && msg.contains(says), "{key}: {msg}");
        assert_eq!(env.full_state(), before, "{key}: a refused state moves nothing");
    }
    // A scene state into a cube env: refused, naming what does not fit; the cube env still steps.
    let mut cube = make("cube-single-v0", &json!(null)).expect("make");
    cube.reset(Some(0), &ResetOptions::default()).expect("reset");
    let cube_before = cube.full_state();
    let msg = cube.set_full_state(&before).expect_err("scene into cube").to_string();
    assert!(msg.contains("qpos") && msg.contains("expected 21"), "{msg}");
    let no_qpos: Vec<(String, Vec<f64>)> =
        before.iter().filter(|(k, _)| !k.starts_with("q") && !k.starts_with("substep") && k != "ctrl").cloned().collect();
    let mut mixed = cube_before.clone();
    mixed.extend(no_qpos.into_iter().filter(|(k, _)| k == "target_drawer_pos"));
    let msg = cube.set_full_state(&mixed).expect_err("a scene key").to_string();
    assert!(msg.contains("target_drawer_pos"), "{msg}");
    assert_eq!(cube.full_state(), cube_before);
    cube.step(&[0.0; 5]).expect("the cube env still steps");
    // Singletask task 3 starts 4 of its 5 sub-goals away (cube, button 1, drawer, window).
    let mut st = make("scene-singletask-task3-v0", &json!(null)).expect("make");
    st.reset(Some(2), &ResetOptions::default()).expect("reset");
    assert_eq!(st.step(&[0.0; 5]).expect("step").reward, -4.0);
    // use_oracle_rep: cube xyz, the lock states, drawer × 18, window × 15 (task 2's goal: closed).
    let mut o = make("scene-v0", &json!({"use_oracle_rep": true})).expect("make");
    let (_, info) = o.reset(Some(0), &ResetOptions { task_id: Some(2), ..Default::default() }).expect("reset");
    let g = vector(&info, "goal");
    assert_eq!(g.len(), 7);
    assert_eq!(&g[3..5], &[0.0, 0.0]);
    assert!(g[5].abs() < 0.05 && g[6].abs() < 0.05, "{g:?}");
}
