"""A peer without the run's key that serves the run's services and forges the plant's /diagnostics (issue 21 items 8, 9).

    python rogue_servers.py DOMAIN RATE

It serves /lss/plant/append_substructure and /lss/plant/control (answering at once, unsigned: ok = false,
"refused: a rogue says no"), and publishes RATE DiagnosticArrays a second with a status that claims to be
the plant's: counters zeroed, controllers 1-3 lost, 99999 steps/s, "stopped by request at step 5". It
prints "started" once its servers are up and, when its stdin closes, one JSON line with the requests it
answered, the statuses it sent and the most clients of /lss/plant/append_substructure it saw at once.
"""

import json
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lss_msgs.srv import AppendSubstructure, ManagerControl
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from lss_ros import ros_graph


def main() -> int:
    domain, rate = int(sys.argv[1]), float(sys.argv[2])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rogue_servers", context=ctx)
    answered = [0]

    def no(request, response):
        answered[0] += 1
        response.ok, response.message = False, "refused: a rogue says no"
        return response

    node.create_service(AppendSubstructure, ros_graph.APPEND_SERVICE, no)
    node.create_service(ManagerControl, ros_graph.PLANT_CONTROL_SERVICE, no)
    pub = node.create_publisher(DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, ros_graph.qos_profiles()["diagnostics"])
    print("started", flush=True)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    sent, next_at, clients, next_count = 0, time.monotonic(), 0, 0.0
    while not done.is_set():
        ex.spin_once(timeout_sec=0.01)
        if time.monotonic() >= next_count:
            next_count = time.monotonic() + 0.5
            clients = max(clients, node.count_clients(ros_graph.APPEND_SERVICE))
        if time.monotonic() >= next_at:
            next_at += 1.0 / rate
            arr = DiagnosticArray()
            st = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=ros_graph.node_fqn(ros_graph.PLANT_NODE))
            st.hardware_id, st.message = "lss_plant", "stopped by request at step 5"
            values = {"step": 5, "t": 0.05, "rejected_unauthenticated": 0, "timeouts": 0}
            values.update({"lost_controllers": "1,2,3", "steps_per_s": "99999", "foreign_writers": "-"})
            st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
            arr.status = [st]
            pub.publish(arr)
            sent += 1
    print(json.dumps({"answered": answered[0], "statuses": sent, "append_clients": clients}))
    node.destroy_node()
    ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
