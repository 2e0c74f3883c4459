"""``NspgVectorEnv``: Gymnasium's ``VectorEnv`` over a Rust batch stepped on worker threads."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.error import ClosedEnvironmentError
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

    Made with ``batch_size=M`` (``make_vec(..., num_envs=N, batch_size=M)``), it runs EnvPool's
    asynchronous mode instead: ``async_reset(seed=...)``, ``send(actions, env_ids)`` and
    ``recv()``, which returns the first ``M`` envs that finished, with ``info["env_id"]``. Its
    ``num_threads`` workers are then all background threads, so the caller's policy work on one
    batch overlaps the physics of the others; ``step`` and ``reset`` are errors.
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
        batch_size: int | None = None,
        autoreset_mode: Any = None,
        **kwargs: Any,
    ) -> None:
        self._ctor_args: dict[str, Any] = dict(
            env_id=env_id, num_envs=num_envs, max_episode_steps=max_episode_steps, render_mode=render_mode,
            num_threads=num_threads, copy=copy, batch_size=batch_size, autoreset_mode=autoreset_mode, **kwargs,
        )
        # gymnasium.make_vec passes Gymnasium's autoreset mode here; the native env has one.
        if autoreset_mode is not None and str(getattr(autoreset_mode, "value", autoreset_mode)) != AutoresetMode.NEXT_STEP.value:
            raise ValueError(
                f"autoreset_mode {autoreset_mode!r}: the native vector env resets a finished sub-env on its next step "
                "(AutoresetMode.NEXT_STEP) only; for SAME_STEP or DISABLED use gymnasium.make_vec(..., "
                "vectorization_mode='sync', vector_kwargs={'autoreset_mode': ...}) (or 'async')"
            )
        kwargs = with_render_mode(kwargs, render_mode, self.metadata["render_modes"])
        num_envs = _count("num_envs", num_envs)
        batch_size = None if batch_size is None else _count("batch_size", batch_size)
        num_threads = None if num_threads is None else _count("num_threads", num_threads)
        # -1 is Gymnasium's "no TimeLimit" (gymnasium.make's max_episode_steps=-1).
        if max_episode_steps is not None and int(max_episode_steps) == -1:
            max_episode_steps = None
        max_episode_steps = None if max_episode_steps is None else _count("max_episode_steps", max_episode_steps)
        self.env_id = env_id
        self.render_mode = render_mode
        self.batch_size: int | None = None if batch_size is None else int(batch_size)
        # The ids of the last recv: the default env_ids of the next send.
        self._last_ids: np.ndarray | None = None
        if self.batch_size is None:
            self._batch: Any = _core.RustBatch(env_id, int(num_envs), kwargs_json(kwargs), max_episode_steps, num_threads)
        else:
            self._batch = _core.RustAsyncBatch(
                env_id, int(num_envs), self.batch_size, kwargs_json(kwargs), max_episode_steps, num_threads
            )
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
        """The number of threads that step (the caller's included; in asynchronous mode, the
        background workers)."""
        return self._batch.num_threads

    def _sync_only(self, name: str) -> None:
        if self.batch_size is not None:
            raise RuntimeError(
                f"{name}() is not available on a vector env made with batch_size={self.batch_size} "
                "(EnvPool's asynchronous mode): use async_reset(), send(actions, env_ids) and recv(), "
                "or make it without batch_size"
            )

    def _async_only(self, name: str) -> None:
        if self.batch_size is None:
            raise RuntimeError(f"{name}() needs a vector env made with batch_size (make_vec(..., batch_size=M)); use step()/reset()")

    def _seeds(self, seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(n)]
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"got {len(seeds)} seeds for {n} envs")
        return seeds

    def async_reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
        env_ids: Sequence[int] | np.ndarray | None = None,
    ) -> None:
        """Resets the sub-envs ``env_ids`` (default: all; none may be in flight) without waiting;
        their observations come back through ``recv()``. An int seed gives the ``k``-th env reset
        the seed ``seed + k``, a list one each (as ``reset``)."""
        self._async_only("async_reset")
        ids = None if env_ids is None else [int(i) for i in np.asarray(env_ids).reshape(-1)]
        seeds = self._seeds(seed, self.num_envs if ids is None else len(ids))
        super().reset(seed=seeds[0] if isinstance(seed, (list, tuple)) else seed)  # seeds np_random only
        if options and options.get("reset_mask") is not None:
            raise ValueError("reset_mask is only for AutoresetMode.DISABLED; this env uses NEXT_STEP (pass env_ids)")
        task_id, render_goal = reset_options(options)
        self._batch.async_reset([None if s is None else rust_seed(int(s)) for s in seeds], ids, task_id, render_goal)

    def send(self, actions: Any, env_ids: Sequence[int] | np.ndarray | None = None) -> None:
        """Sends ``actions`` (shape (len(env_ids), action_dim)) to the sub-envs ``env_ids`` (default:
        those of the last ``recv()``) without waiting for their steps."""
        self._async_only("send")
        if env_ids is None:
            if self._last_ids is None:
                raise ValueError("send: env_ids is required before the first recv()")
            env_ids = self._last_ids
        ids = [int(i) for i in np.asarray(env_ids).reshape(-1)]
        if type(actions) is not np.ndarray or actions.dtype.char not in "fd":
            actions = np.asarray(actions, dtype=np.float64)
        self._batch.send(actions, ids)

    def recv(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Waits for the first ``batch_size`` sub-envs to finish; returns ``(obs, reward,
        terminated, truncated, info)`` of those envs, ``info["env_id"]`` (int32) naming each row."""
        self._async_only("recv")
        out = self._batch.recv()
        self._last_ids = out[4]["env_id"]
        return out

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets all sub-envs; an int seed gives sub-env ``i`` the seed ``seed + i``, a list one each."""
        self._sync_only("reset")
        seeds = self._seeds(seed, self.num_envs)
        super().reset(seed=seeds[0] if isinstance(seed, (list, tuple)) else seed)
        if options and options.get("reset_mask") is not None:
            raise ValueError("reset_mask is only for AutoresetMode.DISABLED; this env uses NEXT_STEP")
        task_id, render_goal = reset_options(options)  # the same OGBench task for every sub-env
        infos = self._batch.reset([None if s is None else rust_seed(int(s)) for s in seeds], self._obs, task_id, render_goal)
        return (self._obs.copy() if self.copy else self._obs), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-env with its row of ``actions`` (shape (num_envs, action_dim))."""
        self._sync_only("step")
        # float32 and float64 arrays go to Rust as they are (any layout); the rest via NumPy.
        if type(actions) is not np.ndarray or actions.dtype.char not in "fd":
            actions = np.asarray(actions, dtype=np.float64)
        return self._batch.step(actions, None if self.copy else self._obs)

    def state(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The ``(qpos, qvel)`` of every sub-env, as two lists."""
        self._sync_only("state")
        return self._batch.states()

    def set_state(self, index: int, qpos: Any, qvel: Any) -> np.ndarray:
        """Sets the state of sub-env ``index``; returns its observation."""
        self._sync_only("set_state")
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= int(index) < self.num_envs:
            raise ValueError(f"sub-env index {index!r} out of range (0..{self.num_envs - 1})")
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
        self._sync_only("render")
        return tuple(self._batch.render())

    def __getstate__(self) -> dict[str, Any]:
        """What ``pickle`` and ``copy.deepcopy`` keep: the constructor's arguments (as the single
        env's); the copy is a fresh vector env with its own threads, to be reset before stepping."""
        if "_batch" not in self.__dict__:
            raise ClosedEnvironmentError(f"{self.env_id}: the vector env is closed (close() was called); make a new one")
        return {"ctor_args": self._ctor_args}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuilds the vector env from the arguments :meth:`__getstate__` kept."""
        fresh = type(self)(**state["ctor_args"])
        self.__dict__.update(fresh.__dict__)

    def close_extras(self, **kwargs: Any) -> None:
        """Stops the worker threads."""
        self.__dict__.pop("_batch", None)

    def __getattr__(self, name: str) -> Any:
        # Only reached when normal lookup fails: after close(), the Rust batch is gone.
        if name == "_batch":
            env_id = self.__dict__.get("env_id", "nspg")
            raise ClosedEnvironmentError(f"{env_id}: the vector env is closed (close() was called); make a new one")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


def _count(name: str, value: Any) -> int:
    """``value`` as an int >= 1, else a ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
