"""Steps/s of nspg's Python envs beside Gymnasium 1.4.0's, in the same process and run.

Single env: ``gymnasium.make`` (default wrappers: PassiveEnvChecker, OrderEnforcing, TimeLimit)
for nspg/<id> and <id>, random float32 actions drawn before the clock starts, resets included.
Vector: ``make_vec`` with nspg's native vector env beside Gymnasium's SyncVectorEnv and
AsyncVectorEnv of the reference, for N = 2, 4, 8 (env steps/s = batch steps/s × N; the async
workers' start-up is outside the clock). Best of ``--repeats`` runs.

    .venv/bin/python bindings/benches/bench_python.py [--steps 10000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import nspg  # noqa: E402, F401

ENVS = ["HalfCheetah-v5", "Ant-v5"]


def single_rate(env_id: str, steps: int, repeats: int) -> float:
    env = gym.make(env_id)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    best = 0.0
    for r in range(repeats):
        env.reset(seed=r)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        best = max(best, steps / (time.perf_counter() - t0))
    env.close()
    return best


def vector_rate(env_id: str, n: int, mode: str, env_steps: int, repeats: int) -> float:
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
    envs.action_space.seed(0)
    batches = max(1, env_steps // n)
    actions = [envs.action_space.sample() for _ in range(batches)]
    best = 0.0
    for r in range(repeats):
        envs.reset(seed=r)
        t0 = time.perf_counter()
        for a in actions:
            envs.step(a)
        best = max(best, batches * n / (time.perf_counter() - t0))
    envs.close()
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10000, help="steps per single-env run (Ant: half)")
    p.add_argument("--vec-steps", type=int, default=8000, help="env steps per vector run (Ant: half)")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    print(f"cores: {os.cpu_count()}, gymnasium {gym.__version__}, nspg {nspg.__version__}")

    print("\n| env | nspg steps/s | Gymnasium steps/s | nspg / Gymnasium |\n|---|---|---|---|")
    for env_id in ENVS:
        steps = args.steps if env_id != "Ant-v5" else args.steps // 2
        ours = single_rate(f"nspg/{env_id}", steps, args.repeats)
        ref = single_rate(env_id, steps, args.repeats)
        print(f"| {env_id} | {ours:.0f} | {ref:.0f} | {ours / ref:.2f}× |", flush=True)

    print(
        "\n| env | N | nspg native env steps/s | Gymnasium Sync | Gymnasium Async | native / Sync | native / Async |"
        "\n|---|---|---|---|---|---|---|"
    )
    for env_id in ENVS:
        vsteps = args.vec_steps if env_id != "Ant-v5" else args.vec_steps // 2
        for n in (2, 4, 8):
            native = vector_rate(f"nspg/{env_id}", n, "vector_entry_point", vsteps, args.repeats)
            sync = vector_rate(env_id, n, "sync", vsteps, args.repeats)
            asyn = vector_rate(env_id, n, "async", vsteps, args.repeats)
            print(
                f"| {env_id} | {n} | {native:.0f} | {sync:.0f} | {asyn:.0f} | {native / sync:.2f}× | {native / asyn:.2f}× |",
                flush=True,
            )


if __name__ == "__main__":
    main()
