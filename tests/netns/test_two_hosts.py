"""Controllers on another machine: a run across two network namespaces joined by a veth pair.

Namespace ``a`` runs ``lss run --deploy external`` (plant, manager, recorder) and a controller host
for substructures 1-2; namespace ``b`` (the "other machine") runs ``lss host`` for 3-5. Discovery is
LOCALHOST plus a static peer on each side (``--peer``), so the two find each other over the veth
and nowhere else. The namespaces share /dev/shm, but Fast DDS takes its shared-memory path only
between participants with the same host id (a hash of the machine's IPv4 addresses, which differ
here): everything between the two goes over the veth, as between two machines (cutting it stops it).
"""

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from system_conftest import ros_env

from lss_core.auth import RunKey
from lss_core.lockstep.host_ranges import parse_substructures

PLAN = """
plan:
  name: c5net
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}}
  controller: {{enabled: true, law: pd_consensus}}
"""
COMMAND_TIMEOUT = 1.0
#: A law swap of a remote controller (host b's substructure 4) during the run: its switch_law service is
#: called across the link, and the run must still equal the single-host run with the same swap.
SWAP = ("--swap", "1.5:4:off")


def lss(*args) -> list:
    return [sys.executable, "-m", "lss_cli.main", *map(str, args)]


def _bag_messages(bag) -> dict:
    """(topic, step, substructure) -> the fields of every measurement and command in the bag (MACs left out)."""
    from mcap_ros2.reader import read_ros2_messages

    out = {}
    for path in sorted(bag.glob("*.mcap")):
        for m in read_ros2_messages(str(path)):
            topic, msg = m.channel.topic, m.ros_msg
            if topic.endswith("/measurement"):
                fields = (
                    msg.stage,
                    msg.y,
                    msg.ydot,
                    msg.tip_z,
                    msg.tip_zdot,
                    msg.header.stamp.sec,
                    msg.header.stamp.nanosec,
                )
            elif topic.endswith("/control"):
                fields = (msg.u, msg.law, msg.header.stamp.sec, msg.header.stamp.nanosec)
            else:
                continue
            key = (topic, msg.step, msg.substructure)
            assert key not in out, f"{key} twice in {bag}"
            out[key] = fields
    return out


def _start_two_host_run(ns, tmp_path, domain, db, t_end, out_name, extra=()):
    plan = tmp_path / "plan.yaml"
    plan.write_text(PLAN.format(t_end=t_end))
    key = RunKey.generate().write(tmp_path / f"{out_name}.key")
    env = ros_env(domain, LSS_DATABASE=db)
    out = tmp_path / out_name
    run = ns.popen(
        ns.a,
        lss(
            "run",
            "--plan",
            plan,
            "--deploy",
            "external",
            "--key",
            key,
            "--peer",
            ns.addr_b,
            "--out",
            out,
            "--no-plots",
            "--record-streams",  # the bag is compared measurement by measurement, command by command
            "--host-wait",
            60,
            "--command-timeout",
            COMMAND_TIMEOUT,
            "--domain",
            domain,
            *extra,
        ),
        env=env,
        log=tmp_path / f"{out_name}-run.log",
    )
    hosts = [
        ns.popen(
            ns.a,
            lss(
                "host",
                "--substructures",
                "1-2",
                "--name",
                "controller_host_a",
                "--key",
                key,
                "--peer",
                ns.addr_b,
                "--domain",
                domain,
            ),
            env=env,
            log=tmp_path / f"{out_name}-host-a.log",
        ),
        ns.popen(
            ns.b,
            lss(
                "host",
                "--substructures",
                "3-5",
                "--name",
                "controller_host_b",
                "--key",
                key,
                "--peer",
                ns.addr_a,
                "--domain",
                domain,
            ),
            env=env,
            log=tmp_path / f"{out_name}-host-b.log",
        ),
    ]
    return out, run, hosts


def _logs(tmp_path) -> str:
    parts = []
    for p in sorted(tmp_path.rglob("*.log")):
        text = p.read_text(errors="replace").splitlines()
        parts.append(f"--- {p.relative_to(tmp_path)}\n" + "\n".join(text[-25:]))
    return "\n".join(parts)


def _wait(proc, timeout, tmp_path):
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"pid {proc.pid} did not exit within {timeout} s\n{_logs(tmp_path)}")


