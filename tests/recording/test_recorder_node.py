"""The recorder node in a subprocess, fed by publishers of this test process.

DDS stays on loopback (tests/conftest.py sets ROS_AUTOMATIC_DISCOVERY_RANGE)
in the domain $ROS_DOMAIN_ID, which the subprocess inherits.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
lss_msgs = pytest.importorskip("lss_msgs.msg")

from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from lss_bag import message_definitions as md  # noqa: E402
from lss_bag import read_metadata  # noqa: E402
from lss_ros.ros_graph import (  # noqa: E402
    ASSEMBLY_STATE_TOPIC,
    COMMAND_BATCH_TOPIC,
    PLANT_STEP_TOPIC,
    STEP_ACK_TOPIC,
    control_topic,
    measurement_topic,
    qos_profiles,
)

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages

# rosbags parses message definitions with lark, which imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

RECORDER = [sys.executable, "-c", "from sim_node.recorder_node import main; main()", "--ros-args"]


@pytest.fixture()
def node():
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    n = rclpy.create_node("recorder_test_publisher", context=context)
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown(context=context)


def start_recorder(tmp_path: Path, *ros_args: str) -> tuple[subprocess.Popen, Path]:
    log = tmp_path / f"recorder_{len(list(tmp_path.glob('recorder_*.log')))}.log"
    env = dict(os.environ)
    assert env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST" and env.get("ROS_DOMAIN_ID")
    with open(log, "w") as handle:
        proc = subprocess.Popen([*RECORDER, *ros_args], env=env, stdout=handle, stderr=subprocess.STDOUT)
    return proc, log


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


def publish_at(publisher, messages, rate_hz: float, also=None) -> None:
    period = 1.0 / rate_hz
    start = time.monotonic()
    for k, msg in enumerate(messages):
        delay = start + k * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        publisher.publish(msg)
        if also is not None:
            also()


def test_recorder_records_latched_periodic_and_late_topics(node, tmp_path):
    qos = qos_profiles()
    bag = tmp_path / "run1"
    latched = node.create_publisher(lss_msgs.AssemblyState, ASSEMBLY_STATE_TOPIC, qos["assembly_state"])
    state = lss_msgs.AssemblyState(stage=1, plan="c5", stage_started_at=0.0)
    state.substructures = [lss_msgs.SubstructureInfo(index=1, type_name="truss_bay13", neighbours=[])]
    latched.publish(state)  # before the recorder exists: only TRANSIENT_LOCAL brings it in
    measurement = node.create_publisher(lss_msgs.SubstructureMeasurement, measurement_topic(1), qos["measurement"])
    ignored = node.create_publisher(String, "/elsewhere/chatter", 10)  # matches no pattern

    proc, log = start_recorder(
        tmp_path, "-p", f"output:={bag}", "-p", "discovery_period:=0.1", "-p", "record_streams:=true"
    )
    try:
        wait_for(
            lambda: measurement.get_subscription_count() >= 1 and latched.get_subscription_count() >= 1,
            30.0,
            "the recorder's subscriptions",
        )
        t_start = time.time_ns()
        n_measurements = 100
        msgs = []
        for k in range(n_measurements):
            m = lss_msgs.SubstructureMeasurement(stage=1, substructure=1, step=k, y=1e-4 * k, tip_z=-2e-4 * k)
            m.header.stamp.sec, m.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
            msgs.append(m)
        publish_at(measurement, msgs, 100.0, also=lambda: ignored.publish(String(data="not recorded")))

        late = node.create_publisher(lss_msgs.StepAck, STEP_ACK_TOPIC, qos["step_ack"])  # appears later
        wait_for(lambda: late.get_subscription_count() >= 1, 30.0, "the subscription to the late topic")
        n_late = 20
        publish_at(late, [lss_msgs.StepAck(step=k, finish=k == n_late - 1) for k in range(n_late)], 100.0)
        time.sleep(1.0)  # let the last messages arrive
        t_end = time.time_ns()
        publishers = {
            t: node.get_publishers_info_by_topic(t)
            for t in (ASSEMBLY_STATE_TOPIC, measurement_topic(1), STEP_ACK_TOPIC)
        }
    finally:
        returncode = stop(proc, signal.SIGINT)
    output = log.read_text()
    assert returncode == 0, output

    info = read_metadata(bag)
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {ASSEMBLY_STATE_TOPIC: 1, measurement_topic(1): n_measurements, STEP_ACK_TOPIC: n_late}
    assert info["message_count"] == 1 + n_measurements + n_late
    metas = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    for topic, key in ((ASSEMBLY_STATE_TOPIC, "assembly_state"), (measurement_topic(1), "measurement")):
        offered = metas[topic]["offered_qos_profiles"]  # what the publisher offered, as the graph reports it
        expected = (qos[key].reliability.name.lower(), qos[key].durability.name.lower())
        assert [(q["reliability"], q["durability"]) for q in offered] == [expected]
    assert metas[ASSEMBLY_STATE_TOPIC]["offered_qos_profiles"][0]["durability"] == "transient_local"
    for topic, infos in publishers.items():
        assert metas[topic]["type_description_hash"] == str(infos[0].topic_type_hash)
        assert metas[topic]["type_description_hash"] == md.type_description_hash(metas[topic]["type"])

    with AnyReader([bag]) as reader:
        got = {}
        for connection, timestamp, raw in reader.messages():
            assert t_start - 5_000_000_000 <= timestamp <= t_end
            got.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    assert [m.step for m in got[measurement_topic(1)]] == list(range(n_measurements))
    assert [m.tip_z for m in got[measurement_topic(1)]] == [m.tip_z for m in msgs]
    assert [m.step for m in got[STEP_ACK_TOPIC]] == list(range(n_late))
    (recorded_state,) = got[ASSEMBLY_STATE_TOPIC]
    assert (recorded_state.stage, recorded_state.plan) == (1, "c5")
    assert recorded_state.substructures[0].type_name == "truss_bay13"

    via_mcap = {}
    for path in info["relative_file_paths"]:
        for item in read_ros2_messages(str(bag / path)):
            via_mcap.setdefault(item.channel.topic, []).append(item)
    assert {t: len(v) for t, v in via_mcap.items()} == counts
    times = [item.log_time_ns for item in via_mcap[measurement_topic(1)]]
    assert times == sorted(times)
    assert [item.ros_msg.step for item in via_mcap[measurement_topic(1)]] == list(range(n_measurements))


def test_by_default_the_loops_streams_are_left_out(node, tmp_path):
    """/lss/plant/step is recorded; the measurement and control streams, batches and acks beside it are not."""
    qos = qos_profiles()
    bag = tmp_path / "compact"
    step = node.create_publisher(lss_msgs.PlantStep, PLANT_STEP_TOPIC, qos["plant_step"])
    streams = [
        node.create_publisher(lss_msgs.SubstructureMeasurement, measurement_topic(1), qos["measurement"]),
        node.create_publisher(lss_msgs.ControlCommand, control_topic(1), qos["control"]),
        node.create_publisher(lss_msgs.ControlCommandBatch, COMMAND_BATCH_TOPIC, qos["command_batch"]),
        node.create_publisher(lss_msgs.StepAck, STEP_ACK_TOPIC, qos["step_ack"]),
    ]
    proc, log = start_recorder(tmp_path, "-p", f"output:={bag}", "-p", "discovery_period:=0.1")
    try:
        wait_for(lambda: step.get_subscription_count() >= 1, 30.0, "the recorder's subscription")
        for k in range(20):
            step.publish(lss_msgs.PlantStep(step=k, stage=1, y=[1e-4 * k], ydot=[0.0], tip_z=[0.0], u_applied=[0.0]))
            streams[0].publish(lss_msgs.SubstructureMeasurement(stage=1, substructure=1, step=k))
            streams[1].publish(lss_msgs.ControlCommand(substructure=1, step=k, law="pd_consensus"))
            streams[2].publish(lss_msgs.ControlCommandBatch(host="/lss/h", substructure=[1], step=[k], u=[0.0]))
            streams[3].publish(lss_msgs.StepAck(step=k))
        wait_for(lambda: step.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "the recorder's acks")
        time.sleep(0.5)  # five more looks at the graph
        assert [p.get_subscription_count() for p in streams] == [0, 0, 0, 0]  # never subscribed to
    finally:
        returncode = stop(proc, signal.SIGINT)
    assert returncode == 0, log.read_text()
    assert "not the loop's streams" in log.read_text()
    info = read_metadata(bag)
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {PLANT_STEP_TOPIC: 20}


def test_sigterm_finalizes_and_names_can_be_remapped(node, tmp_path):
    bag = tmp_path / "idle"
    proc, log = start_recorder(
        tmp_path,
        "-r",
        "__node:=rec_term",
        "-r",
        "__ns:=/recording_test",
        "-p",
        f"output:={bag}",
        "-p",
        "topics:=['/nothing/**']",
        "-p",
        "compression:=none",
    )
    try:
        wait_for(
            lambda: (
                ("rec_term", "/recording_test") in node.get_node_names_and_namespaces()
                and "recording to" in log.read_text()
            ),
            30.0,
            "the remapped node",
        )
    finally:
        returncode = stop(proc, signal.SIGTERM)
    assert returncode == 0, log.read_text()
    info = read_metadata(bag)
    assert info["message_count"] == 0 and info["relative_file_paths"] == ["idle_0.mcap"]
    with AnyReader([bag]) as reader:
        assert list(reader.messages()) == []


def test_refuses_a_non_empty_output_directory(tmp_path):
    bag = tmp_path / "taken"
    bag.mkdir()
    (bag / "keep.txt").write_text("mine")
    proc, log = start_recorder(tmp_path, "-p", f"output:={bag}")
    assert proc.wait(timeout=30) == 2
    assert "not empty" in log.read_text()
    assert os.listdir(bag) == ["keep.txt"]
    proc, log = start_recorder(tmp_path, "-p", "compression:=bz2", "-p", f"output:={tmp_path / 'other'}")
    assert proc.wait(timeout=30) == 2
    assert "compression" in log.read_text()
    assert not (tmp_path / "other").exists()


@pytest.mark.parametrize(
    ("overrides", "recorded"),
    [
        ({}, {PLANT_STEP_TOPIC}),
        (
            {"record_streams": True},
            {PLANT_STEP_TOPIC, measurement_topic(2), control_topic(2), STEP_ACK_TOPIC, COMMAND_BATCH_TOPIC},
        ),
        ({"topics": ["/lss/**", measurement_topic(2)]}, {PLANT_STEP_TOPIC, measurement_topic(2)}),  # named exactly
        (
            {"all": True},
            {
                PLANT_STEP_TOPIC,
                measurement_topic(2),
                control_topic(2),
                "/elsewhere",
                STEP_ACK_TOPIC,
                COMMAND_BATCH_TOPIC,
            },
        ),
    ],
)
def test_which_topics_are_selected(tmp_path, overrides, recorded):
    from rclpy.parameter import Parameter

    from sim_node.recorder_node import RecorderNode

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    params = [Parameter("output", value=str(tmp_path / "bag"))]
    params += [Parameter(name, value=value) for name, value in overrides.items()]
    recorder = RecorderNode(context=context, parameter_overrides=params)
    try:
        candidates = [PLANT_STEP_TOPIC, measurement_topic(2), control_topic(2), "/elsewhere"]
        candidates += [STEP_ACK_TOPIC, COMMAND_BATCH_TOPIC]
        assert {t for t in candidates if recorder.selected(t)} == recorded
    finally:
        recorder.close()
        recorder.destroy_node()
        rclpy.try_shutdown(context=context)


def test_what_was_delivered_but_not_yet_called_back_is_written_at_the_stop(node, tmp_path):
    """A reliable writer sees its samples acknowledged before the recorder's callbacks ran; none is lost.

    The recorder here is never spun, so no callback runs: everything it has
    must come from the stop, after the context is shut down as a signal does.
    """
    from rclpy.parameter import Parameter

    from sim_node.recorder_node import RecorderNode

    qos = qos_profiles()
    step = node.create_publisher(lss_msgs.PlantStep, PLANT_STEP_TOPIC, qos["plant_step"])
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    bag = tmp_path / "bag"
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("output", value=str(bag))])
    try:
        wait_for(lambda: (recorder._discover(), PLANT_STEP_TOPIC in recorder._recorded)[1], 30.0, "the topic")
        wait_for(lambda: step.get_subscription_count() >= 1, 30.0, "the recorder's subscription")
        for k in range(50):
            step.publish(lss_msgs.PlantStep(step=k, stage=1, y=[1e-4 * k], ydot=[0.0], tip_z=[0.0], u_applied=[0.0]))
        wait_for(lambda: step.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "the recorder's acks")
        rclpy.try_shutdown(context=context)
    finally:
        recorder.close()
        recorder.destroy_node()
        rclpy.try_shutdown(context=context)
    steps = [m.ros_msg.step for m in read_ros2_messages(str(next(bag.glob("*.mcap"))))]
    assert steps == list(range(50))


def _recorder_with(tmp_path, **overrides):
    """A RecorderNode in this process with ``overrides`` (output defaults to a new bag directory)."""
    from rclpy.parameter import Parameter

    from sim_node.recorder_node import RecorderNode

    overrides.setdefault("output", str(tmp_path / "bag"))
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        params = [Parameter(name, value=value) for name, value in overrides.items()]
        recorder = RecorderNode(context=context, parameter_overrides=params)
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise
    return recorder, context


@pytest.mark.parametrize(
    "overrides, named",
    [
        ({"output": ""}, "output: required"),
        ({"split_size": -1}, "split_size: must be an integer >= 0"),
        ({"split_size": 5}, "split_size: must be 0 or >= "),
        ({"split_size": 2.5}, "split_size: must be an integer"),
        ({"split_duration": "soon"}, "split_duration: must be a number"),
        ({"split_duration": -1.0}, "split_duration"),
        ({"discovery_period": 0.0}, "discovery_period: must be > 0"),
        ({"chunk_size": 0}, "chunk_size: must be an integer >= 1"),
        ({"compression": "bz2"}, "compression = 'bz2': must be one of ['zstd', 'none']"),
        ({"all": "yes"}, "all: must be true or false"),
        ({"record_streams": 1}, "record_streams: must be true or false"),
        ({"topics": [1, 2]}, "topics"),
        ({"topics": ""}, "topics: empty"),
        ({"topics": ["relative/name"]}, "not an absolute topic name"),
    ],
)
def test_a_bad_parameter_is_refused_naming_it_and_its_value(tmp_path, overrides, named):
    from sim_node.recorder_node import RecorderConfigError

    with pytest.raises(RecorderConfigError) as exc:
        _recorder_with(tmp_path, **overrides)
    assert named in str(exc.value)
    assert not (tmp_path / "bag").exists()  # refused before the bag is made


def test_the_parameters_take_the_types_a_command_line_gives_and_are_described(tmp_path):
    recorder, context = _recorder_with(tmp_path, split_duration=5, discovery_period=1, topics="/a/**, /b")
    try:
        assert recorder.selected("/a/x/y") and recorder.selected("/b") and not recorder.selected("/c")
        assert "MCAP chunk compression" in recorder.describe_parameter("compression").description
        assert recorder.describe_parameter("output").read_only
    finally:
        recorder.close()
        recorder.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_runs_recorder_leaves_forged_plant_steps_out(node, tmp_path, monkeypatch):
    """With the run's key and id, the recorder writes the plant's steps and not the forged ones between them."""
    from lss_core.auth import KEY_FILE_ENV, NO_MAC, RUN_ID_ENV, RunKey, Signer, new_run_id
    from lss_ros import message_auth, wire

    key_file = RunKey.generate().write(tmp_path / "run.key")
    run_id = new_run_id()
    monkeypatch.setenv(KEY_FILE_ENV, str(key_file))
    monkeypatch.setenv(RUN_ID_ENV, run_id)
    run = Signer(RunKey.from_file(key_file), run_id)
    bag = tmp_path / "run_bag"
    step = node.create_publisher(lss_msgs.PlantStep, PLANT_STEP_TOPIC, qos_profiles()["plant_step"])
    proc, log = start_recorder(tmp_path, "-p", f"output:={bag}", "-p", "discovery_period:=0.1")
    try:
        wait_for(lambda: step.get_subscription_count() >= 1, 30.0, "the recorder's subscription")
        for k in range(20):
            fields = wire.PlantStep(k * 10**7, k, 1, (1e-4 * k,), (0.0,), (0.0,), (0.0,), ("pd",), (0,), NO_MAC)
            step.publish(message_auth.signed_encoded(run, fields))
            step.publish(wire.encode_plant_step(fields._replace(y=(1.0,), mac=os.urandom(16))))
        wait_for(lambda: step.wait_for_all_acked(rclpy.duration.Duration(seconds=1)), 30.0, "the recorder's acks")
    finally:
        returncode = stop(proc, signal.SIGINT)
    text = log.read_text()
    assert returncode == 0, text
    assert "20 forged plant steps not recorded" in text, text
    info = read_metadata(bag)
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {PLANT_STEP_TOPIC: 20}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        steps = [m.ros_msg for f in sorted(bag.glob("*.mcap")) for m in read_ros2_messages(str(f))]
    assert [s.step for s in steps] == list(range(20)) and all(s.y[0] < 1.0 for s in steps)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_recorder_writes_leaves_every_record_whole(node, tmp_path, sig):
    """SIGINT raised KeyboardInterrupt inside a callback's write (Python's default handler, which rclpy's
    chains to): a message record was left half written, the stop then wrote more after it, and the bag
    could not be read past it (a CI run). The stop now comes between two writes: every record decodes."""
    qos = qos_profiles()
    pub = node.create_publisher(lss_msgs.ControlCommand, control_topic(3), qos["control"])
    for attempt in range(3):
        bag = tmp_path / f"busy_{sig.name}_{attempt}"
        proc, log = start_recorder(
            tmp_path, "-p", f"output:={bag}", "-p", "discovery_period:=0.05", "-p", "record_streams:=true"
        )
        try:
            wait_for(lambda: pub.get_subscription_count() >= 1, 30.0, "the recorder's subscription")
            msg = lss_msgs.ControlCommand(substructure=3, step=1, law="pd_consensus")
            t_end = time.monotonic() + 1.0 + 0.3 * attempt
            while time.monotonic() < t_end:  # the recorder writes all the time
                for _ in range(200):
                    pub.publish(msg)
            proc.send_signal(sig)
            for _ in range(2000):  # and goes on getting messages while it stops
                pub.publish(msg)
            returncode = proc.wait(timeout=30)  # one signal, as launch sends
        finally:
            stop(proc, signal.SIGKILL)
        text = log.read_text()
        assert returncode in (0, 1), text
        assert "Exception in" not in text, text
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            laws = {m.ros_msg.law for f in sorted(bag.glob("*.mcap")) for m in read_ros2_messages(str(f))}
        assert laws == {"pd_consensus"}
