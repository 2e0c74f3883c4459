"""The single-env class: Gymnasium's env checker, parity with the reference, seeding, bad input."""

import pathlib
import re
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.env_match import check_environments_match

import nspg
from conftest import V5_IDS, seeded_actions

# check_env warns about ±inf observation bounds for every MuJoCo env (Gymnasium's own included).
ACCEPTED = ("space minimum value is -infinity", "space maximum value is infinity")


def expected_max_episode_steps(env_id):
    if env_id.startswith("antmaze-umaze"):
        return 700
    env_id = env_id.removeprefix("visual-")
    if env_id.startswith("cube-single"):
        return 200
    if env_id.startswith(("cube-double", "puzzle-3x3", "puzzle-4x4")):
        return 500
    if env_id.startswith("cube-octuple"):
        return 1500
    if env_id.startswith("scene"):
        return 750
    if env_id.startswith("AdroitHandPen"):
        return 200
    if env_id.startswith("pen-"):
        return 100
    if env_id == "online-antball-v0":
        return 200
    if env_id.startswith("humanoidmaze"):
        return 4000 if env_id.startswith("humanoidmaze-giant") else 2000
    return 1000


def test_every_registry_id_is_registered():
    # 4 v5 + 24 D4RL locomotion + 12 D4RL AntMaze + 133 OGBench manipulation (10 families x 7 ids,
    # and visual for 9 of them: no visual cube-octuple) + 84 OGBench mazes (ant, point and visual
    # ant x 4 mazes x 7 ids) + online-ant-xy-v0 + 56 HumanoidMaze (state and visual x 4 mazes x 7
    # ids) + online-humanoid-xy-v0 + 14 AntSoccer (arena and medium x 7 ids) + online-antball-v0
    # + 5 Adroit pen (AdroitHandPen[Sparse]-v1, pen-{human,cloned,expert}-v1)
    assert len(nspg.ids()) == 335
    for env_id in nspg.ids():
        spec = gym.spec(f"nspg/{env_id}")
        assert spec.max_episode_steps == expected_max_episode_steps(env_id)
        assert spec.vector_entry_point == "nspg.vector:NspgVectorEnv"


# Gymnasium's checker on every id but the singletask task 2-5 ids of the OGBench families, which
# differ from their task-1 id only in the task index (the registry test above and the Rust
# registry tests still run every id); this keeps the suite inside CI's time.
CHECKED_IDS = [i for i in nspg.ids() if not re.search(r"-singletask-task[2-5]-v0$", i)]


