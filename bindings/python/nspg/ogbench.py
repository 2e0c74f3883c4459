"""OGBench's ``make_env_and_datasets`` over the Rust envs and loader, on local files.

The signature and return values are ``ogbench.make_env_and_datasets``'s (ogbench 1.2.2)::

    import nspg.ogbench
    env, train, val = nspg.ogbench.make_env_and_datasets(
        "visual-cube-single-play-singletask-task1-v0", dataset_dir="data")

OGBench's dataset server cannot be reached from every machine, so nothing is downloaded: the
files must be in ``dataset_dir`` (or at ``dataset_path``). ``nspg dataset generate --env
visual-cube-single-play-v0 --out data/visual-cube-single-play-v0.npz`` makes them (the
scripted oracles, OGBench's layout, its ``-val`` file beside it). Real OGBench files load the same.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium
import numpy as np

from nspg import _core

__all__ = ["DEFAULT_DATASET_DIR", "make_env_and_datasets"]

DEFAULT_DATASET_DIR = "~/.ogbench/data"


def _split(dataset_name: str) -> tuple[str, str, bool]:
    """(env id, dataset file stem, singletask) as OGBench splits a dataset name."""
    splits = dataset_name.split("-")
    if "singletask" in splits:
        pos = splits.index("singletask")
        env_name = "-".join(splits[: pos - 1] + splits[pos:])
        data_name = "-".join(splits[:pos] + splits[-1:])
        return env_name, data_name, True
    if "oraclerep" in splits:
        raise NotImplementedError(f"{dataset_name}: oracle goal representations (use_oracle_rep) are not implemented yet")
    if len(splits) < 3:
        raise ValueError(f"'{dataset_name}' is not an OGBench dataset name (e.g. cube-single-play-v0)")
    return "-".join(splits[:-2] + splits[-1:]), dataset_name, False


def make_env_and_datasets(
    dataset_name: str,
    dataset_dir: str = DEFAULT_DATASET_DIR,
    dataset_path: str | None = None,
    compact_dataset: bool = False,
    env_only: bool = False,
    dataset_only: bool = False,
    cur_env: gymnasium.Env | None = None,
    add_info: bool = False,
    **env_kwargs: Any,
) -> Any:
    """The env (``gymnasium.make("nspg/<env id>", **env_kwargs)``) and the train and val datasets
    of ``dataset_name``, as ``ogbench.make_env_and_datasets``: singletask names relabel the data
    with the task's ``rewards`` and ``masks``; ``compact_dataset`` gives ``valids`` instead of
    ``next_observations``; ``add_info`` keeps ``qpos``, ``qvel`` and ``button_states``.
    """
    env_name, data_name, singletask = _split(dataset_name)
    env = cur_env
    if not dataset_only:
        import nspg  # noqa: F401  (registers the nspg/ ids)

        env = gymnasium.make(f"nspg/{env_name}", **env_kwargs)
    if env_only:
        return env
    if dataset_path is None:
        root = os.path.expanduser(dataset_dir)
        train_path = os.path.join(root, f"{data_name}.npz")
        val_path = os.path.join(root, f"{data_name}-val.npz")
    else:
        train_path = os.fspath(dataset_path)
        val_path = train_path.replace(".npz", "-val.npz")
    for p in (train_path, val_path):
        if not os.path.exists(p):
            # Never suggest a command that would write over a file that is there.
            fix = (
                f"make it with `nspg dataset generate --env {data_name} --out {train_path}` (it writes both)"
                if not os.path.exists(train_path)
                else f"the training file {train_path} is there; its validation file is written beside it by the "
                f"`nspg dataset generate --env {data_name}` that made it (give that command another --out to keep this file)"
            )
            raise FileNotFoundError(f"{p}: no such dataset file (nothing is downloaded); {fix}")
    ob_kind = "pixels" if "visual" in env_name else "states"
    task = env_name if singletask else None

    def load(path: str) -> dict[str, np.ndarray]:
        return _core.ogbench_load(path, ob_kind, compact_dataset, add_info, task, env_name)

    train, val = load(train_path), load(val_path)
    if env is not None:
        space = env.observation_space.shape
        for name, data in (("train", train), ("val", val)):
            if tuple(data["observations"].shape[1:]) != tuple(space):
                raise ValueError(
                    f"{dataset_name}: the {name} file's observations are {tuple(data['observations'].shape[1:])} per row, "
                    f"but {env_name}'s are {tuple(space)} (a dataset of another env?)"
                )
    if dataset_only:
        return train, val
    return env, train, val
