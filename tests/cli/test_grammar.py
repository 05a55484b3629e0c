"""One command-line grammar (issue 20 item 8): every verb takes a plan as ``--plan NAME|FILE``,
writes to ``--out PATH`` with a documented default, and shares ``--domain`` and ``--database``
from one parent parser (:mod:`lss_cli.common`); the old spellings still work, with one line.
"""

from __future__ import annotations

import argparse
import json
import re

import numpy as np
import pytest

from lss_cli import common, plot, simulate
from lss_cli.main import build_parser, main
from lss_core.config_paths import plans_dir


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    from lss_core.database import create_database

    return str(create_database(tmp_path_factory.mktemp("db") / "s.sqlite"))


def _lss(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _verbs(parser=None, prefix=()):
    """(command words, parser) for every subcommand parser under ``parser``, depth first."""
    parser = parser or build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from _verbs(sub, (*prefix, name))


def _option(parser, flag):
    for action in parser._actions:
        if flag in action.option_strings:
            return action
    return None


def _with(flag):
    """pytest params: every verb with ``flag``."""
    return [pytest.param(words, id=" ".join(words)) for words, sub in _verbs() if _option(sub, flag) is not None]


# ------------------------------------------------------------------ --plan NAME|FILE


def _simulate(capsys, database, tmp_path, name, *plan_args):
    out = tmp_path / f"{name}.npz"
    code, stdout, err = _lss(capsys, "simulate", *plan_args, "--t-end", "1", "--out", str(out), "--database", database)
    assert code == 0, err
    lines = stdout.splitlines()
    assert lines[-1].startswith("  wall ") and lines[-1].endswith(f"-> {out}")
    return np.load(out, allow_pickle=False), lines[:-1], err


def _same_arrays(a, b) -> None:
    assert sorted(a.files) == sorted(b.files)
    for key in a.files:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key


def test_simulate_takes_a_plan_name_or_file_the_same_way(capsys, database, tmp_path):
    by_name, text_name, err_name = _simulate(capsys, database, tmp_path, "name", "--plan", "c5")
    by_file, text_file, err_file = _simulate(capsys, database, tmp_path, "file", "--plan", str(plans_dir() / "c5.yaml"))
    _same_arrays(by_name, by_file)
    assert text_name == text_file and text_name[0].startswith("c5 (mdma): 5 substructures")
    assert err_name == err_file == ""


def test_the_old_positional_case_still_works_with_one_deprecation_line(capsys, database, tmp_path):
    new, text_new, _ = _simulate(capsys, database, tmp_path, "new", "--plan", "c5")
    old, text_old, err = _simulate(capsys, database, tmp_path, "old", "c5")
    _same_arrays(new, old)
    assert text_new == text_old
    assert err.splitlines() == ["lss simulate CASE is deprecated: use lss simulate --plan c5"]
    code, _, err = _lss(capsys, "simulate", "c5", "--plan", "c5", "--out", str(tmp_path / "x.npz"))
    assert code == 2 and "--plan" in err and "'c5'" in err


def test_modes_takes_a_plan_name_or_file_the_same_way(capsys, database):
    args = ("--stages", "1-2", "--count", "2", "--database", database)
    for extra in ((), ("--json",)):
        code, by_name, err = _lss(capsys, "modes", "--plan", "solar_wing6", *args, *extra)
        assert code == 0, err
        code, by_file, err = _lss(capsys, "modes", "--plan", str(plans_dir() / "solar_wing6.yaml"), *args, *extra)
        assert code == 0, err
        assert by_name == by_file
    assert [s["stage"] for s in json.loads(by_file)["stages"]] == [1, 2]


@pytest.mark.parametrize("verb", [["simulate"], ["modes"]])
@pytest.mark.parametrize("value", ["no_such_plan", "no/such/plan.yaml"])
def test_an_unknown_plan_is_one_line_naming_the_option_the_value_and_the_built_in_plans(
    capsys, database, tmp_path, verb, value
):
    code, out, err = _lss(capsys, *verb, "--plan", value, "--database", database)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"lss {verb[0]}: error: --plan: plan = {value!r}: "), err
    for name in ("c5", "assembly10", "solar_wing6"):
        assert name in err


def test_simulate_needs_a_plan(capsys, database):
    code, _, err = _lss(capsys, "simulate", "--database", database)
    assert code == 2 and err.startswith("lss simulate: error: --plan: ") and "required" in err


@pytest.mark.parametrize("words", _with("--plan"))
def test_plan_is_spelled_the_same_in_every_verb(words):
    action = _option(dict(_verbs())[tuple(words)], "--plan")
    assert action.metavar == common.PLAN_METAVAR
    assert action.help.startswith(common.plan_parent()._actions[0].help)


def test_the_verbs_that_take_a_plan():
    assert {w for w, sub in _verbs() if _option(sub, "--plan")} >= {("simulate",), ("modes",), ("run",)}


# ------------------------------------------------------------------ --out PATH


