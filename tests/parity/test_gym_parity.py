"""Step-by-step parity of nspg's locomotion envs with Gymnasium 1.4.0 on mujoco 3.17.0.

EnvPool's method: reset nspg (its own reset noise), inject nspg's post-reset state into the
Gymnasium env, then step both with identical float64 actions (including actions outside
[-1, 1]) and compare everything. nspg is driven from outside through `nspg rollout`.
"""
import json

import gymnasium as gym
import numpy as np
import pytest

from conftest import run_nspg

OBS_TOL = 1e-9
REWARD_TOL = 1e-6
INFO_TOL = 1e-9
EPISODES = 5
MAX_STEPS = 1000


def actions_for(seed: int, n: int, dim: int, scale: float = 1.0) -> np.ndarray:
    """Seeded float64 actions in scale * [-1.6, 1.6] (at scale 1, 37 % of entries outside [-1, 1])."""
    rng = np.random.default_rng(seed)
    return scale * rng.uniform(-1.6, 1.6, size=(n, dim)).astype(np.float64)


# Per-episode action scales: large ones test clamping, small ones keep the walkers up for long
# episodes (up to the 1000-step limit).
EPISODE_SCALES = [1.0, 0.6, 0.2, 0.1, 0.03]


def nspg_rollout(tmp_path, env_id, kwargs, seed, actions, init_state=None):
    a_path = tmp_path / f"a{seed}.npy"
    out = tmp_path / f"t{seed}.npz"
    np.save(a_path, actions)
    args = ["rollout", "--env", env_id, "--kwargs", json.dumps(kwargs), "--seed", str(seed),
            "--actions", str(a_path), "--out", str(out)]
    if init_state is not None:
        s_path = tmp_path / f"s{seed}.npz"
        np.savez(s_path, qpos=init_state[0], qvel=init_state[1])
        args += ["--init-state", str(s_path)]
    run_nspg(*args)
    with np.load(out) as f:
        return {k: f[k] for k in f.files}


def compare_episode(ref_env, traj, actions, *, ref_action=lambda a: a, obs_slice=slice(None),
                    info_keys=None, check_info_key_set=True, check_reset_info=True):
    """Injects traj's reset state into ref_env, steps it with the same actions, compares."""
    ref = ref_env.unwrapped
    ref_env.reset(seed=0)
    ref.set_state(traj["qpos"][0], traj["qvel"][0])
    obs0 = ref._get_obs()
    np.testing.assert_allclose(traj["obs"][0][obs_slice], obs0, rtol=0, atol=OBS_TOL)
    for k, v in (ref._get_reset_info().items() if check_reset_info else ()):
        if f"reset_info/{k}" in traj:
            assert abs(traj[f"reset_info/{k}"][0] - v) <= INFO_TOL, f"reset info {k}"
        elif check_info_key_set:
            raise AssertionError(f"nspg's reset info lacks '{k}'")
    ours_info = sorted(k[len("info/"):] for k in traj if k.startswith("info/"))
    steps = len(traj["reward"])
    assert steps >= 1
    for t in range(steps):
        obs, reward, terminated, truncated, info = ref_env.step(ref_action(actions[t]))
        d_obs = np.max(np.abs(traj["obs"][t + 1][obs_slice] - obs))
        assert d_obs <= OBS_TOL, f"step {t}: max |dobs| = {d_obs}"
        assert abs(traj["reward"][t] - reward) <= REWARD_TOL, f"step {t}: reward {traj['reward'][t]} vs {reward}"
        assert bool(traj["terminated"][t]) == terminated, f"step {t}: terminated"
        assert bool(traj["truncated"][t]) == truncated, f"step {t}: truncated"
        keys = info_keys if info_keys is not None else sorted(info)
        if check_info_key_set:
            assert ours_info == sorted(info), f"info keys differ: {ours_info} vs {sorted(info)}"
        for k in keys:
            assert abs(traj[f"info/{k}"][t] - info[k]) <= INFO_TOL, f"step {t}: info[{k}]"
        if terminated or truncated:
            break
    # nspg stopped exactly where the reference episode ended (or ran out of actions).
    assert t == steps - 1
    return steps


V5_CASES = [
    ("HalfCheetah-v5", {}),
    ("Hopper-v5", {}),
    ("Walker2d-v5", {}),
    ("Ant-v5", {}),
]
VARIANT_CASES = [
    ("Hopper-v5", {"terminate_when_unhealthy": False}),
    ("Walker2d-v5", {"terminate_when_unhealthy": False, "exclude_current_positions_from_observation": False}),
    ("Ant-v5", {"exclude_current_positions_from_observation": False, "terminate_when_unhealthy": False}),
    ("Ant-v5", {"include_cfrc_ext_in_observation": False, "main_body": "torso", "ctrl_cost_weight": 0.1}),
    ("HalfCheetah-v5", {"exclude_current_positions_from_observation": False, "forward_reward_weight": 2.0}),
]


