"""The campaign spec: validated like a plan, every error naming file, field and value."""

from __future__ import annotations

import pytest

from lss_core.campaign.paths import EVERY, PathError, get_value, parse_path, set_value
from lss_core.campaign.spec import builtin_campaign_names, load_campaign
from lss_core.errors import InputError

GRID = """\
campaign:
  plan: plan.yaml
  variations:
    - path: controller.gains.last.kp
      grid: {values: [50, 100]}
    - path: loads[0].force
      grid: {start: 1.0, stop: 3.0, num: 3}
"""


def test_a_grid_spec_parses(write_spec):
    c = load_campaign(write_spec(GRID))
    assert c.name == "spec" and c.method == "mdma" and c.samples is None
    assert [str(v.path) for v in c.variations] == ["controller.gains.last.kp", "loads[0].force"]
    assert c.variations[0].values == (50, 100)
    assert c.variations[1].values == (1.0, 2.0, 3.0)
    assert c.plan.name == "plan.yaml"


def test_a_log_range_is_geometric(write_spec):
    body = GRID.replace("{start: 1.0, stop: 3.0, num: 3}", "{start: 1.0, stop: 100.0, num: 3, spacing: log}")
    assert load_campaign(write_spec(body)).variations[1].values == pytest.approx((1.0, 10.0, 100.0))


@pytest.mark.parametrize(
    ("old", "new", "field", "value"),
    [
        (
            "    - path: loads[0].force\n",
            "    - path: loads[0].forse\n",
            "campaign.variations[1].path",
            "loads[0].forse",
        ),
        (
            "controller.gains.last.kp",
            "controller.gains.tip.kp",
            "campaign.variations[0].path",
            "controller.gains.tip.kp",
        ),
        ("controller.gains.last.kp", "sequence", "campaign.variations[0].path", "sequence"),
        ("controller.gains.last.kp", "loads[*].force", "campaign.variations[0].path", "loads[*].force"),
        ("{values: [50, 100]}", "{values: [50], num: 3}", "campaign.variations[0].grid.values", [50]),
        ("{start: 1.0, stop: 3.0, num: 3}", "{start: 1.0, num: 3}", "campaign.variations[1].grid.stop", None),
        ("{start: 1.0, stop: 3.0, num: 3}", "{start: 1.0, stop: 3.0, num: 0}", "campaign.variations[1].grid.num", 0),
        ("  plan: plan.yaml\n", "  plan: nosuchplan\n", "campaign.plan", "nosuchplan"),
        ("  plan: plan.yaml\n", "  plan: missing.yaml\n", "campaign.plan", "missing.yaml"),
        ("  plan: plan.yaml\n", "  plan: plan.yaml\n  colour: red\n", "campaign.colour", "red"),
        ("  plan: plan.yaml\n", "  plan: plan.yaml\n  samples: 4\n", "campaign.samples", 4),
        ("  plan: plan.yaml\n", "  plan: plan.yaml\n  method: euler\n", "campaign.method", "euler"),
        ("loads[0].force", "controller.gains.last.kp", "campaign.variations[1].path", "controller.gains.last.kp"),
    ],
)
def test_spec_errors_name_file_field_and_value(write_spec, old, new, field, value):
    path = write_spec(GRID.replace(old, new))
    with pytest.raises(InputError) as err:
        load_campaign(path)
    assert err.value.source == str(path)
    assert err.value.field == field
    assert err.value.value == value


@pytest.mark.parametrize(
    ("dist", "field", "value"),
    [
        ("{kind: normal, mean: 1.0}", "campaign.variations[0].distribution.std", None),
        ("{kind: normal, mean: 1.0, std: -1.0}", "campaign.variations[0].distribution.std", -1.0),
        ("{kind: uniform, low: 2.0, high: 1.0}", "campaign.variations[0].distribution.high", 1.0),
        ("{kind: lognormal, mu: 0.0, sigma: 0.1, mean: 3.0}", "campaign.variations[0].distribution.mean", 3.0),
        ("{kind: cauchy, mean: 1.0}", "campaign.variations[0].distribution.kind", "cauchy"),
    ],
)
def test_distribution_errors(write_spec, dist, field, value):
    body = f"campaign:\n  plan: plan.yaml\n  samples: 2\n  variations:\n    - path: loads[0].force\n      distribution: {dist}\n"
    with pytest.raises(InputError) as err:
        load_campaign(write_spec(body))
    assert (err.value.field, err.value.value) == (field, value)


