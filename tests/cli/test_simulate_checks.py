"""``lss simulate`` checks memory and the output before the work starts (issue 12 items 17, 18)."""

from __future__ import annotations

import time

import pytest

from lss_cli import common
from lss_cli import simulate as lss_simulate
from lss_cli.main import main
from lss_core.errors import InputError


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    from lss_core.database import create_database

    return str(create_database(tmp_path_factory.mktemp("db") / "s.sqlite"))


@pytest.fixture()
def no_simulation(monkeypatch):
    """Fail the test if the integration starts."""
    import lss_core.offline

    def refuse(*_a, **_k):
        raise AssertionError("the simulation started")

    monkeypatch.setattr(lss_core.offline, "simulate_plan", refuse)


def _refused(capsys, *argv):
    t0 = time.monotonic()
    code = main(["simulate", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("lss simulate: error: ")
    assert time.monotonic() - t0 < 20
    return err


@pytest.mark.parametrize("argv", [["--h", "1e-9"], ["--t-end", "1e12"]])
def test_a_plan_that_does_not_fit_in_memory_is_refused_with_the_estimate(
    tmp_path, database, capsys, no_simulation, argv
):
    out = tmp_path / "sub" / "v6.npz"
    err = _refused(capsys, "--plan", "v6", *argv, "--out", str(out), "--database", database)
    assert "iB of memory" in err and "is available" in err and "steps x 6 substructures" in err
    assert not out.parent.exists()  # refused before anything was made


def test_spine1000_fits_the_estimate():
    from lss_core.dynamics.truss import build_truss_model, truss_bay13_spec
    from lss_core.plan import load_plan

    model = build_truss_model("truss_bay13", truss_bay13_spec())
    plan = load_plan("spine1000", sequences=lambda name: ["truss_bay13"] * 1000)
    need = lss_simulate.check_memory(plan, lambda _name: model, available=2**30)  # fits in 1 GiB
    assert need["substructures"] == 1000 and need["steps"] >= 10_000
    assert 300 * 2**20 < need["bytes"] < 800 * 2**20  # measured peak RSS: 532 MB
    with pytest.raises(InputError, match=r"would need about .* MiB of memory"):
        lss_simulate.check_memory(plan, lambda _name: model, available=100 * 2**20)


def test_estimate_against_the_available_memory(tmp_path, database, capsys, monkeypatch, no_simulation):
    monkeypatch.setattr(lss_simulate, "available_memory", lambda: 1000)
    err = _refused(capsys, "--plan", "v6", "--t-end", "1", "--out", str(tmp_path / "a.npz"), "--database", database)
    assert "but 1000 B is available" in err


def test_read_only_output_is_refused_before_simulating(capsys, database, no_simulation):
    err = _refused(capsys, "--plan", "v6", "--t-end", "1", "--out", "/proc/lss_no_such/out.npz", "--database", database)
    assert "--out" in err and "cannot be written" in err


def test_output_that_is_a_directory_is_refused(tmp_path, capsys, database, no_simulation):
    (tmp_path / "d.npz").mkdir()
    err = _refused(capsys, "--plan", "v6", "--t-end", "1", "--out", str(tmp_path / "d.npz"), "--database", database)
    assert "is a directory" in err


def test_the_path_printed_is_the_path_written(tmp_path, capsys, database):
    out = tmp_path / "existing.txt"
    out.write_text("kept")
    assert main(["simulate", "--plan", "v6", "--t-end", "0.05", "--out", str(out), "--database", database]) == 0
    printed = capsys.readouterr().out.strip().rsplit("-> ", 1)[1]
    assert printed == str(tmp_path / "existing.txt.npz")
    assert (tmp_path / "existing.txt.npz").is_file()
    assert out.read_text() == "kept"
    assert lss_simulate.output_path("a/b.npz").name == "b.npz"


@pytest.mark.parametrize(
    "name", ["../../escaped", "..", ".", "a/b", "a\\b", "x/../../y", "", ".hidden", "na me;rm -rf", "ü"]
)
def test_safe_name_is_one_harmless_path_component(name):
    safe = common.safe_name(name)
    assert safe and "/" not in safe and "\\" not in safe
    assert safe not in (".", "..") and not safe.startswith(".")
    assert all(c.isascii() and (c.isalnum() or c in "_.-") for c in safe)
    assert common.safe_name("c5_run-2.b") == "c5_run-2.b"


def test_a_write_error_at_the_end_is_one_line_and_leaves_no_partial_file(tmp_path, capsys, database, monkeypatch):
    import errno

    from lss_core.dynamics.simulation import SimulationResult

    def full_disk(self, path):
        with open(path, "wb") as f:
            f.write(b"partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(SimulationResult, "save", full_disk)
    err = _refused(capsys, "--plan", "v6", "--t-end", "0.05", "--out", str(tmp_path / "r.npz"), "--database", database)
    assert "No space left on device" in err
    assert list(tmp_path.iterdir()) == []
