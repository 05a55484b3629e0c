"""Cases: values applied at their paths, resolved plans that parse to the same Plan, ids by hash,
seeded draws, derived types, and the read-back that fails a case whose values did not apply."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lss_core.campaign.cases import generate_cases, plan_hash, sample_seeds
from lss_core.campaign.prepare import prepare_campaign, run_serial
from lss_core.campaign.spec import load_campaign
from lss_core.plan import parse_plan
from lss_core.yaml_io import read_yaml

GRID = """\
campaign:
  plan: plan.yaml
  variations:
    - path: controller.gains.last.kp
      grid: {values: [50, 100]}
    - path: controller.gains.last.kd
      grid: {start: 10.0, stop: 30.0, num: 2}
"""


def test_a_grid_is_a_full_factorial_plus_the_base_plan(write_spec, db):
    cases = generate_cases(load_campaign(write_spec(GRID)), db)
    assert len(cases) == 5 and cases[0].base and cases[0].requested == {}
    got = [(c.requested["controller.gains.last.kp"], c.requested["controller.gains.last.kd"]) for c in cases[1:]]
    assert got == [(50, 10.0), (50, 30.0), (100, 10.0), (100, 30.0)]
    assert len({c.id for c in cases}) == 5
    for c in cases:
        plan = parse_plan(c.plan, "case")
        assert c.sha256 == plan_hash(c.plan) and c.id == c.sha256[:16]
        assert "sequence" not in c.plan["plan"] and len(plan.stages) == 5
    plan = parse_plan(cases[2].plan, "case")
    assert plan.controller.params == {"last.kp": 50.0, "last.kd": 30.0}


def test_ids_depend_on_the_resolved_plan_only(write_spec, db):
    """The same values give the same id (in another campaign too); the spec's order does not matter."""
    a = generate_cases(load_campaign(write_spec(GRID, name="a.yaml")), db)
    swapped = GRID.replace("controller.gains.last.kp", "KP").replace(
        "controller.gains.last.kd", "controller.gains.last.kp"
    )
    swapped = swapped.replace("KP", "controller.gains.last.kd").replace("[50, 100]", "[10.0, 30.0]")
    swapped = swapped.replace("{start: 10.0, stop: 30.0, num: 2}", "{values: [50, 100]}")
    b = generate_cases(load_campaign(write_spec(swapped, name="b.yaml")), db)
    assert {c.id for c in a} == {c.id for c in b}


def test_the_written_plan_is_the_resolved_plan(write_spec, db, tmp_path):
    prepared = prepare_campaign(load_campaign(write_spec(GRID)), tmp_path / "out", db)
    for c in prepared.cases:
        path = prepared.directory.plan_file(c.id)
        assert read_yaml(path) == c.plan
        text = path.read_text()
        assert f"seed {c.seed}" in text and f"lss simulate --plan {path}" in text


def test_draws_come_from_each_samples_seed(write_spec, db):
    body = """\
    campaign:
      plan: plan.yaml
      samples: 4
      seed: 11
      variations:
        - path: loads[0].force
          distribution: {kind: truncnormal, mean: 2.0, std: 1.0, low: 1.5, high: 2.5}
        - path: stage_interval
          distribution: {kind: uniform, low: 0.0, high: 0.1}
    """
    cases = generate_cases(load_campaign(write_spec(body)), db)
    assert len(cases) == 5 and [c.sample for c in cases[1:]] == [0, 1, 2, 3]
    seeds = sample_seeds(11, 4)
    for c, seed in zip(cases[1:], seeds, strict=True):
        assert c.seed == seed
        rng = np.random.default_rng(seed)
        rng.uniform(0, 1, 1)  # the truncated normal's one uniform draw
        assert c.requested["stage_interval"] == float(rng.uniform(0.0, 0.1, 1)[0])
        assert 1.5 <= c.requested["loads[0].force"] <= 2.5
        starts = [s["start"] for s in c.plan["plan"]["stages"]]
        assert starts == [i * c.requested["stage_interval"] for i in range(5)]
    again = generate_cases(load_campaign(write_spec(body, name="again.yaml")), db)
    assert [c.id for c in again] == [c.id for c in cases]


def test_material_paths_make_derived_types(write_spec, db):
    body = """\
    campaign:
      plan: plan.yaml
      samples: 2
      variations:
        - path: stages[*].material.density
          grid: {values: [2600.0]}
        - path: stages[*].material.youngs_modulus
          relative: true
          distribution: {kind: normal, mean: 1.0, std: 0.05}
    """
    cases = generate_cases(load_campaign(write_spec(body)), db)
    assert cases[0].types == {}
    for c in cases[1:]:
        names = [s["type"] for s in c.plan["plan"]["stages"]]
        assert len(set(names)) == 5 and set(names) == set(c.types)
        for i, name in enumerate(names):
            assert name.startswith("truss_bay13-")
            spec = c.types[name]
            assert spec["material"]["density"] == 2600.0
            assert spec["material"]["youngs_modulus"] == c.requested[f"stages[{i}].material.youngs_modulus"]
    shared = """\
    campaign:
      plan: plan.yaml
      variations:
        - path: stages[*].material.density
          grid: {values: [2600.0]}
    """
    grid_only = generate_cases(load_campaign(write_spec(shared, name="shared.yaml")), db)
    names = {s["type"] for s in grid_only[1].plan["plan"]["stages"]}
    assert len(names) == 1 and len(grid_only[1].types) == 1  # one derived type, shared by every instance


