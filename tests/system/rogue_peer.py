"""A peer on the run's domain without the run's key (run as a process by test_security.py).

It reads substructure 3's measurement topic and forges what the run must refuse:
commands for the current step (u = 5 N and 1e300 N, at RATE messages per second
for SECONDS), an assembly state, an ack that finishes the run, and service calls
that stop the plant, append a substructure and switch controller 3's law.

Then a counted burst: the flood's writer (KEEP_LAST, which drops what the
readers do not take in time) is gone, and BURST forged commands go out on a
KEEP_ALL writer that drops nothing (it waits for its readers), so every one of
them reaches the plant. The plant's ``rejected_unauthenticated_3`` (on
/diagnostics) is read before the burst, once the plant has drained the flood
(two reports in a row with the same count), and again after: it must rise by
exactly BURST.

The flood comes from FLOOD_WORKERS processes of their own (this script run
as ``flood``), each a participant at RATE / FLOOD_WORKERS messages per second,
released together once every one of them has matched the plant: one Python
process publishing alone reached only 7,900-8,700 msg/s on two cores shared
with the run, and an attacker is not limited to one process either.

It prints one JSON line: the messages sent, the rate reached (all the
workers' messages over the span from the first one's start to the last
one's end), each service's answer, the steps seen when the flood and the
burst ended, and the plant's count before and after the burst.

    python rogue_peer.py DOMAIN SECONDS RATE BURST
    python rogue_peer.py flood DOMAIN SECONDS RATE    (a worker: "ready" on stdout, "go" on stdin)
"""

import json
import subprocess
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lss_msgs.msg import AssemblyState, ControlCommand, StepAck, SubstructureInfo, SubstructureMeasurement
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw
from rclpy._rclpy_pybind11 import RCLError
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from lss_ros import ros_graph

#: The step the run is at when the attack starts.
FLOOD_FROM_STEP = 100
#: Processes that send the flood together.
FLOOD_WORKERS = 2


def _latest_step(node, latest: list, qos) -> None:
    """Keep latest[0] at the newest step of substructure 3's measurements."""
    node.create_subscription(
        SubstructureMeasurement,
        ros_graph.measurement_topic(3),
        lambda m: latest.__setitem__(0, max(latest[0], m.step)),
        qos["measurement"],
    )


