"""Where the database and its seed are: environment first, then the defaults."""

from __future__ import annotations

import os
from pathlib import Path

from lss_core.config_paths import config_dir


def default_database_path() -> Path:
    """``$LSS_DATABASE``, else ``${XDG_DATA_HOME:-~/.local/share}/lss/substructures.sqlite``."""
    env = os.environ.get("LSS_DATABASE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_DATA_HOME")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".local" / "share"
    return base / "lss" / "substructures.sqlite"


def default_seed_path() -> Path:
    """``$LSS_SEED``, else ``substructures.yaml`` in the configuration directory.

    The configuration directory is :func:`lss_core.config_paths.config_dir`
    (the source tree's ``msgs_config/config`` or the installed
    ``share/lss_msgs/config``).
    """
    env = os.environ.get("LSS_SEED")
    if env:
        return Path(env).expanduser()
    return config_dir() / "substructures.yaml"
