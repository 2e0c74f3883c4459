//! D4RL AntMaze from `shared/specs/envs.md` 4.1 (D4RL needs mujoco-py, so the facts of the spec
//! are checked directly): model, walls, action mapping, observation, reset, goal sampling,
//! sparse reward and termination, time limits.

use nspg_envs::maze::antmaze::{AntMazeConfig, Maze};
use nspg_envs::{Env, EnvSpec, ResetOptions, State, make, registration};
use serde_json::json;

fn spec(id: &str) -> EnvSpec {
    EnvSpec { id: id.into(), max_episode_steps: None, reward_threshold: None, ref_scores: None }
}

#[test]
fn model_walls_and_spaces_follow_d4rl() {
    for maze in [Maze::Umaze, Maze::Medium, Maze::Large] {
        let env = AntMazeConfig::new(maze, true).build(spec("antmaze-test")).expect("build");
        let m = env.physics().model();
        assert_eq!(env.physics().timestep(), 0.02);
        assert!((env.dt() - 0.1).abs() < 1e-12, "10 Hz");
        assert_eq!(m.actuator_ctrlrange().len(), 8);
        assert!(m.actuator_ctrlrange().iter().all(|r| r[0] == -30.0 && r[1] == 30.0));
        assert!(m.actuator_gear().iter().all(|g| g[0] == 1.0));
        assert_eq!(env.observation_space().size(), 29);
        assert!(env.action_space().low.iter().all(|&x| x == -1.0) && env.action_space().high.iter().all(|&x| x == 1.0));
        // One 4 x 4 x 2 m box per wall cell, centred at (4j - 4, 4i - 4, 1).
        let rows = maze.rows();
        let walls: usize = rows.iter().map(|r| r.chars().filter(|&c| c == '1').count()).sum();
        let boxes: Vec<usize> =
            (0..m.geom_size().len()).filter(|&g| m.geom_type()[g] == mujoco_rs::prelude::MjtGeomBase::mjGEOM_BOX).collect();
        assert_eq!(boxes.len(), walls, "{maze:?}");
        for &g in &boxes {
            let (p, s) = (m.geom_pos()[g], m.geom_size()[g]);
            assert_eq!(s, [2.0, 2.0, 1.0]);
            assert_eq!(p[2], 1.0);
            let (j, i) = (((p[0] + 4.0) / 4.0).round() as usize, ((p[1] + 4.0) / 4.0).round() as usize);
            assert_eq!(rows[i].as_bytes()[j], b'1', "{maze:?}: box at {p:?} is not on a wall cell");
        }
        assert_eq!(rows[1].as_bytes()[1], b'R', "the robot cell is the origin");
    }
    assert_eq!(registration("antmaze-umaze-v0").expect("reg").max_episode_steps, 700);
    assert_eq!(registration("antmaze-large-diverse-v2").expect("reg").max_episode_steps, 1000);
}

#[test]
fn actions_become_thirty_times_the_clipped_action() {
    let mut env = AntMazeConfig::new(Maze::Umaze, true).build(spec("antmaze-test")).expect("build");
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    env.step(&[2.0, -2.0, 0.5, -0.25, 0.0, 1.0, -1.0, 0.1]).expect("step");
    let ctrl = env.physics().data().ctrl().to_vec();
    let want = [30.0, -30.0, 15.0, -7.5, 0.0, 30.0, -30.0, 30.0 * 0.1];
    for (c, w) in ctrl.iter().zip(want) {
        assert!((c - w).abs() < 1e-12, "ctrl {ctrl:?}");
    }
}

