"""ROS_DOMAIN_ID allocation: one id per running graph on this machine.

An id is held by an exclusive ``flock`` on ``<lock dir>/<id>.lock`` for the
life of the process that took it; the kernel drops the lock when the process
dies, so a crashed run never leaks its id. Ids are tried from a start that
depends on the pid, so two runs started together rarely even contend.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

LOCK_DIR = Path(os.environ.get("KD_DOMAIN_LOCK_DIR", Path(tempfile.gettempdir()) / "kd_domain_locks"))
# 0 is everybody's default; ids above 101 collide with ephemeral ports on Linux.
VALID_IDS = range(1, 102)


class DomainLease:
    """An acquired domain id; release() (or process exit) frees it."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def acquire_domain(preferred: int | None = None) -> DomainLease:
    """Lock and return a free domain id (``preferred`` first when given)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(VALID_IDS)
    start = (os.getpid() * 7919) % len(ids)
    order = ids[start:] + ids[:start]
    if preferred is not None:
        order.remove(preferred)
        order.insert(0, preferred)
    for domain_id in order:
        fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return DomainLease(domain_id, fd)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {VALID_IDS.start}..{VALID_IDS.stop - 1}")
