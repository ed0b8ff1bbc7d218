#!/usr/bin/env python3
"""Start a graph of kd nodes and keep it running until Ctrl-C or a node dies.

    scripts/launch.py [GRAPH.yaml] [--robot solo12] [--set node.param=value ...] [--timeout 60]

Default graph: scripts/graphs/kd.yaml (mujoco_bridge, planner, feedback).
Exit status: 0 after a requested stop (SIGINT/SIGTERM), 1 when a node died or
never became ready. The chosen ROS_DOMAIN_ID is printed and recorded in
out/graph.json, where ``scripts/kd`` finds it.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from kdtools.launcher import Graph, LaunchError, load_graph_file

DEFAULT_GRAPH = Path(__file__).resolve().parent / "graphs" / "kd.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("graph", nargs="?", default=str(DEFAULT_GRAPH), help="graph YAML file")
    parser.add_argument("--robot", help="set the robot parameter of every node")
    parser.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE")
    parser.add_argument("--timeout", type=float, default=90.0, help="readiness timeout [s]")
    parser.add_argument("--quiet", action="store_true", help="do not echo node output")
    args = parser.parse_args(argv)

    overrides: dict[str, dict] = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        node, dot, param = key.partition(".")
        if not sep or not dot:
            parser.error(f"--set expects NODE.PARAM=VALUE, got {item!r}")
        overrides.setdefault(node, {})[param] = yaml.safe_load(value)
    try:
        specs = load_graph_file(args.graph, overrides)
    except (OSError, LaunchError) as exc:
        print(f"[launch] {exc}", file=sys.stderr)
        return 1
    if args.robot:
        for spec in specs:
            spec.parameters["robot"] = args.robot

    stop_requested = False

    def request_stop(signum: int, frame: object) -> None:
        nonlocal stop_requested
        stop_requested = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    graph = Graph(specs, timeout_sec=args.timeout, echo=not args.quiet)
    try:
        graph.start()
        print(f"[launch] ROS_DOMAIN_ID={graph.domain_id}; logs in {graph.log_dir}", flush=True)
        graph.wait_ready()
        print(f"[launch] ready: {', '.join(s.name for s in specs)}", flush=True)
        while not stop_requested:
            dead = graph.dead_nodes()
            if dead:
                print(
                    f"[launch] node(s) died: {', '.join(dead)}; stopping the graph",
                    file=sys.stderr,
                    flush=True,
                )
                graph.stop()
                return 1
            time.sleep(0.1)
        print("[launch] stopping", flush=True)
        graph.stop()
        return 0
    except LaunchError as exc:
        print(f"[launch] {exc}", file=sys.stderr, flush=True)
        graph.stop()
        return 1


if __name__ == "__main__":
    sys.exit(main())
