"""A recorder of an earlier run that replays its host announcements and final state (issue 21, leftover 3).

    python announcement_replayer.py RECORDED DOMAIN RATE SECONDS

RECORDED is a file of the earlier run's messages as a recorder kept them: one line per message,
``TOPIC HEX`` (its CDR bytes, MAC included: they were signed with the key this run uses too). The
replayer holds no key (none is in its environment): it publishes the bytes as they are, each topic
from a writer with the real one's QoS (latched), RATE messages a second in all for SECONDS, from
at once (before the host and the run start).

It prints "started" when it starts sending and, at the end, one JSON line: the messages sent.
"""

import json
import sys
import time

import rclpy
from lss_msgs.msg import AssemblyState, ControllerHostAnnouncement
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from lss_ros import ros_graph


def main() -> int:
    recorded, domain, rate, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    messages = []
    with open(recorded, encoding="ascii") as f:
        for line in f:
            topic, data = line.split()
            messages.append((topic, bytes.fromhex(data)))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("recorder_of_an_earlier_run", context=ctx)
    qos = ros_graph.qos_profiles()
    kinds = {
        ros_graph.CONTROLLER_HOSTS_TOPIC: (ControllerHostAnnouncement, qos["controller_hosts"]),
        ros_graph.ASSEMBLY_STATE_TOPIC: (AssemblyState, qos["assembly_state"]),
    }
    writers = {t: node.create_publisher(kinds[t][0], t, kinds[t][1]) for t in {t for t, _ in messages}}
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    print("started", flush=True)
    sent, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        topic, data = messages[sent % len(messages)]
        writers[topic].publish(data)
        sent += 1
        ex.spin_once(timeout_sec=max(0.0, start + sent / rate - time.monotonic()))
    print(json.dumps({"sent": sent}), flush=True)
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
