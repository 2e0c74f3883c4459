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
