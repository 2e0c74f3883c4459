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
    """Reads every array of the ``.npz`` or HDF5 file at ``path`` (dtypes kept: f8, f4, bool, i8, u1)."""
    return _core.read_arrays(os.fspath(path))


def qlearning_dataset(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """``d4rl.qlearning_dataset`` of the file at ``path`` (``terminate_on_end=False``).

    Row i pairs with row i + 1; rows with ``timeouts`` set and the last row are dropped. With a
    ``next_observations`` array every row is kept. Returns float32 ``observations``, ``actions``,
    ``next_observations``, ``rewards`` and bool ``terminals``, plus ``episode_ends`` (terminal,
    timeout or discontinuity) for splitting trajectories. Actions are the file's, not clipped.
    """
    return _core.qlearning_dataset(os.fspath(path))


def info(path: str | os.PathLike[str], format: str | None = None) -> dict[str, Any]:
    """What ``nspg dataset info --json`` prints for the file at ``path``.

    Keys: ``format`` (``"d4rl"`` or ``"ogbench"``, guessed from the file unless given),
    ``episodes``, ``transitions`` (after that format's loader: ``qlearning_dataset`` or
    ``load_dataset``), ``obs_shape``, ``obs_dtype``, ``action_dim``, ``reward_sum`` (None for
    files without rewards, such as play data), ``attributes`` and ``path``.
    """
    return json.loads(_core.dataset_info(os.fspath(path), format))