@pytest.mark.parametrize("env_id", CHECKED_IDS)
def test_check_env_passes_without_warnings(env_id):
    visual = env_id.startswith("visual-")
    # Pixel envs render with the fast preset here: a reference frame of an OGBench scene takes 0.3 s.
    env = gym.make(f"nspg/{env_id}", **({"render_quality": "fast"} if visual else {}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
        env.reset(seed=1)
        for a in seeded_actions(env.action_space, 20, 1):  # through the PassiveEnvChecker too
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
    unexpected = [str(w.message) for w in caught if not any(s in str(w.message) for s in ACCEPTED)]
    assert unexpected == []
    assert env.observation_space.dtype == (np.uint8 if visual else np.float64) and env.action_space.dtype == np.float32
    assert env.metadata["render_fps"] == round(1 / env.unwrapped.dt)
    env.close()
    env.close()


@pytest.mark.parametrize("env_id", V5_IDS)
def test_spaces_and_metadata_equal_the_reference(env_id):
    ours, ref = gym.make(f"nspg/{env_id}"), gym.make(env_id)
    assert ours.observation_space == ref.observation_space
    assert ours.action_space == ref.action_space
    assert ours.metadata["render_fps"] == ref.metadata["render_fps"]
    assert ours.spec.max_episode_steps == ref.spec.max_episode_steps
    assert ours.spec.reward_threshold == ref.spec.reward_threshold


class InjectState(gym.Wrapper):
    """The reference env, started from `source`'s post-reset state (the seeds' RNGs differ), fed
    float64 actions (as nspg computes), with Python-float rewards and info values (types differ:
    np.float64/np.float32 in the reference); values are compared exactly."""

    def __init__(self, env, source):
        super().__init__(env)
        self.source = source

    def reset(self, *, seed=None, options=None):
        self.env.reset(seed=seed, options=options)
        u = self.env.unwrapped
        u.set_state(*self.source.unwrapped.state())
        return u._get_obs(), {k: float(v) for k, v in u._get_reset_info().items()}

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(np.asarray(action, dtype=np.float64))
        return obs, float(r), bool(term), bool(trunc), {k: float(v) for k, v in info.items()}


class Record(gym.Wrapper):
    """Records rewards and infos of reset/step."""

    def __init__(self, env):
        super().__init__(env)
        self.log = []

    def reset(self, **kw):
        obs, info = self.env.reset(**kw)
        self.log.append((0.0, info))
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        self.log.append((out[1], out[4]))
        return out


# Ant's ctrl cost sums 8 squares, which NumPy does pairwise and nspg in order: ~1 ulp apart, so
# Ant compares rewards and info values to 1e-12 (everything else, and the other envs, exactly).
INEXACT = {"Ant-v5"}


@pytest.mark.parametrize("env_id", V5_IDS)
def test_check_environments_match_the_reference(env_id):
    ours = Record(gym.make(f"nspg/{env_id}"))
    ref = Record(InjectState(gym.make(env_id), ours))
    exact = env_id not in INEXACT
    # 1100 steps: HalfCheetah/Ant run into the 1000-step TimeLimit, Hopper/Walker2d terminate often.
    check_environments_match(
        ours, ref, num_steps=1100, seed=3, skip_rew=not exact,
        info_comparison="equivalence" if exact else "keys-equivalence",
    )
    assert len(ours.log) == len(ref.log) > 1100
    for (ra, ia), (rb, ib) in zip(ours.log, ref.log, strict=True):
        assert abs(ra - rb) <= 1e-12 and ia.keys() == ib.keys()
        assert all(abs(ia[k] - ib[k]) <= 1e-12 for k in ia)


def test_state_injection_round_trip():
    env = gym.make("nspg/Ant-v5")
    env.reset(seed=0)
    qpos, qvel = env.unwrapped.state()
    env.step(env.action_space.sample())
    env.unwrapped.set_state(qpos, qvel)
    q2, v2 = env.unwrapped.state()
    assert np.array_equal(qpos, q2) and np.array_equal(qvel, v2)
    with pytest.raises(ValueError):
        env.unwrapped.set_state(qpos[:-1], qvel)


def rollout(env, seed, actions):
    out = [env.reset(seed=seed)[0]]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(np.append(obs, r))
        if term or trunc:
            out.append(env.reset()[0])
    return out


@pytest.mark.parametrize("env_id", ["Hopper-v5", "ant-medium-v2"])
def test_seeding_is_deterministic(env_id):
    a, b = gym.make(f"nspg/{env_id}"), gym.make(f"nspg/{env_id}")
    actions = seeded_actions(a.action_space, 200, 0)
    ra, rb = rollout(a, 42, actions), rollout(b, 42, actions)
    assert all(np.array_equal(x, y) for x, y in zip(ra, rb, strict=True))
    # the same env reseeded repeats itself; another seed differs
    assert all(np.array_equal(x, y) for x, y in zip(rollout(a, 42, actions), ra, strict=True))
    assert not np.array_equal(a.reset(seed=43)[0], ra[0])
    # unseeded resets continue the seeded stream reproducibly
    o1 = [a.reset(seed=5)[0], a.reset()[0], a.reset()[0]]
    o2 = [b.reset(seed=5)[0], b.reset()[0], b.reset()[0]]
    assert all(np.array_equal(x, y) for x, y in zip(o1, o2)) and not np.array_equal(o1[1], o1[2])


def test_bad_actions_raise_value_error_naming_the_shape():
    env = gym.make("nspg/Hopper-v5", disable_env_checker=True)
    env.reset(seed=0)
    for bad, shape in [(np.zeros(4), "(4,)"), (np.zeros((2, 3)), "(2, 3)"), (0.5, "()")]:
        with pytest.raises(ValueError, match=r"expected shape \(3,\)") as e:
            env.step(bad)
        assert shape in str(e.value)
    with pytest.raises(ValueError, match="entry 1 is not finite"):
        env.step([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="entry 2"):
        env.step(np.array([0.0, 0.0, np.inf], dtype=np.float32))
    obs, *_ = env.step([0.1, 0.2, 0.3])  # lists and float32 work, nothing moved before
    assert obs.dtype == np.float64


def test_kwargs_reach_rust_and_errors_are_value_errors():
    env = gym.make("nspg/Hopper-v5", healthy_z_range=(0.7, float("inf")), ctrl_cost_weight=0.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(3))
    assert info["reward_ctrl"] == 0.0
    with pytest.raises(ValueError, match="bogus"):
        gym.make("nspg/Hopper-v5", bogus=1)
    # The references draw uniform(-s, s), which NumPy refuses for s < 0; nspg refuses it at make.
    for env_id in ("Hopper-v5", "Ant-v5", "antmaze-umaze-v2"):
        with pytest.raises(ValueError, match="reset_noise_scale.*must be >= 0"):
            gym.make(f"nspg/{env_id}", reset_noise_scale=-1.0)


@pytest.mark.parametrize("env_id", ["Hopper-v5", "cube-single-singletask-task2-v0", "AdroitHandPen-v1"])
def test_pickle_and_deepcopy_make_a_fresh_env_from_the_arguments_as_gymnasiums_do(env_id):
    import copy
    import pickle

    env = gym.make(f"nspg/{env_id}", render_mode="rgb_array", max_episode_steps=7)
    env.reset(seed=1)
    env.step(env.action_space.sample())
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        u = clone.unwrapped
        assert type(u) is type(env.unwrapped) and u.env_id == env_id and u.render_mode == "rgb_array"
        assert clone.spec.max_episode_steps == 7 and clone.observation_space == env.observation_space
        # a fresh env, as Gymnasium's MuJoCo envs unpickle: reset before stepping, then it is the same env
        with pytest.raises(RuntimeError, match="before reset"):
            u.step(env.action_space.sample())
        a, _ = clone.reset(seed=3)
        b, _ = env.reset(seed=3)
        assert np.array_equal(a, b)
        act = seeded_actions(env.action_space, 1, 0)[0]
        assert np.array_equal(clone.step(act)[0], env.step(act)[0])
        assert clone.render().shape == env.render().shape
    # the constructor's keyword arguments travel with the pickle
    light = pickle.loads(pickle.dumps(gym.make("nspg/Hopper-v5", ctrl_cost_weight=0.0))) if env_id == "Hopper-v5" else None
    if light is not None:
        light.reset(seed=0)
        assert light.step(np.ones(3))[4]["reward_ctrl"] == 0.0


def test_render_without_mode_warns_and_rgb_array_is_plumbed():
    env = gym.make("nspg/Hopper-v5", disable_env_checker=True)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    env = gym.make("nspg/Hopper-v5", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (480, 480, 3)
    assert frame.std() > 10  # not a blank image


def test_make_with_module_prefix_in_a_fresh_interpreter():
    code = "import gymnasium as g; e = g.make('nspg:nspg/Hopper-v5'); print(e.reset(seed=0)[0].shape)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(11,)"


def test_bad_render_settings_and_bad_models_are_value_errors_not_render_unavailable(tmp_path):
    for kwargs in [
        {"camera_name": "nope", "render_mode": "rgb_array"},
        {"width": 9000, "render_mode": "rgb_array"},
        {"render_quality": "ultra"},
        {"visual_options": {"999": True}},
        {"max_geom": 2**31 - 1, "render_mode": "rgb_array"},
        {"camera_name": "tr\0ack"},
    ]:
        with pytest.raises(ValueError) as e:
            gym.make("nspg/Hopper-v5", **kwargs)
        assert not isinstance(e.value, nspg.RenderUnavailableError), kwargs
        assert next(iter(kwargs)) in str(e.value), (kwargs, str(e.value))
    model = tmp_path / "slider.xml"
    model.write_text(
        '<mujoco><worldbody><body><joint name="x" type="slide"/><geom size=".1"/></body></worldbody>'
        '<actuator><motor joint="x"/></actuator></mujoco>'
    )
    with pytest.raises(ValueError, match="rootx, rootz, rooty"):
        gym.make("nspg/Hopper-v5", xml_file=str(model))
    with pytest.raises(ValueError, match="rootx, rootz, rooty"):
        gym.make_vec("nspg/Hopper-v5", num_envs=2, vectorization_mode="vector_entry_point", xml_file=str(model))


@pytest.mark.parametrize("released", [False, True])
def test_a_rust_panic_is_a_python_exception_not_an_abort(released):
    from nspg import _core

    with pytest.raises(BaseException) as info:
        _core._panic_for_tests("boom from Rust", released)
    assert type(info.value).__name__ == "PanicException" and "boom from Rust" in str(info.value)
    # The interpreter and the package go on working.
    env = gym.make("nspg/Hopper-v5")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (11,)


def test_a_mujoco_error_is_a_runtime_error_and_leaves_pythons_mujoco_alone(tmp_path):
    import mujoco

    src = (pathlib.Path(__file__).parents[2] / "envs" / "assets" / "hopper.xml").read_text()
    small = tmp_path / "hopper-6k.xml"
    small.write_text(src.replace('<mujoco model="hopper">', '<mujoco model="hopper"><size memory="6K"/>', 1))
    env = gym.make("nspg/Hopper-v5", xml_file=str(small))
    with pytest.raises(RuntimeError, match="MuJoCo error: mj_stackAlloc"):
        env.reset(seed=0)
    # Python's mujoco in the same process still raises its own FatalError.
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    d = mujoco.MjData(m)
    d.pstack = d.narena
    with pytest.raises(mujoco.FatalError, match="mj_stackAlloc"):
        mujoco.mj_forward(m, d)
    ok = gym.make("nspg/Hopper-v5")
    ok.reset(seed=0)
    ok.step(ok.action_space.sample())
