"""Where the project's configuration files (msgs_config/config) are found.

Order: ``$LSS_CONFIG_DIR``; the source tree's ``msgs_config/config`` (an
editable install, the usual case in this repository); the installed
``share/lss_msgs/config`` under the interpreter prefix or any
``$AMENT_PREFIX_PATH`` entry (a wheel or colcon install).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def config_dir() -> Path:
    env = os.environ.get("LSS_CONFIG_DIR")
    if env:
        return Path(env)
    source_tree = Path(__file__).resolve().parents[3] / "msgs_config" / "config"
    if source_tree.is_dir():
        return source_tree
    prefixes = [sys.prefix] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / "lss_msgs" / "config"
        if candidate.is_dir():
            return candidate
    return source_tree


def plans_dir() -> Path:
    return config_dir() / "plans"
