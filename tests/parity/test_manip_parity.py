"""OGBench cube and puzzle envs step by step against ogbench 1.2.2, by state injection (envs.md §5.11).

Two checks, both from nspg's full state (`nspg rollout`'s `init/*`, and with `--full-state` its
`state/*` after every step: qpos, qvel, qacc_warmstart, the last substep's qpos/qvel, mocap,
cfrc_ext, task, success, step counter). Seeded resets cannot be compared: ogbench's stabilising
steps draw unseeded actions (trap 5).

- Re-synced (`test_resynced_steps_match_ogbench`, the exactness check): before every step the
  reference is put in nspg's state of that step, so each step's error is that step's alone. The
  cube envs stay within 1e-13 on every step. A puzzle step where the gripper meets a button is
  chaotic: the contact set and the solver's iteration count change with the last bit of a control,
  so such a step may differ by up to what a one-ulp change of the reference's own state, action
  or control gives (measured each time; about a tenth of the puzzle steps).
- Open loop (`test_open_loop_matches_ogbench`, a drift report): both run the same float64
  actions from the same start. numpy's `arctan2` on this CPU (AVX-512 SIMD) differs from libm's
  in the last bit for about 8% of arguments, and the controller's 6×6 products run through
  OpenBLAS; both feed the effector yaw and the IK target every step, so the runs start to differ
  at 1e-16 and drift apart once contacts amplify it (puzzles at the first button contact, the
  cubes later or never within 200 steps, depending on the seed). The first
  `OPEN_LOOP_EXACT_STEPS` steps are asserted within 1e-6 with identical rewards and flags, and the
  growth of the error over the whole run is printed.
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
    ("cube-triple-v0", 4),
    ("cube-quadruple-singletask-v0", None),
    ("cube-octuple-v0", 2),
    ("puzzle-4x5-v0", 3),
    ("puzzle-4x6-singletask-v0", None),
    ("scene-v0", 3),
    ("scene-singletask-v0", None),
    ("scene-singletask-task4-v0", None),
]
FAMILIES = ["cube-single", "cube-double", "cube-triple", "cube-quadruple", "cube-octuple", "scene", "puzzle-3x3", "puzzle-4x4", "puzzle-4x5", "puzzle-4x6"]
STEPS = 200
# The one-step bound of the re-synced check (the reference restarted from nspg's state each step).
RESYNC_TOL = 1e-9
# Steps before the first contact of the open-loop cases (see the module docstring).
OPEN_LOOP_EXACT_STEPS = 20


def time_limit(env):
    w = env
    while not isinstance(w, gym.wrappers.TimeLimit):
        w = w.env
    return w


def inject(env, init):
    """Puts the reference in nspg's full state. A state taken after a step has its derived
    quantities (effector pose, ...) from that step's last substep, so the reference replays that
    substep (one `mj_step` from `substep_*` with the step's `ctrl`) and then takes the stepped
    qpos/qvel, as `Env::set_full_state` does."""
    u = env.unwrapped
    d, m = u._data, u._model
    stale = "substep_qpos" in init and not (
        np.array_equal(init["substep_qpos"], init["qpos"]) and np.array_equal(init["substep_qvel"], init["qvel"])
    )
    if "mocap_pos" in init:
        d.mocap_pos[:] = init["mocap_pos"]
        d.mocap_quat[:] = init["mocap_quat"]
    if "ctrl" in init:
        d.ctrl[:] = init["ctrl"]
    if stale:
        d.qpos[:] = init["substep_qpos"]
        d.qvel[:] = init["substep_qvel"]
        d.qacc_warmstart[:] = init["substep_qacc_warmstart"]
        d.time = float(init["substep_time"])
        mujoco.mj_step(m, d)
    d.qpos[:] = init["qpos"]
    d.qvel[:] = init["qvel"]
    if "button_states" in init:
        u._cur_button_states = init["button_states"].astype(np.int64).copy()
        u._target_button_states = init["target_button_states"].astype(np.int64).copy()
        u._target_button = int(init["target_button"])
        if "target_drawer_pos" in init:  # scene: the fixtures' targets and the sub-task
            u._target_drawer_pos = init["target_drawer_pos"].item()
            u._model.site("drawer_handle_center_target").pos[1] = u._target_drawer_pos
            u._target_window_pos = init["target_window_pos"].item()
            u._model.site("window_handle_center_target").pos[0] = u._target_window_pos
            u._target_task = ["cube", "button", "drawer", "window"][int(init["target_task"].item())]
        u._apply_button_states()
    if not stale:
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


# Small actions (×0.01) reach the first contact much later; one case per kind of scene is
# enough for that (the re-synced test below is the exactness check of every case).
SMALL_ACTIONS = {"cube-single-v0", "puzzle-3x3-v0", "scene-v0"}
OPEN_LOOP = [(e, t, 1.0) for e, t in CASES] + [(e, t, 0.01) for e, t in CASES if e in SMALL_ACTIONS]


@pytest.mark.parametrize("env_id,task,scale", OPEN_LOOP)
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
    checked = min(OPEN_LOOP_EXACT_STEPS + 1, len(errs))
    worst = max(errs[:checked])
    assert worst <= 1e-6, f"{env_id} x{scale}: max |Δobs| {worst:.2e} over {checked - 1} steps (growth {growth})"


@pytest.mark.parametrize("family", FAMILIES)
def test_task_tables_and_defaults_match_ogbench(family, tmp_path):
    """Every evaluation task's goal (mocap targets, target buttons) equals ogbench's exactly, its
    start is ogbench's (cubes within the reset's ±1 cm jitter), and `-singletask-v0` means
    ogbench's default task (2, or 4 for puzzle-3x3 and 4x4)."""
    np.save(tmp_path / "a.npy", np.zeros((1, 5)))
    ref = gym.make(f"{family}-singletask-v0", disable_env_checker=True)
    ref.reset(seed=0)
    u = ref.unwrapped
    assert time_limit(ref)._max_episode_steps == int(gym.spec(f"{family}-v0").max_episode_steps)
    for task in [None, 1, 2, 3, 4, 5]:
        env_id = f"{family}-singletask-v0" if task is None else f"{family}-singletask-task{task}-v0"
        out = tmp_path / f"t{task}.npz"
        subprocess.run([NSPG, "rollout", "--env", env_id, "--actions", str(tmp_path / "a.npy"), "--out", str(out)], check=True, capture_output=True)
        t = np.load(out)
        want = task if task is not None else u._reward_task_id
        assert int(t["init/task_id"]) == want, f"{env_id}: task {int(t['init/task_id'])}, ogbench's default is {want}"
        info = u.task_infos[want - 1]
        if family.startswith("cube"):
            for i in range(u._num_cubes):
                m = u._cube_target_mocap_ids[i]
                assert np.array_equal(t["init/mocap_pos"][m], info["goal_xyzs"][i]), f"{env_id}: cube {i} goal"
                a = u._model.joint(f"object_joint_{i}").qposadr[0]
                d = np.abs(t["init/qpos"][a : a + 3] - info["init_xyzs"][i])
                assert d[:2].max() <= 0.0101 and d[2] <= 0.01, f"{env_id}: cube {i} starts at {t['init/qpos'][a : a + 3]}, not {info['init_xyzs'][i]}"
        elif family == "scene":
            init, goal = info["init"], info["goal"]
            m = u._cube_target_mocap_ids[0]
            assert np.array_equal(t["init/mocap_pos"][m], goal["block_xyzs"][0]), f"{env_id}: cube goal"
            a = u._model.joint("object_joint_0").qposadr[0]
            d = np.abs(t["init/qpos"][a : a + 3] - init["block_xyzs"][0])
            assert d[:2].max() <= 0.0101 and d[2] <= 0.01, f"{env_id}: the cube starts at {t['init/qpos'][a : a + 3]}"
            assert np.array_equal(t["init/button_states"], init["button_states"]), env_id
            assert np.array_equal(t["init/target_button_states"], goal["button_states"]), env_id
            assert t["init/target_drawer_pos"].item() == goal["drawer_pos"] and t["init/target_window_pos"].item() == goal["window_pos"], env_id
            for joint, lo, hi in [("drawer_slide", -0.16, 0.0), ("window_slide", 0.0, 0.2)]:
                q = t["init/qpos"][u._model.joint(joint).qposadr[0]]
                want = init["drawer_pos" if joint == "drawer_slide" else "window_pos"]
                assert lo <= q <= hi and abs(q - want) <= 0.0101, f"{env_id}: {joint} starts at {q}, not {want} ± 0.01"
        else:
            assert np.array_equal(t["init/button_states"], info["init_button_states"]), env_id
            assert np.array_equal(t["init/target_button_states"], info["goal_button_states"]), env_id


