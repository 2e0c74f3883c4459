"""D4RL's env methods: the script of D4RL's README, run with its imports changed only (and an id
nspg has), against a dataset made here; get_normalized_score's fraction; qlearning_dataset's
two forms; no download, a clear error when the file is missing."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import nspg
from nspg import d4rl

ROOT = Path(__file__).resolve().parents[2]
NSPG = os.environ.get("NSPG_BIN", str(ROOT / "target" / "release" / "nspg"))

README_SCRIPT = textwrap.dedent(
    """
    import gymnasium as gym
    from nspg import d4rl  # Import required to register environments, you may need to also import the submodule

    # Create the environment
    env = gym.make('hopper-medium-v2')

    # d4rl abides by the OpenAI gym interface
    env.reset()
    env.step(env.action_space.sample())

    # Each task is associated with a dataset
    # dataset contains observations, actions, rewards, terminals, and infos
    dataset = env.get_dataset()
    print(dataset['observations']) # An N x dim_observation Numpy array of observations

    # Alternatively, use d4rl.qlearning_dataset which
    # also adds next_observations.
    dataset = d4rl.qlearning_dataset(env)
    print("SHAPES", dataset['observations'].shape, dataset['next_observations'].shape)
    print("SCORE", env.get_normalized_score(3000.0))
    """
)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("d4rl_data")
    out = d / "hopper-medium-v2.hdf5"
    subprocess.run([NSPG, "dataset", "generate", "--env", "Hopper-v5", "--steps", "300", "--seed", "3", "--out", str(out)], check=True, capture_output=True)
    return d


def test_d4rls_readme_script_runs_with_its_imports_changed(data_dir):
    r = subprocess.run([sys.executable, "-c", README_SCRIPT], env={**os.environ, "NSPG_DATA_DIR": str(data_dir)}, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "SHAPES (299, 11) (299, 11)" in r.stdout, r.stdout
    lo, hi = nspg.registration("hopper-medium-v2")["ref_scores"]
    assert f"SCORE {(3000.0 - lo) / (hi - lo)}" in r.stdout


def test_get_dataset_and_both_qlearning_forms_agree(data_dir, monkeypatch):
    monkeypatch.setenv("NSPG_DATA_DIR", str(data_dir))
    path = data_dir / "hopper-medium-v2.hdf5"
    env = gym.make("nspg/hopper-medium-v2")
    ds = env.unwrapped.get_dataset()
    assert set(ds) >= {"observations", "actions", "rewards", "terminals", "timeouts", "infos/qpos", "infos/qvel"}
    np.testing.assert_array_equal(ds["observations"], nspg.datasets.load(path)["observations"])
    by_path = nspg.datasets.qlearning_dataset(path)
    by_env = nspg.datasets.qlearning_dataset(env)
    by_dict = d4rl.qlearning_dataset(env, dataset=ds)
    by_explicit = nspg.datasets.qlearning_dataset(gym.make("hopper-medium-v2"), h5path=path)
    for other in (by_env, by_dict, by_explicit):
        assert other.keys() == by_path.keys()
        for k in by_path:
            np.testing.assert_array_equal(other[k], by_path[k], err_msg=k)
    # D4RL's fraction, on the unwrapped env and on what gym.make returns for the bare id.
    lo, hi = nspg.registration("hopper-medium-v2")["ref_scores"]
    assert env.unwrapped.get_normalized_score(hi) == pytest.approx(1.0)
    assert env.unwrapped.get_normalized_score(lo) == pytest.approx(0.0)
    assert d4rl.get_normalized_score("hopper-medium-v2", 1234.5) == pytest.approx((1234.5 - lo) / (hi - lo))
    bare = gym.make("antmaze-umaze-v2")
    assert bare.get_normalized_score(1.0) == pytest.approx(1.0) and bare.ref_max_score == 1.0
    assert "hopper-medium-v2" in d4rl.D4RL_IDS and "HalfCheetah-v5" not in d4rl.D4RL_IDS


def test_missing_datasets_and_ids_without_scores_are_clear_errors(tmp_path, monkeypatch):
    monkeypatch.setenv("NSPG_DATA_DIR", str(tmp_path))
    env = gym.make("nspg/walker2d-medium-v2").unwrapped
    with pytest.raises(FileNotFoundError, match=r"walker2d-medium-v2\.hdf5.*NSPG_DATA_DIR.*nothing is downloaded"):
        env.get_dataset()
    with pytest.raises(FileNotFoundError, match="nope.hdf5"):
        env.get_dataset(path=tmp_path / "nope.hdf5")
    with pytest.raises(ValueError, match="no D4RL reference scores"):
        gym.make("nspg/Hopper-v5").unwrapped.get_normalized_score(1.0)
    with pytest.raises(TypeError, match="get_dataset"):
        nspg.datasets.qlearning_dataset(object())


def _d4rl_qlearning(ds, terminate_on_end):
    """D4RL's own loop (d4rl/__init__.py, use_timeouts=True), for comparison."""
    obs, nxt, act, rew, done = [], [], [], [], []
    for i in range(len(ds["rewards"]) - 1):
        if not terminate_on_end and ds["timeouts"][i]:
            continue
        obs.append(ds["observations"][i]), nxt.append(ds["observations"][i + 1]), act.append(ds["actions"][i])
        rew.append(ds["rewards"][i]), done.append(bool(ds["terminals"][i]))
    return {"observations": np.array(obs), "next_observations": np.array(nxt), "actions": np.array(act),
            "rewards": np.array(rew), "terminals": np.array(done)}


def test_terminate_on_end_is_d4rls_and_bad_arrays_name_the_key(data_dir, monkeypatch):
    monkeypatch.setenv("NSPG_DATA_DIR", str(data_dir))
    env = gym.make("hopper-medium-v2")
    ds = env.get_dataset()
    assert ds["timeouts"].any(), "the file should end episodes by timeouts too"
    for flag in (False, True):
        ours, ref = d4rl.qlearning_dataset(env, terminate_on_end=flag), _d4rl_qlearning(ds, flag)
        for k, v in ref.items():
            np.testing.assert_array_equal(ours[k], v.astype(ours[k].dtype), err_msg=f"{k} terminate_on_end={flag}")
    path = data_dir / "hopper-medium-v2.hdf5"
    np.testing.assert_array_equal(nspg.datasets.qlearning_dataset(path, terminate_on_end=True)["rewards"], ref["rewards"])
    ends = d4rl.qlearning_dataset(env, terminate_on_end=True)["episode_ends"]
    assert ends[np.flatnonzero(ds["timeouts"][: len(ends)])].all()
    bad = {**ds, "observations": ds["observations"].tolist()}
    with pytest.raises(ValueError, match="'observations' is a list, not a NumPy array"):
        d4rl.qlearning_dataset(env, dataset=bad)


def test_a_dataset_of_another_body_with_the_same_shapes_is_refused(tmp_path):
    # Walker2d and HalfCheetah both have 17 observations and 6 actions.
    walker = tmp_path / "walker.hdf5"
    subprocess.run([NSPG, "dataset", "generate", "--env", "walker2d-random-v2", "--steps", "50", "--out", str(walker)], check=True, capture_output=True)
    with pytest.raises(ValueError, match=r"recorded in 'walker2d-random-v2' \(walker2d\), but halfcheetah-medium-v2 is an env of halfcheetah"):
        gym.make("halfcheetah-medium-v2").get_dataset(str(walker))
    assert gym.make("walker2d-medium-v2").get_dataset(str(walker))["observations"].shape == (50, 17)
