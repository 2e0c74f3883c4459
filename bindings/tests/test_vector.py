"""The native vector env: make_vec, NEXT_STEP autoreset equal to SyncVectorEnv, bad input."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import nspg
from conftest import seeded_actions


def make_native(env_id, n, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec warns on missing/odd autoreset metadata
        return gym.make_vec(f"nspg/{env_id}", num_envs=n, **kw)


def test_make_vec_defaults_to_the_native_env():
    envs = make_native("Hopper-v5", 3)
    assert isinstance(envs.unwrapped, nspg.NspgVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (3, 11) and envs.observation_space.dtype == np.float64
    assert envs.action_space.shape == (3, 3) and envs.action_space.dtype == np.float32
    assert 1 <= envs.unwrapped.num_threads <= 3
    envs.close()
    envs.close()


def assert_infos_equal(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize(
    "env_id,n,limit,threads", [("Hopper-v5", 4, 40, None), ("HalfCheetah-v5", 3, 25, 2), ("Walker2d-v5", 5, 1000, 1)]
)
def test_autoreset_equals_sync_vector_env(env_id, n, limit, threads):
    """Same sub-env seeds → the same episodes as SyncVectorEnv over the Python NspgEnv, step for
    step: observations, rewards, flags, and the batched info with its masks (autoreset steps
    carry the reset info)."""
    native = make_native(env_id, n, max_episode_steps=limit, num_threads=threads)
    sync = gym.make_vec(f"nspg/{env_id}", num_envs=n, vectorization_mode="sync", max_episode_steps=limit)
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    assert np.array_equal(o1, o2)
    assert_infos_equal(i1, i2)
    dones = 0
    for t, a in enumerate(seeded_actions(native.action_space, 150, 4)):
        r1, r2 = native.step(a), sync.step(a)
        assert np.array_equal(r1[0], r2[0]), t
        for x, y in zip(r1[1:4], r2[1:4]):
            assert x.dtype == y.dtype and np.array_equal(x, y), t
        assert_infos_equal(r1[4], r2[4])
        dones += int(np.sum(r1[2] | r1[3]))
    assert dones > 0  # the test crossed episode boundaries
    # a reset with a seed list restarts every sub-env identically too
    seeds = [3, None, 5, 6, 7][:n]
    seeds[1] = 99
    assert np.array_equal(native.reset(seed=seeds)[0], sync.reset(seed=seeds)[0])


def test_copy_false_returns_the_preallocated_buffer():
    envs = make_native("Hopper-v5", 2, copy=False)
    o1, _ = envs.reset(seed=0)
    o2, *_ = envs.step(np.zeros((2, 3)))
    assert o1 is o2 and o1.base is None


def test_action_dtypes_and_layouts_step_alike_and_results_are_fresh_arrays():
    """float32, float64, non-contiguous, integer and list actions give the same step; with
    copy=True every returned array is new (the next step does not overwrite it)."""
    rng = np.random.default_rng(3)
    a64 = rng.uniform(-1, 1, (3, 6)).astype(np.float32).astype(np.float64)  # exact in float32
    variants = {
        "float64": a64,
        "float32": a64,
        "strided": np.asfortranarray(a64),
        "list": a64.tolist(),
    }
    ref = None
    for name, a in variants.items():
        envs = make_native("HalfCheetah-v5", 3, num_threads=2)
        envs.reset(seed=5)
        out = envs.step(np.asarray(a, dtype=np.float32) if name == "float32" else a)
        if ref is None:
            ref = out
        else:
            for x, y in zip(out[:4], ref[:4]):
                assert np.array_equal(x, y), name
        envs.close()
    envs = make_native("HalfCheetah-v5", 3)
    envs.reset(seed=5)
    first = envs.step(np.zeros((3, 6), dtype=np.int64))
    kept = [x.copy() for x in first[:4]]
    envs.step(np.ones((3, 6), dtype=np.float32))
    for x, y in zip(first[:4], kept):
        assert np.array_equal(x, y)
    assert first[0].dtype == np.float64 and first[0].shape == (3, 17) and first[0].flags.writeable
    assert first[1].dtype == np.float64 and first[2].dtype == np.bool_ and first[3].dtype == np.bool_
    envs.step(np.zeros((3, 6), dtype=np.float16))  # other dtypes go through NumPy
    with pytest.raises(ValueError):
        envs.step(np.full((3, 6), "x"))


def test_state_and_set_state():
    envs = make_native("Ant-v5", 2)
    envs.reset(seed=0)
    qpos, qvel = envs.unwrapped.state()
    single = gym.make("nspg/Ant-v5").unwrapped
    single.reset(seed=1)
    single.set_state(qpos[1], qvel[1])
    obs = envs.unwrapped.set_state(1, qpos[1], qvel[1])
    assert np.array_equal(obs, single._get_obs())


def test_bad_actions_raise_value_error():
    envs = make_native("Hopper-v5", 2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \(2, 3\)"):
        envs.step(np.zeros((3, 3)))
    a = np.zeros((2, 3))
    a[1, 2] = np.nan
    with pytest.raises(ValueError, match="sub-env 1.*entry 2"):
        envs.step(a)
