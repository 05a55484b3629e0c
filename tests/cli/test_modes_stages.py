"""``lss modes`` and ``lss plot`` share one ``--stages`` syntax; modes' default is cut at the sequence (issue 12 item 22)."""

from __future__ import annotations

import json

import pytest

from lss_cli import common, modes, plot
from lss_cli.main import main
from lss_core.errors import InputError


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    from lss_core.database import create_database

    return str(create_database(tmp_path_factory.mktemp("db") / "s.sqlite"))


def _modes(capsys, database, *argv):
    code = main(["modes", "--count", "1", "--json", "--database", database, *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_one_parser_for_both_commands():
    assert modes.parse_stages is common.parse_stages
    assert plot.parse_stages is common.parse_stages
    assert common.parse_stages("18") == [18]
    assert common.parse_stages("1-4") == [1, 2, 3, 4]
    assert common.parse_stages("1,6,18") == [1, 6, 18]
    assert common.parse_stages(" 1, 3,5-7 ") == [1, 3, 5, 6, 7]
    assert common.parse_stages("1-18", limit=5) == [1, 2, 3, 4, 5]
    for bad in ("", "a", "3-1", "0", "1-", "1,,2", "-2"):
        with pytest.raises(InputError):
            common.parse_stages(bad)
    with pytest.raises(InputError, match="has only 5 substructures"):
        common.parse_stages("6", limit=5)
    with pytest.raises(InputError, match="has only 5 substructures"):
        common.parse_stages("7-9", limit=5)


def test_default_stages_are_cut_at_the_sequence_length(capsys, database):
    code, out, err = _modes(capsys, database, "--sequence", "c5")
    assert code == 0, err
    assert [s["stage"] for s in json.loads(out)["stages"]] == [1, 2, 3, 4, 5]


def test_lists_and_single_stages(capsys, database):
    code, out, err = _modes(capsys, database, "--sequence", "c5", "--stages", "1,3")
    assert code == 0, err
    assert [s["stage"] for s in json.loads(out)["stages"]] == [1, 3]
    code, out, err = _modes(capsys, database, "--sequence", "c5", "--stages", "6")
    assert code == 2 and "sequence 'c5' has only 5 substructures" in err and len(err.strip().splitlines()) == 1


def test_help_says_the_default_is_cut(capsys):
    with pytest.raises(SystemExit):
        main(["modes", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "cut at the sequence's length" in text and "1,6,18" in text
