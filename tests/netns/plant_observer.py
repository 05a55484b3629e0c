"""Writes the plant's /diagnostics status reports as JSON lines (run inside a namespace by test_two_hosts.py).

Each line: {"wall": time.time(), "message": ..., "step": int, "lost": "3,4,5" or "-", "timeouts": int,
"values": {...}}. It runs until killed.

    python plant_observer.py OUTFILE
"""

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from lss_ros import ros_graph


def main() -> int:
    out = open(sys.argv[1], "a", buffering=1)  # line-buffered: the test reads it while it grows
    rclpy.init()
    node = rclpy.create_node("test_plant_observer", namespace="/test")

    def on_diagnostics(arr):
        for st in arr.status:
            if st.name != ros_graph.node_fqn(ros_graph.PLANT_NODE):
                continue
            values = {kv.key: kv.value for kv in st.values}
            line = {
                "wall": time.time(),
                "message": st.message,
                "step": int(values.get("step", -1)),
                "lost": values.get("lost_controllers", "-"),
                "timeouts": int(values.get("timeouts", 0)),
                "values": values,
            }
            out.write(json.dumps(line) + "\n")

    node.create_subscription(
        DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, on_diagnostics, ros_graph.qos_profiles()["diagnostics"]
    )
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
