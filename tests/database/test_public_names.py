"""Every name the tree imports from ``lss_core.database`` is there (the package re-exports its modules' names)."""

from __future__ import annotations

import ast
from pathlib import Path

import lss_core.database

REPO = Path(__file__).resolve().parents[2]
ROOTS = ("lss_core", "lss_ros", "sim_node", "controller_nodes", "lss_tools", "tests", "tools")


def _imported_names() -> dict[str, str]:
    """name -> first file:line importing it with ``from lss_core.database import name``."""
    found: dict[str, str] = {}
    for root in ROOTS:
        for path in sorted((REPO / root).rglob("*.py")):
            tree = ast.parse(path.read_text(), str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module == "lss_core.database":
                    for alias in node.names:
                        found.setdefault(alias.name, f"{path.relative_to(REPO)}:{node.lineno}")
    return found


def test_every_imported_name_is_exported():
    names = _imported_names()
    assert {"open_database", "create_database", "DatabaseError"} <= set(names)
    missing = {n: where for n, where in names.items() if not hasattr(lss_core.database, n)}
    assert missing == {}


def test_the_package_lists_what_it_exports():
    assert all(hasattr(lss_core.database, n) for n in lss_core.database.__all__)