#[test]
fn reset_goal_and_observation() {
    for (id, cell) in
        [("antmaze-umaze-v2", [0.0, 8.0]), ("antmaze-medium-play-v2", [20.0, 20.0]), ("antmaze-large-diverse-v2", [32.0, 24.0])]
    {
        let mut env = make(id, &json!(null)).expect("make");
        for seed in 0..20 {
            let (obs, info) = env.reset(Some(seed), &ResetOptions::default()).expect("reset");
            let obs = obs.to_f64();
            assert_eq!(obs.len(), 29);
            assert!(obs[0].abs() <= 0.1 && obs[1].abs() <= 0.1, "start near the origin: {:?}", &obs[..2]);
            assert!((obs[2] - 0.75).abs() <= 0.1);
            let s = env.state();
            assert_eq!(obs[..15], s.qpos[..15]);
            assert_eq!(obs[15..], s.qvel[..14]);
            let g = [info.get_f64("goal_x").expect("goal_x"), info.get_f64("goal_y").expect("goal_y")];
            for k in 0..2 {
                assert!(g[k] >= cell[k] && g[k] < cell[k] + 1.5, "{id}: goal {g:?} not in its cell + [0, 1.5)");
            }
        }
    }
    // v2 draws a new goal at every reset; v0 keeps the first one for the env's life.
    let goals = |id: &str| -> Vec<f64> {
        let mut env = make(id, &json!(null)).expect("make");
        (0..3)
            .map(|i| {
                env.reset(if i == 0 { Some(5) } else { None }, &ResetOptions::default()).expect("reset").1.get_f64("goal_x").expect("goal")
            })
            .collect()
    };
    let v2 = goals("antmaze-umaze-v2");
    assert!(v2[0] != v2[1] && v2[1] != v2[2], "{v2:?}");
    let v0 = goals("antmaze-umaze-v0");
    assert!(v0[0] == v0[1] && v0[1] == v0[2], "{v0:?}");
}

#[test]
fn sparse_reward_terminates_at_the_goal_and_never_on_height() {
    let mut env = make("antmaze-umaze-v2", &json!({"fixed_goal": [0.0, 8.0]})).expect("make");
    env.reset(Some(1), &ResetOptions::default()).expect("reset");
    let mut s = env.state();
    // Far from the goal: reward 0, no termination, even with the torso on the floor (no z check).
    s.qpos[2] = 0.1;
    env.set_state(&s).expect("set");
    let step = env.step(&[0.0; 8]).expect("step");
    assert_eq!((step.reward, step.terminated), (0.0, false));
    assert!((step.info.get_f64("goal_distance").expect("distance") - 8.0).abs() < 0.2);
    // At the goal: reward 1 and termination.
    let mut at = s.clone();
    (at.qpos[0], at.qpos[1], at.qpos[2]) = (0.1, 8.1, 0.75);
    at.qvel.iter_mut().for_each(|v| *v = 0.0);
    env.set_state(&State { ..at }).expect("set");
    let step = env.step(&[0.0; 8]).expect("step");
    assert_eq!((step.reward, step.terminated), (1.0, true));
    assert_eq!(nspg_envs::normalized_score("antmaze-umaze-v2", 1.0).expect("score"), Some(100.0));
    // The time limit truncates (700 steps on umaze) when the goal is not reached.
    let mut env = make("antmaze-umaze-v0", &json!(null)).expect("make");
    env.reset(Some(2), &ResetOptions::default()).expect("reset");
    let mut n = 0;
    loop {
        let st = env.step(&[0.0; 8]).expect("step");
        n += 1;
        if st.terminated || st.truncated {
            assert!(st.truncated && !st.terminated);
            break;
        }
    }
    assert_eq!(n, 700);
    let err = make("antmaze-umaze-v2", &json!({"fixed_goal": [1.0]})).expect_err("bad goal").to_string();
    assert!(err.contains("fixed_goal"), "{err}");
}

#[test]
fn the_maze_renders_from_above() {
    let mut env = make("antmaze-medium-play-v2", &json!({"width": 64, "height": 64, "render_quality": "fast"})).expect("make");
    env.reset(Some(0), &ResetOptions::default()).expect("reset");
    let img = env.render().expect("render");
    // Walls (brown, red > blue) cover a good part of a top-down view of the medium maze.
    let brown = img.rgb.chunks_exact(3).filter(|p| p[0] as i32 > p[2] as i32 + 40).count();
    assert!(brown > 64 * 64 / 10, "only {brown} wall-coloured pixels");
}
