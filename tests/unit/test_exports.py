"""Every name in a package's ``__all__`` imports, and ``__all__`` is sorted."""

from __future__ import annotations

import importlib

import pytest

PACKAGES = [
    "kd_core",
    "kd_core.robots",
    "kd_planner.dynamics",
    "kd_planner.kinematics",
    "kd_planner.contacts",
    "kd_feedback.gains",
    "kd_feedback.hid",
    "kd_mujoco_bridge",
]


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_import_and_are_sorted(name: str) -> None:
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:
            pytest.skip(f"{name} not written yet")
        raise
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    assert list(exported) == sorted(exported)
    for item in exported:
        assert hasattr(module, item), f"{name}.{item}"
