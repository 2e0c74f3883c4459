"""D4RL's dataset conventions, checked from Python with h5py:
- files made by `nspg dataset generate` read in h5py with D4RL's keys, dtypes and alignment,
  and their stored states replay in Gymnasium;
- `nspg dataset qlearning` gives the same transitions as `d4rl.qlearning_dataset`'s rule
  (reimplemented below from its documented behaviour: d4rl itself needs mujoco-py) on an
  h5py-written file with D4RL's quirks.
"""
import gymnasium as gym
import h5py
import numpy as np

from conftest import run_nspg


def qlearning_dataset(d, terminate_on_end=False):
    """d4rl.qlearning_dataset's loop: row i pairs with row i + 1; timeout rows are skipped."""
    obs, nxt, act, rew, done = [], [], [], [], []
    for i in range(d["rewards"].shape[0] - 1):
        final_timestep = bool(d["timeouts"][i])
        if not terminate_on_end and final_timestep:
            continue
        obs.append(d["observations"][i].astype(np.float32))
        nxt.append(d["observations"][i + 1].astype(np.float32))
        act.append(d["actions"][i].astype(np.float32))
        rew.append(np.float32(d["rewards"][i]))
        done.append(bool(d["terminals"][i]))
    return {
        "observations": np.array(obs), "next_observations": np.array(nxt), "actions": np.array(act),
        "rewards": np.array(rew).reshape(-1), "terminals": np.array(done),
    }


def test_generated_hdf5_reads_in_h5py_and_replays_in_gymnasium(tmp_path):
    path = tmp_path / "walker.hdf5"
    run_nspg("dataset", "generate", "--env", "Walker2d-v5", "--steps", "400", "--seed", "5", "--out", str(path))
    with h5py.File(path, "r") as f:
        assert f["observations"].dtype == np.float32 and f["observations"].shape == (400, 17)
        assert f["actions"].dtype == np.float32 and f["actions"].shape == (400, 6)
        assert f["rewards"].dtype == np.float32 and f["rewards"].shape == (400,)
        assert f["terminals"].dtype == np.bool_ and f["timeouts"].dtype == np.bool_
        assert f["infos/qpos"].dtype == np.float64 and f["infos/qvel"].shape == (400, 9)
        assert f.attrs["env_id"] == "Walker2d-v5" and f.attrs["behaviour"] == "random"
        d = {k: f[k][()] for k in ["observations", "actions", "rewards", "terminals", "timeouts", "infos/qpos", "infos/qvel"]}
    # Gymnasium, given each stored state and action, gives the stored observation and reward.
    env = gym.make("Walker2d-v5").unwrapped
    env.reset(seed=0)
    for i in range(400):
        env.set_state(d["infos/qpos"][i], d["infos/qvel"][i])
        assert np.array_equal(env._get_obs().astype(np.float32), d["observations"][i]), i
        _, r, term, _, _ = env.step(d["actions"][i].astype(np.float64))
        assert np.float32(r) == d["rewards"][i], i
        assert term == d["terminals"][i], i
    assert d["terminals"][-1] or d["timeouts"][-1]


def test_qlearning_export_equals_the_d4rl_rule_on_an_h5py_file(tmp_path):
    rng = np.random.default_rng(0)
    n = 500
    term = rng.random(n) < 0.03
    tout = (rng.random(n) < 0.02) & ~term
    tout[[0, 57, n - 2]] = True  # a timeout first, one mid-file, one just before the last row
    term[[n - 2]] = False
    src = {
        "observations": rng.normal(size=(n, 5)).astype(np.float32),
        "actions": rng.uniform(-1, 1, size=(n, 2)).astype(np.float32),
        "rewards": rng.normal(size=(n, 1)).astype(np.float32),  # (N, 1), as some D4RL files
        "terminals": term,
        "timeouts": tout,
    }
    path = tmp_path / "d4rl.hdf5"
    with h5py.File(path, "w") as f:
        for k, v in src.items():
            f.create_dataset(k, data=v, compression="gzip")
        f.create_dataset("metadata/policy", data="sac")  # text metadata is left out
    out = tmp_path / "q.npz"
    run_nspg("dataset", "qlearning", str(path), "--out", str(out))
    ours = np.load(out)
    ref = qlearning_dataset(src)
    for k, v in ref.items():
        assert ours[k].dtype == v.dtype and ours[k].shape == v.shape, k
        assert np.array_equal(ours[k], v), k
    info = run_nspg("dataset", "info", str(path), "--env", "hopper-medium-v2").stdout
    assert f"transitions (qlearning_dataset): {len(ref['rewards'])}" in info, info
    assert "metadata/policy (string) (not read)" in info and "D4RL-normalised" in info, info


def test_corrupt_and_unknown_inputs_fail_cleanly(tmp_path):
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    proc = run_nspg("dataset", "info", str(bad), check=False)
    assert proc.returncode != 0 and "bad.hdf5" in proc.stderr and "panicked" not in proc.stderr
    out = tmp_path / "keep.hdf5"
    out.write_bytes(b"previous contents")
    proc = run_nspg("dataset", "generate", "--env", "NoSuchEnv-v9", "--steps", "5", "--out", str(out), check=False)
    assert proc.returncode != 0 and "NoSuchEnv-v9" in proc.stderr
    assert out.read_bytes() == b"previous contents"  # nothing already written is lost
