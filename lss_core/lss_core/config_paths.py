"""Where the project's files are found: ROS prefixes and the configuration folder.

:func:`ros_prefixes` is the one search order for installed ROS files, as
``ros2`` uses it: each ``$AMENT_PREFIX_PATH`` entry (an overlay first), then
``sys.prefix`` (the PyPI wheels install the ROS prefix at the venv root and
set no ``AMENT_PREFIX_PATH``).

:func:`config_dir` (``msgs_config/config``): ``$LSS_CONFIG_DIR``; the source
tree's ``msgs_config/config`` (an editable install, the usual case in this
repository); the installed ``share/lss_msgs/config`` under a ROS prefix (a
wheel or colcon install).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The repository root when running from the source tree (``<repo>/lss_core/lss_core``).
SOURCE_ROOT = Path(__file__).resolve().parents[2]


def ros_prefixes() -> list[Path]:
    """``$AMENT_PREFIX_PATH`` entries, then ``sys.prefix``; no repeats, order kept."""
    out: list[Path] = []
    for entry in [*os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep), sys.prefix]:
        if entry and Path(entry) not in out:
            out.append(Path(entry))
    return out


def config_dir() -> Path:
    env = os.environ.get("LSS_CONFIG_DIR")
    if env:
        return Path(env)
    source_tree = SOURCE_ROOT / "msgs_config" / "config"
    if source_tree.is_dir():
        return source_tree
    for prefix in ros_prefixes():
        candidate = prefix / "share" / "lss_msgs" / "config"
        if candidate.is_dir():
            return candidate
    return source_tree


def plans_dir() -> Path:
    return config_dir() / "plans"


#: Environment variables that name a Fast DDS XML profile file (Fast DDS 2.x reads the first).
DDS_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def dds_profile_environment(environ=None) -> dict[str, str]:
    """``{FASTRTPS_DEFAULT_PROFILES_FILE: <config>/fastdds_profile.xml}`` unless a profile file is already set.

    The project's profile shortens Fast DDS discovery announcements (see the file); a user's own
    profile file always wins. Empty when the file is not installed.
    """
    environ = os.environ if environ is None else environ
    if any(environ.get(v) for v in DDS_PROFILE_VARIABLES):
        return {}
    profile = config_dir() / "fastdds_profile.xml"
    return {DDS_PROFILE_VARIABLES[0]: str(profile)} if profile.is_file() else {}
