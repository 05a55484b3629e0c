"""``lss run`` refuses bad options, outputs and runs it cannot serve before any process starts (exit 2, one line)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import pytest

from lss_cli import run_options, run_preflight
from lss_cli.main import main
from lss_core.errors import InputError

C5_SHORT = """
plan:
  name: c5short
  sequence: c5
  t_end: 2.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


def _refused(capsys, out, *argv):
    code = main(["run", "--plan", "c5", "--out", str(out), "--no-plots", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("lss run: error: ")
    assert not (out / "launch.log").exists()  # nothing was started
    return err


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--command-timeout", "nan"], "--command-timeout"),
        (["--command-timeout", "inf"], "--command-timeout"),
        (["--command-timeout", "-1"], "--command-timeout"),
        (["--command-timeout", "0"], "--command-timeout"),
        (["--free-running", "-1"], "--free-running"),
        (["--free-running", "nan"], "--free-running"),
        (["--free-running", "0"], "0 would be lockstep"),
        (["--domain", "300"], "0-232"),
        (["--domain", "233"], "0-232"),
        (["--domain", "-1"], "0-232"),
        (["--t-end", "nan"], "--t-end"),
        (["--t-end", "-2"], "--t-end"),
        (["--t-end", "0.001"], "larger than t_end"),
        (["--record-streams", "--no-record"], "not with --no-record"),
    ],
)
def test_bad_options_exit_2_before_anything_starts(tmp_path, isolated_db, capsys, argv, words):
    err = _refused(capsys, tmp_path / "run", *argv)
    assert words in err


def test_a_bad_ros_domain_id_in_the_environment_is_refused(tmp_path, isolated_db, capsys, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "250")
    assert "$ROS_DOMAIN_ID" in _refused(capsys, tmp_path / "run")
    monkeypatch.setenv("ROS_DOMAIN_ID", "abc")
    assert "$ROS_DOMAIN_ID" in _refused(capsys, tmp_path / "run")


def test_domain_limits():
    assert run_options.domain_id(argparse.Namespace(domain=0)) == 0
    assert run_options.domain_id(argparse.Namespace(domain=232)) == 232
    with pytest.raises(InputError):
        run_options.domain_id(argparse.Namespace(domain=233))
    # participants that fit: domain 232 leaves room for 63 (ports up to 65535), low domains for 100
    assert run_preflight.participant_limit(0) == 100
    assert run_preflight.participant_limit(232) == 63


def test_out_on_an_existing_file_is_refused(tmp_path, isolated_db, capsys):
    target = tmp_path / "a_file"
    target.write_text("x")
    err = _refused(capsys, target)
    assert "not a directory" in err


def test_out_on_a_read_only_file_system_is_refused(isolated_db, capsys):
    from pathlib import Path

    out = Path("/sys/lss_run_out_test")  # sysfs is read-only here, even for root
    err = _refused(capsys, out)
    assert "cannot be written" in err


def test_t_end_1e9_is_refused_with_the_estimate(tmp_path, isolated_db, capsys):
    err = _refused(capsys, tmp_path / "run", "--t-end", "1e9")
    assert "100,000,000,000 steps" in err and "~100 bytes" in err and "free" in err
    assert not (tmp_path / "run").exists()  # not even the directory was made


def test_t_end_1e9_without_a_bag_is_refused_for_memory(tmp_path, isolated_db, capsys):
    err = _refused(capsys, tmp_path / "run", "--t-end", "1e9", "--no-record")
    assert "memory" in err and "available" in err


def _many(n: int) -> str:
    return "plan:\n  name: many\n  t_end: 1.0\n  controller: {enabled: true, law: pd_consensus}\n  stages:\n" + "".join(
        f"    - {{type: truss_bay13, start: {0.01 * i:g}}}\n" for i in range(n)
    )


