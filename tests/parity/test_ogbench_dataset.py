"""OGBench's dataset semantics, checked against ogbench 1.2.2 itself (from the wheel in .venv):
- the suite's loader (`nspg_datasets::ogbench::load`) and `ogbench.utils.load_dataset` give
  identical arrays (keys, dtypes, shapes, values) on files written by OGBench's own generator
  (../shared/ogbench-fixtures) and on files the suite generates, regular and compact, with and
  without add_info;
- singletask relabelling equals `ogbench.relabel_utils.relabel_dataset` with ogbench's own
  singletask env, for every task of the fixtures' envs;
- generated files read in plain `np.load` with OGBench's keys, dtypes and row counts.

Files are generated and described by the `nspg` binary users run (`nspg dataset generate`,
`nspg dataset info --json`; $NSPG_BIN overrides). Loading and relabelling, which `nspg train` does
in memory, are dumped to npz by the `ogbench_dataset` example binary (built by
`cargo build --release -p nspg-behaviour --example ogbench_dataset`; $NSPG_OGBENCH_EXAMPLE overrides).
"""
import json
import os
import pathlib
import subprocess

import gymnasium
import numpy as np
import ogbench  # noqa: F401  (registers the envs)
import pytest
from ogbench.relabel_utils import relabel_dataset
from ogbench.utils import load_dataset

from conftest import ROOT

FIXTURES = pathlib.Path(os.environ.get("NSPG_OGBENCH_FIXTURES", ROOT.parent / "shared" / "ogbench-fixtures"))
NSPG = pathlib.Path(os.environ.get("NSPG_BIN", ROOT / "target" / "release" / "nspg"))
EXAMPLE = pathlib.Path(os.environ.get("NSPG_OGBENCH_EXAMPLE", ROOT / "target" / "release" / "examples" / "ogbench_dataset"))
FIXTURE_ENVS = {
    "cube-single": "cube-single",
    "cube-double": "cube-double",
    "puzzle-3x3": "puzzle-3x3",
    "visual-cube-single": "visual-cube-single",
}


def run_binary(binary, build, *args):
    """Runs a Rust binary of this repo; its stdout, or the test fails with its stderr."""
    if not binary.is_file():
        pytest.fail(f"{binary} not found; build it with `{build}`")
    proc = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise AssertionError(f"{binary.name} {' '.join(map(str, args))} failed:\n{proc.stderr}")
    return proc.stdout


def run(*args):
    return run_binary(EXAMPLE, "cargo build --release -p nspg-behaviour --example ogbench_dataset", *args)


def nspg(*args):
    return run_binary(NSPG, "cargo build --release --bins", *args)


def rust_load(path, tmp_path, compact=False, add_info=False, task=None):
    out = tmp_path / f"rust-{path.stem}-{int(compact)}{int(add_info)}{task or ''}.npz"
    args = ["load", path, out]
    if compact:
        args.append("--compact")
    if add_info:
        args.append("--add-info")
    if task:
        args += ["--task", task]
    run(*args)
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


def assert_same(ours, ref, what):
    assert sorted(ours) == sorted(ref), f"{what}: keys {sorted(ours)} vs ogbench {sorted(ref)}"
    for k in ref:
        assert ours[k].dtype == ref[k].dtype, f"{what}[{k}]: dtype {ours[k].dtype} vs {ref[k].dtype}"
        assert ours[k].shape == ref[k].shape, f"{what}[{k}]: shape {ours[k].shape} vs {ref[k].shape}"
        assert np.array_equal(ours[k], ref[k]), f"{what}[{k}]: values differ"


def ob_dtype(path):
    return np.uint8 if "visual" in path.name else np.float32


def fixture_files():
    if not FIXTURES.is_dir():
        pytest.skip(f"no fixtures at {FIXTURES}")
    return sorted(FIXTURES.glob("*-play-fixture.npz"))


@pytest.mark.parametrize("compact", [False, True])
@pytest.mark.parametrize("add_info", [False, True])
def test_loader_matches_ogbench_on_its_own_files(tmp_path, compact, add_info):
    for path in fixture_files():
        ref = load_dataset(str(path), ob_dtype=ob_dtype(path), compact_dataset=compact, add_info=add_info)
        ours = rust_load(path, tmp_path, compact, add_info)
        assert_same(ours, ref, path.name)
        # The fixtures' zero-row val files: ogbench's regular mode raises IndexError on them
        # (a boolean mask of length 1 against 0 rows); the suite gives zero transitions.
        val = path.with_name(path.name.replace(".npz", "-val.npz"))
        ours_val = rust_load(val, tmp_path, compact, add_info)
        if compact:
            ref_val = load_dataset(str(val), ob_dtype=ob_dtype(val), compact_dataset=True, add_info=add_info)
            assert_same(ours_val, ref_val, val.name)
        else:
            with pytest.raises(IndexError):
                load_dataset(str(val), ob_dtype=ob_dtype(val), compact_dataset=False, add_info=add_info)
            assert ours_val["observations"].shape[0] == 0 and ours_val["terminals"].shape == (0,)


