"""Rewrite the build-container Python paths baked into the ROS 2 wheels' CMake exports.

The ros-jazzy-* wheels were built in a container whose Python lived at /opt/python/cp312-cp312.
Their exported CMake targets (``<venv>/share/*/cmake/*.cmake``) still name that Python's include
directory and its numpy include directory; CMake refuses non-existent include paths, so building
any interface package fails. This replaces them with this venv's real paths. Idempotent.
"""
import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_PY = "/opt/python/cp312-cp312"
OLD_NUMPY = BUILD_PY + "/lib/python3.12/site-packages/numpy/_core/include"
OLD_INCLUDE = BUILD_PY + "/include/python3.12"


def main(venv: str) -> int:
    new_include = sysconfig.get_paths()["include"]
    new_numpy = numpy.get_include()
    if not Path(new_include, "Python.h").exists():
        print(f"Python headers not found at {new_include}: install the Python 3.12 development "
              "headers (apt install python3.12-dev, or a pyenv-built 3.12)", file=sys.stderr)
        return 1
    changed = 0
    for path in Path(venv, "share").glob("*/cmake/*.cmake"):
        text = path.read_text()
        if BUILD_PY not in text:
            continue
        path.write_text(text.replace(OLD_NUMPY, new_numpy).replace(OLD_INCLUDE, new_include))
        changed += 1
    print(f"set-up: CMake path fix applied to {changed} file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
