"""A peer on the run's domain without the run's key (run as a process by test_security.py).

It reads substructure 3's measurement topic and forges what the run must refuse:
commands for the current step (u = 5 N and 1e300 N, at RATE messages per second
for SECONDS), an assembly state, an ack that finishes the run, and service calls
that stop the plant, append a substructure and switch controller 3's law. It
prints one JSON line: the messages sent, the rate reached and each service's answer.

    python rogue_peer.py DOMAIN SECONDS RATE
"""

import json
import sys
import time

import rclpy
from lss_msgs.msg import AssemblyState, ControlCommand, StepAck, SubstructureInfo, SubstructureMeasurement
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message

from lss_ros import ros_graph


def main() -> int:
    domain, seconds, rate = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rogue", context=ctx)
    qos = ros_graph.qos_profiles()
    commands = node.create_publisher(ControlCommand, ros_graph.control_topic(3), qos["control"])
    states = node.create_publisher(AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, qos["assembly_state"])
    acks = node.create_publisher(StepAck, ros_graph.STEP_ACK_TOPIC, qos["step_ack"])
    latest = [-1]
    node.create_subscription(
        SubstructureMeasurement,
        ros_graph.measurement_topic(3),
        lambda m: latest.__setitem__(0, max(latest[0], m.step)),
        qos["measurement"],
    )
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
    while latest[0] < 0 and time.monotonic() < deadline:  # the run's first step is out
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
    elapsed = time.monotonic() - start
    print(json.dumps({"sent": sent, "rate": sent / elapsed, "answers": answers}), flush=True)
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
