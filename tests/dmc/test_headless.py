"""``import rc_envs`` on a headless Linux machine picks EGL before dm_control looks for a display."""

import os
import subprocess
import sys

import pytest

CHILD = (
    "import os, rc_envs, gymnasium as gym; "
    "gym.make('rc_envs/cartpole-swingup-v0').reset(seed=0); "
    "print(os.environ.get('MUJOCO_GL'), os.environ.get('PYOPENGL_PLATFORM'))"
)


def run_child(**environ: str) -> subprocess.CompletedProcess:
    """Run ``CHILD`` with MUJOCO_GL, PYOPENGL_PLATFORM and the displays cleared, then ``environ``."""
    env = dict(os.environ)
    for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(name, None)  # tests/conftest.py and the Makefile set the first two
    env.update(environ)
    return subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the default is Linux-only")
def test_no_display_defaults_to_egl_without_a_glfw_warning():
    child = run_child()
    assert "DISPLAY" not in child.stderr, child.stderr
    assert child.stdout.split() == ["egl", "egl"]


def test_explicit_backend_and_displays_are_respected():
    assert run_child(MUJOCO_GL="disable").stdout.split() == ["disable", "None"]
    # With a display, dm_control chooses its backend itself (MUJOCO_GL stays unset).
    assert run_child(DISPLAY=":99").stdout.split()[0] == "None"