def test_a_distribution_needs_samples(write_spec):
    body = "campaign:\n  plan: plan.yaml\n  variations:\n    - path: t_end\n      distribution: {kind: uniform, low: 1, high: 2}\n"
    with pytest.raises(InputError) as err:
        load_campaign(write_spec(body))
    assert err.value.field == "campaign.samples"


def test_grid_and_distribution_together_are_refused(write_spec):
    body = (
        "campaign:\n  plan: plan.yaml\n  samples: 2\n  variations:\n    - path: t_end\n"
        "      grid: {values: [1.0]}\n      distribution: {kind: uniform, low: 1, high: 2}\n"
    )
    with pytest.raises(InputError) as err:
        load_campaign(write_spec(body))
    assert err.value.field == "campaign.variations[0].path" and "exactly one" in err.value.reason


def test_relative_grid_values_are_numbers(write_spec):
    body = (
        "campaign:\n  plan: plan.yaml\n  variations:\n    - path: controller.law\n      relative: true\n"
        "      grid: {values: [pd_local]}\n"
    )
    with pytest.raises(InputError) as err:
        load_campaign(write_spec(body))
    assert (err.value.field, err.value.value) == ("campaign.variations[0].grid.values", "pd_local")


def test_the_root_key_is_required(write_spec):
    path = write_spec("plan:\n  t_end: 1.0\n")
    with pytest.raises(InputError) as err:
        load_campaign(path)
    assert err.value.field == "campaign"


def test_the_builtin_campaigns_parse():
    names = builtin_campaign_names()
    assert {"gain_sweep_c10", "dispersion_assembly10"} <= set(names)
    for name in names:
        load_campaign(name)


def test_an_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(InputError) as err:
        load_campaign("no_such_campaign")
    assert err.value.value == "no_such_campaign" and "gain_sweep_c10" in err.value.reason


def test_paths_parse_get_and_set():
    p = parse_path("stages[*].material.youngs_modulus")
    assert p.tokens == ("stages", EVERY, "material", "youngs_modulus") and p.is_material and p.every
    assert str(p.for_instance(3)) == "stages[3].material.youngs_modulus"
    assert parse_path("loads[0].force").tokens == ("loads", 0, "force")
    data = {"loads": [{"force": 1.0}], "controller": {"enabled": True}}
    set_value(data, ("controller", "gains", "last", "kp"), 5.0)
    assert data["controller"]["gains"] == {"last": {"kp": 5.0}}
    set_value(data, ("loads", 0, "force"), 2.0)
    assert get_value(data, ("loads", 0, "force")) == 2.0
    with pytest.raises(PathError):
        set_value(data, ("loads", 1, "force"), 2.0)
    with pytest.raises(PathError):
        get_value(data, ("swaps", 0))
    with pytest.raises(ValueError):
        parse_path("loads[0]..force")


def test_docs_campaigns_md_has_the_current_field_tables():
    """docs/campaigns.md's field reference is the schema's (lss_core.schema_docs.model_tables)."""
    from pathlib import Path

    from lss_core.campaign.spec import CampaignFileSchema
    from lss_core.schema_docs import model_tables

    text = (Path(__file__).resolve().parents[2] / "docs" / "campaigns.md").read_text()
    start = text.index("<!-- campaign-schema:")
    body = text[text.index("\n", start) + 1 : text.index("<!-- end campaign-schema -->")]
    assert body.strip() == model_tables(CampaignFileSchema, 4).strip()


def test_docs_campaigns_md_has_the_current_results_columns():
    """docs/campaigns.md's table of results.parquet is lss_core.campaign.metrics.RESULT_COLUMNS."""
    from pathlib import Path

    from lss_core.campaign.metrics import results_table_markdown

    text = (Path(__file__).resolve().parents[2] / "docs" / "campaigns.md").read_text()
    start = text.index("<!-- campaign-results:")
    body = text[text.index("\n", start) + 1 : text.index("<!-- end campaign-results -->")]
    assert body.strip() == results_table_markdown().strip()
