"""``lss db import`` refuses, in one line and before any work, a file too big for memory and a read-only database (issue 12 item 17)."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lss_cli.main import main
from lss_core import database as dbmod
from lss_core.errors import InputError

HUGE = """
schema_version: 1
substructure_types:
  huge:
    kind: bay_truss
    geometry: {bays: 100000, bay_length: 1.5, width: 1.5}
    material: {youngs_modulus: 7.0e10, density: 2700.0, poisson_ratio: 0.3}
    section: {area: 1.0e-4}
    damping: {stiffness_proportional: 1.0e-4}
    frames: {root: 0, tip: 100000, sensor: 7, actuator: 7}
"""

SEQUENCE = """
schema_version: 1
assembly_sequences:
  tiny:
    types: [truss_bay13]
"""


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture()
def database(tmp_path):
    from lss_core.database import create_database

    return create_database(tmp_path / "db" / "s.sqlite")


def _refused(capsys, *argv):
    t0 = time.monotonic()
    code = main(["db", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert time.monotonic() - t0 < 20
    return err


def test_a_type_too_big_for_memory_is_refused_with_the_estimate(tmp_path, database, capsys):
    before = _sha(database)
    (tmp_path / "huge.yaml").write_text(HUGE)
    err = _refused(capsys, "import", str(tmp_path / "huge.yaml"), "--database", str(database))
    assert "substructure_types.huge.geometry.bays = 100000" in err
    assert "1,200,012 DOF" in err and "TiB of memory" in err and "is available" in err
    assert _sha(database) == before


def test_the_seed_and_1000_substructure_sequences_fit():
    from lss_core.yaml_io import read_yaml

    seed = read_yaml(dbmod.default_seed_path())
    assert dbmod.check_seed_size(seed, "seed", available=2**30) < 2**30
    many = {"assembly_sequences": {"s": {"repeat": {"type": "truss_bay13", "count": 1000}}}}
    assert dbmod.check_seed_size(many, "x", available=2**30) < 2**20
    with pytest.raises(InputError, match=r"repeat.count = 1000000000000"):
        dbmod.check_seed_size({"assembly_sequences": {"s": {"repeat": {"count": 10**12}}}}, "x", available=2**30)


def test_read_only_database_is_refused_and_left_unchanged(tmp_path, database, capsys, monkeypatch):
    before = _sha(database)
    (tmp_path / "seq.yaml").write_text(SEQUENCE)
    real_access = os.access
    monkeypatch.setattr(dbmod.os, "access", lambda p, mode: False if Path(p) == database else real_access(p, mode))
    err = _refused(capsys, "import", str(tmp_path / "seq.yaml"), "--database", str(database))
    assert "is not writable; nothing was imported" in err and str(database) in err
    assert _sha(database) == before


def _can_mount_read_only() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-rm", "mount", "-t", "tmpfs", "none", "/mnt"], capture_output=True)
    return probe.returncode == 0


@pytest.mark.skipif(not _can_mount_read_only(), reason="needs unshare -rm (user and mount namespaces)")
def test_database_on_a_read_only_file_system(tmp_path, database):
    """A real read-only bind mount in a user namespace: root cannot write there either."""
    before = _sha(database)
    (tmp_path / "seq.yaml").write_text(SEQUENCE)
    d = database.parent
    script = (
        f"mount --bind {d} {d} && mount -o remount,bind,ro {d} && "
        f"exec {sys.executable} -m lss_cli.main db import {tmp_path / 'seq.yaml'} --database {database}"
    )
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
    assert "read-only file system; nothing was imported" in proc.stderr
    assert _sha(database) == before
    # and on the writable database the same file imports
    assert main(["db", "import", str(tmp_path / "seq.yaml"), "--database", str(database)]) == 0
