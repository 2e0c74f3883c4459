"""Steps/s of nspg's Python envs beside Gymnasium 1.4.0's, in the same process and run.

Single env: ``gymnasium.make`` (default wrappers: PassiveEnvChecker, OrderEnforcing, TimeLimit)
for nspg/<id> and <id>, random float32 actions drawn before the clock starts, resets included.
Vector: ``make_vec`` with nspg's native vector env (``num_threads`` 1 and 2) beside Gymnasium's
SyncVectorEnv and AsyncVectorEnv of the reference, for N = 1, 2, 8, 32 (env steps/s = batch
steps/s × N; the async workers' start-up is outside the clock), and EnvPool (``--envpool``:
``pip install envpool`` into its own venv, ``.bench-envpool/``, run there in a subprocess with
the same N, batch = N, 2 threads; skipped with a note when it cannot be installed). The single
env: ``--repeats`` interleaved rounds (nspg's env, then Gymnasium's, each round), medians, and
the median of the per-round ratios. The vector cells: ``--rounds`` interleaved rounds, each
variant (EnvPool's subprocess included) stepping ``--vec-steps`` env steps in turn, so that the
machine's swings hit all of them alike; medians, and medians of the per-round ratios. Random
float32 actions drawn before the clock. ``--busy`` measures every vector cell twice in each round,
on the idle machine and beside one ``nice -n 19`` busy loop that the benchmark starts and stops
itself (the rows marked ``busy``), so both conditions see the same swings.

    .venv/bin/python bindings/benches/bench_python.py [--steps 10000] [--repeats 3] [--rounds 9] [--envpool] [--busy]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import nspg  # noqa: E402, F401

ENVS = ["HalfCheetah-v5", "Ant-v5"]


def single_round(env, actions, seed: int) -> float:
    """Steps/s of one run of ``actions`` from a reset with ``seed`` (resets included)."""
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def single_rates(env_id: str, steps: int, repeats: int) -> tuple[float, float, float]:
    """nspg's and Gymnasium's single env in interleaved rounds: (median nspg steps/s, median
    Gymnasium steps/s, median of the per-round ratios)."""
    ours, ref = gym.make(f"nspg/{env_id}"), gym.make(env_id)
    ref.action_space.seed(0)
    actions = [ref.action_space.sample() for _ in range(steps)]
    a, b = [], []
    for r in range(repeats):
        a.append(single_round(ours, actions, r))
        b.append(single_round(ref, actions, r))
    ours.close()
    ref.close()
    return float(np.median(a)), float(np.median(b)), float(np.median(np.array(a) / np.array(b)))


def make_vector(env_id: str, n: int, mode: str, **kwargs):
    """A reset vector env and `batches` of random float32 actions for it."""
    # The native env takes num_threads as an env kwarg; Gymnasium's take none here.
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **kwargs)
    envs.action_space.seed(0)
    envs.reset(seed=0)
    return envs


def free_round(halves, actions) -> float:
    """Env steps/s of two Python threads, each stepping its own 1-thread native env of half the
    envs with its half of `actions` (the GIL is released while Rust steps): the parallelism the
    machine gives two independent threads at this moment, the ceiling of the 2-thread env."""
    k = halves[0].num_envs

    def run(i: int) -> None:
        for a in actions:
            halves[i].step(a[i * k : (i + 1) * k])

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return len(actions) * 2 * k / (time.perf_counter() - t0)


def vector_round(envs, actions) -> float:
    """Env steps/s of one pass of `actions` through `envs`."""
    t0 = time.perf_counter()
    for a in actions:
        envs.step(a)
    return len(actions) * envs.num_envs / (time.perf_counter() - t0)


class Busy:
    """One ``nice -n 19`` busy loop in a subprocess while the block runs: the load beside which
    the rows marked busy are measured (a no-op when ``on`` is false)."""

    def __init__(self, on: bool) -> None:
        self.on = on
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> "Busy":
        if self.on:
            self.proc = subprocess.Popen(["nice", "-n", "19", sys.executable, "-c", "while True: pass"])
            time.sleep(0.2)  # let it reach the scheduler's steady state
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10000, help="steps per single-env run (Ant: half)")
    p.add_argument("--vec-steps", type=int, default=2000, help="env steps per vector round (Ant: half)")
    p.add_argument("--rounds", type=int, default=9, help="interleaved rounds per vector cell")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--envpool", action="store_true", help="also measure EnvPool (installs it into .bench-envpool/)")
    p.add_argument("--vector-only", action="store_true", help="skip the single-env table")
    p.add_argument("--busy", action="store_true", help="also measure each vector cell beside a nice -n 19 busy loop")
    args = p.parse_args()
    print(f"cores: {os.cpu_count()}, gymnasium {gym.__version__}, nspg {nspg.__version__}")

    print("\n| env | nspg steps/s | Gymnasium steps/s | nspg / Gymnasium |\n|---|---|---|---|")
    for env_id in ENVS if not args.vector_only else []:
        steps = args.steps if env_id != "Ant-v5" else args.steps // 2
        ours, ref, ratio = single_rates(env_id, steps, args.repeats)
        print(f"| {env_id} | {ours:.0f} | {ref:.0f} | {ratio:.2f}× |", flush=True)

    envpool = EnvPool.start() if args.envpool else None
    if args.envpool and envpool is None:
        print("\n(EnvPool: could not be installed or run here; its column is empty)")
    elif envpool is not None:
        print(f"EnvPool {envpool.version}")
    print(
        f"\nMedians over {args.rounds} interleaved rounds (each variant in turn, every round); "
        "ratios are medians of the per-round ratios."
        " The ceiling: two Python threads each stepping a 1-thread native env of N/2 envs."
        "\n\n| env | N | load | native 1 thread | native 2 threads | 2 / 1 threads | ceiling / 1 thread | Gymnasium Sync | Gymnasium Async | EnvPool | native 2 threads / EnvPool |"
        "\n|---|---|---|---|---|---|---|---|---|---|---|"
    )
    for env_id in ENVS:
        vsteps = args.vec_steps if env_id != "Ant-v5" else args.vec_steps // 2
        for n in (1, 2, 8, 32):
            variants = {
                "one": make_vector(f"nspg/{env_id}", n, "vector_entry_point", num_threads=1),
                "two": make_vector(f"nspg/{env_id}", n, "vector_entry_point", num_threads=2),
                "sync": make_vector(env_id, n, "sync"),
            }
            if n > 1:
                variants["async"] = make_vector(env_id, n, "async")
            actions = [variants["one"].action_space.sample() for _ in range(max(1, vsteps // n))]
            halves = [make_vector(f"nspg/{env_id}", n // 2, "vector_entry_point", num_threads=1) for _ in range(2)] if n > 1 else []
            loads = ["idle", "busy"] if args.busy else ["idle"]
            rates: dict[str, dict[str, list[float]]] = {ld: {k: [] for k in [*variants, "free", "envpool"]} for ld in loads}
            for _ in range(args.rounds):
                for ld in loads:
                    with Busy(ld == "busy"):
                        for k, envs in variants.items():
                            rates[ld][k].append(vector_round(envs, actions))
                        if halves:
                            rates[ld]["free"].append(free_round(halves, actions))
                        if envpool is not None:
                            rates[ld]["envpool"].append(envpool.round(env_id, n, len(actions)))
            for envs in [*variants.values(), *halves]:
                envs.close()
            for ld in loads:
                print_vector_row(env_id, n, ld, rates[ld])
    if envpool is not None:
        envpool.stop()


def print_vector_row(env_id: str, n: int, load: str, rates: dict[str, list[float]]) -> None:
    """One row of the vector table from one load condition's per-round rates."""
    med = {k: float(np.median(v)) if v else float("nan") for k, v in rates.items()}
    two_one = float(np.median(np.array(rates["two"]) / np.array(rates["one"])))
    ep = f"{med['envpool']:.0f}" if rates["envpool"] else "–"
    vs_ep = f"{np.median(np.array(rates['two']) / np.array(rates['envpool'])):.2f}×" if rates["envpool"] else "–"
    asyn = f"{med['async']:.0f}" if rates.get("async") else "–"
    free = f"{np.median(np.array(rates['free']) / np.array(rates['one'])):.2f}×" if rates["free"] else "–"
    print(
        f"| {env_id} | {n} | {load} | {med['one']:.0f} | {med['two']:.0f} | {two_one:.2f}× | {free} | {med['sync']:.0f} | {asyn} | {ep} | {vs_ep} |",
        flush=True,
    )


