"""Tests that run processes in network namespaces of their own (root only; skipped otherwise).

``netns_link`` (this directory) makes the namespaces; the ROS environment and the per-test domain
are the system tests' own (``ros_env``, ``domain`` of tests/system/conftest.py), reused here: a test
module imports them with ``from system_conftest import ros_env`` (or ``from conftest import ros_env``).
"""

import importlib.util
import os
import sys

import pytest

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from netns_link import TwoNamespaces, namespaces_available, remove_leftovers  # noqa: E402


def _system_conftest():
    """tests/system/conftest.py, importable here as ``system_conftest`` (every test dir's is ``conftest``)."""
    name = "system_conftest"
    if name not in sys.modules:
        path = os.path.join(os.path.dirname(_HERE), "system", "conftest.py")
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


_system = _system_conftest()
ros_env = _system.ros_env
domain = _system.domain  # the fixture itself: a domain of its own for each test

_UNAVAILABLE = namespaces_available()
if _UNAVAILABLE is None:
    remove_leftovers()  # of an earlier run that was killed before it could clean up


@pytest.fixture()
def two_namespaces(tmp_path):
    """Namespaces ``a`` and ``b`` joined by a veth pair; deleted (and checked gone) afterwards."""
    if _UNAVAILABLE is not None:
        pytest.skip(f"network namespaces unavailable: {_UNAVAILABLE}")
    with TwoNamespaces(workdir=tmp_path) as pair:
        yield pair
