"""Start, watch and stop a graph of ROS 2 nodes as subprocesses (ros2 launch does not exist here).

    with Graph([NodeSpec("mujoco_bridge", "kd_mujoco_bridge.node", {"robot": "solo12"},
                         wait_services=["/mujoco_bridge/reset"])]) as graph:
        ...  # graph.domain_id, graph.env, graph.alive()

Every node runs in its own process group with ROS_DOMAIN_ID set to a domain id
that no other graph on this machine holds (see ``kdtools.domain``) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Output goes to ``out/logs/<node>.log``
and, prefixed with ``[node]``, to the console when ``echo`` is on. Readiness:
the launcher waits until every listed service and topic is visible on the
graph. Stop: SIGINT to every group, then SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import yaml

from kdtools.domain import DomainLease, acquire_domain

ROOT = Path(__file__).resolve().parents[2]
GRAPH_RECORD = ROOT / "out" / "graph.json"


class LaunchError(RuntimeError):
    """A node failed to start, become ready, or stay alive."""


@dataclass
class NodeSpec:
    """One node of a graph.

    Attributes:
        name: node name (also the log file name and the ``__node`` remap).
        module: python module with a ``main()``, run as ``python -m module``.
        parameters: ROS parameters passed through a params file.
        wait_services, wait_topics: absolute names that must exist before ready.
        args: extra command-line arguments before ``--ros-args``.
    """

    name: str
    module: str
    parameters: dict[str, Any] = field(default_factory=dict)
    wait_services: list[str] = field(default_factory=list)
    wait_topics: list[str] = field(default_factory=list)
    args: list[str] = field(default_factory=list)


def load_graph_file(path: str | Path, overrides: dict[str, dict[str, Any]] | None = None) -> list[NodeSpec]:
    """Parse a graph YAML file: ``nodes: [{name, module, parameters, wait_services, wait_topics}]``."""
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict) or not isinstance(data.get("nodes"), list):
        raise LaunchError(f"{path}: expected a mapping with a 'nodes' list")
    specs = []
    for i, item in enumerate(data["nodes"]):
        unknown = set(item) - {"name", "module", "parameters", "wait_services", "wait_topics", "args"}
        if unknown or "name" not in item or "module" not in item:
            raise LaunchError(f"{path}: node #{i} needs 'name' and 'module'; unknown keys {sorted(unknown)}")
        params = dict(item.get("parameters") or {})
        params.update((overrides or {}).get(item["name"], {}))
        specs.append(
            NodeSpec(
                name=item["name"],
                module=item["module"],
                parameters=params,
                wait_services=list(item.get("wait_services") or []),
                wait_topics=list(item.get("wait_topics") or []),
                args=list(item.get("args") or []),
            )
        )
    return specs


class _Process:
    def __init__(self, spec: NodeSpec, popen: subprocess.Popen, log: TextIO, echo: bool) -> None:
        self.spec = spec
        self.popen = popen
        self.log = log
        self.echo = echo
        self.tail: list[str] = []
        self.thread = threading.Thread(target=self._pump, daemon=True)
        self.thread.start()

    def _pump(self) -> None:
        assert self.popen.stdout is not None
        for raw in self.popen.stdout:
            line = raw.decode(errors="replace").rstrip("\n")
            self.log.write(line + "\n")
            self.log.flush()
            self.tail = (self.tail + [line])[-30:]
            if self.echo:
                print(f"[{self.spec.name}] {line}", flush=True)


class Graph:
    """A running graph of nodes; use as a context manager (see module docstring)."""

    def __init__(
        self,
        nodes: list[NodeSpec],
        *,
        timeout_sec: float = 60.0,
        echo: bool = False,
        log_dir: str | Path | None = None,
        domain_id: int | None = None,
        extra_env: dict[str, str] | None = None,
        record: bool = True,
    ) -> None:
        names = [n.name for n in nodes]
        if len(set(names)) != len(names):
            raise LaunchError(f"node names must be unique: {names}")
        self.nodes = nodes
        self.timeout_sec = timeout_sec
        self.echo = echo
        self.log_dir = Path(log_dir) if log_dir else ROOT / "out" / "logs"
        self._preferred_domain = domain_id
        self._extra_env = extra_env or {}
        self._record = record
        self._lease: DomainLease | None = None
        self._processes: list[_Process] = []
        self._param_dir: tempfile.TemporaryDirectory | None = None
        self.env: dict[str, str] = {}

    # -- lifecycle -------------------------------------------------------------------------------
    @property
    def domain_id(self) -> int:
        if self._lease is None:
            raise LaunchError("graph not started")
        return self._lease.domain_id

    def __enter__(self) -> Graph:
        self.start()
        try:
            self.wait_ready()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        self._lease = acquire_domain(self._preferred_domain)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._param_dir = tempfile.TemporaryDirectory(prefix="kd_params_")
        self.env = dict(os.environ)
        self.env.update(self._extra_env)
        self.env["ROS_DOMAIN_ID"] = str(self.domain_id)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        self.env["PYTHONUNBUFFERED"] = "1"
        for spec in self.nodes:
            params_file = Path(self._param_dir.name) / f"{spec.name}.yaml"
            with open(params_file, "w") as f:
                yaml.safe_dump({spec.name: {"ros__parameters": spec.parameters}}, f)
            cmd = [sys.executable, "-m", spec.module, *spec.args, "--ros-args", "-r", f"__node:={spec.name}"]
            if spec.parameters:
                cmd += ["--params-file", str(params_file)]
            log = open(self.log_dir / f"{spec.name}.log", "w")
            popen = subprocess.Popen(
                cmd,
                env=self.env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
                cwd=ROOT,
            )
            self._processes.append(_Process(spec, popen, log, self.echo))
        if self._record:
            GRAPH_RECORD.parent.mkdir(parents=True, exist_ok=True)
            GRAPH_RECORD.write_text(
                json.dumps(
                    {
                        "domain_id": self.domain_id,
                        "launcher_pid": os.getpid(),
                        "nodes": {p.spec.name: p.popen.pid for p in self._processes},
                        "log_dir": str(self.log_dir),
                    },
                    indent=2,
                )
            )

    def wait_ready(self) -> None:
        """Block until every node's services and topics are visible; LaunchError on timeout or death."""
        import rclpy
        from rclpy.node import Node

        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.domain_id)
        probe = Node("kd_launcher_probe", context=context)
        try:
            deadline = time.monotonic() + self.timeout_sec
            while True:
                dead = self.dead_nodes()
                if dead:
                    raise LaunchError(self._death_message(dead))
                services = {name for name, _ in probe.get_service_names_and_types()}
                topics = {name for name, _ in probe.get_topic_names_and_types()}
                missing = [
                    (p.spec.name, name)
                    for p in self._processes
                    for name in p.spec.wait_services
                    if name not in services
                ] + [
                    (p.spec.name, name)
                    for p in self._processes
                    for name in p.spec.wait_topics
                    if name not in topics
                ]
                if not missing:
                    return
                if time.monotonic() > deadline:
                    raise LaunchError(
                        f"graph not ready after {self.timeout_sec:.0f} s; still missing: "
                        + ", ".join(f"{node}:{name}" for node, name in missing)
                    )
                time.sleep(0.1)
        finally:
            probe.destroy_node()
            rclpy.try_shutdown(context=context)

    def dead_nodes(self) -> list[str]:
        return [p.spec.name for p in self._processes if p.popen.poll() is not None]

    def alive(self) -> bool:
        return bool(self._processes) and not self.dead_nodes()

    def pids(self) -> dict[str, int]:
        return {p.spec.name: p.popen.pid for p in self._processes}

    def log_tail(self, node: str) -> list[str]:
        for p in self._processes:
            if p.spec.name == node:
                return list(p.tail)
        raise KeyError(node)

    def _death_message(self, dead: list[str]) -> str:
        parts = []
        for p in self._processes:
            if p.spec.name in dead:
                tail = "\n    ".join(p.tail[-10:])
                parts.append(f"node {p.spec.name} exited with code {p.popen.returncode}:\n    {tail}")
        return "\n".join(parts)

    def stop(
        self, sigint_timeout_sec: float = 8.0, sigterm_timeout_sec: float = 3.0
    ) -> dict[str, int | None]:
        """Stop every node (SIGINT, SIGTERM, SIGKILL) and return the exit codes."""
        for sig, timeout in ((signal.SIGINT, sigint_timeout_sec), (signal.SIGTERM, sigterm_timeout_sec),
                             (signal.SIGKILL, 5.0)):  # fmt: skip
            running = [p for p in self._processes if p.popen.poll() is None]
            if not running:
                break
            for p in running:
                try:
                    os.killpg(p.popen.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout
            for p in running:
                try:
                    p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        # children of the nodes (if any) share the group: make sure none is left
        for p in self._processes:
            try:
                os.killpg(p.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        codes = {p.spec.name: p.popen.returncode for p in self._processes}
        for p in self._processes:
            p.thread.join(timeout=2.0)
            p.log.close()
        self._processes = []
        if self._record and GRAPH_RECORD.exists():
            try:
                if json.loads(GRAPH_RECORD.read_text()).get("launcher_pid") == os.getpid():
                    GRAPH_RECORD.unlink()
            except (OSError, ValueError):
                pass
        if self._param_dir is not None:
            self._param_dir.cleanup()
            self._param_dir = None
        if self._lease is not None:
            self._lease.release()
            self._lease = None
        return codes


def recorded_domain_id() -> int | None:
    """The domain id of the graph started last by ``scripts/launch.py`` (None if none runs)."""
    try:
        return int(json.loads(GRAPH_RECORD.read_text())["domain_id"])
    except (OSError, ValueError, KeyError):
        return None
