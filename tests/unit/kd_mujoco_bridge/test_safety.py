"""The command gate: validation, staleness in sim time, damping, clamping, counters."""

from __future__ import annotations

import re

import numpy as np
import pytest

from kd_mujoco_bridge.safety import CommandGate

NAMES = ("a", "b", "c")
TAU_MAX = np.array([1.0, 2.0, 3.0])
MS = 1_000_000


@pytest.fixture
def gate() -> CommandGate:
    return CommandGate(NAMES, TAU_MAX, damping=0.5, timeout_ns=20 * MS)


def test_fresh_command_is_applied(gate: CommandGate) -> None:
    assert gate.submit(5 * MS, list(NAMES), np.array([0.1, 0.2, 0.3])) is None
    selection = gate.select(5 * MS, np.zeros(3))
    assert selection.source == "command" and selection.stamp_ns == 5 * MS
    np.testing.assert_array_equal(selection.torque, [0.1, 0.2, 0.3])
    assert gate.counters.commands_applied == 1 and gate.counters.late_commands == 0


def test_stale_command_gives_damping_after_the_timeout(gate: CommandGate) -> None:
    gate.submit(0, [], np.array([0.1, 0.2, 0.3]))  # empty names = pinocchio order
    assert gate.select(20 * MS, np.ones(3)).source == "command"  # exactly at the timeout: still valid
    selection = gate.select(20 * MS + 1, np.array([1.0, -2.0, 100.0]))
    assert selection.source == "damping"
    np.testing.assert_array_equal(selection.torque, [-0.5, 1.0, -3.0])  # -d qdot, clamped to tau_max
    assert gate.counters.late_commands == 1
    assert gate.counters.clamped_commands == 0  # clamping damping is not a command event


def test_command_from_the_future_is_not_applied(gate: CommandGate) -> None:
    gate.submit(10 * MS, list(NAMES), np.zeros(3))
    assert gate.select(9 * MS, np.zeros(3)).source == "damping"


def test_no_controller_yet_is_not_counted_late(gate: CommandGate) -> None:
    assert gate.select(0, np.zeros(3)).source == "damping"
    assert gate.counters.late_commands == 0
    gate.submit(0, list(NAMES), np.zeros(3))
    gate.clear()
    assert gate.select(1 * MS, np.zeros(3)).source == "damping"
    assert gate.counters.late_commands == 0


@pytest.mark.parametrize(
    ("names", "torques", "counter", "message"),
    [
        (list(NAMES), np.zeros(2), "wrong_length_commands", "2 entries, expected 3"),
        (["a", "c", "b"], np.zeros(3), "wrong_length_commands", "do not match"),
        (list(NAMES), np.array([0.0, np.nan, 0.0]), "non_finite_commands", r"indices \[1\]"),
        (list(NAMES), np.array([np.inf, 0.0, -np.inf]), "non_finite_commands", r"indices \[0, 2\]"),
    ],
)
def test_bad_commands_are_rejected_and_counted(
    gate: CommandGate, names: list[str], torques: np.ndarray, counter: str, message: str
) -> None:
    gate.submit(0, list(NAMES), np.array([0.1, 0.1, 0.1]))
    problem = gate.submit(1 * MS, names, torques)
    assert problem is not None
    assert re.search(message, problem)
    assert getattr(gate.counters, counter) == 1
    selection = gate.select(1 * MS, np.zeros(3))  # the previous valid command, still fresh
    assert selection.source == "command" and selection.stamp_ns == 0


def test_clamping_is_counted(gate: CommandGate) -> None:
    gate.submit(0, list(NAMES), np.array([5.0, -5.0, 0.0]))
    selection = gate.select(0, np.zeros(3))
    np.testing.assert_array_equal(selection.torque, [1.0, -2.0, 0.0])
    assert selection.clamped and gate.counters.clamped_commands == 1


def test_older_command_does_not_replace_a_newer_one(gate: CommandGate) -> None:
    gate.submit(5 * MS, list(NAMES), np.ones(3) * 0.5)
    gate.submit(4 * MS, list(NAMES), np.zeros(3))
    assert gate.latest_stamp_ns == 5 * MS


def test_commands_from_before_a_reset_are_dropped(gate: CommandGate) -> None:
    gate.submit(5 * MS, list(NAMES), np.ones(3) * 0.5)
    gate.clear(not_before_ns=6 * MS)
    assert gate.submit(5 * MS, list(NAMES), np.ones(3) * 0.5) is None  # valid, so not counted as bad
    assert gate.latest_stamp_ns == -1 and not gate.received_any
    assert gate.select(6 * MS, np.zeros(3)).source == "damping"
    gate.submit(6 * MS, list(NAMES), np.ones(3) * 0.25)
    assert gate.select(6 * MS, np.zeros(3)).source == "command"
