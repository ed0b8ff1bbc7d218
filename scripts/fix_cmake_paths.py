"""Rewrite build-machine include paths baked into the ROS wheels' CMake exports.

The rosidl Python generator exports of the PyPI ROS 2 wheels carry the include
directories of the machine that built them (/opt/python/cp311-cp311/...).
Replace them by this interpreter's Python include directory and numpy's include
directory, inside the venv only. Idempotent: a second run changes nothing.
Prints the number of files changed.
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

PYTHON_INCLUDE = sysconfig.get_paths()["include"]
NUMPY_INCLUDE = numpy.get_include()
NUMPY_PATTERN = re.compile(r"/opt/python/[^;\" ]*/numpy/_core/include")
PYTHON_PATTERN = re.compile(r"/opt/python/cp311-cp311/include/python3\.11")


def main() -> int:
    prefix = Path(sys.prefix)
    changed = 0
    for path in (prefix / "share").rglob("*.cmake"):
        text = path.read_text(errors="surrogateescape")
        if "/opt/python/" not in text:
            continue
        new = NUMPY_PATTERN.sub(NUMPY_INCLUDE, text)
        new = PYTHON_PATTERN.sub(PYTHON_INCLUDE, new)
        if new != text:
            path.write_text(new, errors="surrogateescape")
            changed += 1
    print(changed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