def relabel_reference(path, env_name, compact):
    env = gymnasium.make(env_name)
    ds = load_dataset(str(path), ob_dtype=ob_dtype(path), compact_dataset=compact, add_info=True)
    relabel_dataset(env_name, env, ds)
    env.close()
    return ds


@pytest.mark.parametrize("compact", [False, True])
def test_relabelling_matches_ogbench_for_every_task(tmp_path, compact):
    # Compaction drops rows before the same relabelling: compact files check tasks 1 and 4.
    for path in fixture_files():
        family = path.name.replace("-play-fixture.npz", "")
        for task in [1, 4] if compact else range(1, 6):
            env_name = f"{family}-singletask-task{task}-v0"
            ref = relabel_reference(path, env_name, compact)
            ours = rust_load(path, tmp_path, compact, True, env_name)
            assert_same(ours, ref, f"{path.name} {env_name}")
        # The default task (-singletask-v0) too.
        ref = relabel_reference(path, f"{family}-singletask-v0", compact)
        ours = rust_load(path, tmp_path, compact, True, f"{family}-singletask-v0")
        assert_same(ours, ref, f"{path.name} default task")


def test_relabelling_rejects_a_task_of_another_env(tmp_path):
    path = FIXTURES / "cube-single-play-fixture.npz"
    if not path.is_file():
        pytest.skip("no fixtures")
    proc = subprocess.run([str(EXAMPLE), "load", str(path), str(tmp_path / "x.npz"), "--add-info", "--task", "puzzle-3x3-singletask-task1-v0"],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert "cube-single-play-fixture.npz" in proc.stderr and "button_states" in proc.stderr, proc.stderr


@pytest.mark.parametrize("dataset,obs_shape,nq,nv,buttons", [
    ("cube-double-play-v0", (37,), 28, 26, None),
    ("puzzle-4x4-play-v0", (83,), 30, 30, 16),
    ("cube-single-noisy-v0", (28,), 21, 20, None),
    ("cube-triple-play-v0", (46,), 35, 32, None),
    ("cube-quadruple-noisy-v0", (55,), 42, 38, None),
    ("puzzle-4x5-noisy-v0", (99,), 34, 34, 20),
    ("puzzle-4x6-play-v0", (115,), 38, 38, 24),
    ("scene-play-v0", (40,), 25, 24, 2),
])
def test_generated_files_have_ogbench_layout_and_load_identically(tmp_path, dataset, obs_shape, nq, nv, buttons):
    out = tmp_path / f"{dataset}.npz"
    nspg("dataset", "generate", "--env", dataset, "--out", out, "--episodes", 3, "--val-episodes", 1, "--episode-steps", 60, "--seed", 3)
    info = json.loads(nspg("dataset", "info", "--json", out))
    assert (info["format"], info["episodes"], info["obs_shape"]) == ("ogbench", 3, list(obs_shape)), info
    assert info["transitions"] == len(load_dataset(str(out))["observations"]), info
    for path, rows in [(out, 180), (tmp_path / f"{dataset}-val.npz", 60)]:
        with np.load(path) as f:
            keys = ["observations", "actions", "terminals", "qpos", "qvel"] + (["button_states"] if buttons else [])
            assert f.files == keys
            assert f["observations"].dtype == np.float32 and f["observations"].shape == (rows, *obs_shape)
            assert f["actions"].dtype == np.float32 and f["actions"].shape == (rows, 5)
            assert f["terminals"].dtype == np.bool_ and np.flatnonzero(f["terminals"]).tolist() == list(range(59, rows, 60))
            assert f["qpos"].dtype == np.float32 and f["qpos"].shape == (rows, nq)
            assert f["qvel"].dtype == np.float32 and f["qvel"].shape == (rows, nv)
            if buttons:
                assert f["button_states"].dtype == np.int64 and f["button_states"].shape == (rows, buttons)
            assert np.all(np.abs(f["actions"]) <= 1.0)
        for compact in [False, True]:
            ref = load_dataset(str(path), compact_dataset=compact, add_info=True)
            assert_same(rust_load(path, tmp_path, compact, True), ref, f"{path.name} compact={compact}")
    family = dataset.rsplit("-", 2)[0]
    env_name = f"{family}-singletask-task2-v0"
    ref = relabel_reference(out, env_name, False)
    assert_same(rust_load(out, tmp_path, False, True, env_name), ref, f"{dataset} relabelled")


def test_dataset_info_on_ogbench_files(tmp_path):
    path = FIXTURES / "visual-cube-single-play-fixture.npz"
    if not path.is_file():
        pytest.skip("no fixtures")
    info = json.loads(nspg("dataset", "info", "--json", path))
    ref = load_dataset(str(path), ob_dtype=np.uint8)
    assert info["format"] == "ogbench"
    assert info["transitions"] == len(ref["observations"]) == 100
    assert info["episodes"] == 2
    assert info["obs_shape"] == [64, 64, 3] and info["obs_dtype"] == "uint8"
    assert info["action_dim"] == 5 and info["reward_sum"] is None


def task_goals(family):
    """ogbench's goal positions of the family's 5 tasks (`task_infos`)."""
    env = gymnasium.make(f"{family}-singletask-v0")
    env.reset(seed=0)
    goals = [info["goal_xyzs"] for info in env.unwrapped.task_infos]
    env.close()
    return goals


@pytest.mark.parametrize("family", ["cube-single", "cube-double", "cube-triple", "cube-quadruple"])
def test_relabelling_matches_ogbench_near_the_goals(tmp_path, family):
    """Play data rarely puts a cube at a task's goal: move the cubes of every row to a random
    offset of 0 to 0.08 m from some task's goals (half of them inside the 0.04 radius) and
    compare the relabelling of all 5 tasks. The rows come from the play fixture where there is
    one, else from a small generated file."""
    src = FIXTURES / f"{family}-play-fixture.npz"
    if not src.is_file():
        src = tmp_path / f"{family}-play-v0.npz"
        nspg("dataset", "generate", "--env", f"{family}-play-v0", "--out", src, "--episodes", 2, "--val-episodes", 0, "--episode-steps", 50, "--seed", 1)
    rng = np.random.default_rng(0)
    with np.load(src) as f:
        arrays = {k: f[k].copy() for k in f.files}
    goals = task_goals(family)
    for r in range(len(arrays["qpos"])):
        g = goals[r % 5]
        for i, goal in enumerate(g):
            d = rng.normal(size=3)
            arrays["qpos"][r, 14 + 7 * i:17 + 7 * i] = np.asarray(goal) + d / np.linalg.norm(d) * rng.uniform(0, 0.08)
    path = tmp_path / f"{family}-near.npz"
    np.savez_compressed(path, **arrays)
    for task in range(1, 6):
        env_name = f"{family}-singletask-task{task}-v0"
        ref = relabel_reference(path, env_name, False)
        assert len(np.unique(ref["rewards"])) >= 2, f"{env_name}: the test data should hit and miss the goal"
        assert_same(rust_load(path, tmp_path, False, True, env_name), ref, f"{path.name} {env_name}")


def test_scene_relabelling_matches_ogbench_near_the_goals(tmp_path):
    """As above for `scene`: every row moves the cube to within 0 to 0.08 m of some task's goal,
    the drawer and window joints to within 0.08 of theirs (inside their ranges), and draws each
    lock state at random, so that all five sub-goals hit and miss; all 5 tasks relabel as
    ogbench's `relabel_dataset` does (its drawer and window comparisons run in float32)."""
    src = tmp_path / "scene-play-v0.npz"
    nspg("dataset", "generate", "--env", "scene-play-v0", "--out", src, "--episodes", 2, "--val-episodes", 0, "--episode-steps", 60, "--seed", 1)
    env = gymnasium.make("scene-singletask-v0")
    env.reset(seed=0)
    goals = [info["goal"] for info in env.unwrapped.task_infos]
    env.close()
    rng = np.random.default_rng(0)
    with np.load(src) as f:
        arrays = {k: f[k].copy() for k in f.files}
    for r in range(len(arrays["qpos"])):
        g = goals[r % 5]
        d = rng.normal(size=3)
        arrays["qpos"][r, 14:17] = np.asarray(g["block_xyzs"][0]) + d / np.linalg.norm(d) * rng.uniform(0, 0.08)
        arrays["qpos"][r, 23] = np.clip(g["drawer_pos"] + rng.uniform(-0.08, 0.08), -0.16, 0.0)
        arrays["qpos"][r, 24] = np.clip(g["window_pos"] + rng.uniform(-0.08, 0.08), 0.0, 0.2)
        arrays["button_states"][r] = rng.integers(0, 2, size=2)
    path = tmp_path / "scene-near.npz"
    np.savez_compressed(path, **arrays)
    for task in range(1, 6):
        env_name = f"scene-singletask-task{task}-v0"
        ref = relabel_reference(path, env_name, False)
        assert len(np.unique(ref["rewards"])) >= 3, f"{env_name}: the test data should hit and miss the sub-goals"
        assert_same(rust_load(path, tmp_path, False, True, env_name), ref, f"{path.name} {env_name}")


def test_numpy_reads_zip64_entries_and_ignores_the_comment(tmp_path):
    """Arrays past 4 GiB (a visual dataset's observations) are ZIP64 entries; np.load must read
    them, and the JSON attributes in the archive comment must not disturb it."""
    path = tmp_path / "z.npz"
    run("zip64", path)
    with np.load(path) as f:
        assert f.files == ["observations", "terminals"]
        obs = f["observations"]
        assert obs.dtype == np.uint8 and obs.shape == (3, 64, 64, 3)
        assert [int(obs[i].max()) for i in range(3)] == [0, 1, 2]
        assert f["terminals"].tolist() == [False, False, True]
    import zipfile
    with zipfile.ZipFile(path) as z:
        assert json.loads(z.comment) == {"zip64": True}
        assert all(i.extra for i in z.infolist()), "entries should carry ZIP64 extra fields"
