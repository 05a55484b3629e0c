"""Node executables live in <prefix>/lib/<pkg>/ as ROS installs them, not on the user's PATH."""

import sys
from pathlib import Path

import pytest

from lss_launch.executables import find_executable

NODES = {
    "sim_node": ["plant", "assembly_manager", "recorder", "container"],
    "controller_nodes": ["controller", "controller_host"],
}


@pytest.mark.skipif(not (Path(sys.prefix) / ".setup-stamp").exists(), reason="not the venv that make setup built")
@pytest.mark.parametrize("pkg, exe", [(p, e) for p, names in NODES.items() for e in names])
def test_a_node_executable_is_under_lib_pkg_and_not_in_bin(pkg, exe):
    assert not (Path(sys.prefix) / "bin" / exe).exists(), f"{exe} is on the venv's PATH"
    path = Path(sys.prefix) / "lib" / pkg / exe
    assert find_executable(pkg, exe) == [str(path)]
    assert path.read_text().startswith("#!"), "a console script"
