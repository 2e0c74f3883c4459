"""OGBench's goals through Gymnasium: the rendered goal frame of visual envs (``info["goal"]``),
``render_goal`` (``info["goal_rendered"]``) and ``use_oracle_rep``, against ogbench 1.2.2."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import ogbench  # noqa: F401  (registers ogbench's ids)
import pytest

import nspg  # noqa: F401


def red(f: np.ndarray) -> np.ndarray:
    """Mask of the red pixels (cube 0, buttons that are off)."""
    f = f.astype(np.int32)
    return (f[..., 0] > f[..., 2] + 60) & (f[..., 0] > f[..., 1] + 60)


def blue(f: np.ndarray) -> np.ndarray:
    """Mask of the blue pixels (cube 1, buttons that are on)."""
    f = f.astype(np.int32)
    return (f[..., 2] > f[..., 0] + 60) & (f[..., 2] > f[..., 1] + 20)


def centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([ys.mean(), xs.mean()])


def make_pair(env_id: str, **kwargs):
    return gym.make(f"nspg/{env_id}", **kwargs), gym.make(env_id, disable_env_checker=True, **kwargs)


# The arm's settling moves before the goal frame are unseeded in ogbench (envs.md §5.11), so goal
# frames cannot match byte for byte; what the goal fixes can: the cubes stand exactly at the goal
# (their pixels' centroid) and the buttons show the goal states (the count of blue and red pixels).
@pytest.mark.parametrize("env_id,task", [("visual-cube-single-v0", 2), ("visual-cube-double-v0", 2), ("visual-cube-double-v0", 5)])
def test_the_visual_goal_frame_shows_ogbenchs_goal_cubes(env_id: str, task: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    ours, ref = make_pair(env_id, permute_blocks=False)
    for seed in range(2):
        obs, info = ours.reset(seed=seed, options={"task_id": task})
        np.random.seed(seed)  # ogbench's settling moves use NumPy's global generator
        _, ref_info = ref.reset(seed=seed, options={"task_id": task})
        goal, ref_goal = info["goal"], ref_info["goal"]
        assert goal.dtype == ref_goal.dtype == np.uint8 and goal.shape == ref_goal.shape == (64, 64, 3)
        cubes = [red] if "single" in env_id else [red, blue]
        for mask in cubes:
            c, rc, oc = centroid(mask(goal)), centroid(mask(ref_goal)), centroid(mask(obs))
            assert np.abs(c - rc).max() <= 1.0, (env_id, task, seed, c, rc)
            assert np.abs(c - oc).max() >= 5.0, (env_id, task, seed, c, oc)  # not the initial scene


@pytest.mark.parametrize("env_id,task", [("visual-puzzle-3x3-v0", 1), ("visual-puzzle-4x4-v0", 2)])
def test_the_visual_goal_frame_shows_ogbenchs_goal_buttons(env_id: str, task: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    ours, ref = make_pair(env_id)
    for seed in range(2):
        obs, info = ours.reset(seed=seed, options={"task_id": task})
        np.random.seed(seed)
        _, ref_info = ref.reset(seed=seed, options={"task_id": task})
        goal, ref_goal = info["goal"], ref_info["goal"]
        # The two grippers stand a little apart (the settling moves), and each hides some button
        # pixels. Where both frames show a button, its colour (the on/off state) must agree.
        shown, ref_shown = red(goal) | blue(goal), red(ref_goal) | blue(ref_goal)
        both = shown & ref_shown
        assert both.sum() >= 0.6 * min(shown.sum(), ref_shown.sum()), (env_id, seed, both.sum(), shown.sum())
        disagree = int((blue(goal) != blue(ref_goal))[both].sum())
        assert disagree <= 2, (env_id, seed, disagree, int(both.sum()))
        counts = [int(m(goal).sum()) for m in (blue, red)]
        init_counts = [int(m(obs).sum()) for m in (blue, red)]
        assert sum(abs(a - b) for a, b in zip(counts, init_counts)) >= 40, (env_id, seed, counts, init_counts)


def test_render_goal_and_oracle_reps_match_ogbench(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "egl")
    # render_goal: render()'s frame of the goal (200×200, camera "front", for a state env).
    ours = gym.make("nspg/cube-single-v0")
    _, info = ours.reset(seed=0, options={"task_id": 2, "render_goal": True})
    ref = gym.make("cube-single-v0", disable_env_checker=True)
    _, ref_info = ref.reset(seed=0, options={"task_id": 2, "render_goal": True})
    assert info["goal_rendered"].shape == ref_info["goal_rendered"].shape == (200, 200, 3)
    assert info["goal_rendered"].dtype == np.uint8
    _, info = ours.reset(seed=0, options={"task_id": 2})
    assert "goal_rendered" not in info  # ogbench puts None there; nspg leaves the key out
    with pytest.raises(ValueError, match="render_goal"):
        ours.reset(options={"render_goal": "yes"})
    # use_oracle_rep: button states exactly; cube positions after the settling steps, closely.
    for env_id, task, atol in [("puzzle-4x4-v0", 3, 0.0), ("visual-puzzle-3x3-v0", 2, 0.0), ("cube-double-v0", 4, 1e-3)]:
        kw = {"use_oracle_rep": True, **({"permute_blocks": False} if "cube" in env_id else {})}
        a, b = make_pair(env_id, **kw)
        _, ia = a.reset(seed=1, options={"task_id": task})
        _, ib = b.reset(seed=1, options={"task_id": task})
        assert ia["goal"].shape == ib["goal"].shape and ia["goal"].dtype == np.float64, env_id
        assert np.allclose(ia["goal"], ib["goal"], atol=atol, rtol=0), (env_id, ia["goal"], ib["goal"])


def test_the_vector_env_stacks_goal_frames() -> None:
    envs = gym.make_vec("nspg/visual-cube-single-v0", num_envs=2, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0, options={"task_id": 3})
    assert info["goal"].shape == (2, 64, 64, 3) and info["goal"].dtype == np.uint8 and info["_goal"].all()
    assert obs.shape == (2, 64, 64, 3) and not np.array_equal(obs, info["goal"])
    envs.close()
