"""Bad input to the Python package, as a table: each case must raise the named exception type
with a message naming the bad key, value or file; nothing is printed as a Rust panic, the
interpreter goes on, and an env that refused an input stays usable."""

from __future__ import annotations

import pathlib

import gymnasium as gym
import numpy as np
import pytest

import nspg
import nspg.datasets
import nspg.ogbench


def hopper(**kw):
    return gym.make("nspg/Hopper-v5", disable_env_checker=True, **kw).unwrapped


def reset_hopper():
    env = hopper()
    env.reset(seed=0)
    return env


def cube():
    env = gym.make("nspg/cube-single-v0", disable_env_checker=True).unwrapped
    env.reset(seed=0)
    return env


def empty_hdf5(tmp: pathlib.Path) -> str:
    """An HDF5 file with a root attribute and no datasets."""
    import h5py

    path = tmp / "empty.hdf5"
    with h5py.File(path, "w") as f:
        f.attrs["env_id"] = "Hopper-v5"
    return str(path)


def npz(tmp: pathlib.Path, name: str, **arrays: np.ndarray) -> str:
    """An npz of `arrays`."""
    path = tmp / name
    np.savez(path, **arrays)
    return str(path)


def write(tmp: pathlib.Path, name: str, data: bytes) -> str:
    p = tmp / name
    p.write_bytes(data)
    return str(p)


CASES = [
    ("unknown keyword", lambda t: hopper(bad_kw=1), ValueError, "unknown keyword argument 'bad_kw'"),
    ("NUL in a name", lambda t: hopper(camera_name="a\0b"), ValueError, "NUL byte"),
    ("missing model file", lambda t: hopper(xml_file=str(t / "none.xml")), FileNotFoundError, "none.xml"),
    ("frame too wide", lambda t: hopper(render_mode="rgb_array", width=9000), ValueError, "9000"),
    ("unknown camera", lambda t: hopper(render_mode="rgb_array", camera_name="nope").render(), ValueError, "nope"),
    ("unknown preset", lambda t: hopper(render_quality="ultra"), ValueError, "ultra"),
    ("step before reset", lambda t: hopper().step(np.zeros(3)), RuntimeError, "reset"),
    ("wrong action shape", lambda t: reset_hopper().step(np.zeros(4)), ValueError, r"shape \(4,\), expected shape \(3,\)"),
    ("NaN action", lambda t: reset_hopper().step(np.array([0.0, np.nan, 0.0])), ValueError, "action entry 1 is not finite"),
    ("task for a locomotion env", lambda t: hopper().reset(seed=0, options={"task_id": 1}), ValueError, "no evaluation tasks"),
    ("unknown reset option", lambda t: hopper().reset(seed=0, options={"bogus": 1}), ValueError, "bogus"),
    ("task out of range", lambda t: cube().reset(seed=0, options={"task_id": 9}), ValueError, "1..=5"),
    ("render_goal not a bool", lambda t: cube().reset(seed=0, options={"render_goal": "yes"}), ValueError, "render_goal"),
    ("unknown ob_type", lambda t: gym.make("nspg/cube-single-v0", ob_type="voxels"), ValueError, "voxels"),
    ("state of the wrong size", lambda t: reset_hopper().set_state(np.zeros(2), np.zeros(6)), ValueError, "qpos"),
    ("button states for a cube env", lambda t: cube().set_full_state({"button_states": np.zeros(9)}), ValueError, "button_states"),
    ("missing dataset", lambda t: nspg.datasets.load(t / "none.hdf5"), FileNotFoundError, "none.hdf5"),
    ("corrupt npz", lambda t: nspg.datasets.load(write(t, "bad.npz", b"PK\x03\x04garbage")), ValueError, "bad.npz"),
    ("corrupt HDF5", lambda t: nspg.datasets.load(write(t, "bad.hdf5", b"\x89HDF\r\n\x1a\nbroken")), ValueError, "bad.hdf5"),
    ("HDF5 file without datasets", lambda t: nspg.datasets.load(empty_hdf5(t)), ValueError, r"empty\.hdf5: not a dataset in D4RL's layout: missing observations, actions, rewards, terminals \(file has: no arrays\)"),
    ("npz of other arrays", lambda t: nspg.datasets.qlearning_dataset(npz(t, "other.npz", x=np.zeros(3))), ValueError, "other.npz: not a dataset in OGBench's layout: missing observations, actions, terminals"),
    ("asset folder that is not one", lambda t: nspg._core.set_ogbench_assets(str(t / "none")), ValueError, "none: not a folder"),
    ("unknown dataset format", lambda t: nspg.datasets.info(write(t, "x.npz", b""), format="csv"), ValueError, "csv"),
    ("missing OGBench file", lambda t: nspg.ogbench.make_env_and_datasets("cube-single-play-v0", dataset_dir=str(t)), FileNotFoundError, "cube-single-play-v0"),
    ("negative num_envs", lambda t: gym.make_vec("nspg/Hopper-v5", num_envs=-1), ValueError, "num_envs must be an integer >= 1, got -1"),
    ("zero batch_size", lambda t: gym.make_vec("nspg/Hopper-v5", num_envs=2, batch_size=0), ValueError, "batch_size must be an integer >= 1"),
    ("negative num_threads", lambda t: gym.make_vec("nspg/Hopper-v5", num_envs=2, num_threads=-2), ValueError, "num_threads must be"),
    ("negative time limit", lambda t: gym.make_vec("nspg/Hopper-v5", num_envs=2, max_episode_steps=-3), ValueError, "max_episode_steps must be"),
    ("step after close", lambda t: closed_vector().step(np.zeros((2, 3))), gym.error.ClosedEnvironmentError, "closed"),
    ("another env's dataset", lambda t: gym.make("nspg/walker2d-medium-v2").unwrapped.get_dataset(hopper_rows(t)), ValueError, r"observations have shape \(11,\) per row, but walker2d-medium-v2's observation space is \(17,\)"),
]


def closed_vector():
    envs = gym.make_vec("nspg/Hopper-v5", num_envs=2)
    envs.reset(seed=0)
    envs.close()
    return envs


def hopper_rows(tmp: pathlib.Path) -> str:
    """A D4RL-layout file of 4 Hopper rows."""
    return npz(
        tmp,
        "hopper.npz",
        observations=np.zeros((4, 11), np.float32),
        actions=np.zeros((4, 3), np.float32),
        rewards=np.zeros(4, np.float32),
        terminals=np.zeros(4, bool),
        timeouts=np.zeros(4, bool),
    )


@pytest.mark.parametrize("name,call,exc,match", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_a_clear_error(name, call, exc, match, tmp_path, capfd):
    with pytest.raises(exc, match=match):
        call(tmp_path)
    assert "panicked" not in capfd.readouterr().err
    # The interpreter and the package go on.
    env = reset_hopper()
    env.step(np.zeros(3))
