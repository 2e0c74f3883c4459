"""Env steps/s of a policy loop through nspg's vector env in sync and async (EnvPool) mode, beside EnvPool.

Every batch that comes back goes through the same "policy": a float32 MLP (obs → 256 → 256 →
action, tanh) in NumPy on one thread, so that the loop does a fixed amount of work per batch
besides the physics. Four variants at each (env, N):

- nspg sync: ``make_vec(id, num_envs=N, num_threads=2)``; ``step(policy(obs))``, every env each batch.
- nspg async: ``make_vec(id, num_envs=N, batch_size=N/2, num_threads=2)``; ``recv()`` the first
  N/2 envs that finished, ``send(policy(obs), env_ids)``: the policy on one half overlaps the
  physics of the other.
- EnvPool sync and async: ``envpool.make_gymnasium(id, num_envs=N, batch_size=N or N/2,
  num_threads=2)``, the same loops (``--envpool``: installed into ``.bench-envpool/`` and run
  there in a subprocess, which takes its rounds in turn with nspg's; skipped with a note when it
  cannot be installed).

``--rounds`` interleaved rounds of ``--steps`` env steps each (Ant: half), every variant in turn
each round; medians, and medians of the per-round ratios. Start-up and the first batch are
outside the clock. ``--busy`` measures every cell twice in each round, idle and beside one
``nice -n 19`` busy loop that the benchmark starts and stops itself (the rows marked ``busy``).

    .venv/bin/python bindings/benches/bench_async.py [--steps 4000] [--rounds 5] [--envpool] [--busy]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import nspg  # noqa: E402, F401

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_python import Busy, start_envpool  # noqa: E402

ENVS = ["HalfCheetah-v5", "Ant-v5"]

# The policy and the two loops, shared verbatim with EnvPool's subprocess (exec'd there).
LOOPS = r'''
import time
import numpy as np


class Policy:
    """A float32 MLP obs -> hidden -> hidden -> act with tanh, fixed weights."""

    def __init__(self, obs_dim, act_dim, hidden=256):
        rng = np.random.default_rng(0)
        dims = [obs_dim, hidden, hidden, act_dim]
        self.w = [(rng.standard_normal((a, b)) / np.sqrt(a)).astype(np.float32) for a, b in zip(dims, dims[1:])]

    def __call__(self, obs):
        x = np.asarray(obs, dtype=np.float32)
        for w in self.w[:-1]:
            x = np.tanh(x @ w)
        return np.tanh(x @ self.w[-1])


def sync_round(env, policy, obs, steps):
    """Env steps/s of step(policy(obs)) until `steps` env steps; returns (rate, last obs)."""
    n = obs.shape[0]
    t0 = time.perf_counter()
    for _ in range(max(1, steps // n)):
        obs = env.step(policy(obs))[0]
    return max(1, steps // n) * n / (time.perf_counter() - t0), obs


def async_round(env, policy, state, steps):
    """Env steps/s of recv -> send(policy(obs), env_id) until `steps` env steps; `state` holds
    the (obs, env_id) of the batch received last, whose actions are sent first."""
    obs, ids = state
    m = obs.shape[0]
    t0 = time.perf_counter()
    for _ in range(max(1, steps // m)):
        env.send(policy(obs), ids)
        obs, _, _, _, info = env.recv()
        ids = info["env_id"]
    return max(1, steps // m) * m / (time.perf_counter() - t0), (obs, ids)
'''
exec(LOOPS)  # noqa: S102  (defines Policy, sync_round, async_round)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=4000, help="env steps per round (Ant: half)")
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds per cell")
    p.add_argument("--sizes", default="8,32", help="comma-separated N (batch_size N/2 in async mode)")
    p.add_argument("--envpool", action="store_true", help="also measure EnvPool (installs it into .bench-envpool/)")
    p.add_argument("--busy", action="store_true", help="also measure each cell beside a nice -n 19 busy loop")
    args = p.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    print(f"cores: {os.cpu_count()}, gymnasium {gym.__version__}, nspg {nspg.__version__}, policy 256x256 MLP (NumPy, 1 thread)")
    envpool = EnvPoolLoops.start() if args.envpool else None
    if args.envpool and envpool is None:
        print("(EnvPool: could not be installed or run here; its columns are empty)")
    elif envpool is not None:
        print(f"EnvPool {envpool.version}")
    print(
        f"\nEnv steps/s, medians over {args.rounds} interleaved rounds; ratios are medians of per-round ratios."
        "\n\n| env | N | async batch | load | nspg sync | nspg async | async / sync | EnvPool sync | EnvPool async | EnvPool async / sync | nspg async / EnvPool async |"
        "\n|---|---|---|---|---|---|---|---|---|---|---|"
    )
    for env_id in ENVS:
        steps = args.steps if env_id != "Ant-v5" else args.steps // 2
        for n in sizes:
            m = max(1, n // 2)
            sync = gym.make_vec(f"nspg/{env_id}", num_envs=n, num_threads=2)
            asyn = gym.make_vec(f"nspg/{env_id}", num_envs=n, batch_size=m, num_threads=2)
            policy = Policy(sync.single_observation_space.shape[0], sync.single_action_space.shape[0])
            obs, _ = sync.reset(seed=0)
            asyn.async_reset(seed=0)
            o, *_, info = asyn.recv()
            state = (o, info["env_id"])
            loads = ["idle", "busy"] if args.busy else ["idle"]
            rates = {ld: {"sync": [], "async": [], "ep_sync": [], "ep_async": []} for ld in loads}
            for _ in range(args.rounds):
                for ld in loads:
                    with Busy(ld == "busy"):
                        r, obs = sync_round(sync, policy, obs, steps)
                        rates[ld]["sync"].append(r)
                        r, state = async_round(asyn, policy, state, steps)
                        rates[ld]["async"].append(r)
                        if envpool is not None:
                            rs, ra = envpool.round(env_id, n, m, steps)
                            rates[ld]["ep_sync"].append(rs)
                            rates[ld]["ep_async"].append(ra)
            sync.close()
            asyn.close()
            for ld in loads:
                print_row(env_id, n, m, ld, rates[ld])
    if envpool is not None:
        envpool.stop()


def print_row(env_id: str, n: int, m: int, load: str, rates: dict[str, list[float]]) -> None:
    """One row of the table from one load condition's per-round rates."""

    def ratio(a: str, b: str) -> str:
        return f"{np.median(np.array(rates[a]) / np.array(rates[b])):.2f}×" if rates[a] and rates[b] else "–"

    def rate(k: str) -> str:
        return f"{np.median(rates[k]):.0f}" if rates[k] else "–"

    print(
        f"| {env_id} | {n} | {m} | {load} | {rate('sync')} | {rate('async')} | {ratio('async', 'sync')} | "
        f"{rate('ep_sync')} | {rate('ep_async')} | {ratio('ep_async', 'ep_sync')} | {ratio('async', 'ep_async')} |",
        flush=True,
    )