def last_bit_sensitivity(env, state, action, obs):
    """How far the reference's own step moves when its state, the action or one actuator's
    control moves by one ulp (to the next float up or down): the spread that contact chaos gives
    a step from last-bit differences alone. nspg's come from the controller (numpy's SIMD
    `arctan2` and OpenBLAS's 6×6 products against libm and plain loops), which ends in `ctrl`."""
    worst = 0.0
    for key in ["qpos", "qvel", "action"]:
        for sign in [np.inf, -np.inf]:
            moved, act = dict(state), action
            if key == "action":
                act = np.nextafter(action, sign)
            else:
                moved[key] = np.nextafter(state[key], sign)
            inject(env, moved)
            worst = max(worst, float(np.abs(env.step(act)[0] - obs).max()))
    step = mujoco.mj_step
    try:
        for j in range(env.unwrapped._model.nu):
            for sign in [np.inf, -np.inf]:
                calls = [0]

                def nudged(m, d, *args, **kwargs):
                    if calls[0] == 0:
                        d.ctrl[j] = np.nextafter(d.ctrl[j], sign)
                    calls[0] += 1
                    return step(m, d, *args, **kwargs)

                inject(env, state)
                mujoco.mj_step = nudged
                try:
                    worst = max(worst, float(np.abs(env.step(action)[0] - obs).max()))
                finally:
                    mujoco.mj_step = step
    finally:
        mujoco.mj_step = step
    return worst


