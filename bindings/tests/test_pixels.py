"""Pixel observations and rendering through the Python package: dtypes, shapes, equality with
``render()``, the native vector env, and a clear error when there is no GL."""

import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import nspg
from conftest import seeded_actions

PIX = {"obs_type": "pixels", "width": 32, "height": 24, "render_quality": "fast"}


def test_pixel_observations_are_uint8_frames_of_the_declared_space():
    env = gym.make("nspg/Hopper-v5", render_mode="rgb_array", **PIX)
    space = env.observation_space
    assert space.dtype == np.uint8 and space.shape == (24, 32, 3)
    assert space.low.min() == 0 and space.high.max() == 255
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape == (24, 32, 3) and space.contains(obs)
    assert obs.std() > 10  # the scene, not a blank frame
    assert np.array_equal(obs, env.render())  # the observation is the frame of the same state
    frames = [obs]
    for a in seeded_actions(env.action_space, 10, 0):
        obs, _, term, trunc, _ = env.step(a)
        assert obs.dtype == np.uint8 and obs.shape == (24, 32, 3)
        assert np.array_equal(obs, env.render())
        frames.append(obs)
        assert not (term or trunc)
    assert not np.array_equal(frames[0], frames[-1])  # the hopper moved
    assert np.array_equal(env.unwrapped._get_obs(), frames[-1])


def test_pixel_env_passes_the_env_checker():
    env = gym.make("nspg/HalfCheetah-v5", render_mode="rgb_array", **PIX)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_same_seed_same_pixels_and_state_injection_reproduces_a_frame():
    a = gym.make("nspg/Ant-v5", **PIX)
    b = gym.make("nspg/Ant-v5", **PIX)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    assert np.array_equal(oa, ob)
    for act in seeded_actions(a.action_space, 5, 3):
        oa = a.step(act)[0]
    qpos, qvel = a.unwrapped.state()
    a.unwrapped.set_state(qpos, qvel)
    b.unwrapped.set_state(qpos, qvel)
    assert not np.array_equal(b.unwrapped._get_obs(), ob)  # b's frame follows the injected state
    assert np.array_equal(b.unwrapped._get_obs(), a.unwrapped._get_obs())


def test_vector_env_writes_pixel_observations_equal_to_single_envs():
    n, seed = 3, 11
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        envs = gym.make_vec("nspg/Hopper-v5", num_envs=n, num_threads=2, **PIX)
    assert envs.observation_space.shape == (n, 24, 32, 3) and envs.observation_space.dtype == np.uint8
    singles = [gym.make("nspg/Hopper-v5", **PIX) for _ in range(n)]
    obs, _ = envs.reset(seed=seed)
    assert obs.dtype == np.uint8 and obs.shape == (n, 24, 32, 3)
    for i, e in enumerate(singles):
        assert np.array_equal(obs[i], e.reset(seed=seed + i)[0])
    for act in seeded_actions(envs.action_space, 8, 5):
        obs = envs.step(act)[0]
        for i, e in enumerate(singles):
            assert np.array_equal(obs[i], e.step(act[i])[0]), i
    # A step's frame shows the kinematics mj_step started from (as Gymnasium's); set_state runs
    # mj_forward, so compare with a single env given the same state.
    qpos, qvel = singles[0].unwrapped.state()
    singles[0].unwrapped.set_state(qpos, qvel)
    assert np.array_equal(envs.unwrapped.set_state(1, qpos, qvel), singles[0].unwrapped._get_obs())
    envs.close()


def run_without_egl(code: str) -> str:
    """Runs `code` in a fresh interpreter whose EGL loader points at a missing library; its stdout."""
    env = {**os.environ, "NSPG_EGL_LIBRARY": "/nonexistent/libEGL.so.1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_missing_egl_is_a_clear_python_error_and_stepping_still_works():
    code = (
        "import gymnasium as g, numpy as np, nspg\n"
        "e = g.make('nspg/Hopper-v5', render_mode='rgb_array')\n"
        "e.reset(seed=0); e.step(np.zeros(3))\n"
        "try:\n    e.render()\nexcept nspg.RenderUnavailableError as err:\n    print('ERR', err)\n"
        "e.step(np.zeros(3)); print('STEPPED')\n"
    )
    out = run_without_egl(code)
    assert "ERR" in out and "libegl1" in out and "STEPPED" in out


def test_pixel_env_without_gl_fails_at_reset_with_the_render_error():
    code = (
        "import gymnasium as g, nspg\n"
        "e = g.make('nspg/Hopper-v5', obs_type='pixels', width=16, height=16)\n"
        "try:\n    e.reset(seed=0)\nexcept nspg.RenderUnavailableError as err:\n    print('ERR', err)\n"
    )
    out = run_without_egl(code)
    assert "ERR" in out and "EGL" in out


def test_vector_env_renders_like_sync_vector_env():
    n, kw = 3, {"width": 40, "height": 30, "render_quality": "fast"}
    envs = gym.make_vec("nspg/Walker2d-v5", num_envs=n, render_mode="rgb_array", **kw)
    assert envs.metadata["render_modes"] == ["rgb_array"]
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("nspg/Walker2d-v5", render_mode="rgb_array", **kw)] * n)
    envs.reset(seed=2)
    sync.reset(seed=2)
    for act in seeded_actions(envs.action_space, 4, 2):
        envs.step(act)
        sync.step(act)
    ours, ref = envs.render(), sync.render()
    assert isinstance(ours, tuple) and len(ours) == n
    for a, b in zip(ours, ref):
        assert a.dtype == np.uint8 and a.shape == (30, 40, 3)
        assert np.array_equal(a, b)
    assert not np.array_equal(ours[0], ours[1])  # different seeds, different poses
    with pytest.raises(ValueError, match="render_mode 'human' is not supported"):
        gym.make_vec("nspg/Walker2d-v5", num_envs=2, render_mode="human")
    with pytest.raises(ValueError, match="render_mode 'human' is not supported"):
        nspg.NspgEnv("Walker2d-v5", render_mode="human")  # gym.make would wrap it in HumanRendering