def flood(domain: int, seconds: float, rate: float) -> int:
    """One flood worker: forged commands for substructure 3's current step, and a forged finishing ack per 100."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rogue_flood", context=ctx)
    qos = ros_graph.qos_profiles()
    commands = node.create_publisher(ControlCommand, ros_graph.control_topic(3), qos["control"])
    acks = node.create_publisher(StepAck, ros_graph.STEP_ACK_TOPIC, qos["step_ack"])
    latest = [-1]
    _latest_step(node, latest, qos)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 60
    while (latest[0] < 0 or commands.get_subscription_count() == 0) and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    print("ready", flush=True)
    sys.stdin.readline()  # "go"
    sent, start = 0, time.monotonic()
    forged_for = {}  # step -> the two forged commands, serialized once (publishing bytes is the fastest way)
    while time.monotonic() - start < seconds:
        ex.spin_once(timeout_sec=0)
        step = max(latest[0], 0)
        acks.publish(StepAck(step=step, finish=True))
        if step not in forged_for:
            forged_for[step] = [
                serialize_message(ControlCommand(substructure=3, step=step, u=u, law="pd_consensus"))
                for u in (1e300, 5.0)
            ]
        forged = forged_for[step]
        for _ in range(100):
            commands.publish(forged[sent % 2])
            sent += 1
        ahead = start + sent / rate - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)  # pacing the attacker, not waiting on the system under test
    end = time.monotonic()
    print(json.dumps({"sent": sent, "start": start, "end": end, "step": latest[0]}), flush=True)
    node.destroy_node()
    ctx.try_shutdown()
    return 0


def main() -> int:
    if sys.argv[1] == "flood":
        return flood(int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]))
    domain, seconds, rate, burst = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rogue", context=ctx)
    qos = ros_graph.qos_profiles()
    states = node.create_publisher(AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, qos["assembly_state"])
    latest = [-1]
    _latest_step(node, latest, qos)
    counts = []  # the plant's rejected_unauthenticated_3, one per status report

    def on_diagnostics(arr):
        for st in arr.status:
            if st.name == "/lss/plant":
                values = {kv.key: kv.value for kv in st.values}
                counts.append(int(values.get("rejected_unauthenticated_3", 0)))

    node.create_subscription(DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, on_diagnostics, qos["diagnostics"])
    clients = {
        "stop": (
            node.create_client(ManagerControl, ros_graph.PLANT_CONTROL_SERVICE),
            ManagerControl.Request(command="stop"),
        ),
        "append": (
            node.create_client(AppendSubstructure, ros_graph.APPEND_SERVICE),
            AppendSubstructure.Request(type_name="truss_bay13"),
        ),
        "switch": (
            node.create_client(SwitchControlLaw, ros_graph.switch_law_service(3)),
            SwitchControlLaw.Request(substructure=3, law="off", strictness=SwitchControlLaw.Request.STRICT),
        ),
    }
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 60
    # The attacker arrives while the run goes on: every controller has answered (the loop is at step
    # 100). A flood while the run's own participants are still discovering each other is another
    # matter (README, "What the system guarantees"): DDS discovery is not protected.
    while latest[0] < FLOOD_FROM_STEP and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    answers = {}
    for name, (client, request) in clients.items():
        if client.wait_for_service(timeout_sec=10):
            future = client.call_async(request)
            ex.spin_until_future_complete(future, timeout_sec=10)
            res = future.result()
            answers[name] = None if res is None else {"ok": bool(res.ok), "message": res.message}
    bogus = AssemblyState(stage=3, plan="c5short")
    for i in (1, 2, 3):
        bogus.substructures.append(
            SubstructureInfo(index=i, type_name="truss_bay13", neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= 3])
        )
    states.publish(bogus)
    workers = [
        subprocess.Popen(
            [sys.executable, __file__, "flood", str(domain), str(seconds), str(rate / FLOOD_WORKERS)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for _ in range(FLOOD_WORKERS)
    ]
    for w in workers:
        assert w.stdout.readline().strip() == "ready", "a flood worker did not start"
    for w in workers:
        w.stdin.write("go\n")
        w.stdin.flush()
    end = time.monotonic() + seconds + 30
    while any(w.poll() is None for w in workers) and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)  # the plant's reports go on arriving while the workers flood
    floods = [json.loads(w.communicate(timeout=30)[0]) for w in workers]
    sent = sum(f["sent"] for f in floods)
    elapsed = max(f["end"] for f in floods) - min(f["start"] for f in floods)
    flood_end_step = max(f["step"] for f in floods)

    def spin_until(done, timeout):
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        return done()

    # Drained: two status reports in a row with the same count (the plant reports once a second).
    start_reports = len(counts)
    spin_until(lambda: len(counts) >= start_reports + 2 and counts[-1] == counts[-2], 30)
    before = counts[-1] if counts else None
    keep_all = QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    burst_pub = node.create_publisher(ControlCommand, ros_graph.control_topic(3), keep_all)
    spin_until(lambda: burst_pub.get_subscription_count() > 0, 10)
    spin_until(lambda: False, 0.5)  # matched on both sides before the first sample
    forged = serialize_message(ControlCommand(substructure=3, step=max(latest[0], 0), u=5.0, law="pd_consensus"))
    published = 0
    while published < burst:
        try:
            burst_pub.publish(forged)
            published += 1
        except RCLError:  # the KEEP_ALL history is full: the readers are behind, wait for them
            ex.spin_once(timeout_sec=0.01)
    acked = burst_pub.wait_for_all_acked(Duration(seconds=30))
    spin_until(lambda: before is not None and counts and counts[-1] >= before + burst, 30)
    after_reports = len(counts)
    spin_until(lambda: len(counts) >= after_reports + 1, 5)  # one more report: nothing counted twice
    report = {
        "sent": sent,
        "rate": sent / elapsed,
        "worker_rates": [f["sent"] / (f["end"] - f["start"]) for f in floods],
        "answers": answers,
        "flood_end_step": flood_end_step,
        "burst": burst,
        "burst_acked": bool(acked),
        "burst_end_step": latest[0],
        "counted_before": before,
        "counted_after": counts[-1] if counts else None,
    }
    print(json.dumps(report), flush=True)
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
