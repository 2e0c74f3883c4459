"""Shared fixtures for the Python-side tests: where the nspg binary is, and running it."""
import os
import pathlib
import subprocess

import pytest

# The rendering parity tests compare against Python's EGL renderer; mujoco picks its GL backend
# when first imported, so this must be set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = pathlib.Path(__file__).resolve().parent.parent


def nspg_bin() -> pathlib.Path:
    """The nspg binary: $NSPG_BIN, else target/release/nspg (built by ci/test.sh)."""
    path = pathlib.Path(os.environ.get("NSPG_BIN", ROOT / "target" / "release" / "nspg"))
    if not path.is_file():
        pytest.fail(f"nspg binary not found at {path}; build it with `cargo build --release -p nspg-cli`")
    return path


def run_nspg(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the nspg binary with args and returns the finished process."""
    proc = subprocess.run([str(nspg_bin()), *args], capture_output=True, text=True, cwd=ROOT)
    if check and proc.returncode != 0:
        raise AssertionError(f"nspg {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr}")
    return proc