ENVPOOL_SCRIPT = r"""
import json, sys, time
import numpy as np
import envpool
print(json.dumps({"version": envpool.__version__}), flush=True)
pools = {}
for line in sys.stdin:
    env_id, n, batches = line.split()
    n, batches = int(n), int(batches)
    if (env_id, n) not in pools:
        for key in list(pools):
            pools.pop(key)[0].close()
        env = envpool.make_gymnasium(env_id, num_envs=n, batch_size=n, num_threads=2, seed=0)
        rng = np.random.default_rng(0)
        acts = [rng.uniform(-1, 1, (n,) + env.action_space.shape).astype(np.float32) for _ in range(batches)]
        env.reset()
        pools[(env_id, n)] = (env, acts)
    env, acts = pools[(env_id, n)]
    t0 = time.perf_counter()
    for a in acts[:batches]:
        env.step(a)
    print(json.dumps({"rate": batches * n / (time.perf_counter() - t0)}), flush=True)
"""


def start_envpool(script: str) -> tuple[subprocess.Popen, str] | None:
    """Runs `script` in EnvPool's own venv (``.bench-envpool/``, made and EnvPool installed into
    it if needed) as a subprocess that reads requests on stdin, and reads the version it prints
    first; None (with a note) when EnvPool cannot be installed or run here."""
    venv = Path(__file__).resolve().parents[2] / ".bench-envpool"
    py = venv / "bin" / "python"
    try:
        if not py.exists():
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        if subprocess.run([str(py), "-c", "import envpool"], capture_output=True).returncode != 0:
            subprocess.run([str(py), "-m", "pip", "install", "-q", "envpool"], check=True)
        proc = subprocess.Popen(
            [str(py), "-c", script],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        assert proc.stdout is not None
        return proc, json.loads(proc.stdout.readline())["version"]
    except (subprocess.CalledProcessError, OSError, ValueError, KeyError) as e:
        print(f"EnvPool skipped: {e}", file=sys.stderr)
        return None


class EnvPool:
    """EnvPool in its own venv (it pins its own MuJoCo), as a subprocess that runs one round of
    steps per request, so that its rounds interleave with nspg's in the same run."""

    def __init__(self, proc: subprocess.Popen, version: str) -> None:
        self.proc, self.version = proc, version

    @classmethod
    def start(cls) -> "EnvPool | None":
        started = start_envpool(ENVPOOL_SCRIPT)
        return None if started is None else cls(*started)

    def round(self, env_id: str, n: int, batches: int) -> float:
        """EnvPool's env steps/s over `batches` steps of `n` envs (batch = n, 2 threads)."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{env_id} {n} {batches}\n")
        self.proc.stdin.flush()
        return float(json.loads(self.proc.stdout.readline())["rate"])

    def stop(self) -> None:
        """Ends the subprocess."""
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


if __name__ == "__main__":
    main()
