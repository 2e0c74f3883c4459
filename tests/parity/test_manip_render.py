"""The visual OGBench ids render the same 64×64 frames as ogbench 1.2.2 (camera `front_pixels`,
purple gripper, see-through arm, hidden targets, button colours), byte for byte in the
`reference` preset on the same GL, for the reset frame and 10 steps, by state injection as in
`test_manip_parity.py`."""
import os
import subprocess

import gymnasium as gym
import numpy as np
import ogbench  # noqa: F401
import pytest

from test_manip_parity import inject

NSPG = os.environ.get("NSPG_BIN", "target/release/nspg")
STEPS = 10


@pytest.mark.parametrize("env_id,task", [
    ("visual-cube-single-v0", 2),
    ("visual-cube-double-singletask-v0", None),
    ("visual-puzzle-3x3-v0", 4),
    ("visual-puzzle-4x4-singletask-task1-v0", None),
    ("visual-cube-quadruple-v0", 5),
    ("visual-puzzle-4x6-singletask-v0", None),
    ("visual-scene-v0", 4),
])
def test_frames_are_byte_identical(env_id, task, tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    actions = np.random.default_rng(3).uniform(-1, 1, (STEPS, 5))
    np.save(tmp_path / "a.npy", actions)
    cmd = [NSPG, "rollout", "--env", env_id, "--seed", "2", "--actions", str(tmp_path / "a.npy"), "--out", str(tmp_path / "t.npz")]
    if task is not None:
        cmd += ["--reset-options", f'{{"task_id": {task}}}']
    subprocess.run(cmd, check=True, capture_output=True)
    t = np.load(tmp_path / "t.npz")
    assert t["obs"].dtype == np.uint8 and t["obs"].shape == (STEPS + 1, 64, 64, 3)
    init = {k[5:]: t[k] for k in t.files if k.startswith("init/")}
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=0, options={"task_id": task} if task else None)
    inject(env, init)
    u = env.unwrapped
    frames = [u.compute_observation()]
    for a in actions[: len(t["reward"])]:
        frames.append(env.step(a)[0])
    for i, f in enumerate(frames):
        diff = np.abs(f.astype(int) - t["obs"][i].astype(int))
        assert diff.max() == 0, f"{env_id}: frame {i} differs in {int((diff > 0).sum())} values (max {diff.max()})"
    assert t["obs"][0].std() > 5  # not a blank frame
