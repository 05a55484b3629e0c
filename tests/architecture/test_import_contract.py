"""The layers of README "Architecture", checked on the source: no lower layer imports a higher one.

Every ``import`` and ``from ... import`` in a module counts, including the
ones inside functions (a lazy import is still a dependency). Layers, lowest
first:

1. ``lss_core`` (physics, database, plans, control laws, lockstep state
   machines): the standard library, NumPy, SciPy, PyYAML, threadpoolctl and pydantic only;
2. ``lss_bag`` (the rosbag2 MCAP format) and ``lss_launch`` (the YAML launch
   runner): ROS-free libraries over ``lss_core``;
3. ``lss_ros`` (names, QoS, parameters, node runtime): what the nodes share;
4. ``controller_nodes`` and ``sim_node``: the nodes (``sim_node``'s one-process
   container may host controller nodes; controllers never import the plant);
5. ``lss_plots`` and ``lss_cli``: the tools at the edge.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE_DIRS = {
    "lss_core": REPO / "lss_core" / "lss_core",
    "lss_bag": REPO / "lss_core" / "lss_bag",
    "lss_launch": REPO / "lss_tools" / "lss_launch",
    "lss_ros": REPO / "lss_ros" / "lss_ros",
    "controller_nodes": REPO / "controller_nodes" / "controller_nodes",
    "sim_node": REPO / "sim_node" / "sim_node",
    "lss_plots": REPO / "lss_tools" / "lss_plots",
    "lss_cli": REPO / "lss_tools" / "lss_cli",
}
FIRST_PARTY = set(PACKAGE_DIRS) | {"lss_msgs"}
STDLIB = set(sys.stdlib_module_names)
ROS = {
    "rclpy",
    "rcl_interfaces",
    "builtin_interfaces",
    "std_msgs",
    "rosgraph_msgs",
    "diagnostic_msgs",
    "visualization_msgs",
    "geometry_msgs",
    "lss_msgs",
}

#: package -> (first-party packages it may import, third-party top-level modules it may import or None for any)
ALLOWED = {
    # control: python-control, the optional extra, imported only by lss_core.linear.export.to_control.
    "lss_core": ({"lss_core"}, {"numpy", "scipy", "yaml", "pydantic", "threadpoolctl", "control"}),
    "lss_bag": ({"lss_core", "lss_bag"}, {"yaml", "mcap", "zstandard", "lz4", "numpy"}),
    "lss_launch": ({"lss_core", "lss_launch"}, {"yaml", "lark"}),
    "lss_ros": ({"lss_core", "lss_ros", "lss_msgs"}, ROS | {"numpy"}),
    "controller_nodes": ({"lss_core", "lss_ros", "lss_msgs", "controller_nodes"}, ROS | {"numpy"}),
    "sim_node": ({"lss_core", "lss_bag", "lss_ros", "lss_msgs", "controller_nodes", "sim_node"}, ROS | {"numpy"}),
    "lss_plots": ({"lss_core", "lss_bag", "lss_ros", "lss_plots"}, None),
    "lss_cli": (FIRST_PARTY, None),
}


def imported_top_levels(path: Path):
    """(line, top-level module) of every absolute import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                yield node.lineno, "."  # relative
            elif node.module:
                yield node.lineno, node.module.split(".")[0]


def violations(package: str) -> list[str]:
    first_party, third_party = ALLOWED[package]
    out = []
    for path in sorted(PACKAGE_DIRS[package].rglob("*.py")):
        for line, top in imported_top_levels(path):
            if top == "." or top in STDLIB or top == "__future__":
                continue
            rel = path.relative_to(REPO)
            if top in FIRST_PARTY:
                if top not in first_party:
                    out.append(f"{rel}:{line} imports {top} (a higher layer)")
            elif third_party is not None and top not in third_party:
                out.append(f"{rel}:{line} imports {top} (not allowed in {package})")
    return out


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_layer_imports_a_higher_one(package):
    assert violations(package) == []


def test_every_python_package_of_the_repository_is_in_a_layer():
    found = {p.parent.name for p in REPO.glob("*/*/__init__.py") if p.parent.parent.name not in ("tests", "ros2_ws")}
    assert found == set(PACKAGE_DIRS)


def test_the_checker_sees_lazy_imports(tmp_path):
    mod = tmp_path / "m.py"
    mod.write_text("def f():\n    from sim_node.plant_node import PlantNode\n    import rclpy\n")
    assert [top for _, top in imported_top_levels(mod)] == ["sim_node", "rclpy"]
