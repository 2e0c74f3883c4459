"""Minari, with the real `minari` package: a dataset exported by `nspg dataset export --to minari`
loads with `minari.load_dataset` (local root, no download) and equals the source file; one written
by `minari.DataCollector` around an nspg env reads back in nspg (`load`, `qlearning_dataset`,
`info`); a folder without its metadata is a clear error."""

import os
import shutil
import subprocess
from pathlib import Path

import gymnasium as gym
import minari  # the reference, installed by ci/setup.sh
import numpy as np
import pytest

import nspg
import nspg.datasets

ROOT = Path(__file__).resolve().parents[2]
NSPG = os.environ.get("NSPG_BIN", str(ROOT / "target" / "release" / "nspg"))


def run(*args):
    r = subprocess.run([NSPG, *args], capture_output=True, text=True, env={**os.environ, "RUST_BACKTRACE": "0"})
    return r.returncode, r.stdout, r.stderr


def test_an_exported_dataset_loads_in_minari_and_equals_the_source(tmp_path, monkeypatch):
    src = tmp_path / "hopper.hdf5"
    code, _, err = run("dataset", "generate", "--env", "Hopper-v5", "--steps", "400", "--seed", "5", "--out", str(src))
    assert code == 0, err
    root = tmp_path / "minari"
    code, out, err = run("dataset", "export", str(src), "--to", "minari", "--root", str(root), "--dataset-id", "nspg/hopper-random-v0")
    assert code == 0, err
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("nspg/hopper-random-v0")
    f = nspg.datasets.load(src)
    ends = np.flatnonzero(f["terminals"] | f["timeouts"]).tolist()
    if not ends or ends[-1] != len(f["rewards"]) - 1:
        ends.append(len(f["rewards"]) - 1)
    starts = [0] + [e + 1 for e in ends[:-1]]
    # No next_observations in the source. An episode that ends in a terminal keeps its last step,
    # its final observation the file's next row (D4RL's qlearning_dataset pairing); one that ends
    # in a timeout or at the file's end loses its last step (its successor is unknown) and ends as
    # a truncation.
    n = len(f["rewards"])
    kept = lambda e: bool(f["terminals"][e]) and e + 1 < n
    expected = [(s, e + 1 if kept(e) else e, kept(e)) for s, e in zip(starts, ends) if kept(e) or e > s]
    assert any(k for _, _, k in expected) and not all(k for _, _, k in expected), "both kinds of ending"
    episodes = list(ds.iterate_episodes())
    assert len(episodes) == len(expected) == ds.total_episodes and ds.total_steps == sum(e - s for s, e, _ in expected)
    for ep, (s, e, terminal) in zip(episodes, expected):
        np.testing.assert_array_equal(ep.observations, f["observations"][s : e + 1])
        np.testing.assert_array_equal(ep.actions, f["actions"][s:e])
        np.testing.assert_array_equal(ep.rewards, f["rewards"][s:e].astype(np.float64))
        np.testing.assert_array_equal(ep.terminations, f["terminals"][s:e])
        np.testing.assert_array_equal(ep.truncations[:-1], f["timeouts"][s : e - 1])
        assert ep.truncations[-1] != terminal and ep.terminations[-1] == terminal
    assert ds.recover_environment().unwrapped.env_id == "Hopper-v5"
    # Never overwritten; a bad id names the rule.
    code, _, err = run("dataset", "export", str(src), "--to", "minari", "--root", str(root), "--dataset-id", "nspg/hopper-random-v0")
    assert code == 1 and "never overwritten" in err
    code, _, err = run("dataset", "export", str(src), "--to", "minari", "--root", str(root), "--dataset-id", "hopper")
    assert code == 1 and "NAMESPACE/NAME-vN" in err


