"""Record topics of a running graph and write them as MCAP (ros2msg schemas, CDR payloads).

Messages are kept as the serialized CDR bytes received from DDS (raw
subscriptions), so the file holds exactly what travelled on the wire and opens
in standard robotics viewers. Schemas are the concatenated .msg definitions
(the ``ros2msg`` encoding of MCAP: the type's own text, then each dependency
after a line of 80 '=' and ``MSG: pkg/Type``).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kd_core.qos import LATCHED_QOS, reliable_qos

BUILTIN_TYPES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
}  # fmt: skip
SEPARATOR = "=" * 80


def _msg_file(full_type: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    pkg, _, name = full_type.split("/")
    return Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"


def _field_types(text: str, pkg: str) -> list[str]:
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[0] or len(line.split()) < 2:
            continue
        if re.match(r"^\S+\s+\S+\s*=", line):  # constant
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", line.split()[0])
        base = re.sub(r"<=\d+", "", base)
        if base in BUILTIN_TYPES:
            continue
        if "/" not in base:
            base = "std_msgs/Header" if base == "Header" else f"{pkg}/{base}"
        out.append(base.replace("/msg/", "/"))
    return out


def message_definition(full_type: str) -> str:
    """The MCAP ros2msg schema text of ``pkg/msg/Type``."""
    pkg, _, name = full_type.split("/")
    text = _msg_file(full_type).read_text()
    parts = [text.rstrip("\n")]
    seen: set[str] = set()
    queue = _field_types(text, pkg)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_pkg, dep_name = dep.split("/")
        dep_text = _msg_file(f"{dep_pkg}/msg/{dep_name}").read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip()}")
        queue += _field_types(dep_text, dep_pkg)
    return "\n".join(parts) + "\n"


@dataclass
class RecordedTopic:
    name: str
    type_name: str  # pkg/msg/Type
    msg_type: Any
    messages: list[tuple[int, bytes]] = field(default_factory=list)  # (receive time [ns], CDR bytes)


class Recorder:
    """Raw subscriptions on a ``kdtools.ros_helpers.Client``; ``write_mcap`` at the end."""

    def __init__(self, client: Any, topics: dict[str, Any]) -> None:
        self.client = client
        self.topics: dict[str, RecordedTopic] = {}
        self._subscriptions: list[Any] = []
        for name, msg_type in topics.items():
            module = msg_type.__module__.split(".")[0]
            type_name = f"{module}/msg/{msg_type.__name__}"
            record = RecordedTopic(name, type_name, msg_type)
            self.topics[name] = record
            latched = name.endswith("motion_plan") or name.endswith("markers")
            qos = LATCHED_QOS if latched else reliable_qos(1000)
            subscription = client.node.create_subscription(
                msg_type,
                name,
                lambda data, r=record: r.messages.append((time.time_ns(), data)),
                qos,
                raw=True,
            )
            self._subscriptions.append(subscription)

    def close(self) -> None:
        """Stop recording (the recorded messages stay available)."""
        for subscription in self._subscriptions:
            self.client.node.destroy_subscription(subscription)
        self._subscriptions = []

    def decoded(self, topic: str) -> list[Any]:
        from rclpy.serialization import deserialize_message

        record = self.topics[topic]
        return [deserialize_message(data, record.msg_type) for _, data in record.messages]

    def count(self) -> int:
        return sum(len(r.messages) for r in self.topics.values())

    def write_mcap(self, path: str | Path) -> int:
        """Write every recorded message; returns the number written."""
        from mcap.writer import Writer

        written = 0
        with open(path, "wb") as f:
            writer = Writer(f)
            writer.start(profile="ros2", library="kd-stack")
            for record in self.topics.values():
                schema_id = writer.register_schema(
                    name=record.type_name, encoding="ros2msg",
                    data=message_definition(record.type_name).encode(),
                )  # fmt: skip
                channel_id = writer.register_channel(
                    topic=record.name, message_encoding="cdr", schema_id=schema_id
                )
                for sequence, (stamp, data) in enumerate(record.messages):
                    writer.add_message(
                        channel_id=channel_id, log_time=stamp, data=bytes(data), publish_time=stamp,
                        sequence=sequence,
                    )  # fmt: skip
                    written += 1
            writer.finish()
        return written
