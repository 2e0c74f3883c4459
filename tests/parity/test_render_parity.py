"""Rendering parity: nspg's `reference` preset gives byte-identical frames to Python's
`mujoco.Renderer` (mujoco 3.17.0, MUJOCO_GL=egl) and to Gymnasium 1.4.0's `render()` for the same
model, state and camera on the same GL implementation. nspg is driven through `nspg render`.
"""
import json
import os

import gymnasium as gym
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from conftest import run_nspg

ENVS = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"]


def state_for(env_id, seed):
    """A non-trivial state: Gymnasium's reset plus a few random steps."""
    env = gym.make(env_id).unwrapped
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(10):
        env.step(rng.uniform(-1, 1, env.action_space.shape))
    return env.data.qpos.copy(), env.data.qvel.copy()


def nspg_frame(tmp_path, env_id, kwargs, qpos, qvel, name="f"):
    s_path = tmp_path / f"{name}.npz"
    np.savez(s_path, qpos=qpos, qvel=qvel)
    out = tmp_path / name
    run_nspg("render", "--env", env_id, "--kwargs", json.dumps(kwargs), "--steps", "0",
             "--init-state", str(s_path), "--png-dir", str(out))
    return iio.imread(out / "frame_00000.png")


def assert_same(a, b, what):
    assert a.shape == b.shape and a.dtype == b.dtype == np.uint8, f"{what}: {a.shape} vs {b.shape}"
    diff = np.abs(a.astype(int) - b.astype(int))
    assert diff.max() == 0, f"{what}: {np.count_nonzero(diff.max(axis=2))} pixels differ, max {diff.max()}"


@pytest.fixture(autouse=True)
def _egl():
    assert os.environ.get("MUJOCO_GL") == "egl", "conftest sets MUJOCO_GL=egl"


@pytest.mark.parametrize("env_id", ENVS)
def test_fixed_camera_matches_mujoco_renderer(tmp_path, env_id):
    width, height = 96, 80
    qpos, qvel = state_for(env_id, 1)
    ours = nspg_frame(tmp_path, env_id, {"width": width, "height": height, "camera_name": "track"}, qpos, qvel)
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    env.set_state(qpos, qvel)
    with mujoco.Renderer(env.model, height, width) as r:
        r.update_scene(env.data, "track")
        ref = r.render()
    assert_same(ours, ref, f"{env_id} track camera")
    assert ref.std() > 5, "the reference frame is blank"


@pytest.mark.parametrize("env_id", ENVS)
def test_default_camera_matches_gymnasium_render(tmp_path, env_id):
    qpos, qvel = state_for(env_id, 2)
    ours = nspg_frame(tmp_path, env_id, {"width": 120, "height": 100}, qpos, qvel)
    env = gym.make(env_id, render_mode="rgb_array", width=120, height=100)
    env.reset(seed=0)
    env.unwrapped.set_state(qpos, qvel)
    ref = env.render()
    env.close()
    assert_same(ours, ref, f"{env_id} Gymnasium default camera")


def test_fast_preset_matches_python_with_same_settings(tmp_path):
    env_id, size = "Hopper-v5", 64
    qpos, qvel = state_for(env_id, 3)
    ours = nspg_frame(tmp_path, env_id, {"width": size, "height": size, "camera_name": "track",
                                         "render_quality": "fast"}, qpos, qvel)
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    env.set_state(qpos, qvel)
    env.model.vis.quality.shadowsize = 512
    env.model.vis.quality.offsamples = 0
    env.model.vis.quality.numslices = 12  # nspg's FAST_NUMSLICES / FAST_NUMSTACKS
    env.model.vis.quality.numstacks = 6
    # nspg's fast preset draws each plane as one quad (the third plane size is its grid spacing).
    for i in range(env.model.ngeom):
        if env.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE:
            sz = env.model.geom_size[i]
            sz[2] = max(sz[2], 2 * max(sz[0], sz[1]))
    with mujoco.Renderer(env.model, size, size) as r:
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        r.update_scene(env.data, "track")
        ref = r.render()
    assert_same(ours, ref, "fast preset")
