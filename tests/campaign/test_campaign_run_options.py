"""The timeout policy as a campaign variable: ``run.timeout_policy``, an option of the run, not of the plan.

A law that gives 1 N for its first steps and then NaN (a controller that fails) makes the policy
matter offline: ``hold_last`` keeps applying 1 N, ``zero`` applies 0, ``abort`` ends the run, and
the case is recorded as failed. Each case's policy is read back, its hash includes the policy
(``hold_last``, the default, is the base plan's case), and its plan header says how to reproduce it.
"""

import json
import math

import pytest

from lss_core.campaign.cases import generate_cases
from lss_core.campaign.prepare import prepare_campaign, run_serial
from lss_core.campaign.spec import load_campaign
from lss_core.control import registry
from lss_core.control.base import ControlLaw
from lss_core.errors import InputError

GOOD_STEPS = 20


class FlakyLaw(ControlLaw):
    """1 N on the last substructure for its first GOOD_STEPS calls, then NaN; 0 elsewhere."""

    name = "flaky_test_law"
    description = "test law that fails after a few steps"

    def __init__(self, **parameters):
        super().__init__(**parameters)
        self.calls = 0

    def compute(self, own, neighbours, position):
        if position != "last":
            return 0.0
        self.calls += 1
        return 1.0 if self.calls <= GOOD_STEPS else math.nan


@pytest.fixture()
def flaky_law(monkeypatch):
    class EntryPoint:
        name = FlakyLaw.name

        def load(self):
            return FlakyLaw

    monkeypatch.setattr(
        registry, "entry_points", lambda group: [EntryPoint()] if group == registry.ENTRY_POINT_GROUP else []
    )


PLAN = """\
plan:
  name: flaky
  sequence: c5
  t_end: 1.0
  controller: {enabled: true, law: flaky_test_law}
"""
SPEC = """\
campaign:
  plan: plan.yaml
  variations:
    - path: run.timeout_policy
      grid: {values: [hold_last, zero, abort]}
"""


def test_each_policy_is_run_read_back_and_hashed(flaky_law, write_spec, db, tmp_path):
    campaign = load_campaign(write_spec(SPEC, plan=PLAN))
    cases = generate_cases(campaign, db)
    # hold_last is the default: that case is the base plan's; zero and abort are cases of their own.
    assert [c.run for c in cases] == [
        {"timeout_policy": "hold_last"},
        {"timeout_policy": "zero"},
        {"timeout_policy": "abort"},
    ]
    assert cases[0].base and len({c.id for c in cases}) == 3
    assert cases[1].plan == cases[2].plan == cases[0].plan  # one plan, three runs
    prepared = prepare_campaign(campaign, tmp_path / "out", db)
    rows = {r["id"]: r for r in run_serial(prepared)}
    hold, zero, abort = (rows[c.id] for c in cases)
    for row, policy in ((hold, "hold_last"), (zero, "zero"), (abort, "abort")):
        assert row["applied"] == {"run.timeout_policy": policy}
    assert hold["status"] == zero["status"] == "ok"
    steps = round(1.0 / 0.01) + 1
    assert hold["substituted_commands"] == zero["substituted_commands"] == steps - GOOD_STEPS
    assert hold["peak_u_N"] == 1.0 and zero["peak_u_N"] == 1.0
    assert hold["rms_u_N"] > zero["rms_u_N"]  # 1 N held to the end against 1 N for 20 steps
    assert hold["peak_tip_m"] != zero["peak_tip_m"]
    assert abort["status"] == "failed" and "LawFailure" in abort["error"]
    assert f"at step {GOOD_STEPS}" in abort["error"]
    header = (tmp_path / "out" / "cases" / cases[1].id / "plan.yaml").read_text().splitlines()
    assert any(
        line.startswith("# Reproduce: lss simulate --plan") and line.endswith("--timeout-policy zero")
        for line in header
    )
    record = json.loads((tmp_path / "out" / "cases" / cases[1].id / "case.json").read_text())
    assert record["run"] == {"timeout_policy": "zero"}


def test_an_unknown_policy_is_a_failed_case(flaky_law, write_spec, db):
    spec = SPEC.replace("[hold_last, zero, abort]", "[zero, hold]")
    cases = generate_cases(load_campaign(write_spec(spec, plan=PLAN)), db)
    bad = [c for c in cases if c.run.get("timeout_policy") == "hold"]
    assert len(bad) == 1 and "run.timeout_policy = 'hold': must be one of hold_last, zero, abort" in bad[0].error


@pytest.mark.parametrize(
    ("path", "reason"),
    [
        ("run.timeout", "run takes timeout_policy"),
        ("run", "run takes timeout_policy"),
    ],
)
def test_other_run_paths_are_refused(write_spec, path, reason):
    spec = f"""\
    campaign:
      plan: plan.yaml
      variations:
        - path: {path}
          grid: {{values: [zero]}}
    """
    with pytest.raises(InputError, match=reason):
        load_campaign(write_spec(spec))


def test_a_run_option_cannot_be_relative(write_spec, db):
    spec = """\
    campaign:
      plan: plan.yaml
      variations:
        - path: run.timeout_policy
          relative: true
          grid: {values: [2.0]}
    """
    with pytest.raises(InputError, match="a run option is not a number to scale"):
        generate_cases(load_campaign(write_spec(spec)), db)


def test_the_reproduce_line_of_a_policy_case_gives_its_result(flaky_law, write_spec, db, campaign_db, tmp_path):
    """The ``# Reproduce:`` line of the ``zero`` case, run as written (plus --database, --out), gives that case."""
    import numpy as np

    from lss_cli.main import main

    campaign = load_campaign(write_spec(SPEC, plan=PLAN))
    cases = generate_cases(campaign, db)
    prepared = prepare_campaign(campaign, tmp_path / "out", db)
    rows = {r["id"]: r for r in run_serial(prepared)}
    zero = cases[1]
    header = (tmp_path / "out" / "cases" / zero.id / "plan.yaml").read_text().splitlines()
    line = next(x for x in header if x.startswith("# Reproduce: "))
    argv = line.removeprefix("# Reproduce: lss ").split()
    out = tmp_path / "zero.npz"
    assert main([*argv, "--database", str(campaign_db), "--out", str(out)]) == 0
    tip = np.load(out)["tip_z"]
    assert float(np.nanmax(np.abs(tip))) == rows[zero.id]["peak_tip_m"]
    abort = next(
        x
        for x in (tmp_path / "out" / "cases" / cases[2].id / "plan.yaml").read_text().splitlines()
        if x.startswith("# Reproduce: ")
    )
    assert (
        main(
            [
                *abort.removeprefix("# Reproduce: lss ").split(),
                "--database",
                str(campaign_db),
                "--out",
                str(tmp_path / "abort.npz"),
            ]
        )
        == 3
    )
