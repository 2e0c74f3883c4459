"""``NspgVectorEnv``: Gymnasium's ``VectorEnv`` over a Rust batch stepped on worker threads."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from nspg import _core
from nspg._util import box, kwargs_json, reset_options, rust_seed, with_render_mode


class NspgVectorEnv(VectorEnv):
    """``num_envs`` copies of ``env_id`` stepped in parallel by Rust threads (min(N, cores)).

    Autoreset is Gymnasium's NEXT_STEP: the step after a done returns the reset observation with
    reward 0 and both flags False. ``max_episode_steps`` (passed by ``make_vec``) truncates inside
    Rust. Sub-env ``i`` reset with seed ``s`` gets the Rust seed that ``NspgEnv`` would get from
    ``reset(seed=s)``, so a ``SyncVectorEnv`` of ``NspgEnv``s with the same seeds is identical.
    Observations are written into one preallocated buffer; ``copy=False`` returns that buffer
    itself (overwritten by the next step) instead of a copy.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        num_threads: int | None = None,
        copy: bool = True,
        **kwargs: Any,
    ) -> None:
        kwargs = with_render_mode(kwargs, render_mode, self.metadata["render_modes"])
        self.env_id = env_id
        self.render_mode = render_mode
        self._batch = _core.RustBatch(env_id, int(num_envs), kwargs_json(kwargs), max_episode_steps, num_threads)
        sp = self._batch.spaces()
        self.num_envs = int(num_envs)
        self.single_observation_space = box(sp["observation"])
        self.single_action_space = box(sp["action"])
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.dt: float = self._batch.dt
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / self.dt))}
        self.copy = copy
        n = self.num_envs
        # float64 (n, obs_dim) for state observations, uint8 (n, H, W, 3) for obs_type="pixels".
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=self.single_observation_space.dtype)

    @property
    def num_threads(self) -> int:
        """The number of threads that step (the caller's included)."""
        return self._batch.num_threads

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all sub-envs; an int seed gives sub-env ``i`` the seed ``seed + i``, a list one each."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} envs")
        super().reset(seed=seeds[0] if isinstance(seed, (list, tuple)) else seed)
        if options and options.get("reset_mask") is not None:
            raise ValueError("reset_mask is only for AutoresetMode.DISABLED; this env uses NEXT_STEP")
        task_id, render_goal = reset_options(options)  # the same OGBench task for every sub-env
        infos = self._batch.reset([None if s is None else rust_seed(int(s)) for s in seeds], self._obs, task_id, render_goal)
        return (self._obs.copy() if self.copy else self._obs), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-env with its row of ``actions`` (shape (num_envs, action_dim))."""
        # float32 and float64 arrays go to Rust as they are (any layout); the rest via NumPy.
        if type(actions) is not np.ndarray or actions.dtype.char not in "fd":
            actions = np.asarray(actions, dtype=np.float64)
        return self._batch.step(actions, None if self.copy else self._obs)

    def state(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The ``(qpos, qvel)`` of every sub-env, as two lists."""
        return self._batch.states()

    def set_state(self, index: int, qpos: Any, qvel: Any) -> np.ndarray:
        """Sets the state of sub-env ``index``; returns its observation."""
        obs = self._batch.set_state(
            int(index), np.ascontiguousarray(qpos, dtype=np.float64), np.ascontiguousarray(qvel, dtype=np.float64)
        )
        self._obs[index] = obs
        return obs

    def render(self) -> tuple[np.ndarray, ...] | None:
        """A tuple of (H, W, 3) uint8 frames, one per sub-env, for ``render_mode="rgb_array"``
        (as ``SyncVectorEnv``); None with a warning without a mode."""
        if self.render_mode is None:
            gym.logger.warn("NspgVectorEnv.render: no render_mode; make it with render_mode='rgb_array'")
            return None
        return tuple(self._batch.render())

    def close_extras(self, **kwargs: Any) -> None:
        """Stops the worker threads."""
        self.__dict__.pop("_batch", None)
