"""OGBench cube and puzzle envs step by step against ogbench 1.2.2, by state injection (envs.md §5.11).

nspg's post-reset full state (`init/*` of `nspg rollout`: qpos, qvel, qacc_warmstart, mocap,
cfrc_ext, task, success, step counter) is injected into a fresh ogbench env, then both run the
same float64 actions open loop. Seeded resets cannot be compared: ogbench's stabilising steps
draw unseeded actions (trap 5).

Tolerance: numpy's `arctan2` on this CPU (AVX-512 SIMD) differs from libm's in the last bit for
about 8% of arguments, and the controller's 6×6 products run through OpenBLAS; both feed the
effector yaw and the IK target every step, so the trajectories start to differ at 1e-16.
Observations are compared within 1e-6 (the issue's bound), rewards, success, terminated and
truncated exactly while they are, and the test prints the error's growth per 50 steps.

Cube envs hold 1e-6 over all 200 steps (1.8e-7 with random actions, 4e-14 with actions ×0.01).
Puzzles hold it until the gripper pushes a button: contact with a button's spring-loaded slide
turns the 1e-12 difference into 1e-2 within one step (seen at steps 43, 54 and 63 of the cases
below; the Newton solver's stopping test at tolerance 1e-8 changes its iteration count, and the
contact set follows), after which the two open-loop runs press different buttons. So puzzles
are checked over the first `PUZZLE_EXACT_STEPS` steps, and the whole run is printed.
"""
import os
import subprocess

import gymnasium as gym
import mujoco
import numpy as np
import ogbench  # noqa: F401
import pytest

NSPG = os.environ.get("NSPG_BIN", "target/release/nspg")
CASES = [
    ("cube-single-v0", 1),
    ("cube-double-v0", 3),
    ("cube-single-singletask-task1-v0", None),
    ("cube-double-singletask-v0", None),
    ("puzzle-3x3-v0", 2),
    ("puzzle-4x4-v0", 5),
    ("puzzle-3x3-singletask-task1-v0", None),
    ("puzzle-4x4-singletask-v0", None),
]
STEPS = 200
# Steps before the first button contact of the random-action cases (see the module docstring).
PUZZLE_EXACT_STEPS = 40


def time_limit(env):
    w = env
    while not isinstance(w, gym.wrappers.TimeLimit):
        w = w.env
    return w


def inject(env, init):
    u = env.unwrapped
    d, m = u._data, u._model
    d.qpos[:] = init["qpos"]
    d.qvel[:] = init["qvel"]
    if "mocap_pos" in init:
        d.mocap_pos[:] = init["mocap_pos"]
        d.mocap_quat[:] = init["mocap_quat"]
    if "button_states" in init:
        u._cur_button_states = init["button_states"].astype(np.int64).copy()
        u._target_button_states = init["target_button_states"].astype(np.int64).copy()
        u._target_button = int(init["target_button"])
        u._apply_button_states()
    mujoco.mj_forward(m, d)
    d.qacc_warmstart[:] = init["qacc_warmstart"]
    d.cfrc_ext[:] = init["cfrc_ext"]
    task = int(init["task_id"])
    if task > 0:
        u.cur_task_id = task
        u.cur_task_info = u.task_infos[task - 1]
    u._success = bool(init["success"])
    if "target_block" in init:
        u._target_block = int(init["target_block"])
    time_limit(env)._elapsed_steps = int(init["elapsed_steps"])


@pytest.mark.parametrize("env_id,task", CASES)
@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_open_loop_matches_ogbench(env_id, task, scale, tmp_path):
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1, 1, (STEPS, 5)) * scale
    np.save(tmp_path / "a.npy", actions)
    cmd = [NSPG, "rollout", "--env", env_id, "--seed", "5", "--actions", str(tmp_path / "a.npy"), "--out", str(tmp_path / "t.npz")]
    if task is not None:
        cmd += ["--reset-options", f'{{"task_id": {task}}}']
    subprocess.run(cmd, check=True, capture_output=True)
    t = np.load(tmp_path / "t.npz")
    init = {k[5:]: t[k] for k in t.files if k.startswith("init/")}
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=0, options={"task_id": task} if task else None)
    inject(env, init)
    u = env.unwrapped
    obs = u.compute_observation()
    errs = [float(np.abs(obs - t["obs"][0]).max())]
    n = len(t["reward"])
    for i in range(n):
        obs, r, term, trunc, info = env.step(actions[i])
        errs.append(float(np.abs(obs - t["obs"][i + 1]).max()))
        if max(errs) > 1e-6:
            continue
        assert r == t["reward"][i], f"step {i}: reward {r} vs {t['reward'][i]}"
        assert (term, trunc) == (bool(t["terminated"][i]), bool(t["truncated"][i])), f"step {i}"
        assert bool(info["success"]) == bool(t["info/success"][i]), f"step {i}"
        if term or trunc or bool(t["terminated"][i]) or bool(t["truncated"][i]):
            break
    growth = ", ".join(f"{k}: {max(errs[: k + 1]):.1e}" for k in range(0, len(errs), 50))
    print(f"{env_id} x{scale}: max |Δobs| by step {growth}; final {max(errs):.2e} over {n} steps")
    assert n == STEPS or bool(t["terminated"][-1]) or bool(t["truncated"][-1])
    checked = PUZZLE_EXACT_STEPS + 1 if env_id.startswith("puzzle") else len(errs)
    worst = max(errs[:checked])
    assert worst <= 1e-6, f"{env_id} x{scale}: max |Δobs| {worst:.2e} over {checked - 1} steps (growth {growth})"
