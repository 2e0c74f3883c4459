"""Shared fixtures of the nspg Python tests (the package must be installed: see ci/test.sh)."""

import numpy as np

V5_IDS = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"]


def seeded_actions(space, n: int, seed: int) -> np.ndarray:
    """n float32 actions sampled from `space` (a single or batched Box), seeded."""
    space.seed(seed)
    return np.stack([space.sample() for _ in range(n)])
