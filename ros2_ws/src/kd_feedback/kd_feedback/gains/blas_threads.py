r"""Single-threaded BLAS while designing gains.

The gain recursions multiply thousands of small matrices (9 to 152 rows). With OpenBLAS's
default thread pool, on a loaded machine each small product pays thread synchronization:
measured 10-30x slower than one thread (Solo12 whole body: 8.7 s -> 0.6 s). This context
manager sets every OpenBLAS loaded in the process (numpy's and scipy's) to one thread and
restores the previous count on exit. It is a best-effort no-op where the symbols are absent.
Setting ``OPENBLAS_NUM_THREADS=1`` in the environment of the node has the same effect.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
from collections.abc import Iterator

_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads")
_GETTERS = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads", "openblas_get_num_threads")


@functools.cache
def _libraries() -> tuple[tuple[object, object], ...]:
    import numpy  # noqa: F401  (load numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (load scipy's OpenBLAS)

    found = []
    try:
        with open("/proc/self/maps") as maps:
            paths = sorted(
                {line.split()[-1] for line in maps if "openblas" in line.lower() and ".so" in line}
            )
    except OSError:
        return ()
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        setter = next((getattr(lib, n) for n in _SETTERS if hasattr(lib, n)), None)
        getter = next((getattr(lib, n) for n in _GETTERS if hasattr(lib, n)), None)
        if setter is not None and getter is not None:
            getter.restype = ctypes.c_int
            found.append((setter, getter))
    return tuple(found)


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the enclosed block with one OpenBLAS thread (see the module docstring)."""
    libs = _libraries()
    previous = []
    for setter, getter in libs:
        previous.append(int(getter()))  # type: ignore[operator]
        setter(1)  # type: ignore[operator]
    try:
        yield
    finally:
        for (setter, _), count in zip(libs, previous):
            setter(count)  # type: ignore[operator]
