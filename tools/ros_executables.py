"""Move the node executables of an editable install to ``VENV/lib/<pkg>/``, where ROS keeps them.

    python tools/ros_executables.py VENV PKG [PKG ...]

``pip install -e`` writes every console script into ``VENV/bin`` (PEP 660
editable installs ignore setup.cfg's ``script_dir``), which would put generic
names such as ``plant`` and ``recorder`` on the user's PATH. colcon and
``ros2 run`` keep a package's executables in ``<prefix>/lib/<pkg>/``; the
venv root is the ROS prefix of the PyPI wheels, and ``lss launch`` looks
there first (lss_launch.executables). Idempotent.
"""

from __future__ import annotations

import importlib.metadata
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    venv = Path(argv[0])
    for pkg in argv[1:]:
        scripts = [e.name for e in importlib.metadata.distribution(pkg).entry_points if e.group == "console_scripts"]
        target = venv / "lib" / pkg
        target.mkdir(parents=True, exist_ok=True)
        for name in scripts:
            src = venv / "bin" / name
            if src.exists():
                src.replace(target / name)
            if not (target / name).exists():
                print(f"ros_executables: {pkg} has no executable {name} in {venv / 'bin'}", file=sys.stderr)
                return 1
        print(f"ros_executables: {', '.join(scripts)} of {pkg} in {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
