"""The ``main()`` of every kd node: start rclpy, build the node, spin it, always clean up.

STYLE.md §10: a node stops on SIGINT/SIGTERM without a traceback, and bad parameters at start
give a one-line message and exit status 2 instead of a traceback.

Uses rclpy (not imported by ``kd_core/__init__``, which stays free of it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from kd_core.errors import KdError

STARTUP_ERRORS: tuple[type[Exception], ...] = (
    KdError,
    InvalidParameterTypeException,
    InvalidParameterValueException,
)

NodeT = TypeVar("NodeT", bound=Node)


def run_node(
    name: str, create: Callable[[], NodeT], spin: Callable[[NodeT], None], args: list[str] | None = None
) -> None:
    """``rclpy.init(args)``, ``node = create()``, ``spin(node)``; then ``node.destroy_node()`` and shutdown.

    - SIGINT (``KeyboardInterrupt``) or an external shutdown (SIGTERM) ends quietly.
    - A ``KdError`` or an rclpy parameter type/value error (bad parameters) prints
      ``"<name>: cannot start: <message>"`` and exits with status 2.
    - Any other exception is re-raised while rclpy is still ok; once the context is shut down
      it is a publish racing the shutdown, and the node ends quietly.

    Args:
        name: node name used in the start-up error message.
        create: builds the node (after ``rclpy.init``); parameters are read and checked here.
        spin: runs the node until shutdown (its executor or its own loop).
        args: command-line arguments for ``rclpy.init`` (``None``: ``sys.argv``).
    """
    rclpy.init(args=args)
    node: NodeT | None = None
    try:
        node = create()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as exc:
        print(f"{name}: cannot start: {exc}", flush=True)
        raise SystemExit(2) from None
    except Exception:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