def test_a_run_across_two_namespaces_equals_the_single_host_run(two_namespaces, tmp_path, domain, isolated_db):
    ns = two_namespaces
    t_end = 3.0
    # The same plan on one host (the root namespace, loopback), two controller hosts of its own.
    plan = tmp_path / "plan.yaml"
    plan.write_text(PLAN.format(t_end=t_end))
    ref_out = tmp_path / "single"
    ref = subprocess.run(
        lss(
            "run",
            "--plan",
            plan,
            "--deploy",
            "hosts:2",
            "--out",
            ref_out,
            "--no-plots",
            "--record-streams",
            "--domain",
            domain,
            *SWAP,
        ),
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert ref.returncode == 0, ref.stdout + ref.stderr
    tx_before = ns.tx_packets(ns.b, ns.veth_b)
    out, run, hosts = _start_two_host_run(ns, tmp_path, domain, isolated_db, t_end, "two", SWAP)
    assert _wait(run, 300, tmp_path) == 0, _logs(tmp_path)
    assert [_wait(h, 60, tmp_path) for h in hosts] == [0, 0], _logs(tmp_path)  # each exits with the run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["deploy"] == "external:2"
    assert summary["controller_hosts"] == {"/lss/controller_host_a": "1-2", "/lss/controller_host_b": "3-5"}
    # Host b's controllers really ran over the link: it sent on the veth, the only way out of either
    # namespace (nothing but lo and the veth is in them).
    assert ns.tx_packets(ns.b, ns.veth_b) > tx_before
    assert sorted(ns.interfaces(ns.a)) == sorted(["lo", ns.veth_a])
    assert sorted(ns.interfaces(ns.b)) == sorted(["lo", ns.veth_b])
    single, two = _bag_messages(ref_out / "bag"), _bag_messages(out / "bag")
    steps = round(t_end / 0.01) + 1
    assert len(single) == 2 * 5 * steps  # every measurement and command of every step
    assert two == single  # bit for bit: the same floats, laws, stages and stamps
    laws = {fields[1] for (topic, step, i), fields in two.items() if topic.endswith("/control") and i == 4}
    assert laws == {"pd_consensus", "off"}  # the swap of the remote controller happened


def test_a_link_cut_mid_run_is_substituted_and_the_loop_resumes_when_it_comes_back(
    two_namespaces, tmp_path, domain, isolated_db
):
    ns = two_namespaces
    observed = tmp_path / "plant_status.jsonl"
    observed.touch()
    env = ros_env(domain)
    ns.popen(
        ns.a,
        [sys.executable, str(Path(__file__).with_name("plant_observer.py")), observed],
        env=env,
        log=tmp_path / "observer.log",
    )
    # Long enough for what the test does after step 300 (list, switch, cut, 3 s down, reconnect: 10-20 s of
    # wall time) at any rate the loop reaches: 4000 steps at 511 steps/s ended the run before the link was up.
    out, run, hosts = _start_two_host_run(ns, tmp_path, domain, isolated_db, 200.0, "cut")

    def reports():
        return [json.loads(line) for line in observed.read_text().splitlines() if line.strip()]

    def wait_for(predicate, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            found = [r for r in reports() if predicate(r)]
            if found:
                return found[0]
            if run.poll() is not None:
                break
            time.sleep(0.02)
        pytest.fail(f"{what}: not within {timeout} s\n{_logs(tmp_path)}")

    wait_for(lambda r: r["step"] >= 300 and r["lost"] == "-", 120, "step 300 with every controller answering")
    # lss controller list and switch from the plant's side see and reach the remote controllers.
    cli_env = ros_env(domain)
    listed = ns.run(
        ns.a,
        lss("controller", "list", "--domain", domain, "--peer", ns.addr_b),
        env=cli_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert listed.returncode == 0, listed.stderr
    assert "controllers on the graph: 5" in listed.stdout, listed.stdout
    assert "/lss/controller_4: law pd_consensus" in listed.stdout, listed.stdout
    key = tmp_path / "cut.key"
    switched = ns.run(
        ns.a,
        lss(
            "controller",
            "switch",
            4,
            "dvf",
            "--param",
            "gain=20",
            "--key",
            key,
            "--run-id",
            out / "run.id",
            "--domain",
            domain,
            "--peer",
            ns.addr_b,
        ),
        env=cli_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert switched.returncode == 0, switched.stdout + switched.stderr
    checked_at = time.time()
    wait_for(lambda r: r["wall"] > checked_at and r["lost"] == "-", 30, "a status after the switch")
    cut_at = time.time()
    ns.link_down(ns.b)
    first = wait_for(
        lambda r: r["wall"] > cut_at and set(r["lost"].split(",")) & {"3", "4", "5"},
        20,
        "a remote controller reported lost",
    )
    lost = wait_for(
        lambda r: r["wall"] > cut_at and set(r["lost"].split(",")) >= {"3", "4", "5"},
        20,
        "the remote controllers reported lost",
    )
    detected, all_detected = first["wall"] - cut_at, lost["wall"] - cut_at
    assert set(lost["lost"].split(",")) == {"3", "4", "5"}  # the local controllers 1-2 still answer
    time.sleep(3.0)  # the link stays down; the plant goes on with the timeout policy meanwhile
    during = reports()[-1]
    assert during["step"] > lost["step"] + 50, (lost, during)
    up_at = time.time()
    ns.link_up(ns.b)
    back = wait_for(lambda r: r["wall"] > up_at and r["lost"] == "-", 30, "the remote controllers answering again")
    resumed = back["wall"] - up_at
    print(
        f"link cut: a remote controller lost after {detected:.3f} s, all three after {all_detected:.3f} s; "
        f"link up: answering again after {resumed:.3f} s"
    )
    # Each remote controller is given up on one command timeout after the first step it does not answer:
    # the first within one timeout of the cut; one that had already answered the step being waited on
    # misses the next step, a timeout later.
    assert detected <= COMMAND_TIMEOUT + 0.5, detected
    assert all_detected <= 2 * COMMAND_TIMEOUT + 0.5, all_detected
    code = _wait(run, 300, tmp_path)
    assert code == 1, _logs(tmp_path)  # a degraded run: commands were substituted
    assert [_wait(h, 60, tmp_path) for h in hosts] == [0, 0], _logs(tmp_path)
    status = json.loads((out / "summary.json").read_text())["plant_status"]
    assert {k for k, v in status.items() if k.startswith("timeouts_") and int(v)} == {
        "timeouts_3",
        "timeouts_4",
        "timeouts_5",
    }
    assert status["lost_controllers"] == "-"
    # The plant waited one command timeout for each, not more (its log: "... after W s: hold_last").
    # One line per step for the controllers newly lost at it ("controller 3" or "controllers 3-5").
    waits = re.findall(
        r"no command from controllers? ([0-9,-]+) for step \d+ after ([\d.]+) s", (out / "launch.log").read_text()
    )
    assert sorted({i for ranges, _ in waits for i in parse_substructures(ranges)}) == [3, 4, 5], waits
    assert all(float(w) <= 1.1 * COMMAND_TIMEOUT for _, w in waits), waits
