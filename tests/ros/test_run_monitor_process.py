"""lss run's monitor process: it takes the plant's signed statuses, drops forged ones, counts controllers, ends at once.

The monitor (``python -m lss_cli.run_monitor``) is what lss run sees the graph through. Here a
stand-in plant publishes on /diagnostics what the real one does (a status signed with the run's key
and id) and a forger publishes the same status signed with another key; a node named like a
controller is on the graph. The monitor must show the real status only, count the forged one, count
the controller, and end within a second of reap().
"""

from __future__ import annotations

import io
import time

from lss_cli.run_monitor import MONITOR_NODE, GraphMonitor
from lss_core.auth import RunKey, Signer, new_run_id
from lss_ros import ros_graph


def _status(step: int, message: str, substructures: int):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    arr = DiagnosticArray()
    arr.header.stamp.sec = int(time.time())
    st = DiagnosticStatus(name="/lss/plant", hardware_id="lss_plant", message=message)
    st.values = [
        KeyValue(key="step", value=str(step)),
        KeyValue(key="timeouts", value="0"),
        KeyValue(key="substructures", value=str(substructures)),
    ]
    arr.status = [st]
    return arr


def test_the_monitor_process_shows_the_plants_signed_status_and_counts_forged_ones(tmp_path):
    import os

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from lss_ros import message_auth

    domain = int(os.environ["ROS_DOMAIN_ID"])
    key = RunKey.generate()
    key_file = key.write(tmp_path / "run.key")
    run_id = new_run_id()
    monitor = GraphMonitor(domain, 3, stream=io.StringIO(), controllers=3, check_domain=True)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        assert monitor.wait_for_domain_check() == []
        monitor.follow(str(key_file), run_id)
        node = rclpy.create_node("plant_stand_in", context=ctx)
        controller = rclpy.create_node("controller_2", namespace="/lss", context=ctx)  # kept: on the graph
        pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        real, forger = Signer(key, run_id), Signer(RunKey.generate(), run_id)
        end = time.monotonic() + 30
        while time.monotonic() < end and not (monitor.plant and monitor.forged_diagnostics and monitor.controllers_up):
            # (controllers_up 0 is "not yet": the one controller_2 node is there from the start)
            pub.publish(message_auth.signed_diagnostics(forger, _status(99, "forged", 7)))
            # step 0: the run has not stepped yet, so the monitor still counts the controllers
            pub.publish(message_auth.signed_diagnostics(real, _status(0, "waiting", 2)))
            time.sleep(0.2)
        assert monitor.plant.get("step") == "0" and monitor.plant_message == "waiting"
        assert "lss_mac" not in monitor.plant  # the signature values are not counters
        assert monitor.forged_diagnostics >= 1
        assert monitor.controllers_up == 1 and "1 of 3 controllers up" in monitor.startup_progress
        # The stage is the plant's signed count: the monitor reads no assembly state (a flood of forged
        # ones cost it 0.58 of 2 cores).
        assert monitor.stage == 2
        name, ns = MONITOR_NODE, ros_graph.NAMESPACE
        assert ros_graph.ASSEMBLY_STATE_TOPIC not in dict(node.get_subscriber_names_and_types_by_node(name, ns))
        assert "/diagnostics" in dict(node.get_subscriber_names_and_types_by_node(name, ns))
        controller.destroy_node()
        t0 = time.monotonic()
        monitor.reap()
        assert time.monotonic() - t0 < 1.5
        assert monitor.proc.poll() is not None
    finally:
        monitor.reap()
        ctx.try_shutdown()
