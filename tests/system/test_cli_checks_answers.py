"""The tools that talk to a run check what answers them (issue 21, security round 3 leftovers 1 and 2).

1. ``lss controller list`` prints only what the run signed: each host's ``list_controllers`` answer
   (lss_msgs/srv/ListControllers, signed for the run and the request's nonce by
   ``message_auth.list_answer``) and each controller's newest command with the run's MAC. Rogues on the
   domain: a server on the real host's name that answers first (a forged list), a host of their own
   (an unsigned list), a node named like a controller and unsigned commands with a newer step. None of
   theirs is printed as the run's; the output says which key and run id it checked with.
2. A tool that has the run's key but no run id (no ``DIR/run.id``, no ``--run-id``, no ``$LSS_RUN_ID``)
   says that the run id is missing and how to give it, instead of blaming the run's answer as a rogue's.

The run's side is played in this process by servers and a writer that sign as a run of ``lss run``
does (the key and a run id); the tools run as ``lss`` subprocesses.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest
from conftest import ros_env

rclpy = pytest.importorskip("rclpy")
srv = pytest.importorskip("lss_msgs.srv")
msg = pytest.importorskip("lss_msgs.msg")

from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV, RunKey, Signer, new_run_id, write_run_id  # noqa: E402
from lss_ros import message_auth, ros_graph  # noqa: E402

GOOD_HOST = "/lss/controller_host_good"
ROGUE_HOST = "/lss/controller_host_rogue"
INCARNATION = 4242


def lss(*args) -> list:
    return [sys.executable, "-m", "lss_cli.main", *map(str, args)]


class Graph:
    """Nodes of this process on ``domain``, each spun by a thread of its own until :meth:`close`."""

    def __init__(self, domain: int) -> None:
        from rclpy.context import Context

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.stop = threading.Event()
        self.threads, self.nodes = [], []

    def node(self, name: str):
        from rclpy.executors import SingleThreadedExecutor

        node = rclpy.create_node(name, namespace=ros_graph.NAMESPACE, context=self.ctx)
        ex = SingleThreadedExecutor(context=self.ctx)
        ex.add_node(node)

        def spin():
            while not self.stop.is_set():
                ex.spin_once(timeout_sec=0.05)

        t = threading.Thread(target=spin, daemon=True)
        t.start()
        self.threads.append(t)
        self.nodes.append(node)
        return node

    def close(self) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(2)
        for n in self.nodes:
            n.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture()
def run_dir(tmp_path):
    """DIR with run.key and run.id, as lss run writes them; returns (DIR, the run's signer)."""
    key = RunKey.generate()
    key.write(tmp_path / "run.key")
    run_id = new_run_id()
    write_run_id(tmp_path / "run.id", run_id)
    return tmp_path, Signer(key, run_id)


def _command(signer, i: int, step: int, u: float, law: str):
    cmd = msg.ControlCommand(substructure=i, step=step, u=u, law=law)
    return message_auth.sign(signer, cmd) if signer is not None else cmd


def _publish_every(node, topic: str, message, period: float = 0.1):
    pub = node.create_publisher(msg.ControlCommand, topic, ros_graph.qos_profiles()["control"])
    node.create_timer(period, lambda: pub.publish(message))


def test_controller_list_prints_only_what_the_run_signed(domain, run_dir):
    directory, run = run_dir
    graph = Graph(domain)
    try:
        # The run: a host holding controller 2 (its answer signed by message_auth.list_answer, 0.3 s late so
        # the rogue on its name answers first) and controller 2's signed commands.
        host = graph.node("controller_host_good")
        service = f"{GOOD_HOST}/list_controllers"

        def good_list(request, response):
            time.sleep(0.3)
            return message_auth.list_answer(run, request, response, service, INCARNATION, [("/lss/controller_2", 5, 2)])

        host.create_service(srv.ListControllers, service, good_list)
        _publish_every(host, ros_graph.control_topic(2), _command(run, 2, 10, 0.25, "pd_consensus"))

        # The rogues: a server on the real host's name (answers at once), a host of their own, a node named
        # controller_9 with unsigned commands, and unsigned commands for controller 2 with a newer step.
        def forged_list(name, index):
            def answer(request, response):
                response.success, response.incarnation = True, 1
                response.full_node_names, response.unique_ids, response.substructures = [name], [1], [index]
                return response

            return answer

        rogue = graph.node("rogue_server")
        rogue.create_service(srv.ListControllers, service, forged_list("/lss/controller_8", 8))
        rogue_host = graph.node("controller_host_rogue")
        rogue_host.create_service(
            srv.ListControllers, f"{ROGUE_HOST}/list_controllers", forged_list("/lss/controller_7", 7)
        )
        fake = graph.node("controller_9")
        _publish_every(fake, ros_graph.control_topic(9), _command(None, 9, 99, 5.0, "rogue_law"))
        _publish_every(rogue, ros_graph.control_topic(2), _command(None, 2, 10**6, 5.0, "rogue_law"))
        time.sleep(1.0)  # every server and writer on the graph before the tool looks

        env = ros_env(domain)
        env.pop(KEY_FILE_ENV, None)
        env.pop(RUN_ID_ENV, None)
        res = subprocess.run(
            lss("controller", "list", "--key", directory, "--domain", domain),
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        graph.close()
    out, err = res.stdout, res.stderr
    assert res.returncode == 0, out + err
    # Which key and run it checked with, on stderr (as lss control) and in the listing's head.
    assert f"for run {run.run_id}" in err, err
    assert f"controllers on the graph: 2 (checked with {(directory / 'run.key').resolve()} for run {run.run_id})" in out
    # The run's own: controller 2's signed command, the host's signed answer.
    assert "/lss/controller_2: law pd_consensus, step 10, U = 0.25 N" in out, out
    assert f"hosted by {GOOD_HOST} (its signed answer)" in out, out
    assert f"host {GOOD_HOST} (incarnation {INCARNATION}): 1 controllers" in out, out
    # The rogues': counted or said, never printed as the run's.
    assert "rogue_law" not in out and "controller_8" not in out and "controller_7" not in out, out
    assert "/lss/controller_9: no authentic command yet" in out and "without the run's MAC ignored" in out, out
    assert f"{ROGUE_HOST}/list_controllers: no answer signed for this run" in out, out
    assert f"dropped 1 answer from {service} not signed with the run's key" in err, err


@pytest.mark.parametrize("verb", ["control", "controller switch", "controller list"])
def test_a_tool_with_the_key_but_no_run_id_says_the_run_id_is_missing(domain, run_dir, tmp_path, verb):
    directory, run = run_dir
    # The key alone, in a directory without run.id (copied as a user might, to talk to the run).
    lone = tmp_path / "elsewhere"
    lone.mkdir()
    (lone / "copy.key").write_text((directory / "run.key").read_text())
    (lone / "copy.key").chmod(0o600)
    graph = Graph(domain)
    try:
        node = graph.node("run_servers")
        for service, srv_type in [
            (ros_graph.PLANT_CONTROL_SERVICE, srv.ManagerControl),
            (ros_graph.switch_law_service(2), srv.SwitchControlLaw),
        ]:

            def handler(request, response, service=service):
                refused = message_auth.request_refusal(run, request, service=service)
                response.ok, response.message = refused is None, refused or "done"
                return response

            node.create_service(srv_type, service, message_auth.answering(run, handler, service))
        service = f"{GOOD_HOST}/list_controllers"
        node.create_service(
            srv.ListControllers,
            service,
            lambda q, r: message_auth.list_answer(run, q, r, service, INCARNATION, [("/lss/controller_2", 5, 2)]),
        )
        time.sleep(1.0)
        args = {
            "control": ["control", "pause"],
            "controller switch": ["controller", "switch", 2, "pd_local"],
            "controller list": ["controller", "list"],
        }[verb]
        env = ros_env(domain)
        env.pop(KEY_FILE_ENV, None)
        env.pop(RUN_ID_ENV, None)
        started = time.monotonic()
        res = subprocess.run(
            lss(*args, "--key", lone / "copy.key", "--domain", domain),
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        took = time.monotonic() - started
    finally:
        graph.close()
    out, err = res.stdout, res.stderr
    # What is missing and how to give it; the run's answer is not called a rogue's.
    assert "no run id" in err and "--run-id DIR/run.id" in err and "$LSS_RUN_ID" in err, err
    assert f"no run.id beside {(lone / 'copy.key').resolve()}" in err, err
    assert "dropped" not in err and "rogue" not in err, err
    if verb == "controller list":
        assert res.returncode == 0, out + err
        assert "NOT checked against a run: no run id" in out, out
        assert "hosted by" not in out, out
    else:
        assert res.returncode == 2, out + err
        assert "did not answer" not in out and "no answer" not in out, out
        assert took < 4.5, took  # said once the answer came, not after the whole 5 s timeout