ENVPOOL_SCRIPT = (
    LOOPS
    + r'''
import json, sys
import envpool
print(json.dumps({"version": envpool.__version__}), flush=True)
cells = {}
for line in sys.stdin:
    env_id, n, m, steps = line.split()
    n, m, steps = int(n), int(m), int(steps)
    if (env_id, n, m) not in cells:
        for key in list(cells):
            for e in cells.pop(key)[:2]:
                e.close()
        sync = envpool.make_gymnasium(env_id, num_envs=n, batch_size=n, num_threads=2, seed=0)
        asyn = envpool.make_gymnasium(env_id, num_envs=n, batch_size=m, num_threads=2, seed=0)
        policy = Policy(sync.observation_space.shape[0], sync.action_space.shape[0])
        obs, _ = sync.reset()
        asyn.async_reset()
        o, *_, info = asyn.recv()
        cells[(env_id, n, m)] = [sync, asyn, policy, obs, (o, info["env_id"])]
    sync, asyn, policy, obs, state = cells[(env_id, n, m)]
    rs, cells[(env_id, n, m)][3] = sync_round(sync, policy, obs, steps)
    ra, cells[(env_id, n, m)][4] = async_round(asyn, policy, state, steps)
    print(json.dumps({"sync": rs, "async": ra}), flush=True)
'''
)


class EnvPoolLoops:
    """EnvPool in its own venv (it pins its own MuJoCo), as a subprocess that runs one sync and
    one async round per request, so that its rounds interleave with nspg's in the same run."""

    def __init__(self, proc: subprocess.Popen, version: str) -> None:
        self.proc, self.version = proc, version

    @classmethod
    def start(cls) -> "EnvPoolLoops | None":
        started = start_envpool(ENVPOOL_SCRIPT)
        return None if started is None else cls(*started)

    def round(self, env_id: str, n: int, m: int, steps: int) -> tuple[float, float]:
        """EnvPool's env steps/s in one sync round (batch n) and one async round (batch m)."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{env_id} {n} {m} {steps}\n")
        self.proc.stdin.flush()
        out = json.loads(self.proc.stdout.readline())
        return float(out["sync"]), float(out["async"])

    def stop(self) -> None:
        """Ends the subprocess."""
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


if __name__ == "__main__":
    main()
