"""The launcher with small real nodes: readiness, death, clean stop, isolation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from kdtools.launcher import Graph, LaunchError, NodeSpec
from kdtools.ros_helpers import Client

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
NODES = Path(__file__).resolve().parent / "nodes"
ENV = {"PYTHONPATH": f"{NODES}:{os.environ.get('PYTHONPATH', '')}"}


def probe(name: str, **parameters: object) -> NodeSpec:
    return NodeSpec(
        name=name,
        module="probe_node",
        parameters={"topic": f"/{name}/out", **parameters},
        wait_services=[f"/{name}/ping"],
        wait_topics=[f"/{name}/out"],
    )


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead for our purpose
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


def test_start_ready_and_services_answer(tmp_path: Path) -> None:
    from std_srvs.srv import Trigger

    with Graph([probe("alpha"), probe("beta")], log_dir=tmp_path, extra_env=ENV, record=False) as graph:
        assert graph.alive()
        with Client(graph.domain_id) as c:
            response = c.call("/beta/ping", Trigger, Trigger.Request(), timeout_sec=10.0)
        assert response.success and response.message == "beta"
        pids = graph.pids()
    assert not any(pid_alive(p) for p in pids.values())
    assert "dying" not in (tmp_path / "alpha.log").read_text()


def test_readiness_timeout_names_missing_service(tmp_path: Path) -> None:
    spec = probe("gamma")
    spec.wait_services.append("/gamma/does_not_exist")
    with pytest.raises(LaunchError, match="/gamma/does_not_exist"):
        with Graph([spec], timeout_sec=4.0, log_dir=tmp_path, extra_env=ENV, record=False):
            pass


def test_two_graphs_get_different_domains_and_cannot_see_each_other(tmp_path: Path) -> None:
    with (
        Graph([probe("left")], log_dir=tmp_path / "a", extra_env=ENV, record=False) as a,
        Graph([probe("right")], log_dir=tmp_path / "b", extra_env=ENV, record=False) as b,
    ):
        assert a.domain_id != b.domain_id
        with Client(a.domain_id) as c:

            def services() -> set[str]:
                return {name for name, _ in c.node.get_service_names_and_types()}

            assert c.spin_until(lambda: "/left/ping" in services(), 20.0)  # discovery takes a moment
            c.spin_for(1.0)
            assert "/right/ping" not in services()


def _launch_cli(graph_file: Path, tmp_path: Path) -> subprocess.Popen:
    env = dict(os.environ, **ENV)
    return subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "launch.py"), str(graph_file), "--timeout", "60"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
    )  # fmt: skip


def _graph_file(tmp_path: Path, nodes: list[dict]) -> Path:
    import yaml

    path = tmp_path / "graph.yaml"
    path.write_text(yaml.safe_dump({"nodes": nodes}))
    return path


def _node_pids(output: str) -> list[int]:
    record = ROOT / "out" / "graph.json"
    return list(json.loads(record.read_text())["nodes"].values()) if record.exists() else []


def test_cli_node_death_stops_everything_with_nonzero_exit(tmp_path: Path) -> None:
    nodes = [
        {
            "name": "steady",
            "module": "probe_node",
            "parameters": {"topic": "/steady/out"},
            "wait_services": ["/steady/ping"],
        },
        {
            "name": "fragile",
            "module": "probe_node",
            "parameters": {"topic": "/fragile/out", "die_after_sec": 3.0},
            "wait_services": ["/fragile/ping"],
        },
    ]
    proc = _launch_cli(_graph_file(tmp_path, nodes), tmp_path)
    try:
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1, out
    assert "died: fragile" in out
    for line in out.splitlines():
        if "ROS_DOMAIN_ID=" in line:
            break
    else:
        pytest.fail(f"no domain id printed:\n{out}")


def test_cli_sigint_clean_stop_no_orphans(tmp_path: Path) -> None:
    nodes = [
        {
            "name": "parent",
            "module": "probe_node",
            "parameters": {"topic": "/parent/out", "spawn_child": True},
            "wait_services": ["/parent/ping"],
        },
    ]
    proc = _launch_cli(_graph_file(tmp_path, nodes), tmp_path)
    lines: list[str] = []
    assert proc.stdout is not None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "[launch] ready" in line:
            break
    assert any("[launch] ready" in line for line in lines), "".join(lines)
    log = ROOT / "out" / "logs" / "parent.log"
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and "child pid" not in (log.read_text() if log.exists() else ""):
        time.sleep(0.1)
    child_pids = [
        int(line.split("child pid")[1].split()[0])
        for line in log.read_text().splitlines()
        if "child pid" in line
    ]
    node_pids = _node_pids("".join(lines))
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, "".join(lines) + out
    time.sleep(0.5)
    assert node_pids and child_pids
    for pid in node_pids + child_pids:
        assert not pid_alive(pid), f"process {pid} survived the launcher"
