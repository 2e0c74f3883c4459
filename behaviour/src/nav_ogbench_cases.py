# Makes nav_ogbench_cases.in (the expected subgoals of envs/src/maze/nav.rs's subgoals_match_ogbench test)
# with ogbench 1.2.2's own get_oracle_subgoal:  .venv/bin/python envs/src/maze/nav_ogbench_cases.py > envs/src/maze/nav_ogbench_cases.in
import numpy as np, gymnasium, ogbench  # noqa: F401  (ogbench registers its envs)
rng = np.random.default_rng(3)
out = []
for name, rust in [("antmaze-medium-v0", "Maze::Medium"), ("antmaze-large-v0", "Maze::Large")]:
    env = gymnasium.make(name).unwrapped
    m = env.maze_map
    free = [(i, j) for i in range(m.shape[0]) for j in range(m.shape[1]) if m[i, j] == 0]
    for _ in range(30):
        a = free[rng.integers(len(free))]; b = free[rng.integers(len(free))]
        s = np.array(env.ij_to_xy(a)) + rng.uniform(-1.9, 1.9, 2)
        g = np.array(env.ij_to_xy(b)) + rng.uniform(-1.9, 1.9, 2)
        sub = env.get_oracle_subgoal(s, g)[0]
        f = lambda v: "[%r, %r]" % (float(v[0]), float(v[1]))
        out.append("(%s, %s, %s, %s)" % (rust, f(s), f(g), f(sub)))
print("[\n" + ",\n".join(out) + "\n]")
