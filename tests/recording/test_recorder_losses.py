"""A recorder says what it missed, records the run's real writers whatever a foreign one offers, and
writes the history its writers use (issue 22 items 5 and 9, issue 21 item 3)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")
lss_msgs = pytest.importorskip("lss_msgs.msg")

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from lss_bag import read_metadata  # noqa: E402
from lss_bag.gaps import MISSING_KEY, parse_report  # noqa: E402
from lss_ros.ros_graph import PLANT_STEP_TOPIC, control_topic, measurement_topic, qos_profiles  # noqa: E402


@pytest.fixture()
def node():
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    n = rclpy.create_node("recorder_losses_publisher", context=context)
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def _recorder(tmp_path, **overrides):
    from rclpy.parameter import Parameter

    from sim_node.recorder_node import RecorderNode

    overrides.setdefault("output", str(tmp_path / "bag"))
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    params = [Parameter(name, value=value) for name, value in overrides.items()]
    return RecorderNode(context=context, parameter_overrides=params), context


def _close(recorder, context):
    rclpy.try_shutdown(context=context)
    recorder.close()
    recorder.destroy_node()


def _step(k, stage=1):
    return lss_msgs.PlantStep(step=k, stage=stage, y=[0.0] * stage, ydot=[0.0] * stage, tip_z=[0.0] * stage)


def test_steps_the_recorder_missed_are_in_the_bag_and_in_bag_info(node, tmp_path, capsys):
    from lss_cli.main import main

    qos = qos_profiles()
    steps = node.create_publisher(lss_msgs.PlantStep, PLANT_STEP_TOPIC, qos["plant_step"])
    meas = node.create_publisher(lss_msgs.SubstructureMeasurement, measurement_topic(1), qos["measurement"])
    recorder, context = _recorder(tmp_path, record_streams=True)
    try:
        wait_for(
            lambda: (recorder._discover(), {PLANT_STEP_TOPIC, measurement_topic(1)} <= set(recorder._recorded))[1],
            30.0,
            "the topics",
        )
        wait_for(lambda: meas.get_subscription_count() >= 1 and steps.get_subscription_count() >= 1, 30, "matching")
        for k in range(60):
            steps.publish(_step(k))
            if not 20 <= k < 30:  # ten measurements the recorder never gets
                meas.publish(lss_msgs.SubstructureMeasurement(stage=1, substructure=1, step=k))
        for pub in (steps, meas):
            wait_for(lambda pub=pub: pub.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "acks")
    finally:
        _close(recorder, context)
    assert recorder.missing_messages() == 10
    info = read_metadata(tmp_path / "bag")
    (row,) = parse_report((info.get("custom_data") or {}).get(MISSING_KEY))
    assert (row["topic"], row["missing"], row["ranges"]) == (measurement_topic(1), 10, [[20, 29]])
    assert main(["bag", "info", str(tmp_path / "bag")]) == 1  # a bag that misses messages is not a clean one
    text = capsys.readouterr().out
    assert "Missing:" in text and measurement_topic(1) in text and "10 of 60" in text


def test_a_recorder_that_missed_messages_exits_non_zero(node, tmp_path):
    qos = qos_profiles()
    steps = node.create_publisher(lss_msgs.PlantStep, PLANT_STEP_TOPIC, qos["plant_step"])
    bag = tmp_path / "bag"
    log = tmp_path / "recorder.log"
    env = dict(os.environ)
    with open(log, "w") as handle:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "import sys; from sim_node.recorder_node import main; sys.exit(main())",
                "--ros-args",
                "-p",
                f"output:={bag}",
                "-p",
                "discovery_period:=0.1",
            ],
            env=env,
            stdout=handle,
            stderr=subprocess.STDOUT,
        )
    try:
        wait_for(lambda: steps.get_subscription_count() >= 1, 30.0, "the recorder's subscription")
        for k in [*range(10), *range(15, 40)]:  # steps 10-14 never reach it
            steps.publish(_step(k))
        wait_for(lambda: steps.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "acks")
        time.sleep(0.5)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        code = proc.wait(30)
    text = log.read_text()
    assert code == 1, text
    assert PLANT_STEP_TOPIC in text and "5 of 40 messages missing" in text


def test_the_real_volatile_writer_is_recorded_beside_a_rogue_transient_local_one(node, tmp_path):
    """Issue 21 item 3: the rogue's latched writer came first; the real controller's commands went unrecorded."""
    from rclpy.duration import Duration

    rogue_qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rogue = node.create_publisher(lss_msgs.ControlCommand, control_topic(3), rogue_qos)
    recorder, context = _recorder(tmp_path, record_streams=True)
    try:
        wait_for(lambda: (recorder._discover(), control_topic(3) in recorder._recorded)[1], 30.0, "the topic")
        real = node.create_publisher(lss_msgs.ControlCommand, control_topic(3), qos_profiles()["control"])
        wait_for(lambda: real.get_subscription_count() >= 1, 15.0, "the recorder to match the real writer")
        for k in range(20):
            real.publish(lss_msgs.ControlCommand(substructure=3, step=k, u=0.1 * k, law="pd_consensus"))
        wait_for(lambda: real.wait_for_all_acked(Duration(seconds=1)), 30.0, "the recorder's acks")
        del rogue
    finally:
        _close(recorder, context)
    assert recorder.writer.topics[control_topic(3)] == 20


def test_the_bag_has_the_history_the_runs_writers_use_not_unknown(node, tmp_path, capsys):
    from lss_cli.main import main

    qos = qos_profiles()
    meas = node.create_publisher(lss_msgs.SubstructureMeasurement, measurement_topic(2), qos["measurement"])
    recorder, context = _recorder(tmp_path, record_streams=True)
    try:
        wait_for(lambda: (recorder._discover(), measurement_topic(2) in recorder._recorded)[1], 30.0, "the topic")
        wait_for(lambda: meas.get_subscription_count() >= 1, 30.0, "matching")
        meas.publish(lss_msgs.SubstructureMeasurement(stage=2, substructure=2, step=0))
        wait_for(lambda: meas.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "acks")
    finally:
        _close(recorder, context)
    info = read_metadata(tmp_path / "bag")
    (topic,) = [t["topic_metadata"] for t in info["topics_with_message_count"]]
    (offered,) = topic["offered_qos_profiles"]
    assert offered["history"] == "keep_last" and offered["depth"] == qos["measurement"].depth
    main(["bag", "info", str(tmp_path / "bag"), "--no-check"])
    text = capsys.readouterr().out
    assert "history unknown" not in text and f"depth {qos['measurement'].depth}" in text
    assert "recorded with reliable, volatile, depth 1000" in text


def test_a_topic_not_the_runs_is_read_again_when_a_writer_it_cannot_match_appears(node, tmp_path):
    from rclpy.duration import Duration
    from std_msgs.msg import String

    latched = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    first = node.create_publisher(String, "/lss/extra/notes", latched)
    recorder, context = _recorder(tmp_path)
    try:
        wait_for(lambda: (recorder._discover(), "/lss/extra/notes" in recorder._recorded)[1], 30.0, "the topic")
        volatile = node.create_publisher(String, "/lss/extra/notes", 10)
        wait_for(
            lambda: (recorder._discover(), volatile.get_subscription_count() >= 1)[1], 15.0, "a reader that matches"
        )
        for k in range(5):
            volatile.publish(String(data=f"n{k}"))
        wait_for(lambda: volatile.wait_for_all_acked(Duration(seconds=1)), 30.0, "acks")
        del first
    finally:
        _close(recorder, context)
    assert recorder.writer.topics["/lss/extra/notes"] == 5
