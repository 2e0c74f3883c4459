"""Frames/s of Python's mujoco.Renderer, for `nspg bench render` (run as a subprocess, MUJOCO_GL=egl).

Usage: python render_python.py ENV_ID PRESET SIZE SECONDS
The model is Gymnasium's own for ENV_ID (ogbench's for its ids, rendered from its `front_pixels`
camera as its visual ids are); PRESET "reference" keeps MuJoCo's defaults, "fast" applies
nspg's fast preset (shadowsize 512, offsamples 0, 12 slices x 6 stacks, one quad per plane, scene shadow and reflection
flags off). The camera is Gymnasium's default free camera. Prints one JSON line: {"fps": ...}.
"""
import json
import sys
import time

import gymnasium as gym
import mujoco
import numpy as np

try:
    import ogbench  # noqa: F401  (registers the OGBench ids)
except ImportError:
    ogbench = None


def main() -> None:
    env_id, preset, size, seconds = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    env = gym.make(env_id, width=size, height=size).unwrapped
    env.reset(seed=0)
    og = not hasattr(env, "mujoco_renderer")
    model, data = (env._model, env._data) if og else (env.model, env.data)
    if preset == "fast":
        model.vis.quality.shadowsize = 512
        model.vis.quality.offsamples = 0
        model.vis.quality.numslices = 12  # nspg's FAST_NUMSLICES / FAST_NUMSTACKS
        model.vis.quality.numstacks = 6
        for i in range(model.ngeom):  # one quad per plane, as nspg's fast preset
            if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE:
                model.geom_size[i][2] = max(model.geom_size[i][2], 2 * max(model.geom_size[i][0], model.geom_size[i][1]))
    renderer = mujoco.Renderer(model, size, size, max_geom=1000)
    if preset == "fast":
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    if og:
        return timed(renderer, data, "front_pixels", seconds)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = np.median(data.geom_xpos, axis=0)
    cam.distance = model.stat.extent
    for k, v in getattr(env, "mujoco_renderer").default_cam_config.items():
        if isinstance(v, np.ndarray):
            getattr(cam, k)[:] = v
        else:
            setattr(cam, k, v)
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    timed(renderer, data, cam, seconds)


def timed(renderer, data, cam, seconds):
    """Renders one untimed frame, then as many as `seconds` allow (at least 3); prints the rate."""
    renderer.update_scene(data, cam)
    renderer.render()
    n, t0 = 0, time.perf_counter()
    while n < 3 or time.perf_counter() - t0 < seconds:
        renderer.update_scene(data, cam)
        renderer.render()
        n += 1
    print(json.dumps({"fps": n / (time.perf_counter() - t0)}))


if __name__ == "__main__":
    main()
