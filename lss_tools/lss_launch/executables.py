"""Find a package's executables and share directory, as ``ros2 launch`` would, plus two fallbacks.

Prefixes searched, in order: each entry of ``$AMENT_PREFIX_PATH``, then ``sys.prefix``
(the venv root is a ROS prefix with the PyPI wheels).

* Executable ``pkg``/``exec``: ``<prefix>/lib/<pkg>/<exec>`` (colcon / ``ros2 run`` layout);
  otherwise the ``console_scripts`` entry point named ``exec`` of the installed Python
  distribution named ``pkg`` (how a ``pip install -e`` package is found), run as
  ``python -c 'import sys; from MOD import FUNC; sys.exit(FUNC())' ARGS...``.
* ``$(find-pkg-share pkg)``: ``<prefix>/share/<pkg>``; otherwise, for a package of this
  repository (a top-level folder holding a ``package.xml`` with that ``<name>``, e.g.
  ``sim_node`` -> ``<repo>/sim_node``, ``lss_msgs`` -> ``<repo>/msgs_config``) or an
  importable Python package whose parent folder holds a ``package.xml``, that source folder.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import sys
from pathlib import Path

from lss_core.config_paths import SOURCE_ROOT, ros_prefixes

#: The repository root when this module runs from the source tree (``<repo>/sim_node/sim_node/launch``).
REPO_ROOT = SOURCE_ROOT


class LookupFailed(LookupError):
    """A package or executable that is not found; the message lists what was searched."""


def prefixes() -> list:
    """The ROS prefixes as strings, in :func:`lss_core.config_paths.ros_prefixes` order."""
    return [str(p) for p in ros_prefixes()]


def _console_script(pkg: str, exe: str):
    """(entry point or None, reason) for console script ``exe`` of distribution ``pkg``."""
    try:
        dist = importlib.metadata.distribution(pkg)
    except importlib.metadata.PackageNotFoundError:
        return None, "no installed Python distribution of that name"
    scripts = [ep for ep in dist.entry_points if ep.group == "console_scripts"]
    for ep in scripts:
        if ep.name == exe:
            return ep, ""
    names = ", ".join(sorted(ep.name for ep in scripts)) or "none"
    return None, f"it has no such console script (it has: {names})"


def python_entry_point_command(value: str) -> list:
    """``[sys.executable, '-c', CODE]`` that runs entry point ``MOD:FUNC`` like its console script."""
    value = re.sub(r"\s*\[.*\]\s*$", "", value).strip()  # drop "[extras]"
    module, _, attr = value.partition(":")
    module, attr = module.strip(), attr.strip()
    if not module or not attr:
        raise LookupFailed(f"entry point {value!r} is not of the form module:function")
    if "." in attr:
        code = f"import sys, {module}; sys.exit({module}.{attr}())"
    else:
        code = f"import sys; from {module} import {attr}; sys.exit({attr}())"
    return [sys.executable, "-c", code]


def find_executable(pkg: str, exe: str) -> list:
    """The command (a list) that runs executable ``exe`` of package ``pkg``."""
    searched = []
    for prefix in prefixes():
        cand = Path(prefix) / "lib" / pkg / exe
        searched.append(str(cand))
        if cand.is_file() and os.access(cand, os.X_OK):
            return [str(cand)]
    ep, why = _console_script(pkg, exe)
    if ep is not None:
        return python_entry_point_command(ep.value)
    searched.append(f"console script {exe!r} of the Python distribution {pkg!r}: {why}")
    raise LookupFailed(f"executable {exe!r} of package {pkg!r} not found; searched: " + "; ".join(searched))


def _package_xml_name(folder: Path):
    try:
        text = (folder / "package.xml").read_text(encoding="utf-8")
    except OSError:
        return None
    m = re.search(r"<name>\s*([^<\s]+)\s*</name>", text)
    return m.group(1) if m else None


def source_package_dir(pkg: str):
    """The source folder of package ``pkg`` (this repository's, or an importable one's), or None."""
    try:
        for folder in sorted(REPO_ROOT.iterdir()):
            if folder.is_dir() and _package_xml_name(folder) == pkg:
                return str(folder)
    except OSError:
        pass
    try:
        spec = importlib.util.find_spec(pkg) if pkg.isidentifier() else None
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        folder = Path(spec.origin).resolve().parent.parent
        if _package_xml_name(folder) == pkg:
            return str(folder)
    return None


def share_candidates(pkg: str) -> list:
    """Every existing share directory of ``pkg``, in lookup order (installed ones, then the source folder)."""
    out = [str(Path(p) / "share" / pkg) for p in prefixes() if (Path(p) / "share" / pkg).is_dir()]
    src = source_package_dir(pkg)
    if src is not None and src not in out:
        out.append(src)
    return out


def find_package_share(pkg: str) -> str:
    """``$(find-pkg-share pkg)``."""
    found = share_candidates(pkg)
    if found:
        return found[0]
    searched = [str(Path(p) / "share" / pkg) for p in prefixes()]
    raise LookupFailed(
        f"package {pkg!r} not found; searched: "
        + "; ".join(searched)
        + f"; source folders with a package.xml under {REPO_ROOT}; an importable Python package"
    )
