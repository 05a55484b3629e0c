"""``lss bench --quick`` runs end to end and writes valid JSON (not timed: the figures are not checked).

It starts processes (a fresh one per MDMA size and control-design command, a local Dask cluster):
run it under the shared lock, ``flock /tmp/lss-heavy.lock .venv/bin/python -m pytest -q tests/bench``.
"""

import contextlib
import io
import json
from pathlib import Path

import pytest

from lss_cli.main import main


@pytest.fixture(scope="module")
def quick_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["bench", "--quick", "--json", str(out / "b.json"), "--plot", str(out / "b.png")]) == 0
    res = json.loads((out / "b.json").read_text())
    res["table"] = printed.getvalue()
    return res, out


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
    loops = {r["plan"]: r for r in res["simulate_loop"]}
    assert set(loops) == {"v18", "c10"} and loops["v18"]["n"] == 18 and loops["c10"]["closed_loop"]
    for r in loops.values():
        assert r["steps"] == 500 and r["simulate_ms"] > r["physics_ms"] > 0  # the loop does the steps and more
        assert r["loop_ms"] == pytest.approx(r["simulate_ms"] - r["physics_ms"])
    (camp,) = res["campaign"]
    assert camp["cases"] == 8 and camp["failed"] == 0 and camp["t_end"] == 5.0
    assert camp["ratio"] == pytest.approx(camp["serial_s"] / camp["cluster_s"])
    assert 0 < camp["cluster_cpu_ms"] <= camp["cluster_case_ms"] * 1.01
    assert [r["command"] for r in res["linear"]] == [
        "lss stability --plan c5 --no-plots",
        "lss linearize --plan c10 --stage 10 --modes 10",
    ]
    assert all(r["exit"] == 0 and r["wall_s"] > 0 and r["peak_rss_mib"] > 50 for r in res["linear"])
    assert [r["command"] for r in res["figures"]] == ["lss simulate --plan km300 --t-end 0.2", "lss plot km300.npz"]
    assert all(r["exit"] == 0 and r["wall_s"] > 0 and r["peak_rss_mib"] > 50 for r in res["figures"])
    assert res["distributed_km"] == []  # the kilometre rows only with --km
    assert [(r["law"], r["n"]) for r in res["law_batch"]] == [
        ("pd_consensus", 100),
        ("pd_consensus", 500),
        ("pd_local", 100),
        ("pd_local", 500),
    ]
    assert all(r["per_node_us"] > 0 and r["batch_us"] > 0 for r in res["law_batch"])
    assert all(r["speedup"] == pytest.approx(r["per_node_us"] / r["batch_us"]) for r in res["law_batch"])
    assert "simulate loop" in res["table"] and "throughput ratio" in res["table"] and "batch+gather" in res["table"]
    assert {t["target"] for t in res["targets"]} >= {"MDMA step at N=18 (ms)"}
    assert (out / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_bag_losses_count_what_a_bag_lacks_of_each_step(tmp_path):
    import yaml

    from lss_cli.bench_distributed import _bag_losses

    counts = {"/clock": 101, "/lss/plant/step": 100, "/lss/substructure_1/measurement": 101,
              "/lss/substructure_2/measurement": 98, "/lss/substructure_1/control": 7}  # fmt: skip
    meta = {"rosbag2_bagfile_information": {"topics_with_message_count": [
        {"topic_metadata": {"name": k}, "message_count": v} for k, v in counts.items()]}}  # fmt: skip
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert _bag_losses(tmp_path, 2, 100) == 1  # the default bag: /clock and /lss/plant/step only
    assert _bag_losses(tmp_path, 2, 100, streams=True) == 1 + 3
    assert _bag_losses(tmp_path, 3, 100, streams=True) == 1 + 3 + 101  # substructure 3's topic is missing altogether
    assert _bag_losses(tmp_path / "none", 2, 100) is None


def test_the_distributed_targets_are_checked_from_the_rows():
    from lss_cli.bench_report import check_targets

    rows = [
        {"n": 18, "deploy": "composed", "record": False, "steps_per_s": 1200.0, "startup_s": 1.0},
        {"n": 18, "deploy": "composed", "record": True, "steps_per_s": 900.0, "startup_s": 1.0, "bag_lost_messages": 0},
        {"n": 18, "deploy": "process", "record": False, "steps_per_s": 150.0, "startup_s": 12.0},
        {"n": 100, "deploy": "hosts:2", "record": False, "steps_per_s": 120.0, "startup_s": 3.0},
    ]
    res = {"per_step": [], "mdma_scaling": [], "append": [], "distributed": rows}
    got = {t["target"]: t["holds"] for t in check_targets(res)}
    assert got["N=18 composed steps/s"] and got["N=18 composed start-up (s)"]
    assert not got["N=18 composed slowdown with a bag"]  # 25 % slower with a bag: over 15 %
    assert got["N=18 composed bag lost messages"]
    assert not got["N=18 process steps/s"] and not got["N=18 process start-up (s)"]
    assert got["N=100 hosts:2 steps/s"]


def test_the_n18_targets_take_the_median_over_rounds_and_pair_each_bag_with_its_round():
    from lss_cli.bench_distributed import recording_slowdowns
    from lss_cli.bench_report import check_targets

    def row(record, rnd, rate, lost=0):
        r = {"n": 18, "deploy": "hosts:2", "record": record, "round": rnd, "steps_per_s": rate, "startup_s": 2.0}
        return {**r, "bag_lost_messages": lost} if record else r

    # Each round's no-bag run is made before and after its bag. The first round's machine slows down
    # (800, then 600: the bag's 630 is 10 % below their mean, 21 % below the first alone); the second
    # round is slow throughout (400 -> 380, 5 %).
    plain = [row(False, 0, 800.0), row(False, 0, 600.0), row(False, 1, 400.0), row(False, 1, 400.0)]
    plain += [row(False, 2, 700.0), row(False, 2, 700.0)]
    recorded = [row(True, 0, 630.0), row(True, 1, 380.0), row(True, 2, 560.0, lost=2)]
    slow = recording_slowdowns(plain, recorded)
    assert [round(v, 6) for v in slow] == [0.1, 0.05, 0.2]
    res = {"per_step": [], "mdma_scaling": [], "append": [], "distributed": plain + recorded}
    got = {t["target"]: t for t in check_targets(res)}
    assert got["N=18 hosts:2 steps/s"]["value"] == 650.0 and got["N=18 hosts:2 steps/s"]["holds"]
    assert round(got["N=18 hosts:2 slowdown with a bag"]["value"], 6) == 0.1  # the median of the pairs
    # (a median of all rates, 700 against 560, would say 20 %)
    assert got["N=18 hosts:2 bag lost messages"]["value"] == 2 and not got["N=18 hosts:2 bag lost messages"]["holds"]


def test_each_n18_round_runs_without_a_bag_before_and_after_the_bags(monkeypatch):
    from lss_cli import bench_distributed as bench

    made = []

    def fake_run(cmd, log, row):
        out = Path(cmd[cmd.index("--out") + 1])
        out.mkdir(parents=True)
        kind = "streams" if "--record-streams" in cmd else ("no" if "--no-record" in cmd else "bag")
        made.append((row["n"], row["round"], cmd[cmd.index("--deploy") + 1], kind))
        plan = Path(cmd[cmd.index("--plan") + 1]).read_text()
        assert f"t_end: {bench.DISTRIBUTED_T_END['composed']}" in plan and row["t_end"] == 40.0
        (out / "summary.json").write_text(json.dumps({"steps_per_s": 100.0, "startup_s": 1.0}))
        row["_sampler"] = None
        return 0, "clean run"

    monkeypatch.setattr(bench, "_run_sampled", fake_run)
    rows = bench.distributed_rows(sizes=(6, 18), deploys=("composed",), stream_sizes=(18,), rounds=2)
    assert made == [
        (6, 0, "composed", "no"), (6, 0, "composed", "bag"),
        (18, 0, "composed", "no"), (18, 0, "composed", "bag"), (18, 0, "composed", "streams"), (18, 0, "composed", "no"),
        (18, 1, "composed", "no"), (18, 1, "composed", "bag"), (18, 1, "composed", "streams"), (18, 1, "composed", "no"),
    ]  # fmt: skip
    assert [r["steps_per_s"] for r in rows] == [100.0] * len(made)


def test_the_distributed_table_names_the_simulated_time_its_rows_ran():
    from lss_cli import bench_report as bench

    rows = [{"n": 18, "deploy": "composed", "record": False, "round": 0, "t_end": 5.0, "steps_per_s": 900.0,
             "wall_s": 3.0}]  # fmt: skip
    res = {"quick": False, "machine": "test", "per_step": [], "mdma_scaling": [], "append": [], "distributed": rows}
    res["targets"] = bench.check_targets(res)
    text = bench.table_text(res)
    assert "simulated: composed 5 s)" in text
