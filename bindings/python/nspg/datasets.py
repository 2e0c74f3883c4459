"""Offline-RL datasets as dicts of NumPy arrays, read by the Rust ``nspg_datasets`` crate.

NumPy ``.npz`` archives (OGBench's container, ``nspg rollout`` trajectories) and HDF5 files in
D4RL's flat layout (``observations``, ``actions``, ``rewards``, ``terminals``, ``timeouts``,
``infos/qpos``, ...), as ``d4rl``'s ``get_dataset`` returns them: one key per dataset path. The
format is told by the file's signature, not its name. String datasets (D4RL's ``metadata/*``
text) are left out.
"""

from __future__ import annotations

import os

import numpy as np

from nspg import _core

__all__ = ["load", "qlearning_dataset"]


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