def test_an_invalid_case_is_a_failed_case_not_a_stopped_campaign(write_spec, db, tmp_path):
    body = GRID.replace("[50, 100]", "[50, -1.0]")
    prepared = prepare_campaign(load_campaign(write_spec(body)), tmp_path / "out", db)
    bad = [c for c in prepared.cases if c.requested.get("controller.gains.last.kp") == -1.0]
    assert len(bad) == 2 and all("controller.gains.last.kp" in c.error for c in bad)
    rows = {r["id"]: r for r in run_serial(prepared)}
    assert len(rows) == 5
    for c in bad:
        assert rows[c.id]["status"] == "failed" and "-1.0" in rows[c.id]["error"]
    assert sum(r["status"] == "ok" for r in rows.values()) == 3


def test_a_value_the_plan_ignores_fails_the_case(write_spec, db, tmp_path):
    """stage_interval only acts with a sequence: on a plan of explicit stages the read-back catches it."""
    plan = """\
plan:
  name: explicit
  stages: [{type: truss_bay13}, {type: truss_bay13, start: 0.1}]
  t_end: 0.3
  controller: {enabled: true}
"""
    body = "campaign:\n  plan: plan.yaml\n  variations:\n    - path: stage_interval\n      grid: {values: [0.2]}\n"
    prepared = prepare_campaign(load_campaign(write_spec(body, plan=plan)), tmp_path / "out", db)
    rows = run_serial(prepared)
    assert rows[0]["status"] == "ok"
    assert rows[1]["status"] == "failed"
    assert "requested values not applied: stage_interval: requested 0.2, applied 0.1" in rows[1]["error"]


def test_gains_are_read_back_from_the_law(write_spec, db, tmp_path):
    """A gain that params override elsewhere is not applied; the base case records the law's defaults."""
    plan = """\
plan:
  name: overridden
  sequence: c5
  t_end: 0.1
  controller: {enabled: true, params: {last.kd: 7.0}}
"""
    body = (
        "campaign:\n  plan: plan.yaml\n  variations:\n    - path: controller.gains.last.kd\n      grid: {values: [9.0]}\n"
        "    - path: controller.gains.first.kp\n      grid: {values: [120.0]}\n"
    )
    rows = run_serial(prepare_campaign(load_campaign(write_spec(body, plan=plan)), tmp_path / "out", db))
    assert rows[0]["applied"] == {"controller.gains.last.kd": 7.0, "controller.gains.first.kp": 100.0}
    assert rows[1]["status"] == "failed" and "controller.gains.last.kd: requested 9.0, applied 7.0" in rows[1]["error"]


def test_material_values_are_read_back_from_the_built_model(write_spec, db, tmp_path):
    body = """\
    campaign:
      plan: plan.yaml
      samples: 1
      variations:
        - path: stages[*].damping.stiffness_proportional
          distribution: {kind: uniform, low: 0.001, high: 0.003}
    """
    rows = run_serial(prepare_campaign(load_campaign(write_spec(body)), tmp_path / "out", db))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["applied"]["stages[0].damping.stiffness_proportional"] == 0.002
    values = [rows[1]["applied"][f"stages[{i}].damping.stiffness_proportional"] for i in range(5)]
    assert len(set(values)) == 5 and all(0.001 <= v <= 0.003 for v in values)
    assert math.isfinite(rows[1]["peak_tip_m"]) and rows[1]["peak_tip_m"] > 0


def test_a_rerun_runs_only_the_missing_cases(write_spec, db, tmp_path):
    spec = load_campaign(write_spec(GRID))
    first = prepare_campaign(spec, tmp_path / "out", db)
    first.tasks = first.tasks[:2]
    run_serial(first)
    again = prepare_campaign(spec, tmp_path / "out", db)
    assert len(again.done) == 2 and len(again.tasks) == 3
    assert {t["id"] for t in again.tasks}.isdisjoint(again.done)


@pytest.mark.parametrize("path", ["stages[4].type", "swaps", "controller.law"])
def test_other_paths_apply(write_spec, db, tmp_path, path):
    values = {
        "stages[4].type": "[panel_2x1]",
        "swaps": "[[{t: 0.05, substructure: 5, law: off}]]",
        "controller.law": "[pd_local]",
    }[path]
    body = f"campaign:\n  plan: plan.yaml\n  variations:\n    - path: {path}\n      grid: {{values: {values}}}\n"
    rows = run_serial(prepare_campaign(load_campaign(write_spec(body)), tmp_path / "out", db))
    assert [r["status"] for r in rows] == ["ok", "ok"], rows[1]["error"]
