"""Seconds to collect and write a D4RL-style random-policy dataset with Gymnasium and h5py, for
`nspg bench dataset` (run as a subprocess).

Usage: python dataset_python.py ENV_ID STEPS OUT.hdf5
The same work as `nspg dataset generate`: uniform random actions (drawn inside the loop), the
state (qpos, qvel) before every step, resets on termination or truncation, then one HDF5 file
with float32 observations/actions/rewards, bool terminals/timeouts, float64 infos/qpos and
infos/qvel, gzip-compressed. Prints one JSON line: {"seconds": ..., "steps_per_s": ...}.
"""
import json
import sys
import time

import gymnasium as gym
import h5py
import numpy as np


def main() -> None:
    env_id, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    t0 = time.perf_counter()
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    cols = {k: [] for k in ["observations", "actions", "rewards", "terminals", "timeouts", "qpos", "qvel"]}
    for i in range(steps):
        data = env.unwrapped.data
        cols["qpos"].append(data.qpos.copy())
        cols["qvel"].append(data.qvel.copy())
        a = env.action_space.sample()
        nxt, r, term, trunc, _ = env.step(a)
        cols["observations"].append(obs)
        cols["actions"].append(a)
        cols["rewards"].append(r)
        cols["terminals"].append(term)
        cols["timeouts"].append(trunc or (i + 1 == steps and not term))
        obs = nxt
        if term or trunc:
            obs, _ = env.reset()
    with h5py.File(out, "w") as f:
        for k, dtype in [("observations", np.float32), ("actions", np.float32), ("rewards", np.float32),
                         ("terminals", np.bool_), ("timeouts", np.bool_)]:
            f.create_dataset(k, data=np.asarray(cols[k], dtype=dtype), compression="gzip", compression_opts=4)
        for k in ["qpos", "qvel"]:
            f.create_dataset(f"infos/{k}", data=np.asarray(cols[k]), compression="gzip", compression_opts=4)
        f.attrs["env_id"] = env_id
    dt = time.perf_counter() - t0
    print(json.dumps({"seconds": dt, "steps_per_s": steps / dt}))


if __name__ == "__main__":
    main()
