"""nspg's OGBench manipulation scenes compile to exactly the arrays of ogbench 1.2.2's models.

The reference is ogbench's own `build_mjcf_model` + `compile_model_and_data` (post-compilation
edits included, before `reset` recolours cubes and buttons). Only file paths differ (dm_control
renames mesh and texture files by hash), so `paths`, the path addresses, the sizes that count
path bytes (`npaths`, `nbuffer`) and the size signature that hashes them are left out.
"""
import os
import subprocess

import gymnasium as gym
import mujoco
import numpy as np
import ogbench  # noqa: F401  (registers the ids)
import pytest

NSPG = os.environ.get("NSPG_BIN", "target/release/nspg")
IDS = [
    "cube-single-v0",
    "cube-double-v0",
    "cube-triple-v0",
    "cube-quadruple-v0",
    "cube-octuple-v0",
    "scene-v0",
    "puzzle-3x3-v0",
    "puzzle-4x4-v0",
    "puzzle-4x5-v0",
    "puzzle-4x6-v0",
    "visual-cube-single-v0",
    "visual-cube-quadruple-v0",
    "visual-puzzle-3x3-v0",
    "visual-puzzle-4x6-v0",
    "visual-scene-v0",
]
PATHS = {"paths", "mesh_pathadr", "tex_pathadr", "hfield_pathadr", "skin_pathadr", "plugin_pathadr", "npaths", "nbuffer", "signature"}


def reference(env_id):
    env = gym.make(env_id, disable_env_checker=True)
    u = env.unwrapped
    u._mjcf_model = u.build_mjcf_model()
    u.compile_model_and_data()
    return u._model


def arrays(m):
    out = {}
    for name in dir(m):
        if name.startswith("_") or name in PATHS:
            continue
        try:
            v = getattr(m, name)
        except Exception:
            continue
        if isinstance(v, (np.ndarray, int, float)):
            out[name] = v
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_scene_compiles_to_ogbench_model(env_id, tmp_path):
    out = tmp_path / "scene.mjb"
    subprocess.run([NSPG, "model", "--env", env_id, "--out", str(out)], check=True, capture_output=True)
    ours, theirs = arrays(mujoco.MjModel.from_binary_path(str(out))), arrays(reference(env_id))
    assert ours.keys() == theirs.keys()
    differ = [k for k in ours if not np.array_equal(np.asarray(ours[k]), np.asarray(theirs[k]), equal_nan=True)]
    assert not differ, f"{env_id}: compiled fields differ: {differ}"
    assert len(ours) > 300


def test_missing_assets_say_to_run_setup(tmp_path):
    r = subprocess.run(
        [NSPG, "model", "--env", "cube-single-v0", "--out", str(tmp_path / "x.mjb")],
        capture_output=True,
        text=True,
        env={**os.environ, "NSPG_OGBENCH_ASSETS": str(tmp_path / "nowhere")},
    )
    assert r.returncode != 0 and "ci/setup.sh" in r.stderr and "NSPG_OGBENCH_ASSETS" in r.stderr, r.stderr
    assert not (tmp_path / "x.mjb").exists()
