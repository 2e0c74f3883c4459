"""Shared fixtures of the nspg Python tests (the package must be installed: see ci/test.sh)."""

import gymnasium as gym
import numpy as np
import pytest

import nspg

V5_IDS = ["HalfCheetah-v5", "Hopper-v5", "Walker2d-v5", "Ant-v5"]


def render_available() -> bool:
    """Whether this build renders (the renderer lands on another branch)."""
    env = gym.make("nspg/Hopper-v5", render_mode="rgb_array")
    env.reset(seed=0)
    try:
        env.render()
        return True
    except nspg.RenderUnavailableError:
        return False


@pytest.fixture(scope="session")
def can_render() -> bool:
    return render_available()


def seeded_actions(space, n: int, seed: int) -> np.ndarray:
    """n float32 actions sampled from `space` (a single or batched Box), seeded."""
    space.seed(seed)
    return np.stack([space.sample() for _ in range(n)])
