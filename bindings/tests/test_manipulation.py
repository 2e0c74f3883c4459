"""OGBench envs through Gymnasium: reset options pick the task, full_state/set_full_state round
trip, bad options are ValueErrors, the native vector env takes the task too."""

import gymnasium as gym
import numpy as np
import pytest

import nspg  # noqa: F401


def test_task_id_reaches_the_env_and_bad_options_are_value_errors():
    env = gym.make("nspg/cube-single-v0")
    _, info = env.reset(seed=0, options={"task_id": 1})
    full = env.unwrapped.full_state()
    assert full["task_id"][0] == 1
    assert np.allclose(full["mocap_pos"][:3], [0.425, -0.1, 0.02])
    assert info["goal"].shape == (28,)
    _, _ = env.reset(seed=0, options={"task_id": 4})
    assert env.unwrapped.full_state()["task_id"][0] == 4
    for bad, match in [({"task_id": 6}, "1..=5"), ({"task_id": 0}, ">= 1"), ({"task_info": {}}, "unknown reset option")]:
        with pytest.raises(ValueError, match=match):
            env.reset(options=bad)
    loco = gym.make("nspg/Hopper-v5")
    with pytest.raises(ValueError, match="no evaluation tasks"):
        loco.reset(seed=0, options={"task_id": 1})


def test_full_state_round_trip_replays_the_same_steps():
    a, b = gym.make("nspg/puzzle-3x3-v0"), gym.make("nspg/puzzle-3x3-v0")
    a.reset(seed=1, options={"task_id": 3})
    b.reset(seed=9)
    state = a.unwrapped.full_state()
    assert set(state) >= {"qpos", "qvel", "qacc_warmstart", "cfrc_ext", "button_states", "target_button_states", "success"}
    b.unwrapped.set_full_state(state)
    assert np.array_equal(a.unwrapped._get_obs(), b.unwrapped._get_obs())
    rng = np.random.default_rng(0)
    for _ in range(10):
        act = rng.uniform(-1, 1, 5)
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        assert np.array_equal(oa, ob) and ra == rb
    bad = dict(state)
    bad["button_states"] = np.zeros(4)
    with pytest.raises(ValueError, match="button_states"):
        b.unwrapped.set_full_state(bad)


def test_vector_env_resets_every_sub_env_to_the_task():
    envs = gym.make_vec("nspg/cube-double-v0", num_envs=2, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0, options={"task_id": 5})
    assert obs.shape == (2, 37)
    # Task 5 (stack): both targets at x = 0.425, y = 0, z 0.02 and 0.06 (in some cube order).
    goals = info["goal"]
    assert goals.shape == (2, 37)
    for g in goals:
        # Cube positions in the goal observation, ((xyz - (0.425, 0, 0)) * 10): entries 19-21, 28-30.
        z = sorted([g[21], g[30]])
        assert abs(z[0] - 0.2) < 0.05 and abs(z[1] - 0.6) < 0.05, g[19:31]
        assert np.allclose([g[19], g[20], g[28], g[29]], 0.0, atol=0.05)
    with pytest.raises(ValueError, match="1..=5"):
        envs.reset(seed=0, options={"task_id": 7})
    envs.close()
