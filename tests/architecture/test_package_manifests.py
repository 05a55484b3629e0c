"""Each package declares what its modules import (issue 12 item 18), so that
``rosdep install`` and ``colcon list --packages-up-to`` know its dependencies.

Every ``import`` in a package's modules, lazy ones included, is found on the
source. A ROS package (a project package or any interface or client library
package) must be an ``<exec_depend>`` of the package's ``package.xml``; a
Python library must be in its ``setup.py`` ``install_requires`` under its pip
name and, where rosdep has a key for it (the Debian ``python3-*`` package),
an ``<exec_depend>`` on that key as well. Benchmark-only libraries are in
``requirements-bench.txt`` instead.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("lss_core", "lss_ros", "sim_node", "controller_nodes", "lss_tools")
STDLIB = set(sys.stdlib_module_names)

# Python library module -> (pip name, rosdep key or None where rosdep has none; pip installs it).
LIBRARIES = {
    "numpy": ("numpy", "python3-numpy"),
    "scipy": ("scipy", "python3-scipy"),
    "yaml": ("pyyaml", "python3-yaml"),
    # rosdep's python3-pydantic is Ubuntu noble's pydantic 1.10; the code needs pydantic 2, which pip installs.
    "pydantic": ("pydantic", None),
    "matplotlib": ("matplotlib", "python3-matplotlib"),
    "zstandard": ("zstandard", "python3-zstandard"),
    "lz4": ("lz4", "python3-lz4"),
    "threadpoolctl": ("threadpoolctl", "python3-threadpoolctl"),
    "mcap": ("mcap", None),
    "rosbags": ("rosbags", None),
    "dask": ("dask", None),
    "distributed": ("distributed", None),
    "pyarrow": ("pyarrow", None),
}
BENCH_ONLY = {"openseespy": "openseespy", "pyinstrument": "pyinstrument"}
#: Optional libraries (module -> pip name), imported only inside the function that needs them and
#: declared in the package's setup.py extras_require.
OPTIONAL = {"control": "control"}


def _own_modules(package: str) -> set[str]:
    """The top-level Python packages that live in the package's directory."""
    return {p.parent.name for p in (REPO / package).glob("*/__init__.py")}


def _imports(package: str) -> set[str]:
    """Top-level names of every module the package's modules import, stdlib and own modules left out."""
    names: set[str] = set()
    for module_dir in _own_modules(package):
        for path in (REPO / package / module_dir).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.Import):
                    names |= {alias.name.split(".")[0] for alias in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split(".")[0])
    return names - STDLIB - _own_modules(package)


def _exec_depends(package: str) -> set[str]:
    text = (REPO / package / "package.xml").read_text()
    return set(re.findall(r"<(?:exec_)?depend>\s*([^<\s]+)\s*</", text))


def _install_requires(package: str) -> set[str]:
    tree = ast.parse((REPO / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return {re.split(r"[<>=!\[ ]", spec)[0].lower() for spec in ast.literal_eval(node.value)}
    return set()


def _bench_requirements() -> set[str]:
    lines = (REPO / "requirements-bench.txt").read_text().splitlines()
    return {re.split(r"[<>=!\[ ]", line)[0].lower() for line in lines if line and not line.startswith("#")}


def _project_package_of() -> dict[str, str]:
    """Top-level module -> the project package (package.xml name) that installs it."""
    return {module: package for package in PACKAGES for module in _own_modules(package)}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_ros_package_a_module_imports_is_an_exec_depend(package):
    owner = _project_package_of()
    ros_imports = {
        owner.get(name, name)
        for name in _imports(package)
        if name not in LIBRARIES and name not in BENCH_ONLY and name not in OPTIONAL
    }
    ros_imports.discard(package)
    missing = sorted(ros_imports - _exec_depends(package))
    assert not missing, f"{package}/package.xml lacks <exec_depend> for {missing}"


@pytest.mark.parametrize("package", PACKAGES)
def test_every_python_library_a_module_imports_is_declared(package):
    used = _imports(package) & set(LIBRARIES)
    requires, depends = _install_requires(package), _exec_depends(package)
    not_required = sorted(LIBRARIES[m][0] for m in used if LIBRARIES[m][0] not in requires)
    assert not not_required, f"{package}/setup.py install_requires lacks {not_required}"
    no_key = sorted(LIBRARIES[m][1] for m in used if LIBRARIES[m][1] and LIBRARIES[m][1] not in depends)
    assert not no_key, f"{package}/package.xml lacks <exec_depend> for {no_key}"


def _extras_require(package: str) -> set[str]:
    tree = ast.parse((REPO / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "extras_require":
            extras = ast.literal_eval(node.value)
            return {re.split(r"[<>=!\[ ]", spec)[0].lower() for specs in extras.values() for spec in specs}
    return set()


@pytest.mark.parametrize("package", PACKAGES)
def test_every_optional_library_a_module_imports_is_an_extra(package):
    used = _imports(package) & set(OPTIONAL)
    missing = sorted(OPTIONAL[m] for m in used if OPTIONAL[m] not in _extras_require(package))
    assert not missing, f"{package}/setup.py extras_require lacks {missing}"


def test_benchmark_only_libraries_are_in_the_bench_requirements():
    used = set().union(*(_imports(p) for p in PACKAGES)) & set(BENCH_ONLY)
    missing = sorted(BENCH_ONLY[m] for m in used if BENCH_ONLY[m] not in _bench_requirements())
    assert not missing, f"requirements-bench.txt lacks {missing}"


def test_the_scan_finds_what_a_package_is_known_to_import():
    """Guards the scan itself: sim_node's plant imports rclpy, lss_msgs and numpy; lss_cli imports lss_bag."""
    assert {"rclpy", "lss_msgs", "numpy", "lss_core"} <= _imports("sim_node")
    assert "lss_bag" in _imports("lss_tools") and _project_package_of()["lss_bag"] == "lss_core"
