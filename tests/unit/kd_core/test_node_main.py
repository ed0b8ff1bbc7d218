"""``run_node``: the shared node ``main()`` (quiet stop, start-up errors, cleanup in every case)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from kd_core.errors import UnknownRobot
from kd_core.node_main import run_node


class _Probe(Node):
    destroyed = 0

    def __init__(self) -> None:
        super().__init__("run_node_probe", start_parameter_services=False)

    def destroy_node(self) -> None:
        type(self).destroyed += 1
        super().destroy_node()


def _raise(exc: BaseException):  # type: ignore[no-untyped-def]
    def spin(node: Node) -> None:
        assert rclpy.ok()
        raise exc

    return spin


@pytest.fixture(autouse=True)
def _reset_probe() -> None:
    _Probe.destroyed = 0


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), ExternalShutdownException()])
def test_signal_stops_quietly_and_cleans_up(exc: BaseException) -> None:
    run_node("probe", _Probe, _raise(exc), args=[])
    assert _Probe.destroyed == 1
    assert not rclpy.ok()


def test_spin_returning_cleans_up() -> None:
    run_node("probe", _Probe, lambda node: None, args=[])
    assert _Probe.destroyed == 1
    assert not rclpy.ok()


@pytest.mark.parametrize(
    "exc",
    [UnknownRobot("unknown robot 'atlas'"), InvalidParameterValueException("damping", "x", "a number")],
)
def test_bad_parameters_print_one_line_and_exit_2(exc: Exception, capsys: pytest.CaptureFixture[str]) -> None:
    def create() -> _Probe:
        raise exc

    with pytest.raises(SystemExit) as info:
        run_node("probe", create, lambda node: None, args=[])
    assert info.value.code == 2
    assert capsys.readouterr().out == f"probe: cannot start: {exc}\n"
    assert _Probe.destroyed == 0
    assert not rclpy.ok()


def test_other_errors_propagate_while_running_and_the_node_is_destroyed() -> None:
    with pytest.raises(ZeroDivisionError):
        run_node("probe", _Probe, _raise(ZeroDivisionError("bug")), args=[])
    assert _Probe.destroyed == 1
    assert not rclpy.ok()


def test_errors_after_shutdown_are_a_normal_stop() -> None:
    def spin(node: Node) -> None:
        rclpy.shutdown()
        raise RuntimeError("publish on a shut down context")

    run_node("probe", _Probe, spin, args=[])
    assert _Probe.destroyed == 1
