"""``kd``: the user CLI for a running kd graph (ros2cli is not installable here).

    kd services                         list services and their types
    kd topics                           list topics and their types
    kd echo TOPIC [--count N]           print messages of a topic as YAML
    kd call SERVICE 'YAML request'      call any service by introspection

The graph's domain id comes from --domain, $KD_DOMAIN_ID, or out/graph.json
written by scripts/launch.py.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import yaml

from kdtools.launcher import recorded_domain_id

COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {}


def command(
    name: str,
) -> Callable[[Callable[[argparse.Namespace], int]], Callable[[argparse.Namespace], int]]:
    def register(fn: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        COMMANDS[name] = fn
        return fn

    return register


def domain_of(args: argparse.Namespace) -> int:
    if args.domain is not None:
        return int(args.domain)
    if os.environ.get("KD_DOMAIN_ID"):
        return int(os.environ["KD_DOMAIN_ID"])
    recorded = recorded_domain_id()
    if recorded is None:
        raise SystemExit("kd: no running graph found (start one with scripts/launch.py, or pass --domain)")
    return recorded


def client(args: argparse.Namespace) -> Any:
    from kdtools.ros_helpers import Client

    return Client(domain_of(args), name=f"kd_cli_{os.getpid()}")


def _names_and_types(args: argparse.Namespace, kind: str) -> list[tuple[str, list[str]]]:
    with client(args) as c:
        result: list[tuple[str, list[str]]] = []
        end = time.monotonic() + args.wait
        while time.monotonic() < end:  # discovery needs a moment
            getter = (
                c.node.get_service_names_and_types if kind == "services" else c.node.get_topic_names_and_types
            )
            result = sorted(getter())
            c.spin_for(0.2)
        return result


def _print_names_and_types(args: argparse.Namespace, kind: str) -> int:
    for name, types in _names_and_types(args, kind):
        print(f"{name} [{', '.join(types)}]")
    return 0


@command("services")
def cmd_services(args: argparse.Namespace) -> int:
    return _print_names_and_types(args, "services")


@command("topics")
def cmd_topics(args: argparse.Namespace) -> int:
    return _print_names_and_types(args, "topics")


def _type_of(c: Any, name: str, kind: str, timeout_sec: float = 5.0) -> str:
    end = time.monotonic() + timeout_sec
    while time.monotonic() < end:
        getter = c.node.get_service_names_and_types if kind == "service" else c.node.get_topic_names_and_types
        for n, types in getter():
            if n == name and types:
                return str(types[0])
        c.spin_for(0.1)
    raise SystemExit(f"kd: no {kind} named {name} on domain {c.context.get_domain_id()}")


@command("echo")
def cmd_echo(args: argparse.Namespace) -> int:
    from kdtools.ros_helpers import import_type, message_to_dict

    with client(args) as c:
        msg_type = import_type(_type_of(c, args.topic, "topic"))
        received: list[Any] = []

        def on_message(msg: Any) -> None:
            received.append(msg)
            print(yaml.safe_dump(message_to_dict(msg, args.max_items), sort_keys=False).rstrip())
            print("---", flush=True)

        c.subscribe(args.topic, msg_type, on_message, transient_local=args.transient_local)
        end = time.monotonic() + args.timeout if args.timeout else float("inf")
        try:
            while (args.count is None or len(received) < args.count) and time.monotonic() < end:
                c.executor.spin_once(timeout_sec=0.1)
        except KeyboardInterrupt:
            pass
    return 0 if received or args.count is None else 1


@command("call")
def cmd_call(args: argparse.Namespace) -> int:
    from kdtools.ros_helpers import fill_message, import_type, message_to_dict

    with client(args) as c:
        srv_type = import_type(_type_of(c, args.service, "service"))
        try:
            values = yaml.safe_load(args.request) if args.request else {}
            request = fill_message(srv_type.Request(), values)
        except (yaml.YAMLError, ValueError) as exc:
            print(f"kd: bad request: {exc}", file=sys.stderr)
            return 2
        response = c.call(args.service, srv_type, request, timeout_sec=args.timeout)
        print(yaml.safe_dump(message_to_dict(response, args.max_items), sort_keys=False).rstrip())
        return 0 if getattr(response, "success", True) else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kd", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--domain", type=int, help="ROS_DOMAIN_ID of the graph")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("services", "topics"):
        p = sub.add_parser(name)
        p.add_argument("--wait", type=float, default=1.5, help="discovery time [s]")
    p = sub.add_parser("echo")
    p.add_argument("topic")
    p.add_argument("--count", type=int)
    p.add_argument("--timeout", type=float, help="give up after this many seconds")
    p.add_argument("--max-items", type=int, default=20)
    p.add_argument("--transient-local", action="store_true", help="also get the last latched message")
    p = sub.add_parser("call")
    p.add_argument("service")
    p.add_argument("request", nargs="?", default="", help="YAML mapping of request fields")
    p.add_argument("--timeout", type=float, default=300.0)
    p.add_argument("--max-items", type=int, default=20)
    extend_parser(sub)
    return parser


def extend_parser(sub: Any) -> None:
    """Commands of the end-to-end job (plan-motion, execute, record) register here."""
    try:
        from kdtools import jobs
    except ImportError:
        return
    jobs.register(sub, COMMANDS)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return COMMANDS[args.command](args)
