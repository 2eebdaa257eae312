"""Point the CMake exports of the ROS 2 PyPI wheels at this machine's Python and numpy.

The wheels are built under /opt/python/cp3XX-cp3XX; their exported CMake targets
(share/*/cmake/*Export.cmake) name that Python's include directory and its numpy include
directory, which do not exist here, so CMake's generate step fails for any interface
package. This rewrites both paths in the given prefix (default: this venv). Idempotent:
a file is only written when it still contains a build-machine path, so CMake does not see
spurious changes.
"""

import re
import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_ROOT = r"/opt/python/cp3\d+-cp3\d+"
NUMPY_INCLUDE = re.compile(
    BUILD_ROOT + r"/lib/python3\.\d+/site-packages/numpy/(?:_core|core)/include"
)
PYTHON_INCLUDE = re.compile(BUILD_ROOT + r"/include/python3\.\d+")


def fix_file(path: Path) -> bool:
    text = path.read_text()
    fixed = NUMPY_INCLUDE.sub(lambda _: numpy.get_include(), text)
    fixed = PYTHON_INCLUDE.sub(lambda _: sysconfig.get_paths()["include"], fixed)
    if fixed == text:
        return False
    path.write_text(fixed)
    return True


def main() -> int:
    prefix = Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    changed = [p for p in sorted(prefix.glob("share/*/cmake/*.cmake")) if fix_file(p)]
    if changed:
        print(f"fix_ros_wheel_paths: rewrote {len(changed)} CMake export file(s) in {prefix}")
    leftover = [p for p in prefix.glob("share/*/cmake/*.cmake") if "/opt/python/" in p.read_text()]
    for p in leftover:
        print(f"fix_ros_wheel_paths: unhandled /opt/python path left in {p}", file=sys.stderr)
    return 1 if leftover else 0


if __name__ == "__main__":
    sys.exit(main())
