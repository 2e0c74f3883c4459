"""Steps/s of nspg's Python envs beside Gymnasium 1.4.0's, in the same process and run.

Single env: ``gymnasium.make`` (default wrappers: PassiveEnvChecker, OrderEnforcing, TimeLimit)
for nspg/<id> and <id>, random float32 actions drawn before the clock starts, resets included.
Vector: ``make_vec`` with nspg's native vector env (``num_threads`` 1 and 2) beside Gymnasium's
SyncVectorEnv and AsyncVectorEnv of the reference, for N = 1, 2, 8, 32 (env steps/s = batch
steps/s × N; the async workers' start-up is outside the clock), and EnvPool (``--envpool``:
``pip install envpool`` into its own venv, ``.bench-envpool/``, measured there in a subprocess
with the same N, batch = N, 2 threads; skipped with a note when it cannot be installed). Best
of ``--repeats`` runs; random float32 actions drawn before the clock.

    .venv/bin/python bindings/benches/bench_python.py [--steps 10000] [--repeats 3] [--envpool]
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


def vector_rate(env_id: str, n: int, mode: str, env_steps: int, repeats: int, **kwargs) -> float:
    # The native env takes num_threads as an env kwarg; Gymnasium's take none here.
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **kwargs)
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
    p.add_argument("--envpool", action="store_true", help="also measure EnvPool (installs it into .bench-envpool/)")
    p.add_argument("--vector-only", action="store_true", help="skip the single-env table")
    args = p.parse_args()
    print(f"cores: {os.cpu_count()}, gymnasium {gym.__version__}, nspg {nspg.__version__}")

    print("\n| env | nspg steps/s | Gymnasium steps/s | nspg / Gymnasium |\n|---|---|---|---|")
    for env_id in ENVS if not args.vector_only else []:
        steps = args.steps if env_id != "Ant-v5" else args.steps // 2
        ours = single_rate(f"nspg/{env_id}", steps, args.repeats)
        ref = single_rate(env_id, steps, args.repeats)
        print(f"| {env_id} | {ours:.0f} | {ref:.0f} | {ours / ref:.2f}× |", flush=True)

    envpool = envpool_rates(args) if args.envpool else None
    if args.envpool and envpool is None:
        print("\n(EnvPool: could not be installed or run here; its column is empty)")
    print(
        "\n| env | N | native 1 thread | native 2 threads | 2 / 1 threads | Gymnasium Sync | Gymnasium Async | EnvPool | native / EnvPool |"
        "\n|---|---|---|---|---|---|---|---|---|"
    )
    for env_id in ENVS:
        vsteps = args.vec_steps if env_id != "Ant-v5" else args.vec_steps // 2
        for n in (1, 2, 8, 32):
            one = vector_rate(f"nspg/{env_id}", n, "vector_entry_point", vsteps, args.repeats, num_threads=1)
            two = vector_rate(f"nspg/{env_id}", n, "vector_entry_point", vsteps, args.repeats, num_threads=2)
            sync = vector_rate(env_id, n, "sync", vsteps, args.repeats)
            asyn = vector_rate(env_id, n, "async", vsteps, args.repeats) if n > 1 else float("nan")
            ep = (envpool or {}).get(f"{env_id}/{n}")
            ep_s = f"{ep:.0f}" if ep else "–"
            ratio = f"{max(one, two) / ep:.2f}×" if ep else "–"
            print(
                f"| {env_id} | {n} | {one:.0f} | {two:.0f} | {two / one:.2f}× | {sync:.0f} | {asyn:.0f} | {ep_s} | {ratio} |",
                flush=True,
            )


ENVPOOL_SCRIPT = r"""
import json, sys, time
import numpy as np
import envpool
steps, repeats = int(sys.argv[1]), int(sys.argv[2])
out = {"version": envpool.__version__}
for env_id in ("HalfCheetah-v5", "Ant-v5"):
    vsteps = steps if env_id != "Ant-v5" else steps // 2
    for n in (1, 2, 8, 32):
        env = envpool.make_gymnasium(env_id, num_envs=n, batch_size=n, num_threads=2, seed=0)
        rng = np.random.default_rng(0)
        batches = max(1, vsteps // n)
        acts = [rng.uniform(-1, 1, (n,) + env.action_space.shape).astype(np.float32) for _ in range(batches)]
        best = 0.0
        for _ in range(repeats):
            env.reset()
            t0 = time.perf_counter()
            for a in acts:
                env.step(a)
            best = max(best, batches * n / (time.perf_counter() - t0))
        out[f"{env_id}/{n}"] = best
        env.close()
print(json.dumps(out))
"""


def envpool_rates(args) -> dict | None:
    """EnvPool's env steps/s per (env, N), measured in its own venv (it pins its own MuJoCo)."""
    venv = Path(__file__).resolve().parents[2] / ".bench-envpool"
    py = venv / "bin" / "python"
    try:
        if not py.exists():
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        if subprocess.run([str(py), "-c", "import envpool"], capture_output=True).returncode != 0:
            subprocess.run([str(py), "-m", "pip", "install", "-q", "envpool"], check=True)
        r = subprocess.run(
            [str(py), "-c", ENVPOOL_SCRIPT, str(args.vec_steps), str(args.repeats)],
            check=True,
            capture_output=True,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        rates = json.loads(r.stdout.strip().splitlines()[-1])
        print(f"EnvPool {rates.pop('version')}")
        return rates
    except (subprocess.CalledProcessError, OSError, ValueError, IndexError) as e:
        print(f"EnvPool skipped: {e}", file=sys.stderr)
        return None


if __name__ == "__main__":
    main()
