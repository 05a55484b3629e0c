"""Fixtures of the campaign tests: a database of the seed, tiny plans and specs (2 cores shared: runs of 0.5 s)."""

from __future__ import annotations

import textwrap

import pytest


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "heavy: starts a Dask cluster or real scheduler/worker processes (run under the shared flock)"
    )


@pytest.fixture(scope="session")
def campaign_db(tmp_path_factory):
    """A database made from the seed, shared by the campaign tests (read-only use)."""
    from lss_core.database import create_database

    path = tmp_path_factory.mktemp("campaign-db") / "substructures.sqlite"
    create_database(path)
    return path


@pytest.fixture()
def db(campaign_db):
    from lss_core.database import open_database

    with open_database(campaign_db, create=False) as handle:
        yield handle


TINY_PLAN = """\
plan:
  name: tiny
  sequence: c5
  t_end: 0.5
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2}
  controller: {enabled: true, law: pd_consensus}
"""


@pytest.fixture()
def write_spec(tmp_path):
    """``write_spec(body, plan=TINY_PLAN) -> path`` of a campaign file next to its base plan ``plan.yaml``."""

    def write(body: str, plan: str = TINY_PLAN, name: str = "spec.yaml"):
        (tmp_path / "plan.yaml").write_text(plan)
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path

    return write
