"""OGBench's play-data generation loop (envs.md §5.8, `generate_manipspace.py --dataset_type=play`), timed, for
`nspg bench play`: ogbench 1.2.2's env in data-collection mode and its plan oracles, arrays collected as the
generator does (observations, actions, terminals, qpos, qvel, button_states) and saved with np.savez_compressed.

Usage: python ogbench_play.py ENV_NAME EPISODES EPISODE_STEPS OUT.npz  → prints {"steps_per_s": ...}.
"""
import json
import sys
import time

import gymnasium
import numpy as np
import ogbench  # noqa: F401  (registers the envs)
from ogbench.manipspace.oracles.plan.button_plan import ButtonPlanOracle
from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle
from ogbench.manipspace.oracles.plan.drawer_plan import DrawerPlanOracle
from ogbench.manipspace.oracles.plan.window_plan import WindowPlanOracle

env_name, episodes, steps, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
env = gymnasium.make(env_name, terminate_at_goal=False, mode="data_collection", max_episode_steps=steps)
puzzle, scene = "puzzle" in env_name, "scene" in env_name
buttons = puzzle or scene
# generate_manipspace.py's agents, picked by info["privileged/target_task"].
if puzzle:
    agents = {"button": ButtonPlanOracle(env=env, gripper_always_closed=True)}
elif scene:
    agents = {"cube": CubePlanOracle(env=env), "button": ButtonPlanOracle(env=env), "drawer": DrawerPlanOracle(env=env),
              "window": WindowPlanOracle(env=env)}
else:
    agents = {"cube": CubePlanOracle(env=env)}
data = {k: [] for k in ["observations", "actions", "terminals", "qpos", "qvel"] + (["button_states"] if buttons else [])}
t0 = time.perf_counter()
for _ in range(episodes):
    ob, info = env.reset()
    p_stack = np.random.uniform(0.0, 0.25) if "double" in env_name else 0.0
    oracle = agents[info["privileged/target_task"]]
    oracle.reset(ob, info)
    done = False
    while not done:
        action = np.clip(oracle.select_action(ob, info), -1, 1)
        next_ob, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        if oracle.done and not done:
            agent_ob, agent_info = env.unwrapped.set_new_target(p_stack=p_stack)
            oracle = agents[agent_info["privileged/target_task"]]
            oracle.reset(agent_ob, agent_info)
        data["observations"].append(ob)
        data["actions"].append(action)
        data["terminals"].append(done)
        data["qpos"].append(info["prev_qpos"])
        data["qvel"].append(info["prev_qvel"])
        if buttons:
            data["button_states"].append(info["prev_button_states"])
        ob = next_ob
dtypes = {"observations": np.float32, "actions": np.float32, "terminals": bool, "qpos": np.float32, "qvel": np.float32,
          "button_states": np.int64}
np.savez_compressed(out, **{k: np.array(v, dtype=dtypes[k]) for k, v in data.items()})
dt = time.perf_counter() - t0
print(json.dumps({"steps_per_s": episodes * steps / dt, "rows": len(data["terminals"])}))
