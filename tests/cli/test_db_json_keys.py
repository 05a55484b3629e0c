"""``db list --json`` and ``db show --json`` name the length alike: ``length_m`` (issue 12 item 22)."""

from __future__ import annotations

import json

from lss_cli.main import main


def test_list_and_show_use_length_m(tmp_path, capsys):
    db = str(tmp_path / "s.sqlite")
    assert main(["db", "list", "--json", "--database", db]) == 0
    listed = {t["name"]: t for t in json.loads(capsys.readouterr().out)["types"]}
    assert main(["db", "show", "truss_bay13", "--json", "--database", db]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert "length" not in listed["truss_bay13"]
    assert listed["truss_bay13"]["length_m"] == shown["length_m"] == 19.5