def test_simulate_without_out_writes_its_documented_default(capsys, database, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _lss(capsys, "simulate", "--plan", "v6", "--t-end", "0.05", "--database", database)
    assert code == 0, err
    printed = out.strip().rsplit("-> ", 1)[1]
    assert simulate.DEFAULT_OUT == "runs/PLAN-YYYYmmdd-HHMMSS.npz"
    assert re.fullmatch(r"runs/v6-\d{8}-\d{6}\.npz", printed), printed
    assert (tmp_path / printed).is_file()
    assert "runs/PLAN-YYYYmmdd-HHMMSS.npz" in " ".join(_option(dict(_verbs())[("simulate",)], "--out").help.split())


def test_a_default_output_never_overwrites_an_earlier_one(tmp_path):
    now = 1_700_000_000.0
    first = common.default_out("c5", ".npz", base=tmp_path, now=now)
    assert first.parent == tmp_path and re.fullmatch(r"c5-\d{8}-\d{6}\.npz", first.name)
    first.write_bytes(b"")
    second = common.default_out("c5", ".npz", base=tmp_path, now=now)
    assert second.name == first.name.replace(".npz", "-2.npz")
    assert common.default_out("../x", base=tmp_path, now=now).parent == tmp_path  # one safe path component


def test_plot_without_out_writes_beside_its_source(tmp_path):
    assert plot.default_out_dir(tmp_path / "c5-1.npz") == tmp_path / "c5-1-plots"
    run_dir = tmp_path / "run"
    (run_dir / "bag").mkdir(parents=True)
    assert plot.default_out_dir(run_dir) == run_dir / "plots"
    bare_bag = tmp_path / "bag1"
    bare_bag.mkdir()
    assert plot.default_out_dir(bare_bag) == tmp_path / "bag1-plots"


@pytest.mark.parametrize("words", [("simulate",), ("plot",), ("bag", "record"), ("run",)])
def test_every_verb_that_writes_takes_out_with_a_default(words):
    action = _option(dict(_verbs())[words], "--out")
    assert action is not None and not action.required and action.default is None
    assert "(default " in action.help


@pytest.mark.parametrize("old", ["-o", "--output"])
def test_bag_record_old_output_spellings_still_work_with_one_deprecation_line(capsys, tmp_path, old):
    from lss_cli.bag import recorder_command

    parse = build_parser().parse_args
    bag = str(tmp_path / "b")
    args = parse(["bag", "record", old, bag, "/x"])
    assert capsys.readouterr().err.splitlines() == [f"{old} is deprecated: use --out"]
    assert args.out == bag
    assert recorder_command(args) == recorder_command(parse(["bag", "record", "--out", bag, "/x"]))
    assert capsys.readouterr().err == ""


def test_bag_record_without_out_records_to_its_default(tmp_path, monkeypatch):
    from lss_cli.bag import DEFAULT_OUT, recorder_command

    monkeypatch.chdir(tmp_path)
    cmd = recorder_command(build_parser().parse_args(["bag", "record", "/x"]))
    output = dict(a.split(":=", 1) for a in cmd[cmd.index("--ros-args") + 1 :] if a != "-p")["output"]
    assert DEFAULT_OUT == "runs/bag-YYYYmmdd-HHMMSS"
    assert re.fullmatch(rf"'{re.escape(str(tmp_path))}/runs/bag-\d{{8}}-\d{{6}}'", output), output


# ------------------------------------------------------------------ --domain, --database


@pytest.mark.parametrize("words", _with("--domain"))
def test_domain_help_is_the_same_string_in_every_verb(words):
    action = _option(dict(_verbs())[tuple(words)], "--domain")
    assert action.help == common.DOMAIN_HELP
    assert action.default is None and action.type is int


def test_the_verbs_that_take_a_domain():
    have = {w for w, sub in _verbs() if _option(sub, "--domain")}
    assert have >= {("control",), ("controller", "list"), ("controller", "switch"), ("bag", "record"), ("run",)}


@pytest.mark.parametrize("words", _with("--database"))
def test_database_help_is_the_same_string_in_every_verb(words):
    assert _option(dict(_verbs())[tuple(words)], "--database").help == common.DATABASE_HELP


def test_one_domain_rule(monkeypatch):
    ns = argparse.Namespace
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert common.domain_id(ns(domain=None)) == 0
    monkeypatch.setenv("ROS_DOMAIN_ID", "17")
    assert common.domain_id(ns(domain=None)) == 17
    assert common.domain_id(ns(domain=3)) == 3
    assert common.domain_id(ns(domain=common.MAX_DOMAIN_ID)) == common.MAX_DOMAIN_ID
    with pytest.raises(common.InputError, match="--domain"):
        common.domain_id(ns(domain=common.MAX_DOMAIN_ID + 1))
    monkeypatch.setenv("ROS_DOMAIN_ID", "abc")
    with pytest.raises(common.InputError, match=r"\$ROS_DOMAIN_ID"):
        common.domain_id(ns(domain=None))


@pytest.mark.parametrize(
    "argv", [["control", "pause"], ["controller", "switch", "1", "pd"], ["bag", "record", "/x", "--out", "{tmp}/b"]]
)
def test_a_bad_domain_is_refused_before_anything_starts(capsys, tmp_path, argv):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, _, err = _lss(capsys, *argv, "--domain", "999")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--domain: domain = 999" in err, err
    assert not (tmp_path / "b").exists()
