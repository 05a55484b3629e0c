"""A recorder of an earlier run who replays its traffic into a later run that uses the same key (issue 21 item 6).

    python replayer.py BAG RUN_ID_FILE DOMAIN APPEND_AT_STEP

BAG is the earlier run's bag (``lss run --record-streams``: its commands and acks are in it). For every
new step k the later run's plant publishes, it sends the earlier run's recorded commands of step k
on their control topics and its ack of step k (its finishing ack at its own last step included) on
the manager's ack topic, each as recorded (their MACs are the earlier run's, made with the same key).
Once the later run reaches APPEND_AT_STEP it calls /lss/plant/append_substructure three times with
requests as the earlier run's manager signed them (the key and the earlier run's id, RUN_ID_FILE:
what a peer that captured them on the wire would send). The key comes from $LSS_RUN_KEY_FILE.

It prints "started" once it has read the bag and, when its stdin closes, one JSON line: the
messages replayed and the append answers it got.
"""

import json
import os
import sys
import threading
from pathlib import Path

import rclpy
from lss_msgs.msg import ControlCommand, PlantStep, StepAck
from lss_msgs.srv import AppendSubstructure
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rosbags.highlevel import AnyReader

from lss_core.auth import RunKey, Signer, read_run_id
from lss_ros import message_auth, ros_graph, wire


def _recorded(bag):
    """step -> [(topic, raw CDR)] of the earlier run's commands and acks."""
    by_step: dict[int, list] = {}
    with AnyReader([Path(bag)]) as reader:
        wanted = [c for c in reader.connections if c.topic.endswith("/control") or c.topic == ros_graph.STEP_ACK_TOPIC]
        for con, _, raw in reader.messages(connections=wanted):
            decode = wire.decode_ack if con.topic == ros_graph.STEP_ACK_TOPIC else wire.decode_command
            by_step.setdefault(int(decode(raw).step), []).append((con.topic, bytes(raw)))
    return by_step


def main() -> int:
    bag, run_id_file, domain, append_at = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    by_step = _recorded(bag)
    # An earlier run without a run id (before lss run chose one) signed with the key alone.
    run_id = read_run_id(run_id_file) if os.path.exists(run_id_file) else None
    earlier = Signer(RunKey.from_environment(), run_id)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("replayer", context=ctx)
    qos = ros_graph.qos_profiles()
    writers = {}
    for topic in {t for items in by_step.values() for t, _ in items}:
        if topic == ros_graph.STEP_ACK_TOPIC:
            writers[topic] = node.create_publisher(StepAck, topic, qos["step_ack"])
        else:
            writers[topic] = node.create_publisher(ControlCommand, topic, qos["control"])
    append = node.create_client(AppendSubstructure, ros_graph.APPEND_SERVICE)
    sent, answers, seen = [0], [], [-1]

    def on_step(data: bytes) -> None:
        try:
            k = wire.decode_plant_step(data).step
        except wire.DecodeError:
            return
        if k <= seen[0]:
            return
        for step in range(seen[0] + 1, k + 1):
            for topic, raw in by_step.get(step, []):
                writers[topic].publish(raw)
                sent[0] += 1
        seen[0] = k
        if k >= append_at and not answers:
            answers.append(None)
            for _ in range(3):
                req = message_auth.sign(earlier, AppendSubstructure.Request(type_name="truss_bay13"))
                append.call_async(req).add_done_callback(lambda f: answers.append(f.result().message))

    node.create_subscription(PlantStep, ros_graph.PLANT_STEP_TOPIC, on_step, qos["plant_step_reader"], raw=True)
    print("started", flush=True)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    while not done.is_set():
        ex.spin_once(timeout_sec=0.05)
    print(json.dumps({"replayed": sent[0], "newest_step": seen[0], "append_answers": [a for a in answers if a]}))
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    raise SystemExit(main())