def test_ten_thousand_controller_processes_are_refused_with_the_reason(tmp_path, isolated_db, capsys):
    plan = tmp_path / "many.yaml"
    plan.write_text(_many(10_000))
    code = main(["run", "--plan", str(plan), "--out", str(tmp_path / "run"), "--no-plots"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1
    assert "participants" in err or "memory" in err
    assert "--deploy hosts:K or composed" in err
    assert not (tmp_path / "run" / "launch.log").exists()


def test_the_estimate_counts_the_streams_only_when_they_are_recorded(tmp_path):
    from lss_core.plan import load_plan

    plan_file = tmp_path / "many.yaml"
    plan_file.write_text(_many(7))  # t_end 1 s at h = 0.01 s: 100 steps, controllers on
    plan = load_plan(str(plan_file), sequences=lambda name: [])
    assert run_preflight.estimate(plan, record=True, plots=False)["messages"] == 100 * 2  # clock, plant step
    # + the ack, 7 measurements and 7 commands a step
    assert run_preflight.estimate(plan, record=True, plots=False, streams=True)["messages"] == 100 * (3 + 2 * 7)
    assert run_preflight.estimate(plan, record=False, plots=False, streams=True)["messages"] == 0


def test_the_limits_allow_a_thousand_substructures_composed(tmp_path):
    from lss_core.plan import load_plan

    plan_file = tmp_path / "many.yaml"
    plan_file.write_text(_many(1000))
    plan = load_plan(str(plan_file), sequences=lambda name: [])
    args = argparse.Namespace(deploy=run_options.parse_deploy("composed"), no_record=False, no_plots=False)
    need = run_preflight.check_resources(plan, args, tmp_path, 0)
    assert need["substructures"] == 1000
    assert need["steps"] == 100


@pytest.mark.parametrize("text, parsed", [("process", ("process", 0)), ("composed", ("composed", 0)),
                                          ("hosts", ("hosts", 2)), ("hosts:5", ("hosts", 5)),
                                          ("external", ("external", 0))])  # fmt: skip
def test_the_deployments_parse(text, parsed):
    deploy = run_options.parse_deploy(text)
    assert (deploy.name, deploy.hosts) == parsed
    assert run_options.parse_deploy(deploy.text()) == deploy  # the summary's text parses back


@pytest.mark.parametrize("text", ["hosts:0", "hosts:x", "host", "process:2", "", "none"])
def test_a_bad_deployment_is_refused_before_anything_starts(text, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--plan", "c5", "--out", str(tmp_path / "run"), "--deploy", text])
    assert exc.value.code == 2 and "--deploy" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_a_thousand_substructures_over_two_hosts_are_two_participants(tmp_path):
    from lss_core.plan import load_plan

    plan_file = tmp_path / "many.yaml"
    plan_file.write_text(_many(1000))
    plan = load_plan(str(plan_file), sequences=lambda name: [])
    args = argparse.Namespace(deploy=run_options.parse_deploy("hosts:2"), no_record=True, no_plots=True)
    assert run_preflight.check_resources(plan, args, tmp_path, 0)["substructures"] == 1000


def test_t_end_and_swaps_of_the_command_line_are_in_the_resolved_plan_every_node_reads(tmp_path, isolated_db):
    """lss run's parameters name DIR/plan.resolved.yaml and its hash; the file holds --t-end and --swap."""
    from lss_cli.common import with_cli_swaps
    from lss_cli.main import build_parser
    from lss_cli.run_config import run_parameters
    from lss_core.database import open_database
    from lss_core.plan import load_plan
    from lss_core.resolved_plan import RESOLVED_PLAN_FILE, read_resolved_plan

    src = tmp_path / "c5short.yaml"
    src.write_text(C5_SHORT)
    out = tmp_path / "run"
    args = build_parser().parse_args(
        ["run", "--plan", str(src), "--out", str(out), "--t-end", "0.5", "--swap", "0.2:3:pd_local:kp=50"]
    )
    db = open_database(isolated_db, create=True, readonly=True)
    plan = with_cli_swaps(load_plan(str(src), sequences=db.sequence).with_overrides(t_end=args.t_end), args.swap)
    params = run_parameters(plan, args, str(isolated_db), out, out / "summary.json")
    resolved = read_resolved_plan(out / RESOLVED_PLAN_FILE)
    for node in ("/lss/plant", "/lss/assembly_manager"):
        assert params[node]["plan_file"] == str(resolved.path) and params[node]["plan_hash"] == resolved.sha256
    again = resolved.plan
    assert again.t_end == 0.5 and again.name == "c5short" and len(again.stages) == 5
    assert [(sw.t, sw.substructure, sw.law, sw.params["last.kp"]) for sw in again.swaps] == [(0.2, 3, "pd_local", 50.0)]
    # No physics and no reader of lss run's own in the parameters: the plan file has the one, the launch file the other.
    for p in params.values():
        assert not {"h", "rho_inf", "mass", "u_max", "plan", "watchers", "wait_for_recorder"} & set(p)
        assert p["wait_for_readers"] == ""


def test_help_lists_t_end_and_the_exit_codes():
    out = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "run", "--help"],
        capture_output=True,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
        check=True,
    ).stdout
    assert "--t-end" in out and "130" in out and "0-232" in out


def test_the_estimate_counts_the_3d_view():
    """c5 for 2 s: ``lss run --plan c5 --t-end 2 --no-plots`` wrote a 226,192-byte bag (zstd), 160,458 B of it the
    21 views of /lss/visualization; the estimate left the view out and said 74,000 B."""
    from lss_core.plan import load_plan

    plan = load_plan("c5", sequences=lambda name: ["truss_bay13"] * 5).with_overrides(t_end=2.0)
    need = run_preflight.estimate(plan, record=True, plots=False)
    assert need["bag_bytes"] >= 0.9 * 226_192
    assert 0.9 * 160_458 <= need["view_bytes"] <= 1.2 * 160_458
    assert run_preflight.estimate(plan, record=False, plots=False)["bag_bytes"] == 0


def test_a_thousand_controller_processes_are_refused_up_front_with_the_estimate_and_what_fits(
    tmp_path, isolated_db, capsys
):
    """Issue 23 item 4: N = 1000 in the process deployment (1000 Python processes) is refused before anything
    starts, with the estimate (memory per process x N against this machine, its cores) and what fits."""
    plan = tmp_path / "k1000.yaml"
    plan.write_text(_many(1000))
    code = main(["run", "--plan", str(plan), "--out", str(tmp_path / "run"), "--no-plots", "--deploy", "process"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert "1000 processes x ~70 MB" in err and "available" in err, err
    cores = run_preflight.usable_cores()
    assert f"on {cores} core" in err and f"{run_preflight.process_deployment_limit()} here" in err, err
    assert "--deploy hosts:K or composed" in err and "--deploy hosts:" in err, err
    assert not (tmp_path / "run").exists()  # nothing started, not even the directory


def test_the_process_deployment_takes_its_measured_limit_and_refuses_one_more(tmp_path):
    from lss_core.plan import load_plan

    limit = run_preflight.process_deployment_limit(cores=2)
    assert limit == 30  # measured: N = 30 ran clean on 2 cores, N = 60 did not (docs/faults.md)
    args = argparse.Namespace(
        deploy=run_options.parse_deploy("process"), no_record=True, no_plots=True, record_streams=False
    )
    for n, refused in (
        (run_preflight.process_deployment_limit(), False),
        (run_preflight.process_deployment_limit() + 1, True),
    ):
        plan_file = tmp_path / f"n{n}.yaml"
        plan_file.write_text(_many(n))
        plan = load_plan(str(plan_file), sequences=lambda name: [])
        if refused:
            with pytest.raises(InputError, match="measured to work up to"):
                run_preflight.check_resources(plan, args, tmp_path, 0)
        else:
            run_preflight.check_resources(plan, args, tmp_path, 0)
    hosts = argparse.Namespace(deploy=run_options.parse_deploy("hosts:2"), no_record=True, no_plots=True)
    plan_file = tmp_path / "n1000.yaml"
    plan_file.write_text(_many(1000))
    run_preflight.check_resources(load_plan(str(plan_file), sequences=lambda name: []), hosts, tmp_path, 0)


def test_the_process_deployment_limit_can_be_set_for_measuring_another_machine():
    env = run_preflight.PROCESS_LIMIT_ENV
    assert run_preflight.process_deployment_limit(cores=2, environ={env: "45"}) == 45
    for bad in ("0", "x", "-3", "2.5"):
        with pytest.raises(InputError, match=env):
            run_preflight.process_deployment_limit(cores=2, environ={env: bad})


@pytest.mark.parametrize(
    ("plan", "expected"),
    [
        ("assembly10", 1),  # stages end by a rule: only the first is there at step 0
        ("sps_segment", 1),  # one attached every 8 s
        ("c5", 5),  # all five at t = 0
        ("km300", 300),
        ("spine1000", 0),  # open loop: no controllers
    ],
)
def test_the_start_up_line_counts_the_controllers_step_0_waits_for(plan, expected, isolated_db):
    """lss run's start-up progress says "k of N controllers up": N is what step 0 needs, not every stage's."""
    from lss_cli.common import open_db, resolve_plan
    from lss_cli.run import _controllers_at_step_0

    db = open_db(argparse.Namespace(database=None))
    assert _controllers_at_step_0(resolve_plan(plan, sequences=db.sequence)) == expected


@pytest.mark.parametrize(
    "name, n, t_end, measured",
    [
        # lss run --plan km1000 --deploy hosts:2 --no-plots (t_end 1 s; the default bag): 1 view of 1000
        ("km1000", 1000, 1.0, 1_401_870),
        # the same with --t-end 5 (tools/measure_throughput.py's bag runs): 3 views
        ("km1000", 1000, 5.0, 8_122_270),
        ("km300", 300, 5.0, 5_035_388),  # km300 hosts:2 --t-end 5: 8 views of 300
    ],
)
def test_the_bag_estimate_at_scale_follows_the_views_the_plant_publishes(name, n, t_end, measured):
    """The plant publishes a view of many substructures on every k-th step of its 10 Hz grid only (at most
    visualization_bytes_per_s: sim_node.view_stride); the estimate counted one on every step of the grid:
    21.0 MB for the 1.4 MB km1000 bag (15x), 98.7 MB for 8.1 MB, 29.7 MB for km300's 5.0 MB. It stays an
    upper bound (the plant step counted uncompressed: the bags held 8-20 of its 34 B per substructure)."""
    from lss_core.plan import load_plan

    plan = load_plan(name, sequences=lambda _name: ["truss_bay13"] * n).with_overrides(t_end=t_end)
    need = run_preflight.estimate(plan, record=True, plots=False)
    assert measured <= need["bag_bytes"] <= 4 * measured, need
