"""Offline-RL datasets as dicts of NumPy arrays, read by the Rust ``nspg_datasets`` crate.

Today: NumPy ``.npz`` archives (OGBench's container, ``nspg rollout`` trajectories) with their
own key names (``observations``, ``actions``, ``terminals``, ``qpos``, ...). D4RL HDF5 joins
when the datasets crate reads it.
"""

from __future__ import annotations

import os

import numpy as np

from nspg import _core

__all__ = ["load"]


def load(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Reads every array of the ``.npz`` file at ``path`` (dtypes kept: f8, f4, bool, i8, u1)."""
    return _core.read_npz(os.fspath(path))
