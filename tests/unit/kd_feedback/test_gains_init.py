"""The public names of kd_feedback.gains import and are sorted."""

from __future__ import annotations

import importlib

import kd_feedback.gains as gains


def test_every_name_in_all_imports() -> None:
    module = importlib.import_module("kd_feedback.gains")
    for name in gains.__all__:
        assert getattr(module, name) is not None


def test_all_is_sorted() -> None:
    assert list(gains.__all__) == sorted(gains.__all__)
