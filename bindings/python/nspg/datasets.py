"""Offline-RL datasets as dicts of NumPy arrays, read by the Rust ``nspg_datasets`` crate.

NumPy ``.npz`` archives (OGBench's container, ``nspg rollout`` trajectories) and HDF5 files in
D4RL's flat layout (``observations``, ``actions``, ``rewards``, ``terminals``, ``timeouts``,
``infos/qpos``, ...), as ``d4rl``'s ``get_dataset`` returns them: one key per dataset path. The
format is told by the file's signature, not its name. String datasets (D4RL's ``metadata/*``
text) are left out.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from nspg import _core

__all__ = ["info", "load", "qlearning_dataset"]


def load(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Reads every array of the ``.npz`` or HDF5 file (or Minari folder) at ``path`` (dtypes kept:
    f8, f4, bool, i8, u1). A file without a dataset's arrays (``observations``, ``actions``,
    ``terminals``, and ``rewards`` for D4RL's layout) is a ``ValueError`` naming what it lacks."""
    return _core.read_arrays(os.fspath(path))


def qlearning_dataset(
    env_or_path: Any, dataset: dict[str, np.ndarray] | None = None, terminate_on_end: bool = False, **kwargs: Any
) -> dict[str, np.ndarray]:
    """``d4rl.qlearning_dataset`` of a file, or of an env's dataset.

    ``qlearning_dataset(path)`` reads the file at ``path``. ``qlearning_dataset(env, dataset=None,
    **kwargs)`` is D4RL's form: ``dataset`` (a dict as ``get_dataset`` returns) or else
    ``env.unwrapped.get_dataset(**kwargs)``. Row i pairs with row i + 1; rows with ``timeouts``
    set and the last row are dropped. With a ``next_observations`` array every row is kept.
    Returns float32 ``observations``, ``actions``, ``next_observations``, ``rewards`` and bool
    ``terminals``, plus ``episode_ends`` (terminal, timeout or discontinuity) for splitting
    trajectories. Actions are the file's, not clipped.

    ``terminate_on_end=True`` is D4RL's too: timeout rows are kept, each paired with the next row
    (the next episode's first observation, as D4RL pairs it), and only the last row is dropped;
    ``episode_ends`` still marks them.
    """
    if isinstance(env_or_path, (str, os.PathLike)):
        if dataset is not None or kwargs:
            raise TypeError("qlearning_dataset(path) takes no dataset or keyword arguments other than terminate_on_end")
        if not terminate_on_end:
            return _core.qlearning_dataset(os.fspath(env_or_path))
        dataset = load(env_or_path)
    if dataset is None:
        unwrapped = getattr(env_or_path, "unwrapped", env_or_path)
        if not hasattr(unwrapped, "get_dataset"):
            raise TypeError(f"qlearning_dataset takes a path or an env with get_dataset(), not {type(env_or_path).__name__}")
        dataset = unwrapped.get_dataset(**kwargs)
    for key in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations"):
        if key in dataset and not isinstance(dataset[key], np.ndarray):
            raise ValueError(f"the dataset's '{key}' is a {type(dataset[key]).__name__}, not a NumPy array")
    arrays = {k: _supported(v) for k, v in dataset.items() if isinstance(v, np.ndarray)}
    timeouts = arrays.get("timeouts")
    if terminate_on_end and timeouts is not None and "next_observations" not in arrays:
        # D4RL's rule with timeouts ignored: every row but the last pairs with the next one.
        arrays["timeouts"] = np.zeros_like(timeouts, dtype=bool)
        out = _core.qlearning_arrays(arrays)
        n = len(out["rewards"])
        out["episode_ends"] = out["episode_ends"] | np.asarray(timeouts[:n], dtype=bool)
        return out
    return _core.qlearning_arrays(arrays)


def _supported(a: np.ndarray) -> np.ndarray:
    """The array in a dtype the Rust reader takes (f8, f4, bool, i8, u1); other ints as int64."""
    if a.dtype in (np.float64, np.float32, np.bool_, np.int64, np.uint8) or a.dtype.kind not in "iuf":
        return a
    return a.astype(np.int64 if a.dtype.kind in "iu" else np.float64)


def info(path: str | os.PathLike[str], format: str | None = None) -> dict[str, Any]:
    """What ``nspg dataset info --json`` prints for the file at ``path``.

    Keys: ``format`` (``"d4rl"`` or ``"ogbench"``, guessed from the file unless given),
    ``episodes``, ``transitions`` (after that format's loader: ``qlearning_dataset`` or
    ``load_dataset``), ``obs_shape``, ``obs_dtype``, ``action_dim``, ``reward_sum`` (None for
    files without rewards, such as play data), ``attributes`` and ``path``.
    """
    return json.loads(_core.dataset_info(os.fspath(path), format))
