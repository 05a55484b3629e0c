"""The documented hand launch: the parameters file ``lss run`` wrote runs under the launch file alone.

``ros2 launch lss_msgs lss_run.launch.yaml params_file:=DIR/params.yaml`` (here
with the project's launch runner, ``lss launch``, which reads the same file)
must run the plan again, clean: ``params.yaml`` names no node that only
``lss run`` starts (its monitor once made the hand launch wait 60 s and blame
the recorder), and the nodes read the same resolved plan, so the run is the
same run.
"""

import json
import subprocess
import sys

import pytest
from conftest import REPO, ros_env

from lss_core.auth import KEY_FILE_ENV
from lss_core.resolved_plan import RESOLVED_PLAN_FILE, read_resolved_plan

PLAN = """
plan:
  name: hand3
  stages: [{type: truss_bay13}, {type: truss_bay13, start: 0.3}, {type: truss_bay13, start: 0.6}]
  t_end: 1.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2, each_stage: true}
  controller: {enabled: true, law: pd_consensus, gains: {last: {kd: 20.0}}}
"""

#: The run's figures that must be the same in the hand-launched run (physics, not wall time).
SAME = ("plan", "stages", "types", "stage_start_times_s", "peak_control_force_n", "peak_y_m", "steps", "h_s")


@pytest.mark.parametrize("deploy", ["process", "composed"])
def test_a_params_file_written_by_lss_run_runs_clean_under_the_launch_file_alone(tmp_path, domain, isolated_db, deploy):
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(PLAN)
    out = tmp_path / "run"
    first = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan_file), "--out", str(out), "--no-plots",
         "--deploy", deploy],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert first.returncode == 0, first.stdout + first.stderr
    by_lss_run = json.loads((out / "summary.json").read_text())
    params = (out / "params.yaml").read_text()
    assert "lss_run_monitor" not in params and "recorder" not in params
    resolved = read_resolved_plan(out / RESOLVED_PLAN_FILE)
    assert resolved.sha256 in params and by_lss_run["plan_sha256"] == resolved.sha256

    (out / "summary.json").unlink()
    launch_file = (
        REPO
        / "msgs_config"
        / "launch"
        / ("lss_run_composed.launch.yaml" if deploy == "composed" else "lss_run.launch.yaml")
    )
    hand = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "launch", str(launch_file), f"params_file:={out / 'params.yaml'}",
         f"bag:={out / 'bag2'}"],
        env={**env, KEY_FILE_ENV: str(out / "run.key")}, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    output = hand.stdout + hand.stderr
    assert hand.returncode == 0, output
    assert "did not appear" not in output and "ending the run" not in output, output
    by_hand = json.loads((out / "summary.json").read_text())
    assert by_hand["end_code"] == 0, by_hand
    assert {k: by_hand[k] for k in SAME} == {k: by_lss_run[k] for k in SAME}
    assert (out / "bag2" / "metadata.yaml").is_file()