def test_a_datacollector_dataset_of_an_nspg_env_reads_back_in_nspg(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    from minari import DataCollector

    env = DataCollector(gym.make("nspg/Hopper-v5", max_episode_steps=40))
    for ep in range(4):
        env.reset(seed=ep)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            done = term or trunc
    env.create_dataset(dataset_id="nspg/hopper-collected-v0", algorithm_name="random", author="nspg tests", author_email="-", code_permalink="-", description="test")
    ds = minari.load_dataset("nspg/hopper-collected-v0")
    eps = list(ds.iterate_episodes())
    folder = tmp_path / "nspg" / "hopper-collected-v0"
    back = nspg.datasets.load(folder)
    np.testing.assert_array_equal(back["observations"], np.concatenate([e.observations[:-1] for e in eps]))
    np.testing.assert_array_equal(back["next_observations"], np.concatenate([e.observations[1:] for e in eps]))
    np.testing.assert_array_equal(back["actions"], np.concatenate([e.actions for e in eps]))
    np.testing.assert_array_equal(back["rewards"], np.concatenate([e.rewards for e in eps]))
    np.testing.assert_array_equal(back["terminals"], np.concatenate([e.terminations for e in eps]))
    np.testing.assert_array_equal(back["timeouts"], np.concatenate([e.truncations for e in eps]))
    q = nspg.datasets.qlearning_dataset(folder)
    assert len(q["rewards"]) == ds.total_steps  # next_observations given: every step is kept
    info = nspg.datasets.info(folder / "data")
    assert info["transitions"] == ds.total_steps and info["attributes"]["format"] == "minari"
    assert info["attributes"]["env_id"] == "Hopper-v5"
    # The same folder trains: `nspg dataset info` reads it through the CLI as well.
    code, out, err = run("dataset", "info", str(folder), "--json")
    assert code == 0, err


def test_a_minari_folder_without_metadata_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    src = tmp_path / "h.hdf5"
    assert run("dataset", "generate", "--env", "Hopper-v5", "--steps", "100", "--seed", "1", "--out", str(src))[0] == 0
    assert run("dataset", "export", str(src), "--to", "minari", "--root", str(tmp_path), "--dataset-id", "nspg/h-v0")[0] == 0
    folder = tmp_path / "nspg" / "h-v0"
    os.remove(folder / "data" / "metadata.json")
    with pytest.raises(FileNotFoundError, match="metadata.json"):
        nspg.datasets.load(folder)
    code, _, err = run("dataset", "info", str(folder))
    assert code == 1 and "metadata.json" in err and "panicked" not in err
    shutil.rmtree(folder)


def collect(tmp_path, gym_id, dataset_id, episodes=3, steps=15):
    """A Minari dataset written by the real `minari.DataCollector` around an nspg env."""
    from minari import DataCollector

    env = DataCollector(gym.make(gym_id, max_episode_steps=steps))
    for ep in range(episodes):
        env.reset(seed=ep)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            done = term or trunc
    env.create_dataset(dataset_id=dataset_id, algorithm_name="random", author="nspg tests", author_email="-", code_permalink="-", description="test")
    return tmp_path / dataset_id


def test_a_pen_minari_folder_trains_on_the_pen_ids_and_not_elsewhere(tmp_path, monkeypatch):
    """A D4RL/pen-style folder (env spec AdroitHandPen-v1) trains and evaluates on pen-human-v1;
    it refuses a non-pen task, and a pen task refuses a Hopper folder, naming both envs."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    pen = collect(tmp_path, "nspg/AdroitHandPen-v1", "D4RL/pen/human-v2")
    assert minari.load_dataset("D4RL/pen/human-v2").spec.env_spec.id == "nspg/AdroitHandPen-v1"
    assert nspg.datasets.info(pen / "data")["attributes"]["env_id"] == "AdroitHandPen-v1"
    small = ["--steps", "2", "--set", "agent.hidden_dims=[16,16]", "--set", "agent.num_critics=2", "--set", "train.batch_size=4",
             "--set", "train.eval_episodes=1", "--set", "train.eval_every=2", "--quiet"]
    code, out, err = run("train", "--algo", "bc", "--task", "pen-human-v1", "--dataset", str(pen), "--out", str(tmp_path / "r1"), *small)
    assert code == 0, err
    code, _, err = run("train", "--algo", "bc", "--task", "hopper-medium-v2", "--dataset", str(pen), "--out", str(tmp_path / "r2"), *small)
    assert code == 1 and "'AdroitHandPen-v1'" in err and "hopper-medium-v2" in err and "not a pen env" in err, err
    assert not (tmp_path / "r2").exists(), "nothing is written for a refused run"
    hopper = collect(tmp_path, "nspg/Hopper-v5", "nspg/hopper-collected-v0")
    code, _, err = run("train", "--algo", "bc", "--task", "pen-cloned-v1", "--dataset", str(hopper), "--out", str(tmp_path / "r3"), *small)
    assert code == 1 and "'Hopper-v5'" in err and "pen-cloned-v1" in err, err
