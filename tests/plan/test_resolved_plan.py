"""The resolved plan file (lss_core.resolved_plan): the plan read back from it is the plan, its hash is
the sha256 of its bytes, and a file that is not the run's is refused naming the file and both hashes."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import pytest
import yaml

from lss_core.config_paths import plans_dir
from lss_core.control.registry import create_law
from lss_core.database import open_database
from lss_core.errors import InputError
from lss_core.plan import load_plan, parse_plan
from lss_core.resolved_plan import (
    RESOLVED_PLAN_FILE,
    canonical_bytes,
    hash_mismatch,
    read_resolved_plan,
    write_resolved_plan,
)

BUILTIN = sorted(p.stem for p in plans_dir().glob("*.yaml"))


def _same_law(a_law, a_params, b_law, b_params) -> bool:
    return a_law == b_law and dict(create_law(a_law, a_params).parameters) == dict(
        create_law(b_law, b_params).parameters
    )


def _assert_same_plan(got, want) -> None:
    """Every field of ``got`` is ``want``'s; the law parameters compared as the laws they make."""
    assert _same_law(got.controller.law, got.controller.params, want.controller.law, want.controller.params)
    assert replace(got.controller, params=None) == replace(want.controller, params=None)
    assert len(got.swaps) == len(want.swaps)
    for a, b in zip(got.swaps, want.swaps):
        assert _same_law(a.law, a.params, b.law, b.params)
        assert (a.t, a.substructure) == (b.t, b.substructure)
    strip = {"source": "", "controller": None, "swaps": ()}
    assert replace(got, **strip) == replace(want, **strip)


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return open_database(tmp_path_factory.mktemp("db") / "lss.sqlite", create=True, readonly=True)


@pytest.mark.parametrize("name", BUILTIN)
def test_every_built_in_plan_reads_back_from_its_resolved_file_as_itself(name, db, tmp_path):
    plan = load_plan(name, sequences=db.sequence)
    resolved = write_resolved_plan(plan, tmp_path)
    assert resolved.path == tmp_path / RESOLVED_PLAN_FILE
    data = resolved.path.read_bytes()
    assert resolved.sha256 == hashlib.sha256(data).hexdigest()
    _assert_same_plan(resolved.plan, plan)
    again = read_resolved_plan(resolved.path, resolved.sha256)
    _assert_same_plan(again.plan, plan)
    # Nothing is left to look up: the stages are written out, the law's parameters complete.
    body = yaml.safe_load(data)["plan"]
    assert "sequence" not in body and len(body["stages"]) == len(plan.stages)
    assert set(body["controller"]["params"]) == set(create_law(plan.controller.law).parameters)


def test_the_bytes_are_canonical_and_the_hash_follows_the_physics(db, tmp_path):
    plan = load_plan("c5", sequences=db.sequence)
    assert canonical_bytes(plan) == canonical_bytes(replace(plan, source="elsewhere.yaml"))
    a = write_resolved_plan(plan, tmp_path / "a")
    b = write_resolved_plan(plan.with_overrides(h=plan.h / 2), tmp_path / "b")
    assert a.sha256 != b.sha256
    assert b.plan.h == plan.h / 2


def test_a_changed_file_is_refused_naming_the_file_and_both_hashes(db, tmp_path):
    resolved = write_resolved_plan(load_plan("c5", sequences=db.sequence), tmp_path)
    resolved.path.write_text(resolved.path.read_text().replace("h: 0.01", "h: 0.02"))
    with pytest.raises(InputError) as err:
        read_resolved_plan(resolved.path, resolved.sha256)
    text = str(err.value)
    assert str(resolved.path) in text and resolved.sha256 in text
    assert hashlib.sha256(resolved.path.read_bytes()).hexdigest() in text
    assert read_resolved_plan(resolved.path).plan.h == 0.02  # no expected hash: the file as it is


def test_a_missing_file_names_itself(tmp_path):
    with pytest.raises(InputError, match="cannot read the resolved plan"):
        read_resolved_plan(tmp_path / RESOLVED_PLAN_FILE, "0" * 64)


def test_another_managers_hash_is_a_refusal_naming_both_hashes_and_the_file(db, tmp_path):
    resolved = write_resolved_plan(load_plan("c5", sequences=db.sequence), tmp_path)
    assert hash_mismatch("/lss/plant", resolved, resolved.sha256) is None
    text = hash_mismatch("/lss/plant", resolved, "ab" * 32)
    assert "/lss/plant" in text and "ab" * 32 in text and resolved.sha256 in text and str(resolved.path) in text
    assert "(none announced)" in hash_mismatch("/lss/plant", resolved, "")


def test_a_plan_with_gains_by_position_resolves_to_the_laws_flat_parameters(tmp_path):
    doc = {
        "plan": {
            "name": "g",
            "stages": [{"type": "truss_bay13"}, {"type": "truss_bay13", "start": 1.0}],
            "t_end": 2.0,
            "controller": {"enabled": True, "gains": {"last": {"kd": 7.0}}, "params": {"kp": 3.0}},
            "swaps": [{"t": 1.5, "substructure": 1, "law": "dvf", "params": {"gain": 4.0}}],
        }
    }
    plan = parse_plan(doc, "g.yaml")
    resolved = write_resolved_plan(plan, tmp_path)
    params = resolved.plan.controller.params
    assert params["last.kd"] == 7.0 and params["first.kp"] == params["middle.kp"] == params["last.kp"] == 3.0
    assert params["first.kd"] == create_law("pd_consensus").parameters["first.kd"]  # a default, written out
    assert resolved.plan.swaps[0].params == {"gain": 4.0}


def test_the_files_bytes_sent_to_another_machine_read_as_the_file_and_are_checked_the_same_way(db, tmp_path):
    resolved = write_resolved_plan(load_plan("c5", sequences=db.sequence), tmp_path)
    elsewhere = tmp_path / "not_on_this_machine" / RESOLVED_PLAN_FILE
    got = read_resolved_plan(elsewhere, resolved.sha256, resolved.data)
    assert got.sha256 == resolved.sha256 and got.path == elsewhere
    _assert_same_plan(got.plan, resolved.plan)
    with pytest.raises(InputError, match="it is not the plan of this run"):
        read_resolved_plan(elsewhere, resolved.sha256, resolved.data.replace(b"h: 0.01", b"h: 0.02"))


def test_a_file_read_again_is_parsed_once_and_a_changed_one_again(db, tmp_path):
    """A host's N controllers read the same file: parsing is O(N), so it is parsed once per process."""
    from lss_core import resolved_plan as module

    resolved = write_resolved_plan(load_plan("c5", sequences=db.sequence), tmp_path)
    first = read_resolved_plan(resolved.path, resolved.sha256)
    calls = []
    real = module._parse
    try:
        module._parse = lambda data, path: calls.append(path) or real(data, path)
        again = read_resolved_plan(resolved.path, resolved.sha256)
        assert again.plan is first.plan and calls == []
        resolved.path.write_text(resolved.path.read_text().replace("h: 0.01", "h: 0.02"))
        changed = read_resolved_plan(resolved.path)
        assert changed.plan.h == 0.02 and calls == [resolved.path]
    finally:
        module._parse = real
