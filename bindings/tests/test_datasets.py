"""nspg.datasets.load: npz files (plain and compressed) as dicts of NumPy arrays, dtypes kept."""

import numpy as np
import pytest

import nspg


@pytest.mark.parametrize("compressed", [False, True])
def test_load_npz_keeps_keys_and_dtypes(tmp_path, compressed):
    rng = np.random.default_rng(0)
    arrays = {
        "observations": rng.normal(size=(7, 3)).astype(np.float32),
        "actions": rng.normal(size=(7, 2)),
        "terminals": rng.random(7) < 0.3,
        "button_states": rng.integers(0, 5, size=(7, 2)),
        "pixels": rng.integers(0, 255, size=(7, 4, 4, 3), dtype=np.uint8),
    }
    path = tmp_path / "d.npz"
    (np.savez_compressed if compressed else np.savez)(path, **arrays)
    got = nspg.datasets.load(path)
    assert sorted(got) == sorted(arrays)
    for k, v in arrays.items():
        assert got[k].dtype == v.dtype and np.array_equal(got[k], v), k


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        nspg.datasets.load(tmp_path / "nope.npz")


def d4rl_like(path, rng, n=9):
    """An HDF5 file as D4RL ships them: (N, 1) rewards, bool flags, infos/ groups, text metadata."""
    import h5py

    arrays = {
        "observations": rng.normal(size=(n, 3)).astype(np.float32),
        "actions": rng.uniform(-1, 1, size=(n, 2)).astype(np.float32),
        "rewards": rng.normal(size=(n, 1)).astype(np.float32),
        "terminals": np.arange(n) == 3,
        "timeouts": np.arange(n) == 6,
        "infos/qpos": rng.normal(size=(n, 4)),
        "infos/goal": rng.normal(size=(n, 2)).astype(np.float32),
        "infos/step": np.arange(n, dtype=np.int32),
    }
    with h5py.File(path, "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v, compression="gzip" if v.ndim == 2 else None)
        f.create_dataset("metadata/algorithm", data="SAC")
        f.attrs["env"] = "hopper-medium-v2"
    return arrays


def test_load_d4rl_hdf5_written_by_h5py(tmp_path):
    arrays = d4rl_like(tmp_path / "d.hdf5", np.random.default_rng(1))
    got = nspg.datasets.load(tmp_path / "d.hdf5")
    expected = dict(arrays, **{"infos/step": arrays["infos/step"].astype(np.int64)})
    assert sorted(got) == sorted(expected)  # metadata/algorithm (a string) is left out
    for k, v in expected.items():
        assert got[k].dtype == v.dtype and np.array_equal(got[k], v), k


def test_corrupt_hdf5_is_a_value_error_naming_the_file(tmp_path):
    d4rl_like(tmp_path / "d.hdf5", np.random.default_rng(2))
    data = (tmp_path / "d.hdf5").read_bytes()
    (tmp_path / "cut.hdf5").write_bytes(data[: len(data) // 3])
    with pytest.raises(ValueError, match="cut.hdf5"):
        nspg.datasets.load(tmp_path / "cut.hdf5")


def test_qlearning_dataset_follows_d4rl(tmp_path):
    arrays = d4rl_like(tmp_path / "d.hdf5", np.random.default_rng(3))
    q = nspg.datasets.qlearning_dataset(tmp_path / "d.hdf5")
    # 9 rows, a timeout at row 6 and the last row dropped: rows 0-5 and 7 are kept.
    kept = [0, 1, 2, 3, 4, 5, 7]
    assert q["observations"].dtype == np.float32 and q["terminals"].dtype == np.bool_
    assert np.array_equal(q["observations"], arrays["observations"][kept])
    assert np.array_equal(q["next_observations"], arrays["observations"][[k + 1 for k in kept]])
    assert np.array_equal(q["actions"], arrays["actions"][kept])
    assert np.array_equal(q["rewards"], arrays["rewards"][kept, 0])
    assert np.array_equal(q["terminals"], arrays["terminals"][kept])
    assert q["episode_ends"].tolist() == [False, False, False, True, False, True, True]
    np.savez(tmp_path / "bad.npz", observations=np.zeros((3, 2)), actions=np.zeros((2, 1)),
             rewards=np.zeros(3), terminals=np.zeros(3, bool))
    with pytest.raises(ValueError, match="lengths differ"):
        nspg.datasets.qlearning_dataset(tmp_path / "bad.npz")
