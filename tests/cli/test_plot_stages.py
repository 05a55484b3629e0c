"""``lss plot --stages`` takes the syntax of ``lss modes --stages`` (issue 12 item 22)."""

from __future__ import annotations

import pytest

from lss_cli.main import main


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from lss_core.database import create_database

    tmp = tmp_path_factory.mktemp("plot")
    db = str(create_database(tmp / "s.sqlite"))
    assert main(["simulate", "--plan", "v6", "--t-end", "0.05", "--out", str(tmp / "v6.npz"), "--database", db]) == 0
    return tmp, db


@pytest.mark.parametrize("stages", ["1,3", "2-4", "1-99", "3"])
def test_plot_accepts_the_modes_syntax(setup, capsys, stages):
    tmp, db = setup
    out = tmp / f"fig{stages.replace(',', '_')}"
    argv = ["plot", str(tmp / "v6.npz"), "--out", str(out), "--database", db, "--stages", stages, "--dpi", "40"]
    assert main(argv) == 0, capsys.readouterr().err
    assert (out / "first_frequency_per_stage.png").is_file()


@pytest.mark.parametrize("stages", ["0", "19", "x", "4-2"])
def test_plot_refuses_bad_stages_in_one_line(setup, capsys, stages):
    tmp, db = setup
    argv = ["plot", str(tmp / "v6.npz"), "--out", str(tmp / "bad"), "--database", db, "--stages", stages]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--stages" in err


def test_plot_without_out_writes_beside_the_npz(setup, capsys):
    tmp, db = setup
    argv = ["plot", str(tmp / "v6.npz"), "--database", db, "--stages", "1", "--dpi", "40"]
    assert main(argv) == 0, capsys.readouterr().err
    assert f"figure(s) in {tmp / 'v6-plots'}" in capsys.readouterr().out
    assert (tmp / "v6-plots" / "first_frequency_per_stage.png").is_file()
