"""nspg's own MJCF files compile to exactly the arrays of the Gymnasium reference models."""
import pathlib

import gymnasium.envs.mujoco as gm
import mujoco
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
REF = pathlib.Path(gm.__file__).parent / "assets"
PAIRS = [
    ("half_cheetah.xml", "half_cheetah.xml"),
    ("hopper.xml", "hopper.xml"),
    ("walker2d.xml", "walker2d_v5.xml"),
    ("ant.xml", "ant.xml"),
]


def model_arrays(m):
    out = {}
    for name in dir(m):
        if name.startswith("_"):
            continue
        try:
            v = getattr(m, name)
        except Exception:
            continue
        if isinstance(v, np.ndarray) or isinstance(v, (int, float)):
            out[name] = v
    return out


def assert_same_model(a, b):
    xa, xb = model_arrays(a), model_arrays(b)
    assert xa.keys() == xb.keys()
    differ = [k for k in xa if not np.array_equal(np.asarray(xa[k]), np.asarray(xb[k]), equal_nan=True)]
    assert not differ, f"compiled fields differ: {differ}"
    assert len(xa) > 300


@pytest.mark.parametrize("ours,theirs", PAIRS)
def test_compiled_model_identical(ours, theirs):
    assert_same_model(mujoco.MjModel.from_xml_path(str(ROOT / "envs" / "assets" / ours)),
                      mujoco.MjModel.from_xml_path(str(REF / theirs)))


def test_walker_v2_friction_edit_equals_gyms_walker2d_xml():
    """The D4RL v2 walker is our model with the right foot's first friction set to 0.9."""
    m = mujoco.MjModel.from_xml_path(str(ROOT / "envs" / "assets" / "walker2d.xml"))
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "foot_geom")
    m.geom_friction[foot][0] = 0.9
    assert_same_model(m, mujoco.MjModel.from_xml_path(str(REF / "walker2d.xml")))
