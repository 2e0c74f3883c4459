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
    for bad in (-1, 2, 1.0, True):
        with pytest.raises(ValueError, match=r"sub-env index .* out of range \(0\.\.1\)"):
            envs.unwrapped.set_state(bad, qpos[1], qvel[1])


def test_a_pickled_vector_env_is_a_fresh_one_with_the_same_arguments():
    import copy
    import pickle

    envs = gym.make_vec("nspg/Hopper-v5", num_envs=2, max_episode_steps=7, ctrl_cost_weight=0.0)
    envs.reset(seed=0)
    for clone in (pickle.loads(pickle.dumps(envs)), copy.deepcopy(envs)):
        assert clone.num_envs == 2 and clone.unwrapped.env_id == "Hopper-v5"
        a, _ = clone.reset(seed=3)
        b, _ = envs.reset(seed=3)
        assert np.array_equal(a, b)
        acts = np.ones((2, 3), dtype=np.float32)
        _, _, _, _, info = clone.step(acts)
        assert np.all(info["reward_ctrl"] == 0.0)  # the kwargs travel
        for _ in range(6):
            _, _, term, trunc, _ = clone.step(acts * 0)
        assert trunc.all() and not term.any()  # the time limit travels: 7 steps, and Hopper stands that long
        clone.close()
    envs.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        pickle.dumps(envs)


def test_make_vec_autoreset_modes_next_step_works_and_the_others_say_where_to_go():
    envs = gym.make_vec("nspg/Hopper-v5", num_envs=2, autoreset_mode=AutoresetMode.NEXT_STEP)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    envs.reset(seed=0)
    for mode in (AutoresetMode.SAME_STEP, AutoresetMode.DISABLED):
        with pytest.raises(ValueError, match="NEXT_STEP.*only.*vectorization_mode='sync'"):
            gym.make_vec("nspg/Hopper-v5", num_envs=2, autoreset_mode=mode)
    sync = gym.make_vec("nspg/Hopper-v5", num_envs=2, vectorization_mode="sync", vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})
    assert sync.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


