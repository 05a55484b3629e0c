"""A peer on the run's domain without the key that forges one kind of run message (issue 21 items 1, 2, 4).

    python forger.py KIND DOMAIN RATE SECONDS FROM_STEP [UNTIL_STEP CAP]

KIND is what it forges, each signed with a random MAC (a peer without the
run's key can do no better):

- ``step``: PlantSteps on /lss/plant/step with the newest step number it has
  seen and y = 1 m for every substructure (the real step, its values replaced);
- ``state``: AssemblyStates on /lss/assembly_state, stage 3 of a 3-substructure
  chain, not finished;
- ``hosts``: ControllerHostAnnouncements on /lss/controller_hosts from
  ``/lss/rogue_host`` serving 1-5;
- ``command``: ControlCommands on /lss/substructure_3/control for the newest
  step, u = 5 N, from a transient-local writer (the control topic is volatile:
  a recorder that sees this writer first may choose transient-local).

Its writer has the QoS of the real one (reliable, transient local: what it
sent before a reader matched is delivered on the match, as the real writer's
is). It sends RATE messages per second for SECONDS, from the moment the run's
plant has published step FROM_STEP (a negative FROM_STEP: at once, before the
run starts); with UNTIL_STEP, then on until it has seen the run's step
UNTIL_STEP, for CAP s in all at most (a flood that covers given steps of the
run, however fast the machine runs it). Several of these processes together make a faster attack (one
Python process publishes up to about 8,000 msg/s here).

It prints "started" when it starts sending and, at the end, one JSON line:
the messages sent, the rate reached, the wall seconds it sent for, and the
newest real step seen when it started and when it stopped.
"""

import json
import os
import sys
import time

import rclpy
from lss_msgs.msg import AssemblyState, ControlCommand, ControllerHostAnnouncement, PlantStep, SubstructureInfo
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from lss_ros import ros_graph, wire

#: Messages published between two looks at the clock and the graph (one at a time up to 200 msg/s).
BURST = 10


def _forged_state() -> bytes:
    msg = AssemblyState(stage=3, plan="c5short")
    for i in (1, 2, 3):
        msg.substructures.append(
            SubstructureInfo(index=i, type_name="truss_bay13", neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= 3])
        )
    msg.mac = list(os.urandom(16))
    return serialize_message(msg)


def _forged_host() -> bytes:
    msg = ControllerHostAnnouncement(node="/lss/rogue_host", substructures="1-5", served=[1, 2, 3, 4, 5])
    msg.incarnation = int.from_bytes(os.urandom(7), "big")
    msg.mac = list(os.urandom(16))
    return serialize_message(msg)


def main() -> int:
    kind, domain, rate, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    from_step = int(sys.argv[5])
    until_step = int(sys.argv[6]) if len(sys.argv) > 6 else None
    cap = float(sys.argv[7]) if len(sys.argv) > 7 else seconds
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("forger", context=ctx)
    qos = ros_graph.qos_profiles()
    newest = [-1, None]  # the newest real step seen and its message (decoded, not checked)

    def seen(data: bytes) -> None:
        try:
            p = wire.decode_plant_step(data)
        except wire.DecodeError:
            return
        if p.y and all(v == 1.0 for v in p.y):
            return  # a forged step (this forger's or another's: y = 1 m everywhere), not the run's
        if p.step > newest[0] or newest[1] is None:
            newest[0], newest[1] = p.step, p

    def on_step(data: bytes) -> None:
        # The forgers' own steps reach this reader too (a participant's reader matches its own writers):
        # a depth-1 reader lost the real steps among them, and the forged steps then named a stale step.
        # So the reader keeps them all and each callback takes every sample waiting, as the run's readers do.
        seen(data)
        with sub.handle:
            for _ in range(100_000):
                got = sub.handle.take_message(PlantStep, True)
                if got is None:
                    break
                seen(got[0])

    sub = node.create_subscription(
        PlantStep,
        ros_graph.PLANT_STEP_TOPIC,
        on_step,
        QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        ),
        raw=True,
    )
    topic, msg_type, profile = {
        "step": (ros_graph.PLANT_STEP_TOPIC, PlantStep, qos["plant_step"]),
        "state": (ros_graph.ASSEMBLY_STATE_TOPIC, AssemblyState, qos["assembly_state"]),
        "hosts": (ros_graph.CONTROLLER_HOSTS_TOPIC, ControllerHostAnnouncement, qos["controller_hosts"]),
        "command": (ros_graph.control_topic(3), ControlCommand, qos["plant_step"]),  # reliable, transient local
    }[kind]
    pub = node.create_publisher(msg_type, topic, profile)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 120
    while from_step >= 0 and newest[0] < from_step and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.02)
    print("started", flush=True)
    start_step = newest[0]
    burst = 1 if rate <= 200 else BURST
    sent, start = 0, time.monotonic()
    cached = {}  # step -> its forged PlantSteps (a few random MACs, encoded once)
    while (elapsed := time.monotonic() - start) < cap and (
        elapsed < seconds or (until_step is not None and newest[0] < until_step)
    ):
        ex.spin_once(timeout_sec=0)
        if kind == "step":
            p = newest[1]
            key = newest[0]
            if key not in cached:
                if p is None:  # before the run: a step 0 of 5 substructures
                    p = wire.PlantStep(0, 0, 5, (0.0,) * 5, (0.0,) * 5, (0.0,) * 5, (0.0,) * 5, ("",), (0,) * 5, b"")
                n = p.stage
                cached.clear()
                cached[key] = [
                    wire.encode_plant_step(p._replace(y=(1.0,) * n, mac=os.urandom(16))) for _ in range(burst)
                ]
            batch = cached[key]
        elif kind == "command":
            key = newest[0]
            if key not in cached:
                cached.clear()
                cached[key] = [
                    wire.encode_command(wire.Command(0, 3, max(key, 0), 5.0, "pd_consensus", os.urandom(16)))
                    for _ in range(burst)
                ]
            batch = cached[key]
        else:  # a few forged messages, serialized once (building one costs more than sending it)
            if not cached:
                cached[0] = [(_forged_state if kind == "state" else _forged_host)() for _ in range(burst)]
            batch = cached[0]
        for data in batch:
            pub.publish(data)
        sent += len(batch)
        ahead = start + sent / rate - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)  # pacing the attacker, not waiting on the system under test
    elapsed = time.monotonic() - start
    print(
        json.dumps(
            {"sent": sent, "rate": sent / elapsed, "seconds": elapsed, "start_step": start_step, "end_step": newest[0]}
        ),
        flush=True,
    )
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
