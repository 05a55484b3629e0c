"""lss_cli.process_cpu: roles from command lines, CPU by role over a window, per step."""

import contextlib
import os

from lss_cli.process_cpu import TreeSampler, role_of, stepping_cpu_per_step


def test_each_process_of_a_run_gets_its_role():
    assert role_of("/venv/bin/python /venv/lib/sim_node/plant --ros-args -r __node:=plant") == "plant"
    assert role_of("/venv/bin/python /venv/lib/sim_node/assembly_manager --ros-args") == "manager"
    assert role_of("/venv/bin/python /venv/lib/sim_node/recorder --ros-args") == "recorder"
    assert role_of("/venv/bin/python /venv/lib/sim_node/container --ros-args") == "composed"
    assert role_of("python -m controller_nodes.host --ros-args -r __node:=controller_host_1") == "hosts"
    assert role_of("python -m controller_nodes.controller_node --ros-args") == "controllers"
    assert role_of("python -m lss_cli.main launch x.launch.yaml") == "launcher"
    assert role_of("/venv/bin/python /venv/bin/lss run --plan c5") == "lss run"
    assert role_of("sleep 10") == "other"


def _sampler(samples):
    s = TreeSampler(0)
    s.samples = samples
    return s


def test_cpu_by_role_sums_the_processes_present_in_both_samples():
    a = (100.0, {1: ("plant", 1.0), 2: ("hosts", 2.0), 3: ("hosts", 0.5), 4: ("recorder", 0.2)})
    b = (102.0, {1: ("plant", 2.0), 2: ("hosts", 3.0), 3: ("hosts", 1.5), 5: ("controllers", 9.0)})
    wall, roles = _sampler([a, b]).cpu_by_role(100.1, 101.9)
    assert wall == 2.0 and roles == {"plant": 1.0, "hosts": 2.0}  # 4 ended, 5 started between: left out


def test_the_cpu_per_step_is_that_of_the_stepping_divided_by_its_steps():
    # 1000 steps from t = 10 to 20 (100 steps/s); the plant uses 0.5 s of CPU per wall s, the hosts 1.0.
    samples = [(8.0 + t, {1: ("plant", 0.5 * t), 2: ("hosts", 1.0 * t)}) for t in range(15)]
    got = stepping_cpu_per_step(_sampler(samples), 10.0, 20.0, 1000)
    assert got["window_s"] == 10.0
    assert abs(got["by_role"]["plant"] - 5.0) < 1e-9 and abs(got["by_role"]["hosts"] - 10.0) < 1e-9  # ms per step
    assert abs(got["cores_busy"] - 1.5) < 1e-9 and abs(got["total_ms_per_step"] - 15.0) < 1e-9
    assert stepping_cpu_per_step(_sampler(samples), None, 20.0, 1000) is None


def test_a_real_process_tree_is_sampled():
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        sampler = TreeSampler(os.getpid())
        sampler.sample()
        while True:  # until the busy child has used 0.2 s of CPU since the first sample (or the test times out)
            with contextlib.suppress(subprocess.TimeoutExpired):
                child.wait(0.05)
            sampler.sample()
            wall, roles = sampler.cpu_by_role(sampler.samples[0][0], sampler.samples[-1][0])
            if roles.get("other", 0.0) > 0.2:
                break
            assert child.poll() is None
    finally:
        child.kill()
        child.wait()
    assert wall > 0.0 and roles["other"] <= wall * os.cpu_count() + 0.05  # no more CPU than the cores had