@pytest.mark.parametrize("env_id,task", CASES)
def test_resynced_steps_match_ogbench(env_id, task, tmp_path):
    """Contact chaos cannot hide a bug here: before every step the reference is put in nspg's full
    state of that step (`nspg rollout --full-state`), so each step's error is that step's own.
    A step's observation is within RESYNC_TOL, and its reward, success and flags identical;
    where it is not within RESYNC_TOL, the reference itself must be that chaotic there: moving
    its state, the action or a control by one ulp moves its own step by at least a tenth of the error (the
    gripper meeting a button: the contact set and solver iterations change; the test prints each
    such step), and at most a quarter of the steps may be such steps."""
    actions = np.random.default_rng(11).uniform(-1, 1, (STEPS, 5))
    np.save(tmp_path / "a.npy", actions)
    cmd = [NSPG, "rollout", "--env", env_id, "--seed", "3", "--actions", str(tmp_path / "a.npy"), "--out", str(tmp_path / "t.npz"), "--full-state"]
    if task is not None:
        cmd += ["--reset-options", f'{{"task_id": {task}}}']
    subprocess.run(cmd, check=True, capture_output=True)
    t = np.load(tmp_path / "t.npz")
    keys = [k[5:] for k in t.files if k.startswith("init/")]
    assert sorted(keys) == sorted(k[6:] for k in t.files if k.startswith("state/")), "state/ and init/ keys differ"
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=0, options={"task_id": task} if task else None)
    n = len(t["reward"])
    assert n == STEPS or bool(t["terminated"][-1]) or bool(t["truncated"][-1])
    worst, chaotic = (0.0, -1), []
    for i in range(n):
        state = {k: t[f"init/{k}"] for k in keys} if i == 0 else {k: t[f"state/{k}"][i - 1] for k in keys}
        inject(env, state)
        obs, r, term, trunc, info = env.step(actions[i])
        err = float(np.abs(obs - t["obs"][i + 1]).max())
        if err > RESYNC_TOL:
            spread = last_bit_sensitivity(env, state, actions[i], obs)
            assert err <= 10 * spread, f"{env_id} step {i}: one-step |Δobs| {err:.2e}, but an ulp moves ogbench's step by {spread:.1e} only"
            chaotic.append(f"{i} ({err:.0e}, ulp spread {spread:.0e})")
            continue
        worst = max(worst, (err, i))
        assert r == t["reward"][i], f"{env_id} step {i}: reward {r} vs {t['reward'][i]}"
        assert (term, trunc) == (bool(t["terminated"][i]), bool(t["truncated"][i])), f"{env_id} step {i}"
        assert bool(info["success"]) == bool(t["info/success"][i]), f"{env_id} step {i}"
    print(f"{env_id}: worst one-step |Δobs| {worst[0]:.1e} (step {worst[1]}) over {n} re-synced steps; chaotic steps: {', '.join(chaotic) or 'none'}")
    assert len(chaotic) <= n // 4, f"{env_id}: {len(chaotic)} of {n} steps beyond {RESYNC_TOL}: {chaotic}"
