"""The package exports a sorted ``__all__`` whose names all import, and the library never imports rclpy."""

from __future__ import annotations

import subprocess
import sys

import kd_mujoco_bridge


def test_all_is_sorted_and_importable() -> None:
    assert kd_mujoco_bridge.__all__ == sorted(kd_mujoco_bridge.__all__)
    for name in kd_mujoco_bridge.__all__:
        assert getattr(kd_mujoco_bridge, name) is not None


def test_library_does_not_import_rclpy() -> None:
    code = "import sys, kd_mujoco_bridge; print('rclpy' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == "False"