@pytest.mark.parametrize("env_id,kwargs", V5_CASES)
def test_v5_parity(tmp_path, env_id, kwargs):
    ref_env = gym.make(env_id, **kwargs)
    dim = ref_env.action_space.shape[0]
    total = 0
    for ep in range(EPISODES):
        actions = actions_for(1000 + ep, MAX_STEPS, dim, EPISODE_SCALES[ep])
        traj = nspg_rollout(tmp_path, env_id, kwargs, ep, actions)
        total += compare_episode(ref_env, traj, actions)
    assert total >= 100, f"only {total} steps compared"


@pytest.mark.parametrize("env_id,kwargs", VARIANT_CASES)
def test_v5_kwarg_variants_parity(tmp_path, env_id, kwargs):
    ref_env = gym.make(env_id, **kwargs)
    dim = ref_env.action_space.shape[0]
    for ep in range(2):
        actions = actions_for(2000 + ep, 300, dim)
        traj = nspg_rollout(tmp_path, env_id, kwargs, ep, actions)
        compare_episode(ref_env, traj, actions)


def test_full_length_episode_truncates_at_1000(tmp_path):
    """HalfCheetah never terminates: both must truncate at step 1000 together."""
    ref_env = gym.make("HalfCheetah-v5")
    actions = actions_for(7, 1200, 6)
    traj = nspg_rollout(tmp_path, "HalfCheetah-v5", {}, 3, actions)
    assert len(traj["reward"]) == 1000 and traj["truncated"][-1] and not traj["truncated"][:-1].any()
    compare_episode(ref_env, traj, actions)


def d4rl_clip(a):
    """D4RL's NormalizedBoxEnv for lb=-1, ub=1, in its arithmetic."""
    return np.clip(-1.0 + (a + 1.0) * 0.5 * 2.0, -1.0, 1.0)


# The gym-v2 dynamics that D4RL used coincide with Gymnasium's v4 classes on these points:
# v4 pays the alive bonus on the terminal step (as v2), Walker2d-v4 uses gym's walker2d.xml
# (right foot friction 0.9), and Ant-v4 without contact forces observes qpos[2:] ++ qvel
# (v2's cfrc_ext rows are all zero without mj_rnePostConstraint, so they add no cost).
D4RL_CASES = [
    ("halfcheetah-medium-v2", "HalfCheetah-v4", {}, slice(None), ["reward_ctrl", "reward_run"]),
    ("hopper-medium-v2", "Hopper-v4", {}, slice(None), []),
    ("walker2d-medium-v2", "Walker2d-v4", {}, slice(None), []),
    ("ant-medium-v2", "Ant-v4", {"use_contact_forces": False}, slice(0, 27), ["reward_forward", "reward_survive"]),
]


@pytest.mark.parametrize("ours,ref_id,ref_kwargs,obs_slice,info_keys", D4RL_CASES)
def test_d4rl_v2_parity_against_gymnasium_v4(tmp_path, ours, ref_id, ref_kwargs, obs_slice, info_keys):
    ref_env = gym.make(ref_id, **ref_kwargs)
    dim = ref_env.action_space.shape[0]
    for ep in range(3):
        actions = actions_for(3000 + ep, 400, dim)
        traj = nspg_rollout(tmp_path, ours, {}, ep, actions)
        compare_episode(ref_env, traj, actions, ref_action=d4rl_clip, obs_slice=obs_slice,
                        info_keys=info_keys, check_info_key_set=False)
        if ours.startswith("ant"):
            assert np.all(traj["obs"][:, 27:] == 0.0), "D4RL ant-v2 contact rows are zero"


def test_init_state_replay(tmp_path):
    """--init-state starts from a given state instead of the seeded reset noise."""
    ref_env = gym.make("Walker2d-v5")
    ref_env.reset(seed=5)
    qpos = ref_env.unwrapped.data.qpos.copy()
    qvel = ref_env.unwrapped.data.qvel.copy()
    actions = actions_for(11, 200, 6)
    traj = nspg_rollout(tmp_path, "Walker2d-v5", {}, 0, actions, init_state=(qpos, qvel))
    np.testing.assert_array_equal(traj["qpos"][0], qpos)
    np.testing.assert_array_equal(traj["qvel"][0], qvel)
    # Reset info describes the seeded reset, which --init-state replaces: nspg leaves it out.
    assert not any(k.startswith("reset_info/") for k in traj)
    compare_episode(ref_env, traj, actions, check_reset_info=False)
