"""D4RL's module-level API over nspg, for code written against ``import d4rl``.

Importing it registers D4RL's own ids (``hopper-medium-v2``, ``antmaze-umaze-v2``, ...; every
nspg id with D4RL reference scores) in Gymnasium without a namespace, as ``import d4rl`` did, so
that D4RL's scripts run with their imports changed only::

    import gymnasium as gym
    from nspg import d4rl

    env = gym.make("hopper-medium-v2")
    dataset = env.get_dataset()                 # a local file: $NSPG_DATA_DIR/hopper-medium-v2.hdf5
    dataset = d4rl.qlearning_dataset(env)
    env.get_normalized_score(3000.0)             # a fraction, as D4RL's

Gymnasium's wrappers do not forward unknown attributes, so these ids carry one more wrapper
(:class:`D4RLMethods`, outermost) that offers ``get_dataset`` and ``get_normalized_score`` on
the env ``gym.make`` returns; ``env.unwrapped`` has them too, for the ``nspg/`` ids as well.
Nothing is downloaded (see :meth:`nspg.NspgEnv.get_dataset`).
"""

from __future__ import annotations

import os
import gymnasium
import numpy as np
from gymnasium.envs.registration import WrapperSpec

from nspg import _core
from nspg._util import register
from nspg.datasets import qlearning_dataset

__all__ = ["D4RL_IDS", "D4RLMethods", "get_normalized_score", "qlearning_dataset", "register_d4rl_ids"]


class D4RLMethods(gymnasium.Wrapper, gymnasium.utils.RecordConstructorArgs):
    """Offers D4RL's env methods on a wrapped nspg env (Gymnasium's wrappers hide them)."""

    def __init__(self, env: gymnasium.Env) -> None:
        gymnasium.utils.RecordConstructorArgs.__init__(self)
        gymnasium.Wrapper.__init__(self, env)

    def get_dataset(self, path: str | os.PathLike[str] | None = None, h5path: str | os.PathLike[str] | None = None) -> dict[str, np.ndarray]:
        """D4RL's ``env.get_dataset()`` (see :meth:`nspg.NspgEnv.get_dataset`)."""
        return self.env.unwrapped.get_dataset(path=path, h5path=h5path)

    def get_normalized_score(self, score: float) -> float:
        """D4RL's normalised score as a fraction (see :meth:`nspg.NspgEnv.get_normalized_score`)."""
        return self.env.unwrapped.get_normalized_score(score)

    @property
    def ref_min_score(self) -> float:
        """D4RL's random-policy reference return."""
        return float(_core.registration(self.env.unwrapped.env_id)["ref_scores"][0])

    @property
    def ref_max_score(self) -> float:
        """D4RL's expert reference return."""
        return float(_core.registration(self.env.unwrapped.env_id)["ref_scores"][1])


def register_d4rl_ids() -> list[str]:
    """Registers every nspg id with D4RL reference scores under its bare D4RL name (idempotent;
    an id Gymnasium already has is left alone); returns the ids."""
    out = []
    for env_id in _core.ids():
        reg = _core.registration(env_id)
        if reg["ref_scores"] is None:
            continue
        out.append(env_id)
        if env_id in gymnasium.registry:
            continue
        wrapper = WrapperSpec(name="D4RLMethods", entry_point="nspg.d4rl:D4RLMethods", kwargs={})
        register(env_id, env_id, reg, additional_wrappers=(wrapper,))
    return out


def get_normalized_score(env_name: str, score: float) -> float:
    """``d4rl.get_normalized_score(env_name, score)``: the fraction (return − random) / (expert − random)."""
    ref = _core.registration(env_name)["ref_scores"]
    if ref is None:
        raise ValueError(f"{env_name} has no D4RL reference scores")
    lo, hi = ref
    return (float(score) - lo) / (hi - lo)


D4RL_IDS: list[str] = register_d4rl_ids()
