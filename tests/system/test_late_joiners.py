"""Late joiners: an observer that subscribes mid-run sees the run from where it joined, no replay.

An observer adapts its QoS to what the publishers offer, as ``ros2 topic echo``
does (transient-local only if every publisher offers it). On a measurement or
control topic (volatile streams) it gets the steps from the one it joined at on; on
the lockstep exchange (``/lss/plant/step``, latched) a node that joins late
still gets the current step at once, which is what a controller started
mid-run needs.
"""

import threading
import time

from collector import Collector
from test_faults import _lss_run
from waiting import wait_for

# 10000 steps, which the test ends once it has seen what it needs: the observer joins after step 300,
# and at 1000 steps/s a 1000-step run had ended before it matched (seen in CI).
PLAN = """
plan:
  name: c5late
  sequence: c5
  t_end: 100.0
  controller: {enabled: true, law: pd_consensus}
"""


class _Observer:
    """A node of its own that joins the run late and subscribes as ``ros2 topic echo`` would."""

    def __init__(self, domain: int):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("late_observer", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self.steps: dict[str, list[int]] = {}
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                break

    def echo(self, topic: str, msg_type):
        """Subscribe with the durability every publisher offers (``ros2 topic echo``'s rule), depth 10."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        offered = [p.qos_profile for p in self.node.get_publishers_info_by_topic(topic)]
        assert offered, f"no publisher on {topic}"
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(
            depth=10,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

        def on_msg(msg):
            with self.changed:
                self.steps.setdefault(topic, []).append(int(msg.step))
                self.changed.notify_all()

        self.node.create_subscription(msg_type, topic, on_msg, qos)
        return latched

    def wait_for_writers(self, topics, timeout: float):
        """Until this node's graph shows a writer on each of ``topics`` (discovery has no event to wait on)."""
        deadline = time.monotonic() + timeout
        while not all(self.node.get_publishers_info_by_topic(t) for t in topics):
            assert time.monotonic() < deadline, f"no writer on {topics} after {timeout} s"
            time.sleep(0.02)

    def close(self):
        self.node.destroy_node()
        self.ctx.try_shutdown()
        self.thread.join(timeout=5)


def test_a_late_observer_sees_measurements_from_where_it_joined_and_the_current_plant_step(
    tmp_path, domain, isolated_db
):
    from lss_msgs.msg import ControlCommand, PlantStep, SubstructureMeasurement

    proc, _out = _lss_run(tmp_path, domain, isolated_db, PLAN, "--no-record")
    watch = Collector(domain, 1)
    observer = None
    try:
        watch.wait_for_step(300, 120)
        observer = _Observer(domain)
        observer.wait_for_writers(
            ["/lss/substructure_2/measurement", "/lss/substructure_2/control", "/lss/plant/step"], 30
        )
        joined = watch.latest_step()
        assert not observer.echo("/lss/substructure_2/measurement", SubstructureMeasurement)
        assert not observer.echo("/lss/substructure_2/control", ControlCommand)
        assert observer.echo("/lss/plant/step", PlantStep)
        wait_for(
            observer.changed,
            lambda: (
                len(observer.steps.get("/lss/substructure_2/measurement", [])) >= 20
                and len(observer.steps.get("/lss/substructure_2/control", [])) >= 20
                and "/lss/plant/step" in observer.steps
            ),
            60,
            "the observer's first messages",
        )
        with observer.lock:
            measured = list(observer.steps["/lss/substructure_2/measurement"])
            commanded = list(observer.steps["/lss/substructure_2/control"])
            stepped = list(observer.steps["/lss/plant/step"])
        # No replay of old steps: the first measurement is one published after the observer joined, then
        # newer ones in order (a depth-10 reader slower than the run keeps the newest 10, as echo does).
        assert measured[0] >= joined, (joined, measured[:5])
        assert measured == sorted(set(measured)), measured
        assert commanded[0] >= joined and commanded == sorted(set(commanded)), (joined, commanded[:5])
        # The latched exchange hands a late node steps published before it joined (a controller started
        # mid-run gets the current step at once).
        assert min(stepped) <= joined, (joined, stepped[:3])
    finally:
        if observer is not None:
            observer.close()
        watch.close()
        proc.terminate()
        proc.communicate(timeout=60)
