"""Gymnasium's MujocoEnv surface on nspg envs: isinstance, real mujoco.MjModel/MjData views of
the Rust state (equal to Gymnasium's own data after the same steps, derived quantities
included), frame_skip/init_qpos/init_qvel, get_body_com, state_vector, and Gymnasium's
check_mujoco_reset_state."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.envs.mujoco.utils import check_mujoco_reset_state

import nspg  # noqa: F401
from conftest import V5_IDS


@pytest.mark.parametrize("env_id", [*V5_IDS, "cube-single-v0", "antmaze-umaze-v2"])
def test_the_surface_exists_and_follows_the_rust_state(env_id):
    env = gym.make(f"nspg/{env_id}").unwrapped
    assert isinstance(env, MujocoEnv)
    assert isinstance(env.model, mujoco.MjModel) and isinstance(env.data, mujoco.MjData)
    assert env.frame_skip * env.model.opt.timestep == pytest.approx(env.dt)
    np.testing.assert_array_equal(env.init_qpos, env.model.qpos0)
    assert env.init_qvel.shape == (env.model.nv,) and not env.init_qvel.any()
    env.reset(seed=2)
    env.action_space.seed(2)
    for _ in range(3):
        env.step(env.action_space.sample())
        qpos, qvel = env.state()
        np.testing.assert_array_equal(env.data.qpos, qpos)
        np.testing.assert_array_equal(env.data.qvel, qvel)
        np.testing.assert_array_equal(env.state_vector(), np.concatenate([qpos, qvel]))
    # set_state shows at once; a read after a step is fresh again.
    env.set_state(qpos * 0.5, qvel * 0.0)
    np.testing.assert_array_equal(env.data.qpos, qpos * 0.5)
    assert mujoco.mj_stateSize(env.model, mujoco.mjtState.mjSTATE_PHYSICS) == env.model.nq + env.model.nv + env.model.na
    check_mujoco_reset_state(env)


@pytest.mark.parametrize("env_id", V5_IDS)
def test_data_after_a_step_equals_gymnasiums(env_id):
    """Same injected state and actions as Gymnasium's env: every array of the two MjData that
    a step leaves (positions, kinematics, contact forces, sensors) is equal."""
    ref = gym.make(env_id).unwrapped
    ours = gym.make(f"nspg/{env_id}").unwrapped
    ref.reset(seed=0)
    ours.reset(seed=0)
    ours.set_full_state({"qpos": ref.data.qpos, "qvel": ref.data.qvel, "qacc_warmstart": ref.data.qacc_warmstart})
    rng = np.random.default_rng(0)
    for t in range(20):
        a = rng.uniform(-1, 1, ref.action_space.shape)
        _, _, _, _, info_ref = ref.step(a)
        _, _, _, _, info = ours.step(a)
        for name in ("qpos", "qvel", "qacc", "xpos", "xquat", "xipos", "cinert", "cvel", "cfrc_ext", "qfrc_actuator", "sensordata"):
            np.testing.assert_array_equal(getattr(ours.data, name), getattr(ref.data, name), err_msg=f"{env_id} step {t}: {name}")
        np.testing.assert_array_equal(ours.get_body_com("torso"), ref.get_body_com("torso"))
        if "x_velocity" in info:
            assert info["x_velocity"] == info_ref["x_velocity"]


def test_mujoco_envs_own_simulation_calls_are_refused_not_run_on_the_copy():
    env = gym.make("nspg/Hopper-v5")
    env.reset(seed=3)
    u = env.unwrapped
    before = u.state()[0].copy()
    for call in (lambda: u.do_simulation(np.ones(3), 5), lambda: u._step_mujoco_simulation(np.ones(3), 5), u._reset_simulation):
        with pytest.raises(NotImplementedError, match=r"physics of nspg's envs runs in Rust.*step\(action\).*set_state"):
            call()
    assert np.array_equal(u.state()[0], before) and np.array_equal(u.data.qpos, before)
    for bad, what in ((None, "None"), (np.ones(3) * 1j, "complex")):
        with pytest.raises(ValueError, match=f"action is {what}"):
            env.step(bad)
    with pytest.raises(ValueError, match="'reset_mask' is a vector env's"):
        env.reset(options={"reset_mask": np.array([True])})


def test_gymnasiums_velocity_definitions_hold_on_the_views():
    """x_velocity is (qpos[0] after − before) / dt; Ant's is the torso's body com over dt."""
    for env_id in ("HalfCheetah-v5", "Hopper-v5", "Walker2d-v5"):
        env = gym.make(f"nspg/{env_id}").unwrapped
        env.reset(seed=1)
        before = env.data.qpos[0]
        _, _, _, _, info = env.step(env.action_space.sample())
        assert (env.data.qpos[0] - before) / env.dt == info["x_velocity"], env_id
    env = gym.make("nspg/Ant-v5").unwrapped
    env.reset(seed=1)
    before = env.get_body_com("torso")[:2].copy()
    _, _, _, _, info = env.step(env.action_space.sample())
    vx, vy = (env.get_body_com("torso")[:2] - before) / env.dt
    assert (vx, vy) == (info["x_velocity"], info["y_velocity"])
    assert info["distance_from_origin"] == np.linalg.norm(env.data.qpos[0:2] - env.init_qpos[0:2])


def test_observation_structure_matches_gymnasiums():
    for env_id in V5_IDS:
        for kw in ({}, {"exclude_current_positions_from_observation": False}):
            ours = gym.make(f"nspg/{env_id}", **kw).unwrapped
            ref = gym.make(env_id, **kw).unwrapped
            assert ours.observation_structure == ref.observation_structure, (env_id, kw)
    with pytest.raises(AttributeError):
        gym.make("nspg/cube-single-v0").unwrapped.observation_structure
