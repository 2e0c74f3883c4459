"""``NspgEnv``: a thin ``gymnasium.Env`` over one Rust environment."""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

try:
    from gymnasium.envs.mujoco import MujocoEnv as _Base
except ImportError:  # gymnasium's MuJoCo module also imports imageio (the gymnasium[mujoco] extra)
    _Base = gym.Env

from nspg import _core
from nspg._util import box, kwargs_json, reset_options, with_render_mode


class NspgEnv(_Base):  # type: ignore[misc, valid-type]
    """Any env of the nspg registry (``env_id``) with Gymnasium's API.

    Keyword arguments are the reference env's (``ctrl_cost_weight``, ``healthy_z_range``, ...).
    The Rust env never truncates: ``gymnasium.make``'s ``TimeLimit`` does. Observations are
    float64 Boxes, or uint8 ``(height, width, 3)`` frames with ``obs_type="pixels"`` (``width``,
    ``height``, ``camera_name``/``camera_id``, ``render_quality`` as for ``render()``); actions
    are float32 Boxes (any array-like is accepted and converted to float64).
    ``set_state(qpos, qvel)`` and ``state()`` exist as on Gymnasium's ``MujocoEnv``.

    It is a ``gymnasium.envs.mujoco.MujocoEnv`` (when Gymnasium's MuJoCo module imports, which
    needs ``imageio``: ``pip install "gymnasium[mujoco]"``; else a ``gymnasium.Env``) with that
    class's surface either way: ``model`` and ``data``
    are real ``mujoco.MjModel`` / ``mujoco.MjData`` of the same compiled model, built on first
    read and brought up to date from the Rust env's data only when read after a step
    (``mj_copyData`` within the one libmujoco both use, then ``mj_rnePostConstraint`` as
    Gymnasium's step calls it, so derived quantities are as Gymnasium's step leaves them), so
    stepping pays nothing for them. They are read-only views of the Rust state: writes go through
    ``set_state``. ``frame_skip``, ``init_qpos``, ``init_qvel``, ``get_body_com(name)`` and
    ``state_vector()`` are MujocoEnv's.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, env_id: str, render_mode: str | None = None, **kwargs: Any) -> None:
        self._ctor_args: tuple[str, str | None, dict[str, Any]] = (env_id, render_mode, dict(kwargs))
        kwargs = with_render_mode(kwargs, render_mode, self.metadata["render_modes"])
        self.env_id = env_id
        self.render_mode = render_mode
        self._env = _core.RustEnv(env_id, kwargs_json(kwargs))
        sp = self._env.spaces()
        self.observation_space = box(sp["observation"])
        self.action_space = box(sp["action"])
        self._dt: float = self._env.dt
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / self._dt))}
        self._rust_seeded = False
        self._kwargs = dict(kwargs)
        self._model: mujoco.MjModel | None = None
        self._data: mujoco.MjData | None = None
        self._data_fresh = False

    def __getstate__(self) -> dict[str, Any]:
        """What ``pickle`` and ``copy.deepcopy`` keep: the constructor's arguments, as Gymnasium's
        MuJoCo envs do (``EzPickle``); the copy is a fresh env, to be reset before stepping. Its
        ``spec`` is kept too (Gymnasium's copies lose it)."""
        env_id, render_mode, kwargs = self._ctor_args
        return {"env_id": env_id, "render_mode": render_mode, "kwargs": kwargs, "spec": self.spec}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuilds the env from the arguments :meth:`__getstate__` kept."""
        fresh = type(self)(state["env_id"], state["render_mode"], **state["kwargs"])
        self.__dict__.update(fresh.__dict__)
        self.spec = state.get("spec")

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; a seed (or the first reset) reseeds the Rust generator from ``np_random``.

        ``options={"task_id": i}`` picks OGBench's evaluation task ``i`` (1-based); envs without
        tasks refuse it. ``options={"render_goal": True}`` adds the goal state's ``render()`` frame
        as ``info["goal_rendered"]`` (task mode). Any other option is a ``ValueError``.
        """
        if options and "reset_mask" in options:
            raise ValueError("reset option 'reset_mask' is a vector env's (which sub-envs to reset); a single env resets whole")
        task_id, render_goal = reset_options(options)
        gym.Env.reset(self, seed=seed)  # not MujocoEnv.reset: the Rust env resets itself
        self._data_fresh = False
        rseed = None
        if seed is not None or not self._rust_seeded:
            rseed = int(self.np_random.integers(2**63))
            self._rust_seeded = True
        return self._env.reset(rseed, task_id, render_goal)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step; a wrong shape or a NaN/inf entry raises ``ValueError``."""
        if action is None or np.iscomplexobj(action):
            what = "None" if action is None else "complex"
            raise ValueError(f"action is {what}; expected real numbers of shape {self.action_space.shape}")
        # asarray(order="C") = ascontiguousarray without its 0-d → (1,) promotion, so errors show the
        # caller's shape.
        self._data_fresh = False
        return self._env.step(np.asarray(action, dtype=np.float64, order="C"))

    def _rust_physics(self, name: str) -> None:
        raise NotImplementedError(
            f"{name}() would step only the read-only copy in `data`: the physics of nspg's envs runs in Rust. "
            "Use step(action) (frame_skip substeps with the env's control rule), or set_state(qpos, qvel) to move it"
        )

    def do_simulation(self, ctrl: Any, n_frames: int) -> None:
        """Not available: ``MujocoEnv.do_simulation`` would step the read-only ``data`` copy, not
        the Rust physics; raises ``NotImplementedError`` naming ``step`` and ``set_state``."""
        self._rust_physics("do_simulation")

    def _step_mujoco_simulation(self, ctrl: Any, n_frames: int) -> None:
        """Not available (see :meth:`do_simulation`)."""
        self._rust_physics("_step_mujoco_simulation")

    def _reset_simulation(self) -> None:
        """Not available (see :meth:`do_simulation`); ``reset()`` resets the Rust physics."""
        self._rust_physics("_reset_simulation")

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current ``(qpos, qvel)``."""
        return self._env.state()

    def set_state(self, qpos: Any, qvel: Any) -> None:
        """Sets ``qpos``/``qvel`` and recomputes derived quantities (``mj_forward``)."""
        self._data_fresh = False
        self._env.set_state(np.ascontiguousarray(qpos, dtype=np.float64), np.ascontiguousarray(qvel, dtype=np.float64))

    def full_state(self) -> dict[str, np.ndarray]:
        """Every array an exact replay needs, at any step: ``qpos``, ``qvel``, ``qacc_warmstart``,
        ``ctrl``, mocap targets, ``cfrc_ext``, ``elapsed_steps``, the last substep's start
        (``substep_qpos``, ``substep_qvel``, ``substep_qacc_warmstart``, ``substep_time``: after a
        step MuJoCo's poses are that substep's) and, for OGBench envs, ``task_id``, ``success`` and
        ``button_states``/``target_button_states`` (all flattened float64)."""
        return self._env.full_state()

    def set_full_state(self, state: dict[str, Any]) -> None:
        """Restores :meth:`full_state` (a subset of its keys; ``qpos`` and ``qvel`` required); a
        wrong key or length is a ``ValueError`` naming it, and nothing moves."""
        self._data_fresh = False
        self._env.set_full_state(dict(state))

    @property
    def dt(self) -> float:
        """Seconds of simulated time per step (``model.opt.timestep * frame_skip``)."""
        return self._dt

    @property
    def model(self) -> mujoco.MjModel:
        """The env's compiled model as a ``mujoco.MjModel`` (loaded from its ``.mjb`` on first read)."""
        if self._model is None:
            mjb = self._env.model_mjb()
            if mjb is None:
                raise AttributeError(f"{self.env_id} has no MuJoCo model")
            with tempfile.NamedTemporaryFile(suffix=".mjb") as f:
                f.write(mjb)
                f.flush()
                self._model = mujoco.MjModel.from_binary_path(f.name)
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """A ``mujoco.MjData`` of the current state (rebuilt from the Rust state when stale)."""
        if self._data is None:
            self._data = mujoco.MjData(self.model)
        if not self._data_fresh:
            # The Rust env's whole mjData (mj_copyData, same libmujoco), derived quantities as the
            # last step left them, exactly as Gymnasium's data after its step.
            if not self._env._copy_data_into(self.model._address, self._data._address):
                raise RuntimeError(f"{self.env_id}: the MjData view does not match the Rust model's sizes")
            # Gymnasium's MujocoEnv calls this after every mj_step (cacc, cfrc_int, cfrc_ext); the
            # Rust envs only where their task reads it. Same inputs, so the same values.
            mujoco.mj_rnePostConstraint(self.model, self._data)
            self._data_fresh = True
        return self._data

    @property
    def observation_structure(self) -> dict[str, int]:
        """Gymnasium v5's ``observation_structure`` (how many entries of each kind the observation
        holds) for the four v5 locomotion envs; other ids have none (``AttributeError``)."""
        skipped = {"HalfCheetah-v5": 1, "Hopper-v5": 1, "Walker2d-v5": 1, "Ant-v5": 2}.get(self.env_id)
        if skipped is None:
            raise AttributeError(f"{self.env_id} has no observation_structure (Gymnasium's v5 locomotion envs have one)")
        skipped *= int(bool(self._kwargs.get("exclude_current_positions_from_observation", True)))
        out = {"skipped_qpos": skipped, "qpos": self.model.nq - skipped, "qvel": self.model.nv}
        if self.env_id == "Ant-v5":
            out["cfrc_ext"] = (self.model.nbody - 1) * 6 * int(bool(self._kwargs.get("include_cfrc_ext_in_observation", True)))
        return out

    def get_body_com(self, body_name: str) -> np.ndarray:
        """The position of body ``body_name`` (``data.body(name).xpos``), as MujocoEnv's."""
        return self.data.body(body_name).xpos

    def state_vector(self) -> np.ndarray:
        """``qpos`` and ``qvel`` concatenated, as MujocoEnv's."""
        return np.concatenate([self.data.qpos.flat, self.data.qvel.flat])

    @property
    def frame_skip(self) -> int:
        """MuJoCo steps per env step."""
        return int(round(self._dt / self.model.opt.timestep))

    @property
    def init_qpos(self) -> np.ndarray:
        """The model's ``qpos0`` (what Gymnasium's ``MujocoEnv`` stores as ``init_qpos``)."""
        return self.model.qpos0.copy()

    @property
    def init_qvel(self) -> np.ndarray:
        """Zeros of size ``nv`` (Gymnasium's ``init_qvel``)."""
        return np.zeros(self.model.nv)

    def get_normalized_score(self, score: float) -> float:
        """D4RL's normalised score of an episode return, as a fraction (D4RL's scripts print it
        ×100; ``nspg eval`` does): ``(score - random) / (expert - random)`` with D4RL's
        reference returns. Only ids with reference scores have one (``*-v2``, AntMaze)."""
        ref = _core.registration(self.env_id)["ref_scores"]
        if ref is None:
            raise ValueError(f"{self.env_id} has no D4RL reference scores (the *-v2 and antmaze ids have them)")
        lo, hi = ref
        return (float(score) - lo) / (hi - lo)

    def get_dataset(self, path: str | os.PathLike[str] | None = None, h5path: str | os.PathLike[str] | None = None) -> dict[str, np.ndarray]:
        """D4RL's ``env.get_dataset()``: the arrays of a local file, keys as D4RL's (``observations``,
        ``actions``, ``rewards``, ``terminals``, ``timeouts``, ``infos/qpos``, ...). ``path`` (or
        D4RL's ``h5path``) names the file; without it, ``<id>.hdf5`` (or ``.npz``) in the folder
        ``$NSPG_DATA_DIR`` (default ``~/.nspg/datasets``). Nothing is downloaded: a missing file is
        a ``FileNotFoundError`` naming the paths tried and how to make one
        (``nspg dataset generate``)."""
        chosen = path if path is not None else h5path
        data = _core.get_dataset(self.env_id, None if chosen is None else os.fspath(chosen))
        # As D4RL's get_dataset asserts: the rows must fit this env's spaces.
        name = "the dataset" if chosen is None else os.fspath(chosen)
        for key, label, space in (
            ("observations", "observation space", self.observation_space),
            ("actions", "action space", self.action_space),
        ):
            arr = data.get(key)
            if arr is not None and tuple(arr.shape[1:]) != tuple(space.shape):
                raise ValueError(
                    f"{name}: its {key} have shape {tuple(arr.shape[1:])} per row, but {self.env_id}'s {label} "
                    f"is {tuple(space.shape)} (a dataset of another env?)"
                )
        return data

    @property
    def task_infos(self) -> list[dict[str, Any]]:
        """OGBench's ``task_infos``: each evaluation task's ``task_name``, start and goal under
        OGBench's keys and types (``init_xyzs``/``goal_xyzs`` arrays for cubes, button-state arrays
        for puzzles, ``init``/``goal`` layouts for the scene, ``(i, j)`` cells and ``(x, y)`` tuples
        for mazes); ``[]`` for envs without evaluation tasks. OGBench's own evaluation loop reads it."""
        if "_task_infos" not in self.__dict__:
            self._task_infos = [_ogbench_types(t) for t in json.loads(self._env.task_infos())]
        return self._task_infos

    @property
    def num_tasks(self) -> int:
        """The number of evaluation tasks (OGBench's ``num_tasks``; 0 without any)."""
        return len(self.task_infos)

    @property
    def cur_task_id(self) -> int | None:
        """The current episode's evaluation task, 1-based (the reset's ``task_id``, a singletask
        id's task, or the one drawn), as OGBench's ``cur_task_id``; None before a reset or without
        tasks."""
        if not self.task_infos or not self._rust_seeded:
            return None
        t = self._env.full_state().get("task_id")
        return int(t[0]) if t is not None and t[0] >= 1 else None

    @property
    def cur_task_info(self) -> dict[str, Any] | None:
        """``task_infos[cur_task_id - 1]``, as OGBench's ``cur_task_info``; None without a task."""
        t = self.cur_task_id
        return None if t is None else self.task_infos[t - 1]

    def _get_obs(self) -> np.ndarray:
        """The observation of the current state (as Gymnasium's ``MujocoEnv._get_obs``)."""
        return self._env.observation()

    def render(self) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame for ``render_mode="rgb_array"``; None (with a warning) without a mode."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                f'You can specify the render_mode at initialization, e.g. gym.make("nspg/{self.env_id}", render_mode="rgb_array")'
            )
            return None
        return self._env.render()

    def close(self) -> None:
        """Releases nothing yet (the Rust env is freed with the object); may be called twice."""


def _ogbench_types(info: dict[str, Any]) -> dict[str, Any]:
    """A task info from JSON with OGBench's types: cells ``(i, j)`` and positions ``(x, y)`` as
    tuples (its ``ij_to_xy``), other lists as NumPy arrays, nested layouts alike."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = _ogbench_types(value)
        elif key.endswith("_ij"):
            out[key] = tuple(int(v) for v in value)
        elif key.endswith("_xy"):
            out[key] = tuple(float(v) for v in value)
        elif isinstance(value, list):
            out[key] = np.array(value)
        else:
            out[key] = value
    return out
