"""Small rclpy helpers for clients of a running graph (CLI, tests, the main job)."""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from kd_core.qos import reliable_qos

# wait_for_service only sees the server's request reader; until the server has also matched this
# client's response reader, DDS drops the reply (seen once: a plan the planner logged as sent never
# arrived). A new client therefore lets discovery run this long before its first request.
RESPONSE_MATCH_GRACE_SEC = 0.5


class RawMessages(Sequence[Any]):
    """Serialized messages of one type, stored as received and decoded when read.

    Taking raw bytes costs a spinning client a fraction of decoding every message, so it
    keeps up with 1 kHz topics on a loaded machine (a reader that falls behind loses
    samples: the bridge's reliable writers keep only the last 5). Reading one item decodes
    that item; iterating or slicing decodes all (each message once).
    """

    def __init__(self, msg_type: Any) -> None:
        self.msg_type = msg_type
        self._raw: list[bytes] = []
        self._decoded: dict[int, Any] = {}

    def append(self, data: bytes) -> None:
        self._raw.append(data)

    def clear(self) -> None:
        self._raw.clear()
        self._decoded.clear()

    def __len__(self) -> int:
        return len(self._raw)

    def _item(self, i: int) -> Any:
        msg = self._decoded.get(i)
        if msg is None:
            msg = self._decoded[i] = deserialize_message(self._raw[i], self.msg_type)
        return msg

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self._item(i) for i in range(*index.indices(len(self._raw)))]
        i = index + len(self._raw) if index < 0 else index
        if not 0 <= i < len(self._raw):
            raise IndexError(f"index {index} out of range for {len(self._raw)} messages")
        return self._item(i)

    def __iter__(self) -> Iterator[Any]:
        return (self._item(i) for i in range(len(self._raw)))


class Client:
    """An rclpy context + node on a given domain, with blocking helpers.

    with Client(domain_id) as c:
        response = c.call("/planner/plan_motion", PlanMotion, request, timeout_sec=120)
    """

    def __init__(self, domain_id: int, name: str = "kd_client") -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._service_clients: dict[tuple[str, Any], Any] = {}

    def close(self) -> None:
        for client in self._service_clients.values():
            self.node.destroy_client(client)
        self._service_clients.clear()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout_sec: float) -> bool:
        end = time.monotonic() + timeout_sec
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def call(self, name: str, srv_type: Any, request: Any, timeout_sec: float = 30.0) -> Any:
        """Call a service and return its response; TimeoutError when unavailable or too slow.

        Service clients are kept per (name, type) and reused, so that later calls go to a server
        whose discovery of this client is complete.
        """
        key = (name, srv_type)
        client = self._service_clients.get(key)
        if client is None or not client.service_is_ready():
            if client is None:
                client = self.node.create_client(srv_type, name)
                self._service_clients[key] = client
            if not client.wait_for_service(timeout_sec=min(timeout_sec, 15.0)):
                raise TimeoutError(f"service {name} is not available")
            self.spin_for(RESPONSE_MATCH_GRACE_SEC)
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
        if not future.done():
            client.remove_pending_request(future)
            raise TimeoutError(f"service {name} did not answer within {timeout_sec} s")
        return future.result()

    def subscribe(self, topic: str, msg_type: Any, callback: Callable[[Any], None], *,
                  depth: int = 10, transient_local: bool = False, raw: bool = False) -> Any:  # fmt: skip
        """A reliable subscription; ``raw``: the callback gets the serialized bytes (no decoding,
        several times cheaper per message: a 1 kHz topic then keeps up on a loaded machine)."""
        qos = reliable_qos(depth, transient_local=transient_local)
        return self.node.create_subscription(msg_type, topic, callback, qos, raw=raw)

    def collect(self, topic: str, msg_type: Any, count: int, timeout_sec: float, **kwargs: Any) -> list[Any]:
        """Receive up to ``count`` messages of ``topic`` within ``timeout_sec``."""
        received: list[Any] = []
        sub = self.subscribe(topic, msg_type, received.append, **kwargs)
        try:
            self.spin_until(lambda: len(received) >= count, timeout_sec)
        finally:
            self.node.destroy_subscription(sub)
        return received[:count]


def import_type(name: str) -> Any:
    """Resolve 'pkg/msg/Type', 'pkg/srv/Type' or 'pkg.msg.Type' to the generated class."""
    parts = name.replace(".", "/").split("/")
    if len(parts) != 3 or parts[1] not in ("msg", "srv", "action"):
        raise ValueError(f"type {name!r} must look like pkg/msg/Type or pkg/srv/Type")
    module = importlib.import_module(f"{parts[0]}.{parts[1]}")
    try:
        return getattr(module, parts[2])
    except AttributeError as exc:
        raise ValueError(f"{parts[0]}.{parts[1]} has no type {parts[2]!r}") from exc


def fill_message(msg: Any, values: Any, path: str = "") -> Any:
    """Set fields of ``msg`` from a nested dict (YAML), naming the bad field on error."""
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise ValueError(f"{path or 'request'}: expected a mapping, got {type(values).__name__}")
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        where = f"{path}.{key}" if path else key
        if key not in fields:
            raise ValueError(f"unknown field {where!r}; valid: {sorted(fields)}")
        current = getattr(msg, key)
        if hasattr(current, "get_fields_and_field_types"):
            fill_message(current, value, where)
        elif isinstance(value, list) and fields[key].startswith("sequence<") and "/" in fields[key]:
            inner = fields[key][len("sequence<") :].rstrip(">").split(",")[0]
            pkg, typ = inner.split("/")
            cls = import_type(f"{pkg}/msg/{typ}")
            setattr(msg, key, [fill_message(cls(), v, f"{where}[{i}]") for i, v in enumerate(value)])
        else:
            try:
                setattr(msg, key, value)
            except (TypeError, ValueError, AssertionError) as exc:
                raise ValueError(f"field {where!r} ({fields[key]}): {exc}") from exc
    return msg


def message_to_dict(msg: Any, max_items: int = 20) -> Any:
    """A YAML-friendly view of a message; long arrays are shortened."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {k: message_to_dict(getattr(msg, k), max_items) for k in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("array", "ndarray"):
        items = [message_to_dict(v, max_items) for v in list(msg)[:max_items]]
        if len(msg) > max_items:
            items.append(f"... ({len(msg)} items)")
        return items
    if isinstance(msg, bytes):
        return list(msg)
    return msg
