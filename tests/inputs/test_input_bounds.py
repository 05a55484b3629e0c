"""Input that costs more than it says is refused: huge values in messages, alias bombs, deep
nesting, giant integers, non-physical material and sizes, non-finite results."""

import numpy as np
import pytest

from lss_core.errors import MAX_SHOWN, InputError
from lss_core.yaml_io import MAX_DEPTH, parse_yaml_text

#: A 7-level alias "bomb": 9^7 = 4.8 million values from a few hundred bytes.
BOMB = "".join(
    f"{name}: &{name} [{', '.join([f'*{prev}'] * 9) if prev else ', '.join(['x'] * 9)}]\n"
    for name, prev in zip("abcdefg", ["", *"abcdef"])
)


def test_an_error_shows_a_bounded_value():
    huge = [[list(range(1000))] * 1000] * 1000
    for value in (huge, "a" * 100_000, 10**5000, {i: i for i in range(10_000)}):
        text = str(InputError("f.yaml", "x", value, "bad"))
        assert len(text) < MAX_SHOWN + 40, text[:300]
    assert str(InputError("f.yaml", "plan.h", 1.5, "bad")) == "f.yaml: plan.h = 1.5: bad"


def test_an_alias_bomb_is_refused_before_it_expands():
    assert len(BOMB) < 400
    with pytest.raises(InputError, match="expands to more than") as info:
        parse_yaml_text(BOMB, "bomb.yaml")
    assert "bomb.yaml" in str(info.value) and "line" in info.value.field


def test_shared_aliases_within_the_limit_still_load():
    data = parse_yaml_text("a: &a {k: 1}\nb: *a\nc: [*a, *a]\n", "ok.yaml")
    assert data == {"a": {"k": 1}, "b": {"k": 1}, "c": [{"k": 1}, {"k": 1}]}


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 5000])
def test_deep_nesting_is_refused(depth):
    with pytest.raises(InputError, match="nests deeper than"):
        parse_yaml_text("x: " + "[" * depth + "]" * depth, "deep.yaml")


def test_a_5000_digit_integer_is_refused_not_a_traceback():
    with pytest.raises(InputError, match="cannot be read"):
        parse_yaml_text("plan: {t_end: " + "9" * 5000 + "}", "digits.yaml")


def test_the_bomb_in_a_plan_and_in_a_seed_is_refused_with_the_file(tmp_path, isolated_db):
    from lss_cli.main import main

    plan = tmp_path / "bomb_plan.yaml"
    plan.write_text(BOMB + "plan: {t_end: 1.0, sequence: c5}\n")
    assert main(["simulate", "--plan", str(plan), "--out", str(tmp_path / "x.npz")]) == 2
    seed = tmp_path / "bomb_seed.yaml"
    seed.write_text("schema_version: 1\nextra:\n" + "".join("  " + line + "\n" for line in BOMB.splitlines()))
    assert main(["db", "import", str(seed)]) == 2


PLATE = """
schema_version: 1
substructure_types:
  thin_panel:
    kind: plate
    geometry: {size_x: 1.0, size_y: 1.0, thickness: THICKNESS}
    mesh: {nx: 2, ny: 2}
    material: {youngs_modulus: 7.0e10, density: 2700.0, poisson_ratio: 0.3}
    damping: {stiffness_proportional: 0.002}
    frames:
      root: {x: 0.0}
      tip: {x: 1.0}
      sensor: {x: 0.5, y: 0.5}
      actuator: {x: 0.5, y: 0.5}
"""


@pytest.mark.parametrize("thickness", ["1.0e-300", "-0.01", "50.0"])
def test_a_plate_of_a_non_physical_thickness_is_refused(thickness):
    from lss_core.seed import parse_seed

    with pytest.raises(InputError, match="thickness") as info:
        parse_seed(parse_yaml_text(PLATE.replace("THICKNESS", thickness), "thin.yaml"), "thin.yaml")
    text = str(info.value)
    assert "thin.yaml" in text and "geometry.thickness" in text
    assert "greater than or equal to 0.00001" in text or "less than or equal to 1" in text


def test_the_bounds_are_documented_in_formats_md():
    from pathlib import Path

    from lss_core.elements.schema import PHYSICAL_BOUNDS

    text = (Path(__file__).resolve().parents[2] / "docs" / "formats.md").read_text()
    low, high = PHYSICAL_BOUNDS["thickness"]
    assert f"plate thickness h, m ({low:g} .. {high:g})" in text


def test_a_result_that_is_not_finite_is_not_a_success():
    from lss_cli.simulate import non_finite
    from lss_core.dynamics.simulation import SimulationResult

    t = np.arange(4) * 0.01
    y = np.array([[0.0, np.nan], [1.0, np.nan], [2.0, 0.5], [3.0, 0.4]])  # substructure 2 from step 2
    good = SimulationResult(t, y, y, y, y, np.zeros(4), np.zeros(4), np.array([0, 2]), {"stages_assembled": 2})
    assert non_finite(good) == ""
    y_bad = y.copy()
    y_bad[3, 1] = np.inf
    bad = SimulationResult(t, y_bad, y, y, y, np.zeros(4), np.zeros(4), np.array([0, 2]), {"stages_assembled": 2})
    assert "tip_z of substructure 2 at t = 0.03 s" in non_finite(bad)
    res = np.array([0.0, 0.0, np.nan, 0.0])
    diverged = SimulationResult(t, y, y, y, y, res, np.zeros(4), np.array([0, 2]), {"stages_assembled": 2})
    assert "constraint_residual from t = 0.02 s" in non_finite(diverged)
    unattached = SimulationResult(
        t,
        y[:, :1].repeat(2, 1) * [1, np.nan],
        y,
        y,
        y,
        np.zeros(4),
        np.zeros(4),
        np.array([0, 0]),
        {"stages_assembled": 1},
    )
    assert non_finite(unattached) == ""
