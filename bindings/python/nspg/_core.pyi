"""Stubs of the compiled module ``nspg._core`` (see ``bindings/src/lib.rs``)."""

from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

class RenderUnavailableError(RuntimeError):
    """Rendering is not available for this env or build."""

class RustEnv:
    """One Rust environment; never truncates (Gymnasium's TimeLimit does)."""

    def __init__(self, env_id: str, kwargs_json: str) -> None: ...
    @property
    def dt(self) -> float: ...
    def spaces(self) -> dict[str, dict[str, Any]]: ...
    def reset(
        self, seed: int | None = None, task_id: int | None = None, render_goal: bool = False
    ) -> tuple[npt.NDArray[np.float64] | npt.NDArray[np.uint8], dict[str, Any]]: ...
    def task_infos(self) -> str:
        """OGBench's ``task_infos`` as JSON text (an empty list for envs without evaluation tasks)."""
    def model_mjb(self) -> bytes | None: ...
    def _copy_data_into(self, model_address: int, data_address: int) -> bool: ...
    def full_state(self) -> dict[str, npt.NDArray[np.float64]]: ...
    def set_full_state(self, state: dict[str, Any]) -> None: ...
    def step(
        self, action: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64] | npt.NDArray[np.uint8], float, bool, bool, dict[str, Any]]: ...
    def state(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def set_state(self, qpos: npt.NDArray[np.float64], qvel: npt.NDArray[np.float64]) -> None: ...
    def observation(self) -> npt.NDArray[np.float64] | npt.NDArray[np.uint8]: ...
    def render(self) -> npt.NDArray[np.uint8]: ...

class RustBatch:
    """N Rust environments stepped on worker threads with NEXT_STEP autoreset."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        kwargs_json: str,
        max_episode_steps: int | None = None,
        num_threads: int | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def num_threads(self) -> int: ...
    @property
    def dt(self) -> float: ...
    def spaces(self) -> dict[str, dict[str, Any]]: ...
    def reset(
        self,
        seeds: list[int | None],
        obs: npt.NDArray[np.float64] | npt.NDArray[np.uint8],
        task_id: int | None = None,
        render_goal: bool = False,
    ) -> dict[str, Any]: ...
    def step(
        self,
        actions: npt.NDArray[np.float32] | npt.NDArray[np.float64],
        obs: npt.NDArray[np.float64] | npt.NDArray[np.uint8] | None = None,
    ) -> tuple[
        npt.NDArray[np.float64] | npt.NDArray[np.uint8],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]: ...
    def render(self) -> list[npt.NDArray[np.uint8]]: ...
    def states(self) -> tuple[list[npt.NDArray[np.float64]], list[npt.NDArray[np.float64]]]: ...
    def set_state(
        self, index: int, qpos: npt.NDArray[np.float64], qvel: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64] | npt.NDArray[np.uint8]: ...

class RustAsyncBatch:
    """N Rust environments stepped by background workers: send actions, recv batch_size results."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        batch_size: int,
        kwargs_json: str,
        max_episode_steps: int | None = None,
        num_threads: int | None = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def batch_size(self) -> int: ...
    @property
    def num_threads(self) -> int: ...
    @property
    def in_flight(self) -> int: ...
    @property
    def dt(self) -> float: ...
    def spaces(self) -> dict[str, dict[str, Any]]: ...
    def async_reset(
        self,
        seeds: list[int | None],
        env_ids: list[int] | None = None,
        task_id: int | None = None,
        render_goal: bool = False,
    ) -> None: ...
    def send(self, actions: npt.NDArray[np.float32] | npt.NDArray[np.float64], env_ids: list[int]) -> None: ...
    def recv(
        self,
    ) -> tuple[
        npt.NDArray[np.float64] | npt.NDArray[np.uint8],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]: ...

def ids() -> list[str]: ...
def registration(env_id: str) -> dict[str, Any]: ...
def normalized_score(env_id: str, episode_return: float) -> float | None:
    """D4RL's normalised score ×100 (100 = expert; ``get_normalized_score`` gives the fraction); None without reference scores."""
def set_ogbench_assets(path: str | PathLike[str]) -> None:
    """Where the package ships OGBench's assets ($NSPG_OGBENCH_ASSETS still wins)."""
def set_adroit_assets(path: str | PathLike[str]) -> None:
    """Where the package ships the Adroit hand and pen files ($NSPG_ADROIT_ASSETS still wins)."""
def read_arrays(path: str | PathLike[str]) -> dict[str, np.ndarray]: ...
def qlearning_dataset(path: str | PathLike[str]) -> dict[str, np.ndarray]: ...
def qlearning_arrays(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]: ...
def get_dataset(env_id: str, path: str | PathLike[str] | None = None) -> dict[str, np.ndarray]: ...

def dataset_info(path: str, format: str | None = None) -> str:
    """``nspg dataset info --json`` of the file at ``path`` (a JSON object as a string)."""

def ogbench_load(
    path: str,
    ob_kind: str,
    compact_dataset: bool = False,
    add_info: bool = False,
    task: str | None = None,
    env_id: str | None = None,
) -> dict[str, np.ndarray]:
    """``ogbench.utils.load_dataset`` of an OGBench npz, relabelled for the singletask id ``task``;
    a file recorded in another maze or scene than ``env_id`` is a ``ValueError``."""

def _panic_for_tests(message: str, released: bool = False) -> None: ...