def test_bad_actions_raise_value_error():
    envs = make_native("Hopper-v5", 2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \(2, 3\)"):
        envs.step(np.zeros((3, 3)))
    a = np.zeros((2, 3))
    a[1, 2] = np.nan
    with pytest.raises(ValueError, match="sub-env 1.*entry 2"):
        envs.step(a)


def policy(obs, act_dim):
    """A deterministic policy of each row's own observation (float32, in [-1, 1])."""
    return np.sin(3.0 * obs[:, np.arange(act_dim) % obs.shape[1]] + np.arange(act_dim)).astype(np.float32)


@pytest.mark.parametrize("n,batch,threads", [(6, 3, 2), (6, 2, 1), (5, 5, 2), (4, 1, 3)])
def test_async_results_per_env_equal_the_env_alone_whatever_the_timing(n, batch, threads):
    """EnvPool's mode: each env's rows (obs, reward, flags, info) are those of a lone NspgEnv with
    the same seed fed the same policy, NEXT_STEP autoreset included; only the order differs."""
    limit = 9
    envs = make_native("Hopper-v5", n, max_episode_steps=limit, batch_size=batch, num_threads=threads)
    assert envs.batch_size == batch and envs.num_threads == min(threads, n)
    envs.async_reset(seed=40)
    got = {i: [] for i in range(n)}
    for _ in range(60):
        obs, rew, term, trunc, info = envs.recv()
        ids = info["env_id"]
        assert obs.shape == (batch, 11) and ids.dtype == np.int32 and len(set(ids.tolist())) == batch
        for k, i in enumerate(ids):
            got[int(i)].append((obs[k].copy(), rew[k], term[k], trunc[k], float(info["x_position"][k])))
        envs.send(policy(obs, 3), ids)
    envs.close()
    assert sum(len(v) for v in got.values()) == 60 * batch
    crossed = 0
    for i, rows in got.items():
        assert rows, f"env {i} never came back"
        single = gym.make("nspg/Hopper-v5", max_episode_steps=limit)
        o, inf = single.reset(seed=40 + i)
        expect = [(o, 0.0, False, False, inf["x_position"])]
        done = False
        while len(expect) < len(rows):
            if done:
                o, inf = single.reset()
                expect.append((o, 0.0, False, False, inf["x_position"]))
                done = False
                continue
            o, r, te, tr, inf = single.step(policy(expect[-1][0][None], 3)[0])
            expect.append((o, r, te, tr, inf["x_position"]))
            done = te or tr
        for t, (a, b) in enumerate(zip(rows, expect)):
            assert np.array_equal(a[0], b[0]) and a[1:] == tuple(b[1:]), (i, t)
        crossed += sum(r[3] for r in rows)
    assert crossed > 0  # the episodes' time limit was crossed


def test_async_bad_input_names_the_argument_and_the_env_stays_usable():
    for bad in (0, 5):
        with pytest.raises(ValueError, match="batch_size"):
            make_native("Hopper-v5", 4, batch_size=bad)
    envs = make_native("Hopper-v5", 4, batch_size=2)
    # The synchronous calls name batch_size; recv with nothing in flight is an error, not a hang.
    for call in (lambda: envs.step(np.zeros((4, 3))), lambda: envs.reset(seed=0), envs.unwrapped.state):
        with pytest.raises(RuntimeError, match="batch_size=2"):
            call()
    with pytest.raises(ValueError, match=r"batch_size = 2.*0 are in flight"):
        envs.recv()
    with pytest.raises(ValueError, match="never reset"):
        envs.send(np.zeros((1, 3)), [0])
    envs.async_reset(seed=1)
    with pytest.raises(ValueError, match="in flight"):
        envs.async_reset(seed=1)
    _, _, _, _, info = envs.recv()
    ids = [int(i) for i in info["env_id"]]
    other = next(i for i in range(4) if i not in ids)
    cases = {
        "out of range": ([4], (1, 3)),
        "-1 is out of range": ([-1], (1, 3)),
        "appears more than once": ([ids[0], ids[0]], (2, 3)),
        "already in flight": ([other], (1, 3)),
        r"expected shape \(2, 3\)": (ids, (2, 4)),
        "env_ids is empty": ([], (0, 3)),
    }
    for message, (bad_ids, shape) in cases.items():
        with pytest.raises(ValueError, match=message):
            envs.send(np.zeros(shape), bad_ids)
    nan = np.zeros((2, 3))
    nan[1, 0] = np.nan
    with pytest.raises(ValueError, match=f"sub-env {ids[1]}"):
        envs.send(nan, ids)
    # Nothing above was sent: two envs are in flight and the two returned can be sent (by default
    # to the last recv's ids).
    assert envs.unwrapped._batch.in_flight == 2
    envs.send(np.zeros((2, 3)))
    obs, *_ = envs.recv()
    obs, *_ = envs.recv()
    assert obs.shape == (2, 11)
    # A synchronous env has no send/recv.
    sync = make_native("Hopper-v5", 2)
    with pytest.raises(RuntimeError, match="batch_size"):
        sync.recv()


def test_async_reset_of_some_envs_with_options():
    envs = make_native("cube-single-v0", 3, batch_size=1, num_threads=1)
    envs.async_reset(seed=[5, 6], env_ids=[2, 0], options={"task_id": 3})
    rows = {}
    for _ in range(2):
        obs, rew, term, trunc, info = envs.recv()
        rows[int(info["env_id"][0])] = (obs[0], info["goal"][0])
    assert sorted(rows) == [0, 2]
    lone = gym.make("nspg/cube-single-v0")
    for i, s in ((2, 5), (0, 6)):
        o, inf = lone.reset(seed=s, options={"task_id": 3})
        assert np.array_equal(rows[i][0], o) and np.array_equal(rows[i][1], inf["goal"])
    with pytest.raises(ValueError, match="recv returns batch_size = 1 envs, but 0"):
        envs.recv()


def test_async_pixel_envs_return_uint8_frames_of_each_env():
    kw = {"obs_type": "pixels", "width": 32, "height": 24, "render_quality": "fast"}
    envs = make_native("HalfCheetah-v5", 4, batch_size=2, num_threads=2, **kw)
    envs.async_reset(seed=3)
    lone = {i: gym.make("nspg/HalfCheetah-v5", **kw) for i in range(4)}
    expect = {i: lone[i].reset(seed=3 + i)[0] for i in range(4)}
    seen = 0
    for _ in range(6):
        obs, rew, term, trunc, info = envs.recv()
        assert obs.shape == (2, 24, 32, 3) and obs.dtype == np.uint8
        for k, i in enumerate(info["env_id"]):
            assert np.array_equal(obs[k], expect[int(i)]), int(i)
            expect[int(i)] = lone[int(i)].step(np.full(6, 0.2, dtype=np.float32))[0]
            seen += 1
        envs.send(np.full((2, 6), 0.2, dtype=np.float32), info["env_id"])
    assert seen == 12
    envs.close()


def test_max_episode_steps_minus_one_means_no_time_limit_as_in_gymnasium_make():
    # HalfCheetah never terminates, so only a time limit could end its episodes.
    limited = make_native("HalfCheetah-v5", 1, max_episode_steps=5)
    unlimited = make_native("HalfCheetah-v5", 1, max_episode_steps=-1)
    for envs, first_truncation in ((limited, 5), (unlimited, None)):
        envs.reset(seed=0)
        seen = None
        for t in range(1, 1101):
            _, _, terminated, truncated, _ = envs.step(np.zeros((1, 6), np.float32))
            assert not terminated[0]
            if truncated[0]:
                seen = t
                break
        assert seen == first_truncation
        envs.close()
