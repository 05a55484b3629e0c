"""``lss bench --quick`` runs end to end and writes valid JSON (not timed: the figures are not checked)."""

import json

import pytest

from lss_cli.main import main


@pytest.fixture(scope="module")
def quick_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    assert main(["bench", "--quick", "--json", str(out / "b.json"), "--plot", str(out / "b.png")]) == 0
    return json.loads((out / "b.json").read_text()), out


def test_quick_bench_writes_every_row_group(quick_result):
    res, out = quick_result
    assert res["quick"] is True and res["h"] == 0.01
    assert [r["n"] for r in res["per_step"]] == [6, 18]
    for r in res["per_step"]:
        assert r["mdma_ms"] > 0 and r["tdma_ms"] > 0
        # OpenSeesPy: a measured time or a plain "not installed", never a made-up number.
        assert (r["opensees_ms"] is None) == ("opensees_note" in r)
        if r["opensees_ms"] is not None:
            # Same model, same scheme from a = 0: the OpenSeesPy row times the same computation.
            assert r["opensees_vs_mdma_rel_diff"] < 1e-8
    assert [r["n"] for r in res["mdma_scaling"]] == [18, 100]
    assert all(r["dof"] == 168 * r["n"] and r["multipliers"] == 12 * r["n"] for r in res["mdma_scaling"])
    assert [r["n"] for r in res["append"]] == [2, 10, 18, 100]
    for r in res["append"]:
        parts = ("block", "constraint_rows", "state", "factor_extension", "reinitialization")
        assert r["mdma_total_ms"] == pytest.approx(sum(r[f"mdma_{p}_ms"] for p in parts))
        assert r["tdma_rebuild_ms"] > 0
    assert res["distributed"] == [] and res["distributed_note"] == "--quick"
    assert {t["target"] for t in res["targets"]} >= {"MDMA step at N=18 (ms)"}
    assert (out / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lockstep_rate_is_parsed_from_the_plant_log_line():
    from lss_cli.bench import STEPS_RE

    line = "[plant-1] [INFO] [lss.plant]: stopped at step 400 (t = 4 s), 18 substructures; 312 steps/s after start-up"
    assert STEPS_RE.findall(line) == ["312"]
