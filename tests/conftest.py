"""Shared fixtures. Every test process stays on loopback with its own ROS domain."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
# The project's Fast DDS profile (faster discovery announcements), as lss run sets it for its processes.
from lss_core.config_paths import dds_profile_environment

os.environ.update(dds_profile_environment())

import pytest


@pytest.fixture(scope="session")
def truss_bay13():
    """The Table 1 truss, built from its spec (no database)."""
    from lss_core.dynamics.truss import build_truss_model, truss_bay13_spec

    return build_truss_model("truss_bay13", truss_bay13_spec())


@pytest.fixture(scope="session")
def sequences():
    """Assembly sequences as the seed defines them, without a database."""
    n = {"v6": 6, "v18": 18, "c5": 5, "c10": 10, "assembly10": 10}
    return lambda name: ["truss_bay13"] * n[name]


@pytest.fixture()
def isolated_db(tmp_path, monkeypatch):
    """A fresh database path; the user's default database is never touched."""
    path = tmp_path / "substructures.sqlite"
    monkeypatch.setenv("LSS_DATABASE", str(path))
    return path


@pytest.fixture(scope="session")
def eq23_commands():
    """U of Eq. 23 with the Eq. 24 gains, written out by hand for the tests.

    Returns ``f(y, ydot) -> U``, arrays (steps, N) of a chain of N
    substructures (neighbours i-1 and i+1; Kd = 50 on the last one).
    """
    import numpy as np

    def commands(y, ydot):
        n = y.shape[1]
        u = np.empty_like(y)
        for i in range(n):
            kp, kd, kc, kcd = 100.0, (50.0 if i == n - 1 else 5.0), 10.0, 1.0
            u[:, i] = kp * y[:, i] + kd * ydot[:, i]
            for j in (i - 1, i + 1):
                if 0 <= j < n:
                    u[:, i] += kc * (y[:, i] - y[:, j]) + kcd * (ydot[:, i] - ydot[:, j])
        return u

    return commands
