"""nspg.ogbench.make_env_and_datasets and nspg.datasets.info against ogbench 1.2.2's own loader and
relabelling, on play data made by ``nspg dataset generate`` (the binary the test suite builds)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import numpy as np
import ogbench
import pytest

import nspg.datasets
import nspg.ogbench

ROOT = pathlib.Path(__file__).resolve().parents[2]
NSPG = os.environ.get("NSPG_BIN", str(ROOT / "target" / "release" / "nspg"))


@pytest.fixture(scope="module")
def play_dir(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    d = tmp_path_factory.mktemp("ogbench")
    for name in ("cube-single-play-v0", "puzzle-3x3-play-v0", "pointmaze-teleport-navigate-v0"):
        out = d / f"{name}.npz"
        cmd = [NSPG, "dataset", "generate", "--env", name, "--episodes", "3", "--val-episodes", "1", "--episode-steps", "41"]
        subprocess.run([*cmd, "--seed", "4", "--out", str(out)], check=True, capture_output=True)
    # AntSoccer data needs a dribbler: a 300-step snapshot of online-antball-v0 (the layout and the
    # ball's relabelling are under test, not the dribbling).
    sac = d / "sac"
    subprocess.run([NSPG, "sac", "--env", "online-antball-v0", "--steps", "300", "--learning-starts", "200", "--eval-every", "300",
                    "--eval-episodes", "1", "--hidden", "16,16", "--threads", "1", "--out", str(sac)], check=True, capture_output=True)
    subprocess.run([NSPG, "dataset", "generate", "--env", "antsoccer-arena-navigate-v0", "--policy", str(sac / "policies/step-000000300"),
                    "--episodes", "3", "--val-episodes", "1", "--episode-steps", "41", "--seed", "4",
                    "--out", str(d / "antsoccer-arena-navigate-v0.npz")], check=True, capture_output=True)
    return d


@pytest.mark.parametrize(
    "name",
    ["cube-single-play-singletask-task1-v0", "cube-single-play-singletask-v0", "puzzle-3x3-play-singletask-task4-v0", "cube-single-play-v0",
     "pointmaze-teleport-navigate-singletask-task2-v0", "antsoccer-arena-navigate-singletask-task2-v0",
     "antsoccer-arena-navigate-singletask-v0"],
)
@pytest.mark.parametrize("compact", [False, True])
def test_make_env_and_datasets_matches_ogbench(play_dir: pathlib.Path, name: str, compact: bool) -> None:
    data = name.split("-singletask")[0] + "-v0" if "singletask" in name else name
    path = str(play_dir / f"{data}.npz")
    env, train, val = nspg.ogbench.make_env_and_datasets(name, dataset_path=path, compact_dataset=compact)
    ref_env, ref_train, ref_val = ogbench.make_env_and_datasets(name, dataset_path=path, compact_dataset=compact)
    assert env.observation_space.shape == ref_env.observation_space.shape
    for ours, ref in ((train, ref_train), (val, ref_val)):
        assert sorted(ours) == sorted(ref)
        for k in ref:
            assert ours[k].dtype == ref[k].dtype, k
            np.testing.assert_array_equal(ours[k], ref[k], err_msg=k)
    if "singletask" in name:
        assert "rewards" in train and "masks" in train
    env.close()
    ref_env.close()


def test_add_info_and_dataset_only(play_dir: pathlib.Path) -> None:
    path = str(play_dir / "puzzle-3x3-play-v0.npz")
    train, val = nspg.ogbench.make_env_and_datasets("puzzle-3x3-play-v0", dataset_path=path, dataset_only=True, add_info=True)
    assert {"qpos", "qvel", "button_states"} <= set(train)
    assert train["button_states"].dtype == np.int64
    assert nspg.ogbench.make_env_and_datasets("puzzle-3x3-play-v0", env_only=True).spec is not None


def test_a_missing_file_says_how_to_make_it(tmp_path: pathlib.Path) -> None:
    with pytest.raises(FileNotFoundError, match="nspg dataset generate --env cube-single-play-v0"):
        nspg.ogbench.make_env_and_datasets("cube-single-play-singletask-task1-v0", dataset_dir=str(tmp_path))


def test_info_matches_the_command_line(play_dir: pathlib.Path) -> None:
    path = play_dir / "cube-single-play-v0.npz"
    info = nspg.datasets.info(path)
    cli = json.loads(subprocess.run([NSPG, "dataset", "info", str(path), "--json"], check=True, capture_output=True, text=True).stdout)
    assert info == cli
    assert (info["format"], info["episodes"], info["transitions"], info["reward_sum"]) == ("ogbench", 3, 120, None)
    assert info["obs_shape"] == [28] and info["action_dim"] == 5
    with pytest.raises(ValueError, match="expected 'd4rl' or 'ogbench'"):
        nspg.datasets.info(path, format="minari")


def test_data_of_another_scene_or_maze_is_refused_and_the_hint_never_overwrites(play_dir: pathlib.Path, tmp_path: pathlib.Path) -> None:
    cube = str(play_dir / "cube-single-play-v0.npz")
    # Another cube count (other shapes) and another family (a maze task relabelled from cube data).
    with pytest.raises(ValueError, match=r"recorded in 'cube-single-v0' \(cube-single\), but cube-double-v0 is an env of cube-double"):
        nspg.ogbench.make_env_and_datasets("cube-double-play-v0", dataset_path=cube)
    with pytest.raises(ValueError, match="antmaze-medium"):
        nspg.ogbench.make_env_and_datasets("antmaze-medium-navigate-singletask-task1-v0", dataset_path=cube, dataset_only=True)
    # Only the -val file is missing: the hint does not offer to write over the training file.
    lone = tmp_path / "mine.npz"
    lone.write_bytes((play_dir / "cube-single-play-v0.npz").read_bytes())
    with pytest.raises(FileNotFoundError) as e:
        nspg.ogbench.make_env_and_datasets("cube-single-play-v0", dataset_path=str(lone))
    assert "mine-val.npz" in str(e.value) and f"--out {lone}" not in str(e.value), e.value


def _same(a, b, where):
    assert type(a) is type(b) or (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)), (where, type(a), type(b))
    if isinstance(a, dict):
        assert a.keys() == b.keys(), (where, a.keys(), b.keys())
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, (where, a.shape, b.shape, a.dtype, b.dtype)
        np.testing.assert_allclose(a, b, err_msg=where)
    else:
        assert np.allclose(a, b) if not isinstance(a, str) else a == b, (where, a, b)


@pytest.mark.parametrize(
    "env_id", ["cube-single-v0", "cube-double-v0", "puzzle-3x3-v0", "puzzle-4x4-v0", "scene-v0", "antmaze-medium-v0",
               "pointmaze-giant-v0", "antsoccer-arena-v0", "cube-single-singletask-task3-v0"],
)
def test_task_infos_and_the_current_task_are_ogbenchs(env_id: str) -> None:
    import gymnasium

    ours = gymnasium.make(f"nspg/{env_id}").unwrapped
    ref = gymnasium.make(env_id).unwrapped
    assert ours.num_tasks == ref.num_tasks == 5
    for i, (a, b) in enumerate(zip(ours.task_infos, ref.task_infos, strict=True)):
        _same(a, b, f"{env_id} task {i + 1}")
    assert ours.cur_task_id is None and ours.cur_task_info is None
    if "singletask" in env_id:
        ours.reset(seed=0, options={"task_id": 1})  # a singletask id keeps its own task, as OGBench's
        ref.reset(seed=0, options={"task_id": 1})
        assert ours.cur_task_id == ref.cur_task_id == 3
    else:
        ours.reset(seed=0, options={"task_id": 4})
        assert ours.cur_task_id == 4 and ours.cur_task_info["task_name"] == ref.task_infos[3]["task_name"]
        ours.reset(seed=1)  # a task drawn by the env
        assert 1 <= ours.cur_task_id <= 5


def test_envs_without_tasks_have_none() -> None:
    import gymnasium

    env = gymnasium.make("nspg/Hopper-v5").unwrapped
    env.reset(seed=0)
    assert (env.task_infos, env.num_tasks, env.cur_task_id, env.cur_task_info) == ([], 0, None, None)


@pytest.mark.parametrize("env_id", ["antmaze-medium-v0", "pointmaze-medium-v0", "humanoidmaze-medium-v0", "antsoccer-arena-v0"])
def test_maze_step_info_has_ogbenchs_keys_and_types(env_id: str) -> None:
    import gymnasium

    ours, ref = gymnasium.make(f"nspg/{env_id}"), gymnasium.make(env_id)
    ours.reset(seed=0), ref.reset(seed=0)
    before = ours.unwrapped.state()
    a = np.zeros(ours.action_space.shape)
    info, ref_info = ours.step(a)[4], ref.step(a)[4]
    assert set(ref_info) <= set(info), (sorted(ref_info), sorted(info))
    assert type(info["success"]) is type(ref_info["success"]) is float
    after = ours.unwrapped.state()
    for key, want in (("prev_qpos", before[0]), ("prev_qvel", before[1]), ("qpos", after[0]), ("qvel", after[1])):
        assert info[key].shape == ref_info[key].shape, key
        np.testing.assert_array_equal(info[key], want, err_msg=key)
